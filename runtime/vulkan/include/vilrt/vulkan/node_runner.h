// vilrt/vulkan/node_runner.h — runs ONE ir::Node on a Vulkan device through the same kernel table
// the plan backend uses (a one-kernel plan: the node becomes a plan::Kernel, its inputs dense plain
// tensors in the variant's storage type). The generic accuracy harness of tests/vulkan compares it
// with ref::run_node; bench/vulkan times it.
//
// Ownership: keeps the Device alive; owns its buffers. Thread-safety: one run at a time.
// Failure: Error(Unsupported) when the node has no Vulkan form; Error(Device) on Vulkan failures.
#pragma once

#include <memory>
#include <vector>

#include "vilrt/plan/plan.h"
#include "vilrt/ir/graph.h"
#include "vilrt/tensor.h"
#include "vilrt/vulkan/device.h"
#include "vilrt/vulkan/program.h"

namespace vilrt::vk {

// The plan kernel for an IR node (kind, conv params, epilogue, attrs), given its input shapes.
plan::Kernel kernel_from_node(const ir::Node& n, const std::vector<const Tensor*>& inputs);

class NodeRunner {
 public:
  // Uploads inputs (converted to the variant's storage dtype), encodes and records the node.
  // layout NC4HW4: rank-4 activations (not weights) are laid out channel-packed, as plans do.
  NodeRunner(std::shared_ptr<Device> dev, const ir::Node& n, const std::vector<const Tensor*>& inputs,
             shaders::Precision precision, bool timestamps = false, plan::Layout layout = plan::Layout::Plain);
  ~NodeRunner();
  // Runs the recorded command buffer; returns the output widened to FP32.
  Tensor run();
  Program& program() { return *program_; }

 private:
  std::shared_ptr<Device> dev_;
  plan::Kernel kernel_;
  Shape out_shape_;
  plan::DType dtype_;
  plan::Layout out_layout_ = plan::Layout::Plain;
  std::vector<Allocation> allocs_, stage_;
  Allocation out_, out_stage_;
  std::unique_ptr<Program> program_;
};

// Host conversion helpers (FP32 <-> the storage dtype, plain or NC4HW4 with zero padding lanes).
void pack_tensor(const Tensor& t, plan::DType dt, uint8_t* dst, plan::Layout layout = plan::Layout::Plain);
Tensor unpack_tensor(const uint8_t* src, plan::DType dt, const Shape& shape, plan::Layout layout = plan::Layout::Plain);
// Whether operand i of a kernel kind is an activation that plans may keep channel-packed.
bool packable_operand(plan::KernelKind kind, size_t i);

}  // namespace vilrt::vk
