// The whole switch in sai-host's gateway (issue 5 §4: deadline fired -> first refined goal sent
// < 10 ms): GatewayCore in MODE_SHARED with the 26 letter skills (trained on all demonstrations
// but the last two), a held-out letter streamed as teleop frames up to 40 % of it, then the
// gateway tick that detects the missed deadline, recognises, registers (Skill-CPD) and queues
// the first refined goal for sai-rt. Every iteration uses the next letter, so the figure is over
// all 26. Sockets are not included (the gateway sends the queued frame with one non-blocking
// zmq send right after this tick).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "host/gateway/gateway_core.hpp"
#include "host/skill/demo_io.hpp"
#include "host/skill/hsmm_io.hpp"
#include "host/skill/skill_config.hpp"
#include "shared/stats/percentile.hpp"
#include "tests/support/data_dir.hpp"

namespace {

using namespace sai;
namespace sk = sai::host::skill;
constexpr std::int64_t kMs = 1000000;

struct Setup {
  std::filesystem::path models;
  std::vector<sk::Trajectory> operators;
  robot::RobotModel robot;
  host::GatewayConfig config;
};

const Setup& setup() {
  static const Setup s = [] {
    Setup out;
    const auto dir = sai::test::letters_dir();
    out.models =
        std::filesystem::temp_directory_path() / ("sai-bench-skills-" + std::to_string(::getpid()));
    std::filesystem::create_directories(out.models);
    const auto cfg = sk::default_skill_config();
    auto files = sk::list_files(dir, ".csv");
    if (!files) {
      std::fprintf(stderr, "bench_shared_mode: %s\n", files.error().message.c_str());
      std::exit(2);
    }
    for (const auto& f : *files) {
      auto demos = sk::load_demos_csv(f);
      if (!demos) continue;
      auto train = sk::select_demos(*demos, "first:-2");
      auto m = train ? sk::train_hsmm(f.stem().string(), *train, cfg.sample_period_s, cfg.hsmm)
                     : Result<sk::HsmmModel>(std::unexpected(train.error()));
      if (!m || !sk::save_hsmm(*m, out.models / (f.stem().string() + ".hsmm.yaml"))) continue;
      out.operators.push_back(demos->back());
    }
    out.robot = *robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    out.config = *host::load_gateway_config(SAI_CONFIG_DIR "/host/gateway.yaml");
    return out;
  }();
  return s;
}

v1::Frame frame(v1::Frame f, std::uint64_t seq) {
  proto::stamp(f, "bench", seq);
  return f;
}

void BM_GatewaySwitchDeadlineToFirstGoal(benchmark::State& state) {
  const Setup& s = setup();
  if (s.operators.empty()) {
    state.SkipWithError("no letters2d data (SAI_DATA_DIR)");
    return;
  }
  host::SharedModeOptions so;
  so.models_dir = s.models;
  so.config = s.config.shared;
  auto shared = host::SharedMode::create(so);
  if (!shared) {
    state.SkipWithError(shared.error().message.c_str());
    return;
  }
  host::GatewayCore core(s.config, s.robot);
  core.enable_shared(std::move(*shared));
  std::vector<v1::Frame> to_rt, ops;
  std::int64_t now = 1000 * kMs;
  std::uint64_t seq = 0;
  auto request = [&](v1::Frame f) {
    const std::string b = proto::encode(frame(std::move(f), ++seq));
    return core.on_request("bench", b.data(), b.size(), now, to_rt);
  };
  v1::Frame h;
  h.mutable_hello()->set_client_name("bench");
  h.mutable_hello()->set_role(v1::ROLE_OPERATOR);
  request(h);
  const Eigen::Vector3d origin(0.45, 0.05, 0.6);
  std::size_t letter = 0;
  std::int64_t switched = 0, sent = 0;
  std::vector<double> ms;
  for (auto _ : state) {
    v1::Frame l;
    l.mutable_lease()->set_action(v1::LeaseRequest::ACQUIRE);
    request(l);
    v1::Frame m;
    auto* sm = m.mutable_set_mode();
    sm->set_mode(v1::MODE_SHARED);
    sm->mutable_skill_origin()->set_x(origin.x());
    sm->mutable_skill_origin()->set_y(origin.y());
    sm->mutable_skill_origin()->set_z(origin.z());
    sm->set_plane("yz");
    request(m);
    const sk::Trajectory& op = s.operators[letter++ % s.operators.size()];
    const int until = static_cast<int>(0.4 * op.rows());
    for (int i = 0; i < until; ++i) {
      v1::Frame t;
      auto* tp = t.mutable_teleop();
      tp->set_arm(s.robot.arms.front().name);
      tp->mutable_pose()->mutable_position()->set_x(origin.x());
      tp->mutable_pose()->mutable_position()->set_y(origin.y() + 0.01 * op(i, 0));
      tp->mutable_pose()->mutable_position()->set_z(origin.z() + 0.01 * op(i, 1));
      tp->mutable_pose()->mutable_orientation()->set_w(1.0);
      tp->set_sample_stamp_ns(static_cast<std::uint64_t>(now));
      request(t);
      for (int k = 0; k < 5; ++k) {
        now += 2 * kMs;
        core.tick(now, to_rt);
      }
    }
    // Last sample + 50 ms is the deadline; tick just after it.
    now += 50 * kMs;
    to_rt.clear();
    const auto t0 = std::chrono::steady_clock::now();
    core.tick(now, to_rt);
    const auto t1 = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(t1 - t0).count();
    state.SetIterationTime(dt);
    ms.push_back(dt * 1e3);
    const bool skill = core.shared()->arbitrator().mode() == sk::ArbitrationMode::kSkill;
    switched += skill;
    for (const auto& f : to_rt) sent += f.has_teleop();
    v1::Frame d;
    d.mutable_set_mode()->set_mode(v1::MODE_DIRECT);
    request(d);
    to_rt.clear();
    core.drain_telemetry(ops);
    ops.clear();
    now += 10 * kMs;
  }
  std::sort(ms.begin(), ms.end());
  if (!ms.empty()) {
    state.counters["p50_ms"] = stats::percentile(ms, 50.0);
    state.counters["p95_ms"] = stats::percentile(ms, 95.0);
    state.counters["max_ms"] = ms.back();
  }
  state.counters["switched"] =
      benchmark::Counter(static_cast<double>(switched), benchmark::Counter::kAvgIterations);
  state.counters["goal_sent"] =
      benchmark::Counter(static_cast<double>(sent), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_GatewaySwitchDeadlineToFirstGoal)
    ->Unit(benchmark::kMillisecond)
    ->UseManualTime()
    ->Iterations(52);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  std::error_code ec;
  std::filesystem::remove_all(setup().models, ec);
  return 0;
}
