// What recording and the Foxglove server cost the gateway thread per telemetry frame (issue 19):
// Recorder::offer_frame and FoxgloveServer::publish (with their threads running: the recorder
// writing zstd MCAP to /tmp, the Foxglove server with no client), against the baseline the
// gateway pays anyway for every frame it re-publishes (protobuf encode). Offers dropped because
// the recorder's queue was full are counted (`dropped` counter): a drop is the design's answer
// to a writer slower than the offers, never a wait.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>

#include "host/foxglove/foxglove_server.hpp"
#include "host/record/recorder.hpp"
#include "shared/robot/robot_model.hpp"

namespace {

using namespace sai;

v1::Frame sample_state() {
  v1::Frame f;
  f.mutable_header()->set_stamp_ns(123456789);
  auto* rs = f.mutable_robot_state();
  rs->set_robot("jaco2");
  auto* a = rs->add_arms();
  a->set_arm("arm");
  for (int k = 0; k < 7; ++k) {
    a->add_position(0.1 * k);
    a->add_velocity(0.01 * k);
    a->add_command(0.1 * k);
  }
  for (int k = 0; k < 6; ++k) a->add_wrench(0.5 * k);
  a->mutable_ee_pose()->mutable_position()->set_x(0.3);
  a->mutable_ee_pose()->mutable_orientation()->set_w(1.0);
  a->set_plan_status("ok");
  return f;
}

void BM_Baseline_EncodeFrame(benchmark::State& st) {
  const auto f = sample_state();
  for (auto _ : st) benchmark::DoNotOptimize(proto::encode(f));
}
BENCHMARK(BM_Baseline_EncodeFrame);

void BM_Recorder_OfferFrame(benchmark::State& st) {
  const auto f = sample_state();
  const auto file = std::filesystem::temp_directory_path() /
                    ("sai_bench_record_" + std::to_string(::getpid()) + ".mcap");
  std::filesystem::remove(file);
  host::record::Recorder rec({});
  if (!rec.start(file)) {
    st.SkipWithError("cannot start the recorder");
    return;
  }
  std::int64_t t = 0;
  for (auto _ : st) benchmark::DoNotOptimize(rec.offer_frame(f, ++t));
  const auto s = rec.stop();
  st.counters["dropped"] = static_cast<double>(s.dropped());
  st.counters["written"] = static_cast<double>(s.messages());
  std::filesystem::remove(file);
}
BENCHMARK(BM_Recorder_OfferFrame);

void BM_Foxglove_Publish(benchmark::State& st) {
  const auto f = sample_state();
  auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  host::foxglove::FoxgloveOptions o;
  o.port = 0;
  auto srv = m ? host::foxglove::FoxgloveServer::start(o, *m) : std::unexpected(m.error());
  if (!srv) {
    st.SkipWithError("cannot start the Foxglove server");
    return;
  }
  std::int64_t t = 0;
  for (auto _ : st) (*srv)->publish(f, ++t);
  st.counters["dropped"] = static_cast<double>((*srv)->stats().dropped_ingest);
}
BENCHMARK(BM_Foxglove_Publish);

}  // namespace

BENCHMARK_MAIN();
