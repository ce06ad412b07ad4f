// Engines from plan files or plan bytes in memory.
#include "vilrt/vilrt.h"

#include "vilrt/plan/plan.h"

namespace vilrt {

const char* version() noexcept { return VILRT_VERSION; }

std::shared_ptr<const rt::Engine> load_engine(const std::filesystem::path& plan_file, const rt::EngineOptions& options) {
  return rt::Engine::load(plan_file, options);
}

std::shared_ptr<const rt::Engine> load_engine(std::span<const uint8_t> plan_bytes, const rt::EngineOptions& options,
                                              const std::string& origin) {
  return rt::Engine::create(plan::deserialize(plan_bytes, origin), options);
}

}  // namespace vilrt
