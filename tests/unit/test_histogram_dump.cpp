// sai-rt --histograms (rt/report/histogram_dump.hpp, scripts/latency.sh): every non-empty 1 us bin
// and the histogram's own summary (the one nearest-rank percentile definition), the run's facts,
// an atomic write, and an error naming the file when it cannot be written.
#include "rt/report/histogram_dump.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "support/temp_dir.hpp"

namespace sai::rt {
namespace {

TEST(HistogramDump, WritesEveryNonEmptyBinAndTheSummary) {
  realtime::LatencyHistogram wake(100), exec(100);
  for (int i = 0; i < 98; ++i) wake.record_ns(2500);  // bin 2
  wake.record_ns(40'100);                             // bin 40
  wake.record_ns(250'000);                            // overflow (>= 100 us)
  exec.record_ns(700);
  const auto text = histograms_json(
      {{"servo_wakeup", &wake}, {"servo_exec", &exec}, {"plan_time/right", nullptr}},
      {{"robot", "jaco2"}, {"fifo", "true"}});
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j["meta"]["robot"], "jaco2");
  EXPECT_EQ(j["meta"]["fifo"], "true");
  const auto& w = j["histograms"]["servo_wakeup"];
  EXPECT_EQ(w["bin_us"], 1);
  EXPECT_EQ(w["range_us"], 100);
  EXPECT_EQ(w["bins"], nlohmann::json::parse("[[2, 98], [40, 1]]"));
  EXPECT_EQ(w["overflow"], 1);
  EXPECT_EQ(w["count"], 100);
  const auto s = wake.summary();
  EXPECT_DOUBLE_EQ(w["p50_us"].get<double>(), s.p50_us);
  EXPECT_DOUBLE_EQ(w["p99_us"].get<double>(), s.p99_us);
  EXPECT_DOUBLE_EQ(w["p999_us"].get<double>(), s.p999_us);
  EXPECT_DOUBLE_EQ(w["max_us"].get<double>(), 250.0);
  EXPECT_EQ(j["histograms"]["servo_exec"]["bins"], nlohmann::json::parse("[[0, 1]]"));
  EXPECT_FALSE(j["histograms"].contains("plan_time/right"));  // a planner that never ran
}

class HistogramDumpFile : public test::TempDirTest {
 protected:
  HistogramDumpFile() : TempDirTest("histogram_dump") {}
};

TEST_F(HistogramDumpFile, WritesTheFileAtomicallyAndNamesItOnFailure) {
  std::filesystem::create_directories(dir_);
  realtime::LatencyHistogram h(10);
  h.record_ns(3000);
  const auto file = dir_ / "h.json";
  ASSERT_TRUE(write_histograms(file, {{"end_to_end", &h}}, {}));
  std::ifstream is(file);
  std::stringstream ss;
  ss << is.rdbuf();
  EXPECT_EQ(nlohmann::json::parse(ss.str())["histograms"]["end_to_end"]["count"], 1);
  for (const auto& e : std::filesystem::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename(), "h.json") << "a temporary file was left behind";
  }
  const auto missing = dir_ / "no-such-folder" / "h.json";
  auto r = write_histograms(missing, {{"end_to_end", &h}}, {});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find(missing.string()), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace sai::rt
