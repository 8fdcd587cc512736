// The pour task through the whole stack on the twin (issue 16 §4): sai-rt (sim HAL, jaco2, a cup
// of 250 g of water in the reduced-order liquid model so that the twin keeps real time on this
// machine) + sai-host + an operator (saictl pour, or libsai_client); sai-rt plans with NMPC-MP
// (`--planner nmpc`, the default planner; 57 s for this test at load 12 on 2 cores, RMRC 40 s).
//   * a PD pour of 80 g of water ends `done` within 10 g of the target in the twin's bowl, less
//     than 1 g spilled, the wrist estimate agreeing with the bowl, the cup upright where it
//     started;
//   * a cancel mid-pour tilts the cup back upright and the arm holds there;
//   * an e-stop mid-pour latches with the cup where it is (still tilted), the task aborted;
//   * bad requests get an Error with their code.
// Every wait is on observable state (PourStatus / ArmState) with a generous bound.
#include <chrono>
#include <cmath>
#include <optional>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "proto/codec.hpp"
#include "rt/ft/ft_calibration.hpp"
#include "sim/arm/sim_ft_sensor.hpp"
#include "support/process.hpp"
#include "support/wait.hpp"
#include "tools/client/sai_client.hpp"

namespace {

using namespace sai;
using sai::test::run_cmd;

const std::string kBin = SAI_BINARY_DIR;

class PourStack : public test::ProcessTest {
 protected:
  PourStack() : ProcessTest("sai_pour_stack") {}

  void start_stack() {
    rt::FtCalibration cal;  // the sim sensor's true gripper payload and biases
    const sim::SimFtParams truth;
    cal.mass_kg = truth.mass_kg;
    cal.com_m = truth.com_m;
    cal.force_bias = truth.force_bias;
    cal.torque_bias = truth.torque_bias;
    ASSERT_TRUE(rt::save_ft_calibration(cal, dir_ / "ft.yaml").has_value());
    rt_.start({kBin + "/rt/sai-rt",
               "--robot",
               SAI_CONFIG_DIR "/robots/jaco2.yaml",
               "--hal",
               "sim",
               "--liquid",
               "water",
               "--liquid-model",
               "rom",
               "--fill-g",
               "250",
               "--ft-calibration",
               (dir_ / "ft.yaml").string(),
               "--duration",
               "0",
               "--host-timeout",
               "2000",
               "--planner",
               "nmpc",
               "--host-endpoint",
               rt_ep_},
              dir_ / "rt.log");
    host_.start({kBin + "/host/sai-host", "serve", "--robot", SAI_CONFIG_DIR "/robots/jaco2.yaml",
                 "--insecure", "--listen", op_ep_, "--rt", rt_ep_},
                dir_ / "host.log");
    client::ClientOptions o;
    o.endpoint = op_ep_;
    o.insecure = true;
    o.name = "pour-test";
    for (int i = 0; i < 100 && !client_; ++i) {
      auto c = client::Client::connect(o);
      if (c) {
        client_ = std::move(*c);
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    }
    ASSERT_TRUE(client_) << "sai-host did not answer";
    // The held mass settles (cup + water) before anything pours.
    auto st = wait_state(
        [](const v1::ArmState& a) {
          return a.ft_valid() && std::abs(a.held_mass_g() - 370.0) < 25;
        },
        test::scaled(30.0));
    ASSERT_TRUE(st.has_value()) << "the held mass never settled near 370 g";
    ASSERT_TRUE(st->has_twin_poured_g()) << "no twin ground truth on the state stream";
    EXPECT_NEAR(st->twin_poured_g(), 0.0, 1e-9);
  }

  // The operator's reset before a task (the arm may hold after an earlier lease ended).
  void reset() {
    v1::Frame f;
    f.mutable_reset();
    ASSERT_TRUE(client_->simple(f).has_value());
  }

  std::string saictl() const { return kBin + "/tools/saictl --insecure --connect " + op_ep_; }

  template <class Pred>
  std::optional<v1::ArmState> wait_state(Pred pred, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      auto t = client_->next_telemetry(100);
      if (t && t->has_robot_state() && t->robot_state().arms_size() > 0 &&
          pred(t->robot_state().arms(0))) {
        return t->robot_state().arms(0);
      }
    }
    return std::nullopt;
  }
  // Waits for a PourStatus matching pred, renewing the lease meanwhile.
  template <class Pred>
  std::optional<v1::PourStatus> wait_pour(Pred pred, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    auto renew = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() < end) {
      if (std::chrono::steady_clock::now() >= renew) {
        v1::Frame l;
        l.mutable_lease()->set_action(v1::LeaseRequest::RENEW);
        (void)client_->request(l);
        renew = std::chrono::steady_clock::now() + std::chrono::milliseconds(250);
      }
      auto t = client_->next_telemetry(50);
      if (t && t->has_pour_status() && pred(t->pour_status())) return t->pour_status();
    }
    return std::nullopt;
  }
  v1::Frame pour_request(const std::string& liquid, double target) {
    v1::Frame f;
    f.mutable_pour_request()->set_liquid(liquid);
    f.mutable_pour_request()->set_target_g(target);
    f.mutable_pour_request()->set_controller("pd");
    return f;
  }
  // Cup tilt from upright (rad) between two end-effector orientations.
  static double tilt_between(const v1::Pose& a, const v1::Pose& b) {
    const Eigen::Quaterniond qa(a.orientation().w(), a.orientation().x(), a.orientation().y(),
                                a.orientation().z());
    const Eigen::Quaterniond qb(b.orientation().w(), b.orientation().x(), b.orientation().y(),
                                b.orientation().z());
    return qa.angularDistance(qb);
  }

  std::unique_ptr<client::Client> client_;
};

TEST_F(PourStack, PdPourOf80gOfWaterEndsWithin10gUnspilledAndUpright) {
  start_stack();
  if (HasFatalFailure()) return;
  auto before = wait_state([](const v1::ArmState&) { return true; }, 5.0);
  ASSERT_TRUE(before.has_value());
  int rc = -1;
  const std::string out =
      run_cmd(saictl() + " pour --liquid water --target 80 --controller pd --json --timeout " +
                  std::to_string(static_cast<int>(test::scaled(50.0))),
              &rc);
  ASSERT_EQ(rc, 0) << out;
  const auto j = nlohmann::json::parse(out.substr(out.find('{')));
  EXPECT_EQ(j["final_phase"], "done");
  EXPECT_EQ(j["controller"], "pd");
  EXPECT_EQ(j["target_g"].get<double>(), 80.0);
  // Issue 16 §4: within 10 g of the target with nothing spilled ("nothing": under 1 g), measured
  // against the twin's ground truth in the bowl (the wrist estimate is what the task stops on).
  ASSERT_FALSE(j["spilled_g"].is_null()) << out;
  ASSERT_FALSE(j["poured_truth_g"].is_null()) << out;
  const double in_bowl = j["poured_truth_g"].get<double>();
  std::printf(
      "PD 80 g of water: in the bowl %.1f g (error %+.1f g), wrist %.1f g, spilled %.2f g, "
      "%.1f s\n",
      in_bowl, in_bowl - 80.0, j["measured_g"].get<double>(), j["spilled_g"].get<double>(),
      j["duration_s"].get<double>());
  EXPECT_NEAR(in_bowl, 80.0, 10.0) << out;
  EXPECT_LT(j["spilled_g"].get<double>(), 1.0) << out;
  EXPECT_GT(j["duration_s"].get<double>(), 0.0);
  // The wrist estimate agrees with the bowl (within the weight estimator's error).
  EXPECT_NEAR(j["measured_g"].get<double>(), in_bowl, 10.0) << out;
  // Back where it started, upright.
  auto after = wait_state([](const v1::ArmState&) { return true; }, 5.0);
  ASSERT_TRUE(after.has_value());
  EXPECT_LT(tilt_between(before->ee_pose(), after->ee_pose()), 0.05);
}

TEST_F(PourStack, CancelMidPourTiltsBackAndHolds) {
  start_stack();
  if (HasFatalFailure()) return;
  ASSERT_TRUE(client_->acquire_lease().has_value());
  reset();
  auto before = wait_state([](const v1::ArmState&) { return true; }, 5.0);
  ASSERT_TRUE(before.has_value());
  auto r = client_->request(pour_request("water", 150.0));
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->has_ok()) << r->ShortDebugString();
  auto pouring =
      wait_pour([](const v1::PourStatus& s) { return s.phase() == "pour" && s.tilt_rad() > 0.4; },
                test::scaled(40.0));
  ASSERT_TRUE(pouring.has_value()) << "the pour never tilted the cup";
  v1::Frame c;
  c.mutable_pour_cancel();
  auto cr = client_->request(c);
  ASSERT_TRUE(cr.has_value());
  EXPECT_TRUE(cr->has_ok()) << cr->ShortDebugString();
  auto cancelled = wait_pour([](const v1::PourStatus& s) { return !s.active(); }, test::scaled(20));
  ASSERT_TRUE(cancelled.has_value());
  EXPECT_EQ(cancelled->phase(), "cancelled");
  EXPECT_LT(cancelled->measured_g(), 150.0 - 5.0);
  // Upright over the receiver, no goal: it holds there.
  auto held = wait_state([](const v1::ArmState& a) { return !a.goal_active(); }, 5.0);
  ASSERT_TRUE(held.has_value()) << "a goal is still active after the cancel";
  EXPECT_LT(tilt_between(before->ee_pose(), held->ee_pose()), 0.05);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto later = wait_state([](const v1::ArmState&) { return true; }, 5.0);
  ASSERT_TRUE(later.has_value());
  const auto& p0 = held->ee_pose().position();
  const auto& p1 = later->ee_pose().position();
  EXPECT_LT(std::hypot(p1.x() - p0.x(), p1.y() - p0.y(), p1.z() - p0.z()), 0.003);
}

TEST_F(PourStack, EstopMidPourLatchesWithTheCupWhereItIs) {
  start_stack();
  if (HasFatalFailure()) return;
  ASSERT_TRUE(client_->acquire_lease().has_value());
  reset();
  auto before = wait_state([](const v1::ArmState&) { return true; }, 5.0);
  ASSERT_TRUE(before.has_value());
  auto r = client_->request(pour_request("water", 150.0));
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->has_ok()) << r->ShortDebugString();
  auto pouring =
      wait_pour([](const v1::PourStatus& s) { return s.phase() == "pour" && s.tilt_rad() > 0.4; },
                test::scaled(40.0));
  ASSERT_TRUE(pouring.has_value()) << "the pour never tilted the cup";
  v1::Frame e;
  e.mutable_estop();
  auto er = client_->request(e, 5000);
  ASSERT_TRUE(er.has_value());
  EXPECT_TRUE(er->has_ok()) << er->ShortDebugString();
  auto aborted = wait_pour([](const v1::PourStatus& s) { return !s.active(); }, test::scaled(10));
  ASSERT_TRUE(aborted.has_value());
  EXPECT_EQ(aborted->phase(), "aborted");
  EXPECT_EQ(aborted->reason(), "estop");
  auto latched = wait_state([](const v1::ArmState& a) { return a.estop_latched(); }, 5.0);
  ASSERT_TRUE(latched.has_value());
  // Stopped where it was: still tilted (decelerated within limits, never tilted back).
  EXPECT_GT(tilt_between(before->ee_pose(), latched->ee_pose()), 0.3);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto later = wait_state([](const v1::ArmState&) { return true; }, 5.0);
  ASSERT_TRUE(later.has_value());
  EXPECT_TRUE(later->estop_latched());
  EXPECT_NEAR(tilt_between(latched->ee_pose(), later->ee_pose()), 0.0, 0.02);
}

TEST_F(PourStack, BadRequestsGetAnError) {
  start_stack();
  if (HasFatalFailure()) return;
  // Without the lease.
  auto r = client_->request(pour_request("water", 80.0));
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->has_error());
  EXPECT_EQ(r->error().code(), v1::Error::NO_LEASE);
  ASSERT_TRUE(client_->acquire_lease().has_value());
  struct Case {
    v1::Frame f;
    v1::Error::Code code;
  };
  std::vector<Case> cases = {{pour_request("lava", 80.0), v1::Error::UNKNOWN_NAME},
                             {pour_request("water", -3.0), v1::Error::OUT_OF_RANGE},
                             {pour_request("water", std::nan("")), v1::Error::NOT_FINITE}};
  Case bad_ctl{pour_request("water", 80.0), v1::Error::UNKNOWN_NAME};
  bad_ctl.f.mutable_pour_request()->set_controller("telepathy");
  cases.push_back(bad_ctl);
  for (auto& c : cases) {
    auto e = client_->request(c.f);
    ASSERT_TRUE(e.has_value());
    ASSERT_TRUE(e->has_error()) << c.f.ShortDebugString();
    EXPECT_EQ(e->error().code(), c.code) << e->error().message();
  }
  v1::Frame cancel;
  cancel.mutable_pour_cancel();
  auto e = client_->request(cancel);
  ASSERT_TRUE(e.has_value());
  EXPECT_TRUE(e->has_error()) << "a cancel without a pour was accepted";
  // saictl reports a refusal with exit code 1 and the server's message.
  int rc = -1;
  ASSERT_TRUE(client_->release_lease().has_value());
  client_.reset();  // saictl takes the lease
  const std::string out = run_cmd(saictl() + " pour --liquid lava --target 50 2>&1", &rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("lava"), std::string::npos) << out;
}

}  // namespace
