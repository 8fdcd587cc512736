// sai-rt as a process: the front-door runs on the sim and mock HALs, signal handling (the arm is
// stopped before exit), F/T calibration end to end, and clear errors for bad input.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "rt/ft/ft_calibration.hpp"
#include "support/json.hpp"
#include "support/wait.hpp"

namespace {

const std::string kBin = SAI_BINARY_DIR "/rt/sai-rt";
const std::string kRobots = SAI_CONFIG_DIR "/robots/";

struct Run {
  int rc = -1;
  std::string out;  // stdout + stderr
};

Run run(const std::string& args) {
  Run r;
  const std::string cmd = kBin + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) r.out += buf.data();
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// Every arm's final command of the --json report is zero (and there is at least one arm).
bool all_commands_zero(const std::string& out) {
  const auto j = sai::test::last_json_object(out);
  if (!j.is_object() || !j.contains("arms") || j["arms"].empty()) return false;
  for (const auto& arm : j["arms"]) {
    for (const auto& v : arm.at("command")) {
      if (v.get<double>() != 0.0) return false;
    }
  }
  return true;
}

// The names of the report's arms.
std::vector<std::string> arm_names(const nlohmann::json& j) {
  std::vector<std::string> names;
  for (const auto& arm : j.at("arms")) names.push_back(arm.at("name").get<std::string>());
  return names;
}

// Whether process `pid` has a handler for `sig` (the SigCgt mask of /proc/PID/status).
bool catches_signal(pid_t pid, int sig) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("SigCgt:", 0) == 0) {
      const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
      return ((mask >> (sig - 1)) & 1ull) != 0;
    }
  }
  return false;
}

TEST(SaiRtCli, CatchesSignalReadsTheHandlerMask) {
  EXPECT_FALSE(catches_signal(::getpid(), SIGUSR2));
  struct sigaction sa {};
  sa.sa_handler = [](int) {};
  struct sigaction old {};
  ASSERT_EQ(sigaction(SIGUSR2, &sa, &old), 0);
  EXPECT_TRUE(catches_signal(::getpid(), SIGUSR2));
  sigaction(SIGUSR2, &old, nullptr);
}

TEST(SaiRtCli, SimJaco2RunsScriptAndStopsTheArm) {
  const auto r = run("--robot " + kRobots + "jaco2.yaml --hal sim --duration 1.5 --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  const auto j = sai::test::last_json_object(r.out);
  ASSERT_TRUE(j.is_object()) << r.out;
  EXPECT_EQ(j["arms"].at(0).at("state"), "hold") << r.out;
  EXPECT_EQ(j["arms"].at(0).at("reason"), "shutdown") << r.out;
  EXPECT_TRUE(all_commands_zero(r.out)) << r.out;
  // The servo loop ran (how many cycles fit in 1.5 s depends on this VM's stalls: not asserted).
  EXPECT_GT(j.at("cycles").get<std::uint64_t>(), 0u);
}

TEST(SaiRtCli, MockMovoDualArm) {
  const auto r = run("--robot " + kRobots + "movo.yaml --hal mock --duration 1 --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(arm_names(sai::test::last_json_object(r.out)),
            (std::vector<std::string>{"left", "right"}))
      << r.out;
  EXPECT_TRUE(all_commands_zero(r.out)) << r.out;
}

TEST(SaiRtCli, SigintStopsTheArmToZeroVelocityBeforeExit) {
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    const std::string robot = kRobots + "panda.yaml";
    execl(kBin.c_str(), kBin.c_str(), "--robot", robot.c_str(), "--hal", "sim", "--duration", "0",
          "--json", static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[1]);
  // SIGINT only once sai-rt has installed its handler (observable in /proc, not after a guessed
  // delay: before the handler the default action kills the process and the test would fail).
  const bool caught = sai::test::wait_until([&] { return catches_signal(pid, SIGINT); }, 30.0);
  if (!caught) kill(pid, SIGKILL);
  ASSERT_TRUE(caught) << "sai-rt did not install its SIGINT handler within 30 s";
  ASSERT_EQ(kill(pid, SIGINT), 0);
  std::string out;
  std::array<char, 4096> buf{};
  ssize_t n;
  while ((n = read(fds[0], buf.data(), buf.size())) > 0)
    out.append(buf.data(), static_cast<std::size_t>(n));
  close(fds[0]);
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0) << out;
  const auto j = sai::test::last_json_object(out);
  ASSERT_TRUE(j.is_object()) << out;
  EXPECT_EQ(j["arms"].at(0).at("reason"), "shutdown") << out;
  EXPECT_TRUE(all_commands_zero(out)) << out;
}

TEST(SaiRtCli, CalibrateFtRecoversThePayload) {
  const auto file = std::filesystem::temp_directory_path() / "sai_cli_ft_cal.yaml";
  std::filesystem::remove(file);
  const auto r = run("--robot " + kRobots + "jaco2.yaml --hal sim --calibrate-ft " + file.string());
  ASSERT_EQ(r.rc, 0) << r.out;
  auto cal = sai::rt::load_ft_calibration(file);
  ASSERT_TRUE(cal.has_value()) << cal.error().message;
  EXPECT_NEAR(cal->mass_kg, 1.435, 0.002) << r.out;
  EXPECT_NEAR(cal->com_m.x(), -0.0011, 0.001);
  EXPECT_NEAR(cal->com_m.y(), 0.0008, 0.001);
  EXPECT_NEAR(cal->com_m.z(), 0.0786, 0.001);
  EXPECT_GE(cal->poses, 12);
  // Loaded back by the servo loop: the compensated wrench at rest is ~0.
  const auto again = run("--robot " + kRobots +
                         "jaco2.yaml --hal sim --duration 2 --script none "
                         "--ft-calibration " +
                         file.string() + " --json");
  ASSERT_EQ(again.rc, 0) << again.out;
  const auto j = sai::test::last_json_object(again.out);
  ASSERT_TRUE(j.is_object()) << again.out;
  const auto& wrench = j["arms"].at(0).at("wrench");
  ASSERT_EQ(wrench.size(), 6u) << again.out;
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_LT(std::abs(wrench[i].get<double>()), 0.3) << again.out;
}

double goal_error_m(const std::string& out) {
  const auto j = sai::test::last_json_object(out);
  if (!j.is_object()) return 1e9;
  for (const auto& arm : j.at("arms")) {
    if (arm.contains("goal_error_m")) return arm["goal_error_m"].get<double>();
  }
  return 1e9;
}

TEST(SaiRtCli, PlannersReachACartesianGoal) {
  for (const char* planner : {"nmpc", "rmrc"}) {
    const auto r = run("--robot " + kRobots + "jaco2.yaml --hal sim --planner " + planner +
                       " --goal 0.3,0.3,0.6 --duration 8 --json");
    ASSERT_EQ(r.rc, 0) << planner << ": " << r.out;
    EXPECT_LT(goal_error_m(r.out), 0.02) << planner << ": " << r.out;
    const auto j = sai::test::last_json_object(r.out);
    ASSERT_TRUE(j.is_object()) << r.out;
    EXPECT_EQ(j["arms"].at(0).at("planner").at("name"), planner) << r.out;
    EXPECT_TRUE(all_commands_zero(r.out)) << r.out;
  }
}

// NMPC-MP's global guidance in sai-rt (issue 20 §4, s26): a wall between the Panda's home pose and
// the goal stops the local planner 33 cm short (its stall); with --guidance on the worker thread
// plans an RRT-Connect path and the arm reaches the goal round the wall. Also the sai-rt goal
// source re-sends the goal every 10 ms: the stall window must survive that (it did not before).
TEST(SaiRtCli, GuidanceGetsRoundAWallTheLocalPlannerStallsAt) {
  const std::string scene = std::string(SAI_BINARY_DIR) + "/wall_for_sai_rt_guidance.yaml";
  std::ofstream(scene) << "name: wall\nrobot: " << kRobots
                       << "panda.yaml\n"
                          "obstacles:\n"
                          "  - {id: 1, shape: box, xyz: [0.40, -0.2, 0.45], size: [0.40, 0.04, "
                          "0.40]}\n"
                          "goals:\n  - {t: 0, xyz: [0.35, -0.40, 0.40]}\n";
  const std::string args = "--robot " + kRobots + "panda.yaml --hal sim --scene " + scene +
                           " --goal 0.35,-0.40,0.40 --json";
  const auto off = run(args + " --guidance off --duration 6");
  ASSERT_EQ(off.rc, 0) << off.out;
  EXPECT_GT(goal_error_m(off.out), 0.2) << "the local planner alone should stall\n" << off.out;
  const auto j_off = sai::test::last_json_object(off.out);
  EXPECT_FALSE(j_off["arms"].at(0).at("planner").contains("guidance")) << off.out;
  const auto on = run(args + " --guidance on --duration 20");
  ASSERT_EQ(on.rc, 0) << on.out;
  EXPECT_LT(goal_error_m(on.out), 0.02) << on.out;
  const auto j = sai::test::last_json_object(on.out);
  ASSERT_TRUE(j.is_object()) << on.out;
  const auto& g = j["arms"].at(0).at("planner").at("guidance");
  EXPECT_GE(g.at("planned").get<int>(), 1) << on.out;
  EXPECT_GE(g.at("found").get<int>(), 1) << on.out;
  EXPECT_TRUE(all_commands_zero(on.out)) << on.out;
  const auto bad = run(args + " --guidance maybe --duration 1");
  EXPECT_EQ(bad.rc, 2) << bad.out;
}

TEST(SaiRtCli, BadInputGetsClearErrors) {
  auto r = run("--robot " + kRobots + "jaco2.yaml --bogus 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("unknown option '--bogus'"), std::string::npos) << r.out;
  r = run("--hal sim");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--robot NAME|FILE is required"), std::string::npos) << r.out;
  r = run("--robot jaco9 --hal sim");  // a name, looked up in the config search path
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("no robots named 'jaco9'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("known: jaco2, movo, panda"), std::string::npos) << r.out;
  r = run("--robot /nonexistent/robot.yaml");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("/nonexistent/robot.yaml"), std::string::npos) << r.out;
  r = run("--robot " + kRobots + "jaco2.yaml --hal can");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("unknown backend 'can'"), std::string::npos) << r.out;
  r = run("--robot " + kRobots + "jaco2.yaml --rate abc");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("'abc' is not a number"), std::string::npos) << r.out;
  r = run("--robot " + kRobots + "jaco2.yaml --script /nonexistent.csv");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("/nonexistent.csv"), std::string::npos) << r.out;
  r = run("--robot " + kRobots + "jaco2.yaml --planner rrt --goal 0.3,0.3,0.6");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("unknown planner 'rrt'"), std::string::npos) << r.out;
  r = run("--robot " + kRobots + "jaco2.yaml --goal 0.3,0.3");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("expected X,Y,Z"), std::string::npos) << r.out;
  r = run("--robot " + kRobots + "jaco2.yaml --goal 0.3,0.3,0.6 --scene /nonexistent/scene.yaml");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("/nonexistent/scene.yaml"), std::string::npos) << r.out;
  r = run("--robot " + kRobots + "jaco2.yaml --rt fast");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("unknown mode 'fast'"), std::string::npos) << r.out;
}

TEST(SaiRtCli, EnforceModeRefusesANonRtKernel) {
  std::ifstream flag("/sys/kernel/realtime");
  int rt = 0;
  if (flag >> rt && rt == 1) GTEST_SKIP() << "this machine runs a PREEMPT_RT kernel";
  const auto r = run("--robot " + kRobots + "jaco2.yaml --hal sim --duration 0.2 --rt enforce");
  EXPECT_EQ(r.rc, 3) << r.out;
  EXPECT_NE(r.out.find("PREEMPT_RT"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("linux-image-rt"), std::string::npos) << r.out;
}

}  // namespace
