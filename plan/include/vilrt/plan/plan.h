// vilrt/plan/plan.h — the compiled plan: an ordered kernel list over one activation arena.
//
// A Plan is the in-memory form of a .plan file (docs/plan-format.md). Backends (CPU, Vulkan) and the
// plain plan executor consume it: every kernel names its kind (kernel_kind.h), its operands
// (bindings = views into the arena with explicit shape, layout, dtype and strides; weight refs into
// the plan's weight blob), typed conv/epilogue parameters, the source op's attributes, precision and
// dispatch hints. Nothing is implied: a binding's layout, dtype and strides are all a backend reads.
//
// Ownership: value type; a Plan owns its weight blob. Thread-safety: const access from many threads.
// Failure: deserialize / load_plan / verify throw vilrt::Error (Io for files, InvalidModel for
// content) whose message names the check that failed (size/header, checksum, flatbuffers verifier,
// format version, binding / weight / kernel at fault). Never crash on bad bytes.
// Contract: a plan that verify() accepts never crashes the engine. The checksum only detects
// accidents; verify() is the safety boundary (a re-sealed file passes the checksum), so everything
// a backend reads from a plan is checked there, against the limits below.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "vilrt/plan/kernel_kind.h"
#include "vilrt/ir/attr.h"
#include "vilrt/ir/ops.h"
#include "vilrt/tensor.h"

namespace vilrt::plan {

inline constexpr uint32_t kFormatVersion = ir::kPlanFormatVersion;  // from the op table (ops.def)
inline constexpr size_t kHeaderBytes = 32;
inline constexpr char kMagic[8] = {'V', 'I', 'L', 'R', 'T', 'P', 'L', 'N'};
inline constexpr uint64_t kWeightAlignment = 16;

// Limits verify() enforces on numbers read from a file, before anything is sized from them.
inline constexpr size_t kMaxRank = 8;                             // rank of a binding or weight
inline constexpr int64_t kMaxDim = int64_t(1) << 24;              // one dimension; also |integer attribute|
inline constexpr int64_t kMaxElements = int64_t(1) << 34;         // elements of one tensor, and a stride
inline constexpr uint64_t kMaxArenaBytes = uint64_t(1) << 36;     // memory.arena_bytes (64 GiB; the Engine's budget is lower)
inline constexpr uint32_t kMaxArenaAlignment = 1u << 16;          // memory.alignment
inline constexpr size_t kMaxAttrValues = 64;                      // values of one Ints / Floats attribute

enum class DType : uint8_t { F32 = 0, F16 = 1 };
enum class Layout : uint8_t { Plain = 0, NC4HW4 = 1 };
enum class Backend : uint8_t { Cpu = 0, Vulkan = 1 };
// Epilogue activation: the op table's activation rows (ir/include/vilrt/ir/ops.def), values stored.
using Activation = ir::Activation;

const char* to_string(DType d);
const char* to_string(Layout l);
const char* to_string(Backend b);
const char* to_string(Activation a);
size_t dtype_size(DType d);
// "relu" ... (the IR spelling of FusedConv's 'activation'); InvalidModel on an unknown name.
Activation activation_from_name(const std::string& ir_name);
const char* activation_ir_name(Activation a);

// Physical element strides of a dense tensor of `shape` in `layout` (NC4HW4: rank 4 only; strides of
// N, C-block, H, W, with the 4 lanes of a block contiguous).
std::vector<int64_t> dense_strides(Layout layout, const Shape& shape);
// Elements a dense tensor occupies (NC4HW4 pads C up to a multiple of 4).
int64_t dense_elements(Layout layout, const Shape& shape);

struct Binding {
  std::string name;
  DType dtype = DType::F32;
  Layout layout = Layout::Plain;
  Shape shape;
  std::vector<int64_t> strides;
  uint64_t offset = 0;   // bytes into the arena
  uint64_t extent = 0;   // bytes from offset to one past the last element (padding lanes included)
  int32_t buffer = -1;   // memory-plan buffer
  int32_t view_of = -1;  // binding whose storage this aliases, or -1

  // Element position (relative to offset) of a logical index.
  int64_t position(const std::vector<int64_t>& idx) const;
  // Bytes spanned: (largest position + 1) * dtype size (+ the lanes of the last channel block).
  uint64_t span_bytes() const;
  bool is_dense() const { return strides == dense_strides(layout, shape); }
};

struct WeightRef {
  std::string name;
  DType dtype = DType::F32;
  Shape shape;
  uint64_t offset = 0;  // into Plan::weights
  uint64_t size = 0;
};

struct Operand {
  enum class Type : uint8_t { None = 0, Binding = 1, Weight = 2 };
  Type type = Type::None;
  uint32_t index = 0;
};

struct ConvParams {
  int32_t kernel_h = 1, kernel_w = 1, stride_h = 1, stride_w = 1;
  int32_t pad_top = 0, pad_left = 0, pad_bottom = 0, pad_right = 0;
  int32_t dilation_h = 1, dilation_w = 1, groups = 1;
};

// The conv geometry that a (Fused)Conv's attributes (strides, dilations, pads, group) and its weight
// shape [Cout, Cin/group, (kh,) kw] say; a 1-D conv is 1 x kw. The compiler writes it into
// Kernel::conv, verify() checks that the two agree, and the backends read Kernel::conv alone.
// Throws InvalidModel (naming `owner`) when an attribute's count does not fit the weight's rank.
ConvParams conv_params_from(const ir::Attrs& attrs, const Shape& weight, const std::string& owner);

struct Epilogue {
  Activation activation = Activation::None;
  float alpha = ir::attr_float(ir::OpType::FusedConv, {}, "alpha");  // the op table's defaults
  float beta = ir::attr_float(ir::OpType::FusedConv, {}, "beta");
  bool has_bias = false, has_residual = false, has_blend = false;
};

struct SpecConstant {
  uint32_t id = 0;
  int32_t value = 0;
};

// Specialization-constant ids every kernel carries (docs/plan-format.md): the VILRT_PLAN_SPEC entries
// of the shader interface list, kSpecStorageF16 = 0 ... kSpecHasBlend = 9.
enum SpecId : uint32_t {
#define VILRT_PLAN_SPEC(name, id) kSpec##name = id,
#include "vilrt/shaders/interface.def"
};

struct Kernel {
  KernelKind kind = KernelKind::Copy;
  std::string name;
  std::vector<std::string> fused_from;
  std::vector<Operand> operands;
  std::vector<uint32_t> outputs;
  ir::Attrs attrs;
  bool has_conv = false;  // conv kinds: conv + epilogue are meaningful
  ConvParams conv;
  Epilogue epilogue;
  DType storage = DType::F32;
  DType accumulate = DType::F32;
  std::string fp32_reason;
  std::vector<uint32_t> dispatch;   // x, y, z
  std::vector<uint32_t> workgroup;  // x, y, z
  std::vector<SpecConstant> spec_constants;
  double macs = 0;
  // bf16 plans, conv kinds only: the CPU may run this conv's dot products in BF16 (where it has
  // them). Set by the compiler's rule (from 32 output channels per group) or by the BF16 calibration
  // (vilrt/api/calibrate.h), which clears it on the convs whose rounding flips road decisions.
  bool bf16 = false;
};
// The default rule for Kernel::bf16: dense convs with at least this many output channels per group
// (the compiler's, and the CPU engine option's on fp16 plans). Below it, LiteViLNet's 16-channel
// high-resolution 3x3s moved the road decision on real frames past 0.1 % of pixels.
inline constexpr int64_t kBf16MinCoutPerGroup = 32;

struct Buffer {
  uint64_t offset = 0, size = 0;
  int32_t first_kernel = -1, last_kernel = 0;
};

struct MemoryPlan {
  uint64_t arena_bytes = 0;
  uint32_t alignment = 256;
  uint64_t no_reuse_bytes = 0;
  std::vector<Buffer> buffers;
};

struct IoTensor {
  std::string name;
  uint32_t binding = 0;
  Shape shape;
  DType dtype = DType::F32;
  Layout layout = Layout::Plain;
  std::vector<float> mean, std;
  std::string description;
};

struct DeviceFeatures {
  bool fp16_storage = false;
  bool fp16_arithmetic = false;
  uint32_t subgroup_size = 0;
};

struct Plan {
  uint32_t format_version = kFormatVersion;
  std::string compiler_version;
  std::string model_name;
  uint64_t model_hash = 0;
  Backend backend = Backend::Cpu;
  DeviceFeatures features;
  bool fp16 = false;
  // --precision bf16: FP16 storage (fp16 is set too) and BF16 dot products for the convs that are not
  // FP32 islands, where the CPU has them (FP32 arithmetic elsewhere). false in plans from before it.
  bool bf16 = false;
  std::vector<IoTensor> inputs, outputs;
  std::vector<Binding> bindings;
  std::vector<Kernel> kernels;
  MemoryPlan memory;
  std::vector<WeightRef> weight_refs;
  std::vector<uint8_t> weights;  // the blob, 16-byte aligned entries
  std::map<std::string, std::string> metadata;

  // Weight decoded to FP32 (FP16 entries widened).
  Tensor weight(uint32_t index) const;
};

// The compile precision a plan records: "fp32", "fp16" (storage) or "bf16" (FP16 storage + BF16 dots).
inline const char* precision_name(const Plan& p) { return p.bf16 ? "bf16" : p.fp16 ? "fp16" : "fp32"; }

// Semantic checks (after the byte-level ones; plan/src/verify.cpp), all overflow-checked:
//  - shapes: dims in [1, kMaxDim] (weights [0, kMaxDim]), rank <= kMaxRank, elements <= kMaxElements;
//    strides, extent, offsets inside the arena and the binding's buffer; views inside their parent
//    and acyclic; weights inside the blob and the size their shape says;
//  - kernels: kind, operand count / types (operand 0 a binding, required operands present), attribute
//    names, kinds and ranges against the IR op table, and the op's shape inference on the operand
//    shapes giving the output binding's shape (pads / strides counts, axes in range, groups dividing
//    channels, Slice / Resize / Transpose parameters); conv kernels: the typed conv / epilogue / kind /
//    spec-constant fields equal what the attributes and weight shape say; dispatch / workgroup as
//    derived from the output shape;
//  - dataflow: every binding read is a graph input or written by an earlier kernel, no kernel writes
//    a graph input, every output is written, buffer live ranges cover each access and buffers live at
//    the same time do not overlap in the arena;
//  - I/O bindings dense plain FP32.
// Throws vilrt::Error(InvalidModel) naming the kernel index + name + kind (or binding / weight /
// buffer) and the field.
void verify(const Plan& p);

// File bytes: header + flatbuffers payload; identical Plans give identical bytes.
std::vector<uint8_t> serialize(const Plan& p);
// Identity of a plan's contents: xxh3-64 over its serialized structure (everything serialize() writes
// except the weight blob) and then the weight blob, streamed from p.weights without a copy. Equal for
// a plan and deserialize(serialize(plan)); any changed field or weight byte changes it. Cheap
// (≈ memory bandwidth over the weights); the Engine's plan_hash(). Not the file checksum (that one
// covers the header bytes too and needs the serialized file).
uint64_t content_hash(const Plan& p);
// Checks, in order: size and magic, header fields, checksum, flatbuffers verifier, then verify().
Plan deserialize(std::span<const uint8_t> bytes, const std::string& origin = "<memory>");

void save_plan(const Plan& p, const std::filesystem::path& file);
Plan load_plan(const std::filesystem::path& file);

// Recomputes the header checksum of serialized bytes in place (tests use it to craft files).
void reseal(std::vector<uint8_t>& file_bytes);

// `vilrt inspect FILE.plan`: header, I/O, memory plan, then one line per kernel with its operand
// shapes, layouts, precisions and arena offsets.
std::string describe_plan(const Plan& p);

}  // namespace vilrt::plan
