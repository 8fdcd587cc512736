// PourNet's runtime in host/pour (issue 15 §4-5): the policy file round trip and its errors
// (bad magic, truncated, corrupted, mismatched dimensions - each naming file and field), the
// Eigen forward pass without allocation, and the baseline controllers.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>
#include <Eigen/Core>

#include "host/pour/controllers.hpp"
#include "support/alloc_counter.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai::host::pour;

PolicyFile random_policy(std::uint64_t seed, std::vector<std::string> features = {}) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 0.3);
  PolicyFile f;
  f.features = std::move(features);
  const int dim = f.obs_dim();
  int in = dim;
  for (int out : {16, 16, PolicyFile::kActDim}) {
    PolicyLayer l;
    l.weight = Eigen::MatrixXd::NullaryExpr(out, in, [&] { return n(rng); });
    l.bias = Eigen::VectorXd::NullaryExpr(out, [&] { return n(rng); });
    l.activation = out == PolicyFile::kActDim ? Activation::kIdentity : Activation::kTanh;
    f.layers.push_back(l);
    in = out;
  }
  f.obs_mean = Eigen::VectorXd::Constant(dim, 0.5);
  f.obs_std = Eigen::VectorXd::Constant(dim, 2.0);
  f.action_scale = Eigen::Vector2d(1.5, 0.2);
  f.steps = 1234;
  f.command = "sai-train --config x";
  f.train_config = "seed: 1\n";
  return f;
}

class PolicyFileTest : public sai::test::TempDirTest {
 protected:
  PolicyFileTest() : TempDirTest("policyfile") {}
  std::filesystem::path write(const std::string& bytes) {
    std::filesystem::create_directories(dir_);
    const auto p = dir_ / "p.policy";
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }
};

TEST_F(PolicyFileTest, RoundTripKeepsFloat32Weights) {
  const PolicyFile f = random_policy(1);
  std::filesystem::create_directories(dir_);
  ASSERT_TRUE(f.save(dir_ / "p.policy").has_value());
  auto g = PolicyFile::load(dir_ / "p.policy");
  ASSERT_TRUE(g.has_value()) << g.error().message;
  ASSERT_EQ(g->layers.size(), 3u);
  EXPECT_LT((g->layers[1].weight - f.layers[1].weight).cwiseAbs().maxCoeff(), 1e-7);
  EXPECT_EQ(g->steps, 1234);
  EXPECT_EQ(g->command, f.command);
  EXPECT_EQ(g->train_config, f.train_config);
  EXPECT_EQ(g->layers[2].activation, Activation::kIdentity);
}

TEST_F(PolicyFileTest, BadTruncatedCorruptedAndMismatchedFilesAreClearErrors) {
  const std::string good = random_policy(2).serialize();
  auto expect_error = [&](const std::string& bytes, const std::string& field) {
    const auto p = write(bytes);
    auto r = PolicyFile::load(p);
    ASSERT_FALSE(r.has_value()) << field;
    EXPECT_NE(r.error().message.find(p.string()), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find(field), std::string::npos) << r.error().message;
  };
  expect_error("hello world, not a policy", "magic");
  expect_error(good.substr(0, good.size() / 2), "truncated");
  expect_error(good.substr(0, 30), "truncated");
  std::string flipped = good;
  flipped[flipped.size() - 20] ^= 0x40;
  expect_error(flipped, "checksum");
  // A file announcing 13 observations (another observation layout).
  PolicyFile f = random_policy(3);
  std::string s = f.serialize();
  const auto at = s.find("\"obs_dim\":12");
  ASSERT_NE(at, std::string::npos);
  s.replace(at, 12, "\"obs_dim\":13");
  // Recompute the checksum so that only the dimension is wrong.
  s.resize(s.size() - 8);
  std::uint64_t h = 1469598103934665603ull;
  for (char c : s) h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  for (int i = 0; i < 8; ++i) s.push_back(static_cast<char>((h >> (8 * i)) & 0xff));
  expect_error(s, "obs_dim");
  auto missing = PolicyFile::load(dir_ / "nope.policy");
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("nope.policy"), std::string::npos);
  // In-memory checks: wrong output size, NaN.
  PolicyFile w = random_policy(4);
  w.layers.back().weight = Eigen::MatrixXd::Zero(3, 16);
  w.layers.back().bias = Eigen::VectorXd::Zero(3);
  auto v = w.validate("mem");
  ASSERT_FALSE(v.has_value());
  EXPECT_NE(v.error().message.find("layers[-1].out"), std::string::npos) << v.error().message;
  PolicyFile nan = random_policy(5);
  nan.layers[0].weight(0, 0) = std::nan("");
  EXPECT_FALSE(nan.validate("mem").has_value());
}

TEST(MlpPolicy, ForwardPassMatchesAReferenceAndDoesNotAllocate) {
  const PolicyFile f = random_policy(6);
  MlpPolicy p(f);
  PourObservation o{};
  for (std::size_t i = 0; i < o.size(); ++i) o[i] = 0.1 * static_cast<double>(i) - 0.3;
  // Reference with plain loops.
  std::vector<double> x(12);
  for (int i = 0; i < 12; ++i)
    x[static_cast<std::size_t>(i)] =
        std::clamp((o[static_cast<std::size_t>(i)] - 0.5) / 2.0, -10.0, 10.0);
  for (const auto& l : f.layers) {
    std::vector<double> y(static_cast<std::size_t>(l.weight.rows()));
    for (Eigen::Index r = 0; r < l.weight.rows(); ++r) {
      double s = l.bias(r);
      for (Eigen::Index c = 0; c < l.weight.cols(); ++c)
        s += l.weight(r, c) * x[static_cast<std::size_t>(c)];
      y[static_cast<std::size_t>(r)] = l.activation == Activation::kTanh ? std::tanh(s) : s;
    }
    x = y;
  }
  const Eigen::VectorXd out = p.forward(o);
  EXPECT_NEAR(out(0), x[0], 1e-12);
  EXPECT_NEAR(out(1), x[1], 1e-12);
  Eigen::internal::set_is_malloc_allowed(false);
  sai::test::AllocationGuard g;
  double acc = 0.0;
  for (int k = 0; k < 1000; ++k) {
    o[7] = k * 0.1;
    const PourCommand c = p.act(o, 0.05);
    acc += c.rotation_speed;
    EXPECT_LE(std::abs(c.rotation_speed), 1.5);
    EXPECT_LE(std::abs(c.translation_speed), 0.2);
  }
  EXPECT_EQ(g.count(), 0u);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_TRUE(std::isfinite(acc));
}

TEST_F(PolicyFileTest, HistoryFeaturesRoundTripAndBadFeatureListsAreErrors) {
  const PolicyFile f = random_policy(11, {"weight_rate_gps", "tilt_rate_radps"});
  EXPECT_EQ(f.obs_dim(), 14);
  std::filesystem::create_directories(dir_);
  ASSERT_TRUE(f.save(dir_ / "f.policy").has_value());
  auto g = PolicyFile::load(dir_ / "f.policy");
  ASSERT_TRUE(g.has_value()) << g.error().message;
  EXPECT_EQ(g->features, f.features);
  EXPECT_EQ(g->layers[0].weight.cols(), 14);
  // Unknown or repeated feature names, and a network sized for another feature count.
  PolicyFile u = random_policy(12, {"weight_rate_gps", "tilt_rate_radps"});
  u.features[1] = "flow_magic";
  auto vu = u.validate("mem");
  ASSERT_FALSE(vu.has_value());
  EXPECT_NE(vu.error().message.find("features[1]"), std::string::npos) << vu.error().message;
  EXPECT_NE(vu.error().message.find("flow_magic"), std::string::npos) << vu.error().message;
  u.features[1] = "weight_rate_gps";
  EXPECT_FALSE(u.validate("mem").has_value());
  PolicyFile m = random_policy(13, {"weight_rate_gps"});
  m.features.clear();  // the network expects 13 inputs, the file now announces 12
  auto vm = m.validate("mem");
  ASSERT_FALSE(vm.has_value());
  EXPECT_NE(vm.error().message.find("layers[0].in"), std::string::npos) << vm.error().message;
}

TEST(MlpPolicy, HistoryFeaturesAreTheMeasuredFlowAndTheTiltRateAndDoNotAllocate) {
  PolicyFeatures feat({"tilt_rate_radps", "weight_rate_gps"});
  ASSERT_EQ(feat.count(), 2);
  PourObservation o{};
  double out[2] = {-1, -1};
  feat.update(o, 0.05, out);
  EXPECT_EQ(out[0], 0.0);  // first step of a pour: no history yet
  EXPECT_EQ(out[1], 0.0);
  sai::test::AllocationGuard g;
  for (int k = 1; k <= 100; ++k) {  // a steady 100 g/s, tilting at 0.5 rad/s
    o[7] = 5.0 * k;
    o[11] = 0.025 * k;
    feat.update(o, 0.05, out);
  }
  EXPECT_EQ(g.count(), 0u);
  EXPECT_NEAR(out[0], 0.5, 1e-9);
  EXPECT_NEAR(out[1], 100.0, 1e-6);  // the 0.2 s smoothing has converged after 5 s
  feat.reset();
  feat.update(o, 0.05, out);
  EXPECT_EQ(out[1], 0.0);
  // The policy feeds them after the observation: its input is what forward_input() gets.
  const PolicyFile f = random_policy(14, {"weight_rate_gps", "tilt_rate_radps"});
  MlpPolicy p(f), q(f);
  p.reset();
  PourObservation a{};
  a[7] = 10.0;
  (void)p.act(a, 0.05);
  a[7] = 12.0;
  a[11] = 0.1;
  const PourCommand c = p.act(a, 0.05);
  double in[14];
  for (int i = 0; i < 12; ++i) in[i] = a[static_cast<std::size_t>(i)];
  in[12] = 2.0 / 0.05 * 0.25;  // first-order 0.2 s filter, one step of 0.05 s
  in[13] = 0.1 / 0.05;
  const Eigen::VectorXd y = q.forward_input(in);
  EXPECT_NEAR(c.rotation_speed, std::clamp(y(0), -1.0, 1.0) * 1.5, 1e-12);
  EXPECT_NEAR(c.translation_speed, std::clamp(y(1), -1.0, 1.0) * 0.2, 1e-12);
}

TEST(Controllers, EveryBaselineActsWithoutAllocatingAndUnknownNamesFail) {
  const PolicyFile f = random_policy(7);
  for (const char* name : {"policy", "open_loop", "regulator", "pd", "flow"}) {
    auto c = make_controller(name, BaselineParams{}, &f);
    ASSERT_TRUE(c.has_value()) << name;
    EXPECT_EQ((*c)->name(), name);
    PourObservation o{};
    o[0] = 1.0, o[5] = 0.07, o[6] = 0.09, o[8] = 100.0;
    (void)(*c)->act(o, 0.05);  // the open loop computes its angle on the first call
    sai::test::AllocationGuard g;
    for (int k = 0; k < 200; ++k) {
      o[7] = 0.5 * k, o[9] = o[8] - o[7], o[11] = std::min(2.0, 0.01 * k);
      const PourCommand cmd = (*c)->act(o, 0.05);
      EXPECT_TRUE(std::isfinite(cmd.rotation_speed) && std::isfinite(cmd.translation_speed));
    }
    EXPECT_EQ(g.count(), 0u) << name;
  }
  auto bad = make_controller("magic", BaselineParams{});
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("'magic'"), std::string::npos);
  EXPECT_FALSE(make_controller("policy", BaselineParams{}, nullptr).has_value());
}

TEST(Controllers, ClosedLoopBaselinesStopPouringAtTheTarget) {
  for (const char* name : {"regulator", "pd", "flow"}) {
    auto c = make_controller(name, BaselineParams{});
    ASSERT_TRUE(c.has_value());
    PourObservation o{};
    o[0] = 1.0, o[5] = 0.07, o[6] = 0.09, o[8] = 100.0, o[11] = 1.2;
    o[7] = 10.0, o[9] = 90.0;
    (void)(*c)->act(o, 0.05);
    EXPECT_GT((*c)->act(o, 0.05).rotation_speed, 0.0) << name << ": far from the target: tilt";
    o[7] = 105.0, o[9] = -5.0;
    for (int k = 0; k < 5; ++k) (void)(*c)->act(o, 0.05);
    EXPECT_LE((*c)->act(o, 0.05).rotation_speed, 0.0) << name << ": past the target: no more tilt";
  }
}

TEST(Controllers, OpenLoopAngleGrowsWithTheTarget) {
  double prev = 0.0;
  for (double target : {25.0, 50.0, 100.0, 150.0, 200.0}) {
    const double a = tilt_keeping_volume(0.07, 0.09, (250.0 - target) * 1e-6, 2.4);
    EXPECT_GT(a, prev) << target;
    prev = a;
  }
  EXPECT_EQ(tilt_keeping_volume(0.07, 0.09, 1.0, 2.4), 0.0) << "keeps more than it holds";
}

}  // namespace
