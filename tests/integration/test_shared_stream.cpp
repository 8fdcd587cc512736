// Shared mode end to end (issue 5 §3): skills trained with `sai-host skills train`, sai-rt (sim
// HAL, NMPC-MP) + `sai-host --skills`, and `saictl stream --shared --drop-at --drop-for`: the
// stream is cut, the robot keeps drawing the letter on the recognised skill, and the operator
// gets it back without a jump. Behaviour is asserted with loose bounds (the VM stalls); the
// figures are printed.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/data.hpp"
#include "support/json.hpp"
#include "support/process.hpp"
#include "tools/client/sai_client.hpp"

namespace {

using namespace sai;
namespace fs = std::filesystem;
using test::run_cmd;

const std::string kBin = SAI_BINARY_DIR;
const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";

fs::path letters_dir() { return test::letters_dir(); }

class SharedStream : public test::ProcessTest {
 protected:
  SharedStream() : ProcessTest("sai_shared") {}
  void SetUp() override {
    ProcessTest::SetUp();
    fs::create_directories(dir_ / "demos");
    for (const char* l : {"A", "C", "L", "S", "W"}) {
      SAI_REQUIRE_DATA(letters_dir() / (std::string(l) + ".csv"));
      fs::create_symlink(letters_dir() / (std::string(l) + ".csv"),
                         dir_ / "demos" / (std::string(l) + ".csv"));
    }
  }
};

TEST_F(SharedStream, DroppedStreamIsContinuedByTheSkillAndHandedBack) {
  // Train on all demonstrations but the last two of each letter; stream the last one.
  const std::string train =
      run_cmd(kBin + "/host/sai-host skills train --demos " + (dir_ / "demos").string() +
              " --select first:-2 --out " + (dir_ / "models").string());
  ASSERT_TRUE(fs::exists(dir_ / "models" / "S.hsmm.yaml")) << train;

  rt_.start({kBin + "/rt/sai-rt", "--robot", kRobot, "--hal", "sim", "--duration", "120",
             "--host-endpoint", rt_ep_},
            dir_ / "rt.log");
  host_.start({kBin + "/host/sai-host", "serve", "--robot", kRobot, "--listen", op_ep_, "--rt",
               rt_ep_, "--insecure", "--skills", (dir_ / "models").string()},
              dir_ / "host.log");
  client::ClientOptions o;
  o.endpoint = op_ep_;
  o.insecure = true;
  o.name = "probe";
  o.role = v1::ROLE_OBSERVER;
  std::unique_ptr<client::Client> probe;
  for (int i = 0; i < 10 && !probe; ++i) {
    auto c = client::Client::connect(o);
    if (c)
      probe = std::move(*c);
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  ASSERT_NE(probe, nullptr);
  ASSERT_TRUE(probe->latest_state(5000).has_value()) << "no telemetry from sai-rt";

  // S has 13 demonstrations: demo 12 was never used in training.
  const std::string out = run_cmd(kBin + "/tools/saictl --insecure --connect " + op_ep_ +
                                  " stream S --demo 12 --shared --drop-at 0.4 --drop-for 0.8 "
                                  "--settle 1.5 --json");
  std::printf("%s", out.c_str());
  const auto j = test::last_json_object(out);
  ASSERT_TRUE(j.is_object()) << out;
  const auto number = [&](const char* key) { return j.at(key).get<double>(); };
  EXPECT_EQ(number("errors"), 0.0) << "every sample accepted, also after the dropout";
  EXPECT_GT(number("dropped_samples"), 50.0) << out;
  // The skill was recognised and drove the robot; the operator got it back.
  EXPECT_EQ(j.at("skill"), "S") << out;
  const auto modes = j.at("modes").get<std::vector<std::string>>();
  EXPECT_NE(std::find(modes.begin(), modes.end(), "skill"), modes.end()) << out;
  EXPECT_NE(std::find(modes.begin(), modes.end(), "takeover"), modes.end()) << out;
  // The operator got the arm back: the last mode sai-host reported is direct (a list that ends in
  // takeover, where the operator never got the arm back, must fail here).
  ASSERT_FALSE(modes.empty()) << out;
  EXPECT_EQ(modes.back(), "direct") << out;
  // The robot kept drawing during the dropout (an S over 0.8 s is > 10 cm of path): the goals
  // stay near the operator's letter, the end effector follows them (with the planner's lag, which
  // cuts the letter's corners), and no goal jumped more than a few resample steps.
  EXPECT_GT(number("drop_travel_mm"), 40.0) << out;
  EXPECT_LT(number("drop_goal_path_error_max_mm"), 45.0) << out;
  EXPECT_LT(number("drop_path_error_max_mm"), 60.0) << out;
  // Goal steps from each dropout to direct mode again, as sai-host sent them: at most Delta_d
  // (0.6 cm). The same seen through 250 Hz telemetry is only loosely bounded: a stalled state
  // publication shows several goal updates as one step.
  const double host_step = number("switch_step_max");
  EXPECT_GT(host_step, 0.0) << out;
  EXPECT_LE(host_step, 0.6 + 1e-6) << out;
  const double step = number("goal_step_max_mm");
  EXPECT_GE(step, 0.0) << out;
  EXPECT_LT(step, 60.0) << out;
  EXPECT_GT(number("switch_latency_max_us"), 0.0) << out;
  EXPECT_EQ(j.at("state"), "enabled") << out;
  EXPECT_TRUE(rt_.alive());
  EXPECT_TRUE(host_.alive());
}

TEST_F(SharedStream, SharedModeNeedsSkillsAndValidModels) {
  // Without --skills: MODE_SHARED is refused with a hint; with a missing models dir sai-host
  // does not start and says why.
  const std::string bad =
      run_cmd(kBin + "/host/sai-host serve --robot " + kRobot + " --listen " + op_ep_ + " --rt " +
              rt_ep_ + " --insecure --skills " + (dir_ / "none").string() + " --duration 1");
  EXPECT_NE(bad.find((dir_ / "none").string()), std::string::npos) << bad;
  const std::string policy =
      run_cmd(kBin + "/host/sai-host serve --robot " + kRobot + " --insecure --policy x");
  EXPECT_NE(policy.find("--skills"), std::string::npos) << policy;
}

}  // namespace
