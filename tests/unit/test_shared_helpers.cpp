// The helpers every binary shares (issue 14 §3): one percentile definition (shared/stats, the
// histogram's nearest rank), the command-line conventions and number validators (shared/cli on
// CLI11), the config validators (shared/config get_positive / get_in_range), the letters2d reader
// and saictl's trajectory lookup.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "host/skill/demo_io.hpp"
#include "shared/cli/cli.hpp"
#include "shared/config/search_path.hpp"
#include "shared/config/yaml_util.hpp"
#include "shared/io/demo_csv.hpp"
#include "shared/realtime/latency_histogram.hpp"
#include "shared/stats/percentile.hpp"
#include "support/temp_dir.hpp"
#include "tools/client/trajectory.hpp"

namespace sai {
namespace {

TEST(Percentile, NearestRank) {
  EXPECT_EQ(stats::nearest_rank(0, 50), 0u);
  EXPECT_EQ(stats::nearest_rank(4, 50), 2u);  // ceil(0.5 * 4)
  EXPECT_EQ(stats::nearest_rank(5, 50), 3u);
  EXPECT_EQ(stats::nearest_rank(1000, 99.9), 999u);  // no rounding up to 1000
  EXPECT_EQ(stats::nearest_rank(10, 0), 1u);
  EXPECT_EQ(stats::nearest_rank(10, 150), 10u);
  EXPECT_EQ(stats::nearest_rank(10, std::numeric_limits<double>::quiet_NaN()), 1u);
  const std::vector<double> v{1, 2, 3, 4};
  EXPECT_EQ(stats::percentile(v, 50), 2.0);  // not v[n/2] = 3
  EXPECT_EQ(stats::percentile(v, 99), 4.0);
  EXPECT_EQ(stats::percentile(std::vector<double>{}, 50), 0.0);
  const auto s = stats::summarize({5, 1, 4, 2, 3});
  EXPECT_EQ(s.n, 5u);
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.p50, 3.0);
  EXPECT_EQ(s.p99, 5.0);
  EXPECT_EQ(s.max, 5.0);
}

TEST(Percentile, AgreesWithTheLatencyHistogram) {
  // Whole-microsecond samples (so the histogram's bin edge is the sample itself, +1 clamped).
  realtime::LatencyHistogram h(1000);
  std::vector<double> us;
  for (int i = 0; i < 357; ++i) {
    const int x = (i * 37) % 251;
    us.push_back(x + 1.0);
    h.record_ns(static_cast<std::int64_t>(x) * 1000 + 500);  // bin x, upper edge x + 1
  }
  // The histogram clamps its top bin to the exact max: a larger last sample keeps the ranks
  // compared below out of that bin.
  us.push_back(901.0);
  h.record_ns(900'000 + 500);
  std::sort(us.begin(), us.end());
  for (double p : {1.0, 10.0, 50.0, 90.0, 99.0}) {
    EXPECT_DOUBLE_EQ(stats::percentile(us, p), h.percentile_us(p)) << p;
  }
}

std::optional<int> parse(CLI::App& app, std::vector<std::string> args) {
  std::vector<const char*> argv{"prog"};
  for (const auto& a : args) argv.push_back(a.c_str());
  return cli::parse(app, static_cast<int>(argv.size()), argv.data());
}

TEST(Cli, UnknownOptionsAndBadNumbersAreErrors) {
  double rate = 0;
  CLI::App app{"test", "prog"};
  app.add_option("--rate", rate)->check(cli::in_range(1.0, 100.0));
  EXPECT_EQ(parse(app, {"--rate", "10"}), std::nullopt);
  EXPECT_EQ(rate, 10.0);
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(app, {"--rat", "10"}), 2);
  EXPECT_NE(testing::internal::GetCapturedStderr().find("unknown option '--rat'"),
            std::string::npos);
  for (const char* bad : {"nan", "inf", "-inf", "abc", "1e400", "0.5", "101", ""}) {
    CLI::App a{"test", "prog"};
    a.add_option("--rate", rate)->check(cli::in_range(1.0, 100.0));
    testing::internal::CaptureStderr();
    EXPECT_EQ(parse(a, {"--rate", bad}), 2) << bad;
    const std::string err = testing::internal::GetCapturedStderr();
    EXPECT_NE(err.find("--rate"), std::string::npos) << err;
  }
  CLI::App b{"test", "prog"};
  b.add_option("--x", rate)->check(cli::positive());
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(b, {"--x", "0"}), 2);
  EXPECT_NE(testing::internal::GetCapturedStderr().find("'0' is not > 0"), std::string::npos);
  CLI::App c{"test", "prog"};
  c.add_option("--x", rate)->check(cli::non_negative());
  EXPECT_EQ(parse(c, {"--x", "0"}), std::nullopt);
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(c, {"--x", "-1"}), 2);
  testing::internal::GetCapturedStderr();
  CLI::App d{"test", "prog"};
  d.add_option("--x", rate)->check(cli::finite());
  testing::internal::CaptureStderr();
  EXPECT_EQ(parse(d, {"stray"}), 2);
  EXPECT_NE(testing::internal::GetCapturedStderr().find("unexpected argument 'stray'"),
            std::string::npos);
}

TEST(Cli, HelpComesFromTheDefinitionAndExitsZero) {
  double rate = 0;
  CLI::App app{"the test program", "prog"};
  app.add_option("--rate", rate, "samples per second");
  auto* sub = app.add_subcommand("go", "go somewhere");
  const std::string quickly = "quickly";
  sub->add_flag("--fast", quickly);
  testing::internal::CaptureStdout();
  EXPECT_EQ(parse(app, {"--help"}), 0);
  const std::string help = testing::internal::GetCapturedStdout();
  EXPECT_NE(help.find("samples per second"), std::string::npos) << help;
  EXPECT_NE(help.find("go somewhere"), std::string::npos) << help;
  CLI::App app2{"the test program", "prog"};
  auto* sub2 = app2.add_subcommand("go", "go somewhere");
  sub2->add_flag("--fast", quickly);
  testing::internal::CaptureStdout();
  EXPECT_EQ(parse(app2, {"go", "--help"}), 0);
  EXPECT_NE(testing::internal::GetCapturedStdout().find("quickly"), std::string::npos);
}

TEST(ConfigValidators, PositiveAndInRangeNameFileFieldAndValue) {
  auto n = config::Node::load_string("rate: -5\nratio: 1.5\nok: 2\n", "cfg.yaml");
  ASSERT_TRUE(n.has_value());
  auto r = n->get_positive("rate", 1.0);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("cfg.yaml: rate: expected a number > 0, got -5"),
            std::string::npos)
      << r.error().message;
  auto q = n->get_in_range("ratio", 0.5, 0.0, 1.0);
  ASSERT_FALSE(q.has_value());
  EXPECT_NE(q.error().message.find("ratio: expected a number in [0, 1], got 1.5"),
            std::string::npos)
      << q.error().message;
  EXPECT_EQ(n->get_positive("ok", 1.0).value_or(-1), 2.0);
  EXPECT_EQ(n->get_positive("absent", 3.0).value_or(-1), 3.0);
  EXPECT_EQ(n->get_in_range("absent", 0.25, 0.0, 1.0).value_or(-1), 0.25);
  EXPECT_FALSE(n->get_positive("absent", 0.0).has_value());  // a bad default is caught too
}

class DemoCsv : public test::TempDirTest {
 protected:
  DemoCsv() : TempDirTest("demo_csv") {}
  void SetUp() override {
    TempDirTest::SetUp();
    std::filesystem::create_directories(dir_);
  }
};

TEST_F(DemoCsv, ColumnsByNameGroupedByDemoOrderedByT) {
  const auto f = dir_ / "L.csv";
  std::ofstream(f) << "t,y,demo,x,extra\n2,20,1,10,0\n0,0,0,1,0\n1,5,0,2,0\r\n\n0,7,1,8,0\n";
  auto csv = io::read_demo_csv(f);
  ASSERT_TRUE(csv.has_value()) << csv.error().message;
  EXPECT_EQ(csv->dim, 2);
  ASSERT_EQ(csv->demos.size(), 2u);
  ASSERT_EQ(csv->demos.at(1).size(), 2u);
  EXPECT_EQ(csv->demos.at(1)[0].t, 0.0);  // sorted by t
  EXPECT_EQ(csv->demos.at(1)[0].p[0], 8.0);
  EXPECT_EQ(csv->demos.at(1)[1].p[1], 20.0);
  EXPECT_TRUE(io::is_demo_csv(f));

  // The same file through both users of the reader: sai-skills' demonstrations and saictl's
  // letter trajectories (1 unit = 1 cm at scale 0.01, on the yz plane, t in 0.01 s steps).
  auto demos = host::skill::load_demos_csv(f);
  ASSERT_TRUE(demos.has_value()) << demos.error().message;
  ASSERT_EQ(demos->size(), 2u);
  client::PlaneMapping map;
  map.plane = "yz";
  auto traj = client::load_trajectory(f, 1, map);
  ASSERT_TRUE(traj.has_value()) << traj.error().message;
  ASSERT_EQ(traj->size(), static_cast<std::size_t>((*demos)[1].rows()));
  for (std::size_t i = 0; i < traj->size(); ++i) {
    EXPECT_DOUBLE_EQ((*traj)[i].position[1], 0.01 * (*demos)[1](static_cast<int>(i), 0));
    EXPECT_DOUBLE_EQ((*traj)[i].position[2], 0.01 * (*demos)[1](static_cast<int>(i), 1));
  }
  EXPECT_DOUBLE_EQ((*traj)[1].t, 0.02);
  auto missing = client::load_trajectory(f, 5, map);
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().message.find("no samples for demo 5; the file has demos 0..1"),
            std::string::npos)
      << missing.error().message;
}

TEST_F(DemoCsv, BadFilesNameFileLineAndText) {
  const auto f = dir_ / "bad.csv";
  std::ofstream(f) << "demo,t,x,y,z\n0,0,1,2,3\n0,1,nan,2,3\n";
  auto r = io::read_demo_csv(f);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find(
                "bad.csv: line 3: expected finite numbers in demo,t,x,y,z, got '0,1,nan,2,3'"),
            std::string::npos)
      << r.error().message;
  std::ofstream(f) << "demo,t,x\n0,0,1\n";
  r = io::read_demo_csv(f);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("lacks one of demo,t,x,y"), std::string::npos)
      << r.error().message;
  std::ofstream(f) << "demo,t,x,y\n0,0,1,2abc\n";
  EXPECT_FALSE(io::read_demo_csv(f).has_value());  // trailing text is not a number
  EXPECT_EQ(io::read_demo_csv(dir_ / "none.csv").error().code, ErrorCode::kNotFound);
}

// saictl stream's argument: a letter is looked up in the data search path (either case; the
// --data-dir folder before the checkout's data, which has every letter), a path is used as given.
// A letter found nowhere: tests/deploy/test_install.py (installed saictl) and test_search_path.
TEST_F(DemoCsv, TrajectoryFileLooksLettersUpInTheDataSearchPath) {
  const auto letters = dir_ / "letters2d" / "csv";
  std::filesystem::create_directories(letters);
  std::ofstream(letters / "Q.csv") << "demo,t,x,y\n0,0,0,0\n";
  config::set_data_dir_override(dir_.string());
  auto q = client::trajectory_file("q");
  ASSERT_TRUE(q.has_value()) << q.error().message;
  EXPECT_EQ(*q, letters / "Q.csv");
  config::set_data_dir_override("");
  auto path = client::trajectory_file("my/route.csv");
  ASSERT_TRUE(path.has_value());
  EXPECT_EQ(*path, std::filesystem::path("my/route.csv"));
  EXPECT_EQ(client::trajectory_file("").error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace sai
