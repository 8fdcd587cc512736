// PourNet's scale-out (issue 15 §3): `sai-train` with 1 process x 2N environments and
// `mpirun -np 2 sai-train` with 2 processes x N environments give the same policy after K
// updates, within floating-point reordering (the gradient sums and the observation statistics are
// added in another order). The tolerance is checked to be meaningful: a run with another seed
// differs from both by far more than it.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "host/pour/policy_file.hpp"
#include "support/temp_dir.hpp"

namespace {

using sai::host::pour::PolicyFile;

#if defined(SAI_MPIRUN) && defined(SAI_TRAIN_BIN)

// 3 updates of 4 x 128 steps on the ROM, ICM on (pournet.yaml).
int train(const std::string& prefix, const std::filesystem::path& out, int envs, int seed) {
  const std::string cmd = prefix + " \"" + SAI_TRAIN_BIN +
                          "\" --config \"" SAI_CONFIG_DIR
                          "/train/pournet.yaml\" --config-dir \"" SAI_CONFIG_DIR "\" --out \"" +
                          out.string() + "\" --envs " + std::to_string(envs) +
                          " --steps 1536 --seed " + std::to_string(seed) + " --quiet > \"" +
                          out.string() + ".log\" 2>&1";
  return std::system(cmd.c_str());
}

// Largest |a - b| over the weights, biases and the observation normalisation.
double max_difference(const PolicyFile& a, const PolicyFile& b) {
  EXPECT_EQ(a.layers.size(), b.layers.size());
  double d = (a.obs_mean - b.obs_mean).cwiseAbs().maxCoeff();
  d = std::max(d, (a.obs_std - b.obs_std).cwiseAbs().maxCoeff());
  for (std::size_t k = 0; k < a.layers.size() && k < b.layers.size(); ++k) {
    d = std::max(d, (a.layers[k].weight - b.layers[k].weight).cwiseAbs().maxCoeff());
    d = std::max(d, (a.layers[k].bias - b.layers[k].bias).cwiseAbs().maxCoeff());
  }
  return d;
}

class MpiLayouts : public sai::test::TempDirTest {
 protected:
  MpiLayouts() : TempDirTest("mpilayouts") {}
};

TEST_F(MpiLayouts, OneProcessTimesTwoNEqualsTwoProcessesTimesN) {
  std::filesystem::create_directories(dir_);
  const auto one = dir_ / "one", two = dir_ / "two", other = dir_ / "other";
  ASSERT_EQ(train("", one, 4, 3), 0) << "see " << one.string() << ".log";
  ASSERT_EQ(train(std::string("\"") + SAI_MPIRUN + "\" -np 2 --oversubscribe", two, 2, 3), 0)
      << "see " << two.string() << ".log";
  ASSERT_EQ(train("", other, 4, 4), 0);
  auto a = PolicyFile::load(one / "pournet.policy");
  auto b = PolicyFile::load(two / "pournet.policy");
  auto c = PolicyFile::load(other / "pournet.policy");
  ASSERT_TRUE(a && b && c);
  // Weights are float32 after 12 Adam steps of ~3e-4: reordered float sums stay below 1e-5;
  // another seed moves them by > 1e-3.
  constexpr double kTolerance = 2e-5;
  std::printf("max |difference|: 1x4 vs 2x2 %.3g, 1x4 vs other seed %.3g, 2x2 vs other seed %.3g\n",
              max_difference(*a, *b), max_difference(*a, *c), max_difference(*b, *c));
  EXPECT_LT(max_difference(*a, *b), kTolerance);
  EXPECT_GT(max_difference(*a, *c), 50 * kTolerance);
  EXPECT_GT(max_difference(*b, *c), 50 * kTolerance);
}

#else

TEST(MpiLayouts, OneProcessTimesTwoNEqualsTwoProcessesTimesN) {
  GTEST_SKIP() << "needs mpirun and sai-train";
}

#endif

}  // namespace
