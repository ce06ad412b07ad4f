// The .vgraph loader refuses broken files and graphs with a message naming what is wrong.
#include <gtest/gtest.h>

#include <fstream>

#include "vilrt/error.h"
#include "vilrt/ir/serialize.h"

using namespace vilrt;
using namespace vilrt::ir;

namespace {

Graph base() {
  Graph g;
  g.add_input("x", {1, 4, 5, 5});
  g.add_weight("c.weight", Tensor({4, 4, 3, 3}, 0.1f));
  std::string y = g.add_node(OpType::Conv, "c", {"x", "c.weight"}, {{"pads", std::vector<int64_t>{1, 1, 1, 1}}});
  y = g.add_node(OpType::Relu, "r", {y});
  g.add_output(y);
  return g;
}

// Loads bytes and returns the error; fails the test when loading succeeds.
Error load_error(const std::vector<uint8_t>& bytes) {
  try {
    deserialize(bytes, "broken.vgraph");
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "loading succeeded";
  return Error(ErrorCategory::Internal, "none");
}

void expect_error(const std::vector<uint8_t>& bytes, ErrorCategory cat, const std::string& needle) {
  const Error e = load_error(bytes);
  EXPECT_EQ(e.category(), cat) << e.what();
  EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "message: " << e.what() << "\nexpected: " << needle;
  EXPECT_NE(std::string(e.what()).find("broken.vgraph"), std::string::npos) << e.what();
}

}  // namespace

TEST(LoaderErrors, TooShort) { expect_error({1, 2, 3}, ErrorCategory::InvalidModel, "too short"); }

TEST(LoaderErrors, NotAVgraph) {
  std::vector<uint8_t> junk(256, 0xAB);
  expect_error(junk, ErrorCategory::InvalidModel, "identifier 'VGRF' missing");
}

TEST(LoaderErrors, Truncated) {
  auto bytes = serialize(base());
  bytes.resize(bytes.size() / 2);
  expect_error(bytes, ErrorCategory::InvalidModel, "verification failed");
}

TEST(LoaderErrors, CorruptedOffsets) {
  auto bytes = serialize(base());
  // Root offset pointing past the end of the buffer.
  bytes[0] = 0xFF; bytes[1] = 0xFF; bytes[2] = 0xFF; bytes[3] = 0x7F;
  expect_error(bytes, ErrorCategory::InvalidModel, "verification failed");
}

TEST(LoaderErrors, NewerIrVersion) {
  Graph g = base();
  g.ir_version = kIrVersion + 1;
  expect_error(serialize(g), ErrorCategory::InvalidModel, "is newer than this build supports");
}

TEST(LoaderErrors, UnknownOp) {
  // Write a valid file, then rename the op in place: "Relu" -> "Relx".
  auto bytes = serialize(base());
  const std::string needle = "Relu";
  auto it = std::search(bytes.begin(), bytes.end(), needle.begin(), needle.end());
  ASSERT_NE(it, bytes.end());
  it[3] = 'x';
  const Error e = load_error(bytes);
  EXPECT_EQ(e.category(), ErrorCategory::Unsupported);
  EXPECT_NE(std::string(e.what()).find("node 1 'r': unknown op 'Relx'"), std::string::npos) << e.what();
}

TEST(LoaderErrors, DanglingInput) {
  Graph g = base();
  g.nodes[1].inputs[0] = "nowhere";
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 1 'r' (Relu): input 'nowhere' is not a graph input, a weight, or any node's output");
}

TEST(LoaderErrors, DoublyProducedTensor) {
  Graph g = base();
  g.nodes[1].outputs[0] = "c";
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 1 'r' (Relu): output 'c' is already produced");
}

TEST(LoaderErrors, Cycle) {
  Graph g = base();
  g.add_node(OpType::Add, "a1", {"r", "a2"});
  g.add_node(OpType::Relu, "a2", {"a1"});
  expect_error(serialize(g), ErrorCategory::InvalidModel, "is part of a cycle");
}

TEST(LoaderErrors, WeightSizeMismatch) {
  Graph g = base();
  g.weights.at("c.weight").data.resize(10);
  expect_error(serialize(g), ErrorCategory::InvalidModel, "weight 0 'c.weight': shape 4x4x3x3 needs 576 bytes, field 'data' has 40");
}

TEST(LoaderErrors, AttributeKindMismatch) {
  Graph g = base();
  g.nodes[0].attrs["group"] = 1.5f;
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 0 'c' (Conv): attribute 'group' has kind float, expected int");
}

TEST(LoaderErrors, UnknownAttribute) {
  Graph g = base();
  g.nodes[1].attrs["alpha"] = 0.1f;
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 1 'r' (Relu): unknown attribute 'alpha'");
}

TEST(LoaderErrors, ChannelMismatch) {
  Graph g = base();
  g.inputs[0].shape = {1, 5, 5, 5};
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 0 'c' (Conv): input has 5 channels but weight 4x4x3x3 with group 1 expects 4");
}

TEST(LoaderErrors, MissingRequiredAttribute) {
  Graph g = base();
  g.add_node(OpType::Concat, "cat", {"r", "r"});
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 2 'cat' (Concat): required attribute 'axis' is missing");
}

TEST(LoaderErrors, WrongArity) {
  Graph g = base();
  g.nodes[1].inputs.push_back("x");
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 1 'r' (Relu): has 2 inputs, Relu takes 1..1");
}

TEST(LoaderErrors, OutputNotProduced) {
  Graph g = base();
  g.outputs = {"ghost"};
  expect_error(serialize(g), ErrorCategory::InvalidModel, "graph output 'ghost' is not produced by any node");
}

TEST(LoaderErrors, NoOutputs) {
  Graph g = base();
  g.outputs.clear();
  expect_error(serialize(g), ErrorCategory::InvalidModel, "graph has no outputs");
}

TEST(LoaderErrors, DynamicInputShape) {
  Graph g = base();
  g.inputs[0].shape = {-1, 4, 5, 5};
  expect_error(serialize(g), ErrorCategory::InvalidModel, "graph input 'x' has non-static or invalid shape");
}

TEST(LoaderErrors, InferenceConsumesTrainingOnly) {
  Graph g = base();
  g.nodes[0].training_only = true;
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 1 'r' (Relu): inference node consumes 'c', the output of a training-only node");
}

TEST(LoaderErrors, ReshapeElementCount) {
  Graph g = base();
  g.add_node(OpType::Reshape, "rs", {"r"}, {{"shape", std::vector<int64_t>{1, 7}}});
  expect_error(serialize(g), ErrorCategory::InvalidModel, "node 2 'rs' (Reshape): cannot reshape 1x4x5x5 (100 elements) into 1x7");
}

TEST(LoaderErrors, MissingFile) {
  try {
    load("/nonexistent/dir/model.vgraph");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), ErrorCategory::Io);
    EXPECT_NE(std::string(e.what()).find("'/nonexistent/dir/model.vgraph': no such file"), std::string::npos) << e.what();
  }
}

TEST(LoaderErrors, RandomBitFlipsNeverCrash) {
  // Flip bytes all over a valid file: each load either succeeds (a flip in weight data) or
  // throws vilrt::Error — never crashes or throws anything else.
  const auto good = serialize(base());
  uint64_t s = 12345;
  int errors = 0;
  for (int trial = 0; trial < 400; ++trial) {
    auto bytes = good;
    for (int k = 0; k < 3; ++k) {
      s = s * 6364136223846793005ull + 1442695040888963407ull;
      bytes[size_t(s >> 33) % bytes.size()] ^= uint8_t(1u << ((s >> 20) & 7));
    }
    try {
      deserialize(bytes, "flip");
    } catch (const Error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 0);
}
