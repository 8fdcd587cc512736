// Fault campaign, faults inside sai-rt (issue 13 §6): each case starts sai-rt with one
// `--inject KIND@T+D` (sim HAL fault, or planner failure around the planner), drives the arm
// toward a goal through sai-host, and checks from sai-rt's state stream what the arm did: the
// expected safety state and reason, that it came to rest, that a reset after the fault does not
// move it until a new goal arrives, and that the new goal does.
#include "fault/fault_fixture.hpp"

namespace {

using namespace sai;
using test::Sample;

class HalFault : public test::FaultTest {
 protected:
  struct Expect {
    std::string name;
    std::string inject;  // --inject
    double at_s = 0.0;
    double duration_s = 0.0;
    v1::SafetyState state = v1::SAFETY_FAULT;
    std::string reason;
    bool reset_during_window = false;  // reset as soon as stopped (planner failure)
    // The readings are unavailable or stuck during the fault (read error, frozen encoder): "at
    // rest" is then the servo's command at zero; the real motion shows once the fault ends.
    bool blind = false;
  };

  void run_case(const Expect& e) {
    bring_up({"--inject", e.inject});
    if (HasFatalFailure()) return;
    const std::size_t i_move = watcher_->size();
    drive_to_goal(*op_);
    if (HasFatalFailure()) return;
    const std::int64_t onset = first_motion_ns_ + static_cast<std::int64_t>(e.at_s * 1e9);
    std::size_t i_react = 0;
    auto react = watcher_->wait_for(
        i_move, [&](const Sample& s) { return s.state == e.state && s.reason == e.reason; }, 15,
        keepalive(op_.get()), &i_react);
    ASSERT_TRUE(react.has_value()) << e.name << ": no " << v1::SafetyState_Name(e.state) << " ("
                                   << e.reason << ") after the injection";
    // Nothing else happened first: between the motion and the reaction the arm was Enabled.
    const auto before = watcher_->since(i_move);
    for (std::size_t k = 0; k + i_move < i_react && k < before.size(); ++k) {
      EXPECT_NE(before[k].state, v1::SAFETY_FAULT)
          << e.name << ": another fault first (" << before[k].reason << ")";
    }
    std::size_t i_stop = 0;
    auto stop = e.blind ? watcher_->wait_for(
                              i_react, [](const Sample& s) { return s.max_cmd() == 0.0; }, 10,
                              keepalive(op_.get()), &i_stop)
                        : wait_stopped(i_react, 10, &i_stop, op_.get());
    ASSERT_TRUE(stop.has_value()) << e.name << ": the arm did not come to rest";
    // Braking never speeds a joint up (docs/safety.md, Limiter "Braking"): from the reaction on,
    // every joint's commanded speed is non-increasing.
    {
      const auto braking = watcher_->since(i_react);
      for (std::size_t k = 1; k < braking.size() && k + i_react <= i_stop; ++k) {
        for (std::size_t j = 0; j < braking[k].cmd.size(); ++j) {
          EXPECT_LE(std::abs(braking[k].cmd[j]), std::abs(braking[k - 1].cmd[j]) + 1e-12)
              << e.name << ": joint " << j << " sped up " << (braking[k].servo_ns - onset) * 1e-6
              << " ms after the onset";
        }
      }
    }
    if (getenv("SAI_FAULT_DEBUG") != nullptr) {
      for (const auto& s : watcher_->since(i_react)) {
        std::printf("%.1f %s %s cmd %.4f dq0 %.4f\n", (s.servo_ns - onset) * 1e-6,
                    v1::SafetyState_Name(s.state).c_str(), s.reason.c_str(), s.max_cmd(), s.dq[0]);
      }
    }
    const double reaction_ms = static_cast<double>(react->servo_ns - onset) * 1e-6;
    const double stop_ms = static_cast<double>(stop->servo_ns - onset) * 1e-6;
    // The reaction holds: no motion from rest until the reset.
    if (!e.reset_during_window) {
      const std::int64_t window_end = onset + static_cast<std::int64_t>((e.duration_s + 0.2) * 1e9);
      auto ka = keepalive(op_.get());
      while (test::mono_ns() < window_end) {
        ka();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      const auto rest = watcher_->since(i_stop);
      for (const auto& s : rest) {
        EXPECT_NE(s.state, v1::SAFETY_ENABLED) << e.name << ": re-enabled by itself";
        EXPECT_EQ(s.max_cmd(), 0.0) << e.name << ": commanded motion after the stop";
      }
      // Once the fault is over the readings are true again: the arm is at rest, not far from
      // where the fault met it (a runaway while blind would show here).
      ASSERT_FALSE(rest.empty());
      for (double v : rest.back().dq) EXPECT_LT(std::abs(v), 1e-2) << e.name << ": still moving";
      // Stopping from full speed (0.84 rad/s, 2 rad/s^2, 10 rad/s^3) takes up to ~0.26 rad.
      EXPECT_LT(test::max_joint_delta(*react, rest.back()), 0.35)
          << e.name << ": the arm travelled on after the fault met it";
    }
    // Reset: the arm must not move until a new goal or jog arrives.
    const std::size_t i_reset = watcher_->size();
    ASSERT_TRUE(send_simple(*op_, reset_frame())) << e.name << ": reset refused";
    auto ready = watcher_->wait_for(
        i_reset,
        [](const Sample& s) {
          return s.state == v1::SAFETY_READY || s.state == v1::SAFETY_ENABLED;
        },
        10, keepalive(op_.get()));
    ASSERT_TRUE(ready.has_value()) << e.name << ": the reset did not leave " << e.reason;
    const double moved = expect_still(i_reset, e.reset_during_window ? 2.5 : 1.0, op_.get(),
                                      e.name + " after reset");
    report(e.name, reaction_ms, stop_ms, moved >= 2e-3);
    // A new goal does move it.
    drive_to_goal(*op_, -0.1);
  }
};

TEST_F(HalFault, ReadErrorFaultsAndStops) {
  run_case({"read_error", "read_error@0.2+0.2", 0.2, 0.2, v1::SAFETY_FAULT, "hal-read-error", false,
            true});
}

TEST_F(HalFault, FrozenEncoderFaultsAndStops) {
  // The readings freeze while the stamps advance: only the motion the servo commanded without
  // any change of the reading reveals it. The true arm must not run on while blind.
  run_case({"frozen_encoder", "frozen_encoder@0.2+0.6", 0.2, 0.6, v1::SAFETY_FAULT,
            "encoder-frozen", false, true});
}

TEST_F(HalFault, NanSensorFaultsAndStops) {
  run_case({"nan_sensor", "nan_sensor@0.2+0.1", 0.2, 0.1, v1::SAFETY_FAULT, "non-finite-input"});
}

TEST_F(HalFault, DroppedWritesFaultAndStop) {
  run_case({"write_dropped", "write_dropped@0.2+0.3", 0.2, 0.3, v1::SAFETY_FAULT, "write-failed"});
}

TEST_F(HalFault, PlannerFailureHoldsAndResetDoesNotRedrive) {
  // Long enough for the arm to come to rest while the planner still fails; the reset comes inside
  // the window, and the planner's recovery afterwards must not re-drive the old goal.
  run_case(
      {"planner_fail", "planner_fail@0.2+2", 0.2, 2.0, v1::SAFETY_HOLD, "planner-failure", true});
}

}  // namespace
