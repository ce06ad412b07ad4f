#include "litevilnet_fixture.h"

#include "vilrt/models/litevilnet.h"
#include "vilrt/reference/executor.h"

namespace vilrt::fixtures {

const ir::Graph& litevilnet_96x320() {
  static const ir::Graph g = [] {
    models::LiteViLNetOptions o;
    o.height = 96;
    o.width = 320;
    o.seed = 3;
    return models::build_litevilnet(o);
  }();
  return g;
}

const std::map<std::string, Tensor>& litevilnet_inputs() {
  static const auto in = [] {
    std::map<std::string, Tensor> m;
    uint64_t seed = 11;
    for (const auto& i : litevilnet_96x320().inputs) {
      Tensor t(i.shape);
      fill_uniform(t, seed++, -2.f, 2.f);
      m[i.name] = std::move(t);
    }
    return m;
  }();
  return in;
}

const Tensor& litevilnet_reference_logits() {
  static const Tensor t = ref::Executor(litevilnet_96x320()).run(litevilnet_inputs()).at("logits");
  return t;
}

}  // namespace vilrt::fixtures
