// vilrt/vulkan/program.h — a sequence of steps (dispatches, buffer copies) recorded ONCE into one
// command buffer with exactly the barriers its data hazards need, then resubmitted per run.
//
// Barriers: a global memory barrier is inserted before a step that reads bytes written, or writes
// bytes read or written, since the previous barrier (read-after-write, write-after-read, WAW);
// independent dispatches run without one. Optional timestamps: one query before the first step and
// one after each, so per-step device time is the difference of neighbours.
// Ownership: owns its command pool/buffer, fence, descriptor sets, texel buffer views, parameter buffer
// and query pool;
// keeps the Device alive. Thread-safety: run() is not reentrant (one Program per context).
// Failure: Error(Device) on Vulkan failures; run() on a lost device throws and never hangs
// (DeviceOptions::submit_timeout_ns bounds the wait).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <variant>
#include <vector>

#include "vilrt/vulkan/device.h"
#include "vilrt/vulkan/dispatch.h"

namespace vilrt::vk {

struct CopyStep {
  BufferRange src, dst;  // dst.range bytes are copied
  std::string label;
};
using Step = std::variant<Dispatch, CopyStep>;

struct ProgramStats {
  size_t dispatches = 0, copies = 0, barriers = 0, pipelines = 0;
};

class Program {
 public:
  Program(std::shared_ptr<Device> dev, std::vector<Step> steps, bool timestamps = false);
  ~Program();
  Program(const Program&) = delete;
  Program& operator=(const Program&) = delete;

  void run();  // submit the recorded command buffer and wait
  // After run() with timestamps: device milliseconds of each step (empty without timestamps).
  std::vector<double> step_ms() const;
  double total_ms() const;  // first to last timestamp
  const std::vector<Step>& steps() const { return steps_; }
  const ProgramStats& stats() const { return stats_; }

 private:
  void record();
  std::shared_ptr<Device> dev_;
  std::vector<Step> steps_;
  bool timestamps_;
  ProgramStats stats_;
  VkCommandPool pool_ = VK_NULL_HANDLE;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  bool submitted_ = false;  // run() was called: fence_ belongs to a submission
  VkQueryPool queries_ = VK_NULL_HANDLE;
  Allocation params_, dummy_;
  std::vector<VkDescriptorSet> sets_;
  std::map<std::tuple<VkBuffer, plan::DType, bool, VkDeviceSize, VkDeviceSize>, VkBufferView> views_;  // see record()
};

}  // namespace vilrt::vk
