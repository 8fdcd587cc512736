// Shared mode end to end (issue 5 §3): skills trained with `sai-host skills train`, sai-rt (sim
// HAL, NMPC-MP) + `sai-host --skills`, and `saictl stream --shared --drop-at --drop-for`: the
// stream is cut, the robot keeps drawing the letter on the recognised skill, and the operator
// gets it back without a jump. Behaviour is asserted with loose bounds (the VM stalls); the
// figures are printed.
#include <filesystem>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "support/data.hpp"
#include "support/process.hpp"
#include "tools/client/sai_client.hpp"

namespace {

using namespace sai;
namespace fs = std::filesystem;
using test::run_cmd;

const std::string kBin = SAI_BINARY_DIR;
const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";

fs::path letters_dir() { return test::letters_dir(); }

double number(const std::string& out, const std::string& key) {
  std::smatch m;
  if (!std::regex_search(out, m, std::regex("\"" + key + "\": (-?[0-9.]+)"))) return -1.0;
  return std::stod(m[1]);
}

// The last quoted name of a JSON list's contents ("direct", "skill", ...); empty when none.
std::string last_mode(const std::string& list) {
  std::string last;
  const std::regex name("\"([a-z_]+)\"");
  for (auto it = std::sregex_iterator(list.begin(), list.end(), name); it != std::sregex_iterator(); ++it) {
    last = (*it)[1];
  }
  return last;
}

TEST(SharedStreamCheck, LastModeIsTheListsLastEntry) {
  EXPECT_EQ(last_mode("\"direct\", \"skill\", \"takeover\", \"direct\""), "direct");
  // The old check (rfind("\"direct\") != npos) passed on this list, where the operator never got
  // the arm back.
  EXPECT_EQ(last_mode("\"direct\", \"skill\", \"takeover\""), "takeover");
  EXPECT_EQ(last_mode(""), "");
}

class SharedStream : public test::ProcessTest {
 protected:
  SharedStream() : ProcessTest("sai_shared") {}
  void SetUp() override {
    ProcessTest::SetUp();
    fs::create_directories(dir_ / "demos");
    for (const char* l : {"A", "C", "L", "S", "W"}) {
      SAI_REQUIRE_DATA(letters_dir() / (std::string(l) + ".csv"));
      fs::create_symlink(letters_dir() / (std::string(l) + ".csv"), dir_ / "demos" / (std::string(l) + ".csv"));
    }
  }
};

TEST_F(SharedStream, DroppedStreamIsContinuedByTheSkillAndHandedBack) {
  // Train on all demonstrations but the last two of each letter; stream the last one.
  const std::string train = run_cmd(kBin + "/host/sai-host skills train --demos " + (dir_ / "demos").string() +
                                    " --select first:-2 --out " + (dir_ / "models").string());
  ASSERT_TRUE(fs::exists(dir_ / "models" / "S.hsmm.yaml")) << train;

  rt_.start({kBin + "/rt/sai-rt", "--robot", kRobot, "--hal", "sim", "--duration", "120",
             "--host-endpoint", rt_ep_},
            dir_ / "rt.log");
  host_.start({kBin + "/host/sai-host", "serve", "--robot", kRobot, "--listen", op_ep_, "--rt", rt_ep_,
               "--insecure", "--skills", (dir_ / "models").string()},
              dir_ / "host.log");
  client::ClientOptions o;
  o.endpoint = op_ep_;
  o.insecure = true;
  o.name = "probe";
  o.role = v1::ROLE_OBSERVER;
  std::unique_ptr<client::Client> probe;
  for (int i = 0; i < 10 && !probe; ++i) {
    auto c = client::Client::connect(o);
    if (c) probe = std::move(*c);
    else std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  ASSERT_NE(probe, nullptr);
  ASSERT_TRUE(probe->latest_state(5000).has_value()) << "no telemetry from sai-rt";

  // S has 13 demonstrations: demo 12 was never used in training.
  const std::string out = run_cmd(kBin + "/tools/saictl --insecure --connect " + op_ep_ +
                                  " stream S --demo 12 --shared --drop-at 0.4 --drop-for 0.8 "
                                  "--settle 1.5 --json");
  std::printf("%s", out.c_str());
  EXPECT_EQ(number(out, "errors"), 0.0) << "every sample accepted, also after the dropout";
  EXPECT_GT(number(out, "dropped_samples"), 50.0) << out;
  // The skill was recognised and drove the robot; the operator got it back.
  EXPECT_NE(out.find("\"skill\": \"S\""), std::string::npos) << out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, std::regex("\"modes\": \\[([^\\]]*)\\]"))) << out;
  const std::string modes = m[1];
  EXPECT_NE(modes.find("\"skill\""), std::string::npos) << modes;
  EXPECT_NE(modes.find("\"takeover\""), std::string::npos) << modes;
  // The operator got the arm back: the last mode sai-host reported is direct.
  EXPECT_EQ(last_mode(modes), "direct") << modes;
  // The robot kept drawing during the dropout (an S over 0.8 s is > 10 cm of path): the goals
  // stay near the operator's letter, the end effector follows them (with the planner's lag, which
  // cuts the letter's corners), and no goal jumped more than a few resample steps.
  EXPECT_GT(number(out, "drop_travel_mm"), 40.0) << out;
  EXPECT_LT(number(out, "drop_goal_path_error_max_mm"), 45.0) << out;
  EXPECT_LT(number(out, "drop_path_error_max_mm"), 60.0) << out;
  // Goal steps from each dropout to direct mode again, as sai-host sent them: at most Delta_d
  // (0.6 cm). The same seen through 250 Hz telemetry is only loosely bounded: a stalled state
  // publication shows several goal updates as one step.
  const double host_step = number(out, "switch_step_max");
  EXPECT_GT(host_step, 0.0) << out;
  EXPECT_LE(host_step, 0.6 + 1e-6) << out;
  const double step = number(out, "goal_step_max_mm");
  EXPECT_GE(step, 0.0) << out;
  EXPECT_LT(step, 60.0) << out;
  EXPECT_GT(number(out, "switch_latency_max_us"), 0.0) << out;
  EXPECT_NE(out.find("\"state\": \"enabled\""), std::string::npos) << out;
  EXPECT_TRUE(rt_.alive());
  EXPECT_TRUE(host_.alive());
}

TEST_F(SharedStream, SharedModeNeedsSkillsAndValidModels) {
  // Without --skills: MODE_SHARED is refused with a hint; with a missing models dir sai-host
  // does not start and says why.
  const std::string bad = run_cmd(kBin + "/host/sai-host serve --robot " + kRobot + " --listen " + op_ep_ +
                                  " --rt " + rt_ep_ + " --insecure --skills " + (dir_ / "none").string() +
                                  " --duration 1");
  EXPECT_NE(bad.find((dir_ / "none").string()), std::string::npos) << bad;
  const std::string policy = run_cmd(kBin + "/host/sai-host serve --robot " + kRobot + " --insecure --policy x");
  EXPECT_NE(policy.find("--skills"), std::string::npos) << policy;
}

}  // namespace
