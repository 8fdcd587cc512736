// PourNet's trainer (issue 15 §1, §4, §7; LibTorch): PPO learns a tiny 1-D target-reaching task
// to a known return within a bounded number of seeded updates; the ICM's losses decrease; a
// checkpoint resumes bit-identically (trainer level and the whole `sai-train` run); the Eigen
// forward pass of the exported policy matches LibTorch's within 1e-5 on 1 000 observations.
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>

#include "host/pour/mlp_policy.hpp"
#include "sim/train/pour_vector_env.hpp"
#include "sim/train/ppo.hpp"
#include "sim/train/train_loop.hpp"
#include "support/temp_dir.hpp"

namespace {

using namespace sai::sim;
using train::TrainConfig;

// 1-D reaching: obs (x, goal), action a in [-1, 1] moves x by 0.25 a; reward -|x - goal| per
// step; 16 steps per episode. A still policy scores about -10.7, a good one above -3.
class ReachEnv final : public train::VectorEnv {
 public:
  ReachEnv(int n, std::uint64_t seed)
      : x_(static_cast<std::size_t>(n)), g_(x_.size()), t_(x_.size()), rng_(seed) {
    for (std::size_t i = 0; i < x_.size(); ++i) restart(i);
  }
  int size() const override { return static_cast<int>(x_.size()); }
  int obs_dim() const override { return 2; }
  int act_dim() const override { return 1; }
  void observe(std::vector<float>& o) const override {
    o.resize(2 * x_.size());
    for (std::size_t i = 0; i < x_.size(); ++i) o[2 * i] = x_[i], o[2 * i + 1] = g_[i];
  }
  void step(const std::vector<float>& a, train::StepBatch& out) override {
    const std::size_t n = x_.size();
    out.rewards.assign(n, 0.0f);
    out.dones.assign(n, 0);
    out.terminal_obs.resize(2 * n);
    out.ended.clear();
    for (std::size_t i = 0; i < n; ++i) {
      x_[i] = std::clamp(x_[i] + 0.25f * std::clamp(a[i], -1.0f, 1.0f), -2.0f, 2.0f);
      out.rewards[i] = -std::abs(x_[i] - g_[i]);
      ret_[i] += out.rewards[i];
      out.terminal_obs[2 * i] = x_[i], out.terminal_obs[2 * i + 1] = g_[i];
      if (++t_[i] >= 16) {
        out.dones[i] = 1;
        out.ended.push_back({static_cast<int>(i), 0, ret_[i], 16, 0.0, 0.0});
        restart(i);
      }
    }
  }
  std::string save_state() const override {
    std::ostringstream s;
    s.precision(9);
    s << rng_;
    for (std::size_t i = 0; i < x_.size(); ++i)
      s << ' ' << x_[i] << ' ' << g_[i] << ' ' << t_[i] << ' ' << ret_[i];
    return s.str();
  }
  sai::Result<void> load_state(const std::string& st) override {
    std::istringstream s(st);
    s >> rng_;
    for (std::size_t i = 0; i < x_.size(); ++i) s >> x_[i] >> g_[i] >> t_[i] >> ret_[i];
    return {};
  }

 private:
  void restart(std::size_t i) {
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    x_[i] = u(rng_), g_[i] = u(rng_), t_[i] = 0;
    if (ret_.size() < x_.size()) ret_.resize(x_.size());
    ret_[i] = 0.0;
  }
  std::vector<float> x_, g_;
  std::vector<int> t_;
  std::vector<double> ret_;
  std::mt19937 rng_;
};

TrainConfig tiny_config() {
  TrainConfig c;
  c.seed = 3;
  c.envs = 16;
  c.rollout_steps = 64;
  c.epochs = 4;
  c.minibatches = 4;
  c.hidden = {32, 32};
  c.learning_rate = 3e-3;
  c.gamma = 0.9;
  c.entropy_coef = 0.0;
  c.icm.enabled = false;
  return c;
}

double mean_return(const std::vector<train::EpisodeEnd>& e) {
  double s = 0.0;
  for (const auto& x : e) s += x.return_;
  return e.empty() ? -1e9 : s / static_cast<double>(e.size());
}

TEST(Ppo, LearnsTheOneDimensionalReachingTask) {
  const TrainConfig c = tiny_config();
  train::PpoTrainer ppo(c, 2, 1);
  ReachEnv env(c.envs, 11);
  std::vector<train::EpisodeEnd> ended;
  ppo.iterate(env, c.learning_rate, ended);
  const double first = mean_return(ended);
  double last = first;
  int updates = 1;
  for (; updates < 60 && last < -3.0; ++updates) {
    ended.clear();
    ppo.iterate(env, c.learning_rate * (1.0 - updates / 60.0), ended);
    last = mean_return(ended);
  }
  EXPECT_LT(first, -6.0) << "the untrained policy barely moves";
  EXPECT_GE(last, -3.0) << "after " << updates << " updates";
}

TEST(Ppo, SameSeedSameCurve) {
  const TrainConfig c = tiny_config();
  std::vector<double> a, b;
  for (auto* out : {&a, &b}) {
    train::PpoTrainer ppo(c, 2, 1);
    ReachEnv env(c.envs, 5);
    std::vector<train::EpisodeEnd> ended;
    for (int k = 0; k < 3; ++k) {
      const auto st = ppo.iterate(env, c.learning_rate, ended);
      out->push_back(st.policy_loss);
      out->push_back(st.value_loss);
      out->push_back(mean_return(ended));
    }
  }
  EXPECT_EQ(a, b);
}

TEST(Ppo, CheckpointResumesBitIdentically) {
  TrainConfig c = tiny_config();
  c.icm.enabled = true;
  train::PpoTrainer a(c, 2, 1);
  ReachEnv ea(c.envs, 9);
  std::vector<train::EpisodeEnd> ended;
  for (int k = 0; k < 3; ++k) a.iterate(ea, c.learning_rate, ended);
  const std::string ckpt = a.save(), env_state = ea.save_state();
  train::TrainConfig other = c;
  other.seed = 999;  // different initialisation: everything must come from the checkpoint
  train::PpoTrainer b(other, 2, 1);
  ASSERT_TRUE(b.load(ckpt).has_value());
  ReachEnv eb(c.envs, 1);
  ASSERT_TRUE(eb.load_state(env_state).has_value());
  for (int k = 0; k < 3; ++k) {
    const auto sa = a.iterate(ea, 1e-3, ended), sb = b.iterate(eb, 1e-3, ended);
    EXPECT_EQ(sa.policy_loss, sb.policy_loss) << k;
    EXPECT_EQ(sa.value_loss, sb.value_loss) << k;
    EXPECT_EQ(sa.icm_forward_loss, sb.icm_forward_loss) << k;
    EXPECT_EQ(sa.intrinsic_reward, sb.intrinsic_reward) << k;
  }
  const std::vector<float> probe{0.1f, -0.4f, 0.7f, 0.2f};
  EXPECT_EQ(a.actor_mean(probe), b.actor_mean(probe));
  EXPECT_EQ(a.value(probe), b.value(probe));
  EXPECT_FALSE(b.load("not a checkpoint").has_value());
}

TEST(Icm, InverseAndForwardLossesDecrease) {
  TrainConfig c = tiny_config();
  c.icm.enabled = true;
  train::PpoTrainer ppo(c, 2, 1);
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> s, a, s2;
  for (int i = 0; i < 512; ++i) {
    const float x = u(rng), g = u(rng), act = u(rng);
    s.push_back(x), s.push_back(g), a.push_back(act);
    s2.push_back(std::clamp(x + 0.25f * act, -2.0f, 2.0f)), s2.push_back(g);
  }
  const auto [inv0, fwd0] = ppo.icm_losses(s, a, s2);
  for (int k = 0; k < 300; ++k) ppo.train_icm(s, a, s2);
  const auto [inv1, fwd1] = ppo.icm_losses(s, a, s2);
  EXPECT_LT(inv1, 0.5 * inv0) << inv0 << " -> " << inv1;
  EXPECT_LT(fwd1, fwd0) << fwd0 << " -> " << fwd1;
}

pour::RomTable rom_table() {
  pour::RomTable t;
  for (const char* n : {"water", "ink", "oil", "glycerine", "honey", "ketchup"}) {
    pour::RomCoefficients k;
    k.discharge = 0.4;
    t.liquids[n] = k;
  }
  return t;
}

// `count` random observations in the ranges the pour produces, row-major: the 12 of PourEnv,
// then (with_features) the history features measured flow (g/s) and tilt rate (rad/s).
std::vector<float> random_observations(std::uint64_t seed, int count, bool with_features) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<float> obs;
  for (int i = 0; i < count; ++i) {
    const double w = 250.0 * u(rng), t = 30.0 + 200.0 * u(rng);
    const double o[12] = {0.8 + 0.8 * u(rng),
                          0.003 * u(rng),
                          0.008 * u(rng),
                          80.0 * u(rng),
                          0.1 * u(rng),
                          0.05 + 0.05 * u(rng),
                          0.07 + 0.06 * u(rng),
                          w,
                          t,
                          t - w,
                          20.0 * u(rng),
                          2.4 * u(rng)};
    for (double x : o) obs.push_back(static_cast<float>(x));
    if (with_features) {
      obs.push_back(static_cast<float>(-50.0 + 350.0 * u(rng)));
      obs.push_back(static_cast<float>(-1.5 + 3.0 * u(rng)));
    }
  }
  return obs;
}

TEST(Export, EigenForwardPassMatchesLibTorchOn1000Observations) {
  auto c = TrainConfig::load(std::string(SAI_CONFIG_DIR) + "/train/pournet.yaml");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  c->envs = 4;
  c->rollout_steps = 16;
  auto env = train::PourVectorEnv::create(*c, SAI_CONFIG_DIR, rom_table(), 0);
  ASSERT_TRUE(env.has_value()) << env.error().message;
  train::PpoTrainer ppo(*c, 12, 2);
  std::vector<train::EpisodeEnd> ended;
  for (int k = 0; k < 2; ++k) ppo.iterate(**env, 3e-3, ended);  // non-trivial weights + stats
  const auto file = ppo.export_policy({1.5, 0.2});
  auto parsed = sai::host::pour::PolicyFile::parse(file.serialize(), "exported");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().message;
  sai::host::pour::MlpPolicy mlp(*parsed);
  const std::vector<float> obs = random_observations(1, 1000, false);
  const std::vector<float> ref = ppo.actor_mean(obs);
  double worst = 0.0;
  for (int i = 0; i < 1000; ++i) {
    sai::host::pour::PourObservation o{};
    for (std::size_t k = 0; k < 12; ++k) o[k] = obs[static_cast<std::size_t>(i) * 12 + k];
    const Eigen::VectorXd y = mlp.forward(o);
    for (int k = 0; k < 2; ++k) {
      worst = std::max(worst, std::abs(y(k) - ref[static_cast<std::size_t>(2 * i + k)]));
    }
  }
  EXPECT_LT(worst, 1e-5);
}

// A policy trained with history features (pournet-flow.yaml): 14 inputs, the same agreement.
TEST(Export, EigenMatchesLibTorchWithHistoryFeatures) {
  auto c = TrainConfig::load(std::string(SAI_CONFIG_DIR) + "/train/pournet-flow.yaml");
  ASSERT_TRUE(c.has_value()) << c.error().message;
  ASSERT_EQ(c->features.size(), 2u);
  c->envs = 4;
  c->rollout_steps = 16;
  auto env = train::PourVectorEnv::create(*c, SAI_CONFIG_DIR, rom_table(), 0);
  ASSERT_TRUE(env.has_value()) << env.error().message;
  const int dim = (*env)->obs_dim();
  ASSERT_EQ(dim, 14);
  train::PpoTrainer ppo(*c, dim, 2);
  std::vector<train::EpisodeEnd> ended;
  for (int k = 0; k < 2; ++k) ppo.iterate(**env, 3e-3, ended);
  auto file = ppo.export_policy({1.5, 0.2});
  file.features = c->features;
  auto parsed = sai::host::pour::PolicyFile::parse(file.serialize(), "exported");
  ASSERT_TRUE(parsed.has_value()) << parsed.error().message;
  sai::host::pour::MlpPolicy mlp(*parsed);
  const std::vector<float> obs = random_observations(2, 1000, true);
  const std::vector<float> ref = ppo.actor_mean(obs);
  double worst = 0.0;
  double in[14];
  for (int i = 0; i < 1000; ++i) {
    for (std::size_t k = 0; k < 14; ++k) in[k] = obs[static_cast<std::size_t>(i) * 14 + k];
    const Eigen::VectorXd y = mlp.forward_input(in);
    for (int k = 0; k < 2; ++k) {
      worst = std::max(worst, std::abs(y(k) - ref[static_cast<std::size_t>(2 * i + k)]));
    }
  }
  EXPECT_LT(worst, 1e-5);
}

class TrainRunTest : public sai::test::TempDirTest {
 protected:
  TrainRunTest() : TempDirTest("trainrun") {}
};

std::string strip_timing(const std::string& csv) {
  // Drop the last two columns (steps_per_s, wall_s), which differ between runs.
  std::istringstream in(csv);
  std::string line, out;
  while (std::getline(in, line)) {
    for (int k = 0; k < 2; ++k) line = line.substr(0, line.rfind(','));
    out += line + "\n";
  }
  return out;
}

TEST_F(TrainRunTest, ResumedRunEqualsAnUninterruptedOne) {
  std::filesystem::create_directories(dir_);
  ASSERT_TRUE(rom_table().save(dir_ / "rom.yaml").has_value());
  std::ifstream in(std::string(SAI_CONFIG_DIR) + "/train/pournet.yaml");
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string yaml = ss.str();
  yaml.replace(yaml.find("rom: config/train/rom.yaml"), 26, "rom: " + (dir_ / "rom.yaml").string());
  yaml.replace(yaml.find("checkpoint_every: 20"), 20, "checkpoint_every: 1");
  yaml.replace(yaml.find("rollout_steps: 128"), 18, "rollout_steps: 16");
  std::ofstream(dir_ / "t.yaml") << yaml;
  train::Reducer solo;
  auto run = [&](const std::string& out, long long steps, bool resume, long long pause = 0) {
    train::TrainOptions o;
    o.config_file = dir_ / "t.yaml";
    o.out_dir = dir_ / out;
    o.config_dir = SAI_CONFIG_DIR;
    o.envs = 3;
    o.steps = steps;
    o.resume = resume;
    o.progress = false;
    o.stop_after_updates = pause;
    return train::run_training(o, solo);
  };
  const long long per = 3 * 16;
  auto full = run("full", 6 * per, false);
  ASSERT_TRUE(full.has_value()) << full.error().message;
  auto half = run("split", 6 * per, false, 3);
  ASSERT_TRUE(half.has_value()) << half.error().message;
  EXPECT_EQ(half->updates, 3);
  auto rest = run("split", 6 * per, true);
  ASSERT_TRUE(rest.has_value()) << rest.error().message;
  EXPECT_EQ(rest->updates, 6);
  auto read = [](const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
  };
  EXPECT_EQ(strip_timing(read(dir_ / "full" / "log.csv")),
            strip_timing(read(dir_ / "split" / "log.csv")));
  auto p1 = sai::host::pour::PolicyFile::load(dir_ / "full" / "pournet.policy");
  auto p2 = sai::host::pour::PolicyFile::load(dir_ / "split" / "pournet.policy");
  ASSERT_TRUE(p1 && p2);
  for (std::size_t l = 0; l < p1->layers.size(); ++l) {
    EXPECT_EQ(p1->layers[l].weight, p2->layers[l].weight) << l;
    EXPECT_EQ(p1->layers[l].bias, p2->layers[l].bias) << l;
  }
  EXPECT_EQ(p1->obs_mean, p2->obs_mean);
  auto missing = run("nothing-here", 6 * per, true);
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("checkpoint"), std::string::npos);
}

}  // namespace
