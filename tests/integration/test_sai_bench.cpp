// sai-bench plan end to end: the jogging scene (ph = ch = 1, short) through the real binary with
// --json gives the required keys (read back with nlohmann-json); --repeats reports success over
// the repeats and identical trajectories; a short obstacle scene succeeds with a real clearance;
// bad arguments (also unknown options) and bad scene files exit 2 with a message.
#include <array>
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

std::string run(const std::string& args, int& rc) {
  const std::string cmd = std::string(SAI_BINARY_DIR "/bench/plan/sai-bench ") + args + " 2>&1";
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) {
    rc = -1;
    return out;
  }
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) out += buf.data();
  const int st = pclose(p);
  rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

nlohmann::json parse(const std::string& out) {
  auto j = nlohmann::json::parse(out, nullptr, /*allow_exceptions=*/false);
  EXPECT_FALSE(j.is_discarded()) << "not JSON:\n" << out;
  return j;
}

TEST(SaiBench, JoggingJsonHasTheIssueKeys) {
  int rc = 0;
  const std::string out =
      run("plan --robot " SAI_CONFIG_DIR "/robots/jaco2.yaml --scene " SAI_CONFIG_DIR
          "/scenes/jogging.yaml --json",
          rc);
  ASSERT_EQ(rc, 0) << out;
  const auto j = parse(out);
  for (const char* key : {"success_rate", "reached_rate", "min_clearance_m", "plan_ms",
                          "path_length_normalized", "pos_sq_err", "quat_sq_err", "iterations",
                          "paper", "failures", "time_cap_hits", "repeats", "repeats_succeeded"}) {
    EXPECT_TRUE(j.contains(key)) << key << "\n" << out;
  }
  for (const char* key : {"mean", "p50", "p99", "max"})
    EXPECT_TRUE(j["plan_ms"].contains(key)) << key;
  // Failure reasons per kind (issue 20 §5); they add up to plan_failures.
  int sum = 0;
  for (const char* kind : {"goal_in_collision", "infeasible", "check_failed", "time_cap"}) {
    ASSERT_TRUE(j["failures"].contains(kind)) << kind << "\n" << out;
  }
  for (const auto& [k, v] : j["failures"].items()) sum += v.get<int>();
  EXPECT_EQ(sum, j["plan_failures"].get<int>());
  // Guidance counters with the worker's reasons per failed path (empty here: guidance off).
  ASSERT_TRUE(j["guidance"].contains("failed_by")) << out;
  EXPECT_TRUE(j["guidance"]["failed_by"].is_object()) << out;
}

// --repeats N (issue 20 §1): success over the repeats, one trajectory hash per repeat, all equal.
TEST(SaiBench, RepeatsReportSuccessAndIdenticalTrajectories) {
  int rc = 0;
  const std::string out =
      run("plan --scene " SAI_CONFIG_DIR "/scenes/jogging.yaml --json --repeats 3", rc);
  ASSERT_EQ(rc, 0) << out;
  const auto j = parse(out);
  EXPECT_EQ(j["repeats"].get<int>(), 3);
  ASSERT_EQ(j["runs"].size(), 3u);
  EXPECT_EQ(j["repeats_succeeded"].get<int>(), 3) << out;
  if (j["time_cap_hits"].get<int>() == 0) {
    EXPECT_TRUE(j["identical_trajectories"].get<bool>()) << out;
  }
}

// A short scene (3 s, one 10 cm goal beside a sphere): NMPC-MP reaches the goal, keeps the safety
// distance, and the clearance is a real distance to the obstacle (1e9 would mean it was ignored).
TEST(SaiBench, ShortObstacleSceneSucceedsWithClearance) {
  const std::string scene = std::string(SAI_BINARY_DIR) + "/short_obstacle_for_sai_bench.yaml";
  std::ofstream(scene)
      << "name: short-obstacle\ntask: iii\nrobot: " SAI_CONFIG_DIR
         "/robots/jaco2.yaml\n"
         "duration_s: 3\nplanner_rate_hz: 100\n"
         "nmpc: {q_quat: 2, pf_quat: 20, r: 0.2}\n"
         "obstacles:\n  - {id: 1, shape: sphere, xyz: [0.45, -0.05, 0.35], radius: 0.05}\n"
         "goals:\n  - {t: 0, offset: [0.0, -0.10, 0.0]}\n"
         "success: {pos_tol: 0.02, ori_tol: 0.1}\n";
  int rc = 0;
  const std::string out = run("plan --scene " + scene + " --json", rc);
  ASSERT_EQ(rc, 0) << out;
  const auto j = parse(out);
  EXPECT_EQ(j["success_rate"].get<double>(), 1.0) << out;
  const double clearance = j["min_clearance_m"].get<double>();
  EXPECT_GE(clearance, 0.0) << "the arm came closer than the safety distance\n" << out;
  EXPECT_LT(clearance, 0.5) << "no real distance to the obstacle was measured\n" << out;
  EXPECT_FALSE(j["limit_violation"].get<bool>()) << out;
  EXPECT_FALSE(j["faulted"].get<bool>()) << out;
}

// The RRT-Connect baseline is deterministic (issue 20, s26): seeded sampler and planner, OMPL's
// process seed, a validity-check budget instead of a wall-clock limit. Two processes give the same
// goal configurations, path lengths and check counts for every goal of every repeat, and the
// repeats (seed + r) differ from each other.
TEST(SaiBench, RrtConnectBaselineIsTheSameInTwoProcesses) {
  const std::string args = "plan --scene " SAI_CONFIG_DIR
                           "/scenes/panda-limits.yaml --baseline rrtconnect --repeats 2 "
                           "--json";
  int rc = 0;
  const std::string out1 = run(args, rc);
  ASSERT_EQ(rc, 0) << out1;
  const std::string out2 = run(args, rc);
  ASSERT_EQ(rc, 0) << out2;
  const auto a = parse(out1);
  const auto b = parse(out2);
  ASSERT_TRUE(a.contains("goals")) << out1;
  ASSERT_EQ(a["goals"].size(), 4u) << out1;  // 2 goals x 2 repeats
  EXPECT_EQ(a["wall_clock_capped"].get<int>(), 0) << out1;
  EXPECT_EQ(a["goals"], b["goals"]) << out1 << "\n" << out2;
  EXPECT_NE(a["goals"][0]["validity_checks"], a["goals"][2]["validity_checks"]) << out1;
}

TEST(SaiBench, RmrcBaselineRuns) {
  int rc = 0;
  const std::string out =
      run("plan --scene " SAI_CONFIG_DIR "/scenes/jogging.yaml --baseline rmrc", rc);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("method rmrc"), std::string::npos) << out;
}

TEST(SaiBench, BadInputsExitTwoWithAReason) {
  int rc = 0;
  std::string out = run("plan --scene " SAI_CONFIG_DIR "/scenes/jogging.yaml --baseline nope", rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("nope"), std::string::npos) << out;
  out = run("plan --scene " SAI_CONFIG_DIR "/scenes/jogging.yaml --repaets 3", rc);  // a typo
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("repaets"), std::string::npos) << out;
  out = run("plan --scene " SAI_CONFIG_DIR "/scenes/jogging.yaml --repeats 0", rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("repeats"), std::string::npos) << out;
  const std::string bad = std::string(SAI_BINARY_DIR) + "/bad_scene_for_sai_bench.yaml";
  std::ofstream(bad) << "robot: " SAI_CONFIG_DIR
                        "/robots/jaco2.yaml\n"
                        "obstacles:\n  - {shape: sphere, xyz: [0, 0, 1], radius: -1}\n"
                        "goals:\n  - {t: 0, offset: [0.1, 0, 0]}\n";
  out = run("plan --scene " + bad, rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("bad_scene_for_sai_bench.yaml"), std::string::npos) << out;
  EXPECT_NE(out.find("obstacles[0].radius"), std::string::npos) << out;
}

}  // namespace
