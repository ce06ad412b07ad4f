// LiteViLNet at the paper's 384x1248 on the reference executor, against PyTorch (label: slow).
#include <gtest/gtest.h>

#include <cmath>

#include "vilrt/models/litevilnet.h"
#include "vilrt/reference/executor.h"

using namespace vilrt;

TEST(LiteViLNetSlow, MatchesPyTorchAt384x1248) {
  const std::string dir = VILRT_PT384_DIR;
  ir::Graph g = models::build_litevilnet({.height = 384, .width = 1248});
  models::load_weight_dump(g, dir + "/lv.weights.bin");
  const Tensor rgb = load_raw_f32(dir + "/rgb.f32", {1, 3, 384, 1248});
  const Tensor geo = load_raw_f32(dir + "/geo.f32", {1, 3, 384, 1248});
  const Tensor want = load_raw_f32(dir + "/logits.f32", {1, 1, 384, 1248});
  const Tensor got = ref::Executor(g).run({{"rgb", rgb}, {"geo", geo}}).at("logits");
  ASSERT_EQ(got.shape, want.shape);
  double max_ref = 0, max_diff = 0, sum = 0;
  for (size_t i = 0; i < want.data.size(); ++i) {
    ASSERT_TRUE(std::isfinite(got.data[i]));
    max_ref = std::max(max_ref, std::abs(double(want.data[i])));
    const double d = std::abs(double(got.data[i]) - double(want.data[i]));
    max_diff = std::max(max_diff, d);
    sum += d;
  }
  EXPECT_LE(max_diff, 1e-4 * max_ref);
  EXPECT_LE(sum / double(want.data.size()), 1e-5 * max_ref);
  std::printf("384x1248: max|logit| %.4f, max abs diff %.3g, mean abs diff %.3g\n", max_ref, max_diff,
              sum / double(want.data.size()));
}
