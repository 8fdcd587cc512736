// sai-host's pour task frame by frame (issue 16 §3): Algorithm 4's action handler, the PourTask
// state machine against an ideal arm (the end effector is where the last goal put it) holding a
// toy liquid (outflow above a tilt threshold), and PourService's request validation.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "host/pour/action_handler.hpp"
#include "host/pour/pour_service.hpp"
#include "host/pour/pour_task.hpp"
#include "host/pour/reach.hpp"
#include "shared/kinematics/chain.hpp"
#include "shared/robot/robot_model.hpp"

namespace {

using namespace sai;
using namespace sai::host::pour;

constexpr std::int64_t kMs = 1'000'000;

TEST(ActionHandler, MovesTowardsThePourPositionUprightThenTiltsAndStops) {
  HandlerGeometry g;
  g.pour_position = {0.0, 0.0, 0.2};
  HandlerLimits l;
  HandlerState s;
  s.pivot = {-0.1, 0.0, 0.2};
  s.tilt = 0.3;
  // Not above: horizontal motion at |r| * dt, tilt going back at the maximum speed.
  HandlerState n = apply_action(g, l, s, {1.0, 0.1}, 0.0, 100.0, 0.05);
  EXPECT_FALSE(n.above);
  EXPECT_NEAR(n.pivot.x(), -0.095, 1e-12);
  EXPECT_NEAR(n.pivot.z(), 0.2, 1e-12);
  EXPECT_NEAR(n.tilt, 0.3 - 1.5 * 0.05, 1e-12);
  // Too low: up first.
  s.pivot.z() = 0.05;
  n = apply_action(g, l, s, {1.0, 0.1}, 0.0, 100.0, 0.05);
  EXPECT_NEAR(n.pivot.z(), 0.055, 1e-12);
  EXPECT_NEAR(n.pivot.x(), -0.1, 1e-12);
  // Above: tilt by omega dt while below target - tolerance, then latch and tilt back.
  s.pivot = g.pour_position;
  s.tilt = 0.5;
  n = apply_action(g, l, s, {0.4, 0.0}, 50.0, 100.0, 0.05);
  EXPECT_TRUE(n.above);
  EXPECT_NEAR(n.tilt, 0.52, 1e-12);
  EXPECT_FALSE(n.filled);
  n = apply_action(g, l, n, {0.4, 0.0}, 96.0, 100.0, 0.05);
  EXPECT_TRUE(n.filled);
  EXPECT_NEAR(n.tilt, 0.52 - 0.5 * 0.05, 1e-12);
  // Latched: the weight falling back below the threshold does not tilt forward again.
  n = apply_action(g, l, n, {0.4, 0.0}, 10.0, 100.0, 0.05);
  EXPECT_LT(n.tilt, 0.52 - 0.5 * 0.05);
}

// An ideal arm: the end effector goes to each goal at once; the cup (axis `offset` ahead of the
// tool point) pours 40 g/s per rad of tilt beyond 0.6 rad; the held mass is what is left.
struct ToyRig {
  Eigen::Isometry3d ee = Eigen::Isometry3d::Identity();
  double liquid_g = 250.0, poured_g = 0.0;
  std::uint64_t cycle = 0;
  bool estop = false;
  ArmSafety safety = ArmSafety::kEnabled;
  std::vector<Eigen::Isometry3d> goals;
  int cancels = 0;
  std::optional<TaskOutput::Obstacle> obstacle;
  ToyRig() {
    ee.translation() = Eigen::Vector3d(0.3, 0.0, 0.25);
    ee.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  }
  ArmSnapshot snapshot(std::int64_t now) {
    ArmSnapshot s;
    s.received_ns = now;
    s.cycle = ++cycle;
    s.ee = ee;
    s.base = Eigen::Vector3d::Zero();
    s.held_mass_g = 120.0 + liquid_g;
    s.weight_valid = true;
    s.safety = safety;
    s.reason = safety == ArmSafety::kHold ? "user-hold" : "";
    s.estop = estop;
    s.twin_poured_g = poured_g;
    s.twin_spilled_g = 0.0;
    return s;
  }
  // One 10 ms step of the task and the rig.
  void step(PourTask& t, std::int64_t now, double tilt) {
    t.on_state(snapshot(now));
    const TaskOutput out = t.tick(now);
    if (out.obstacle) obstacle = out.obstacle;
    if (out.goal) {
      goals.push_back(*out.goal);
      if (!estop) ee = *out.goal;
    }
    if (out.cancel_goal) ++cancels;
    const double flow = std::max(0.0, tilt - 0.6) * 40.0 * 0.01;
    const double d = std::min(flow, liquid_g);
    liquid_g -= d;
    poured_g += d;
  }
};

PourSpec toy_spec(double target) {
  PourSpec s;
  s.arm = "arm";
  s.liquid.name = "water";
  s.container.name = "cup";
  s.receiver = {"bowl", 0.09, 0.08, 0.003, 0.004, 0.2};
  s.target_g = target;
  s.controller = "pd";
  return s;
}

PourSettings toy_settings() {
  PourSettings st;
  st.weigh_s = 0.1;
  st.settle_s = 0.2;
  return st;
}

std::unique_ptr<PourTask> make_task(double target, std::int64_t now,
                                    PourSettings st = toy_settings()) {
  BaselineParams p;
  auto c = make_controller("pd", p);
  EXPECT_TRUE(c.has_value());
  return std::make_unique<PourTask>(toy_spec(target), std::move(*c), st, now);
}

// Runs until `until` holds or 60 s of task time; returns the time.
template <class Pred>
std::int64_t run(ToyRig& rig, PourTask& t, std::int64_t now, Pred until) {
  for (int i = 0; i < 6000 && !until(); ++i) {
    now += 10 * kMs;
    rig.step(t, now, t.active() ? t.measured_tilt() : 0.0);
  }
  return now;
}

TEST(PourTask, PdPourGoesThroughEveryPhaseAndEndsNearTheTarget) {
  ToyRig rig;
  std::int64_t now = 1000 * kMs;
  auto t = make_task(80.0, now);
  std::vector<PourPhase> seen;
  now = run(rig, *t, now, [&] {
    if (seen.empty() || seen.back() != t->phase()) seen.push_back(t->phase());
    return !t->active();
  });
  const std::vector<PourPhase> want = {
      PourPhase::kApproach, PourPhase::kWeigh,   PourPhase::kPour, PourPhase::kTiltBack,
      PourPhase::kSettle,   PourPhase::kRetreat, PourPhase::kDone};
  EXPECT_EQ(seen, want);
  const PourProgress p = t->progress(now);
  EXPECT_EQ(p.phase, PourPhase::kDone);
  EXPECT_NEAR(p.measured_g, rig.poured_g, 1e-6);  // held at start - held now
  EXPECT_NEAR(p.measured_g, 80.0, 10.0);
  ASSERT_TRUE(p.poured_truth_g.has_value());
  EXPECT_NEAR(*p.poured_truth_g, rig.poured_g, 1e-9);
  // The receiver went to sai-rt as an obstacle, the first goal keeps the cup upright, and the
  // last goal is the pose the task started from.
  ASSERT_TRUE(rig.obstacle.has_value());
  EXPECT_NEAR(rig.obstacle->radius, 0.048, 1e-12);
  ASSERT_FALSE(rig.goals.empty());
  const Eigen::Vector3d axis0 =
      rig.goals.front().linear() * (ToyRig().ee.linear().transpose() * Eigen::Vector3d::UnitZ());
  EXPECT_NEAR(axis0.z(), 1.0, 1e-9);
  EXPECT_NEAR((rig.goals.back().translation() - ToyRig().ee.translation()).norm(), 0.0, 1e-9);
  EXPECT_EQ(rig.cancels, 0);
}

TEST(PourTask, CancelMidPourTiltsBackThenCancelsTheGoal) {
  ToyRig rig;
  std::int64_t now = 1000 * kMs;
  auto t = make_task(150.0, now);
  now =
      run(rig, *t, now, [&] { return t->phase() == PourPhase::kPour && t->measured_tilt() > 0.7; });
  ASSERT_EQ(t->phase(), PourPhase::kPour);
  t->cancel(now);
  const std::size_t goals_before = rig.goals.size();
  now = run(rig, *t, now, [&] { return !t->active(); });
  EXPECT_EQ(t->phase(), PourPhase::kCancelled);
  EXPECT_EQ(rig.cancels, 1);
  ASSERT_GT(rig.goals.size(), goals_before);
  EXPECT_NEAR(t->measured_tilt(), 0.0, 0.03);  // upright where it stopped
  EXPECT_EQ(t->progress(now).reason, "operator");
  // Nothing more after the end.
  const std::size_t n = rig.goals.size();
  run(rig, *t, now, [&] { return false; });
  EXPECT_EQ(rig.goals.size(), n);
}

TEST(PourTask, EstopMidPourAbortsWithoutAnotherGoal) {
  ToyRig rig;
  std::int64_t now = 1000 * kMs;
  auto t = make_task(150.0, now);
  now =
      run(rig, *t, now, [&] { return t->phase() == PourPhase::kPour && t->measured_tilt() > 0.7; });
  ASSERT_EQ(t->phase(), PourPhase::kPour);
  rig.estop = true;
  const std::size_t n = rig.goals.size();
  now = run(rig, *t, now, [&] { return !t->active(); });
  EXPECT_EQ(t->phase(), PourPhase::kAborted);
  EXPECT_EQ(t->progress(now).reason, "estop");
  EXPECT_EQ(rig.goals.size(), n);
  EXPECT_GT(t->measured_tilt(), 0.6);  // the cup stays where it stopped
}

TEST(PourTask, StoppingHoldAndStaleStateAbort) {
  {
    ToyRig rig;
    std::int64_t now = 1000 * kMs;
    auto t = make_task(80.0, now);
    now = run(rig, *t, now, [&] { return t->phase() == PourPhase::kPour; });
    rig.safety = ArmSafety::kHold;
    run(rig, *t, now, [&] { return !t->active(); });
    EXPECT_EQ(t->phase(), PourPhase::kAborted);
    EXPECT_EQ(t->progress(now).reason, "hold:user-hold");
    EXPECT_EQ(rig.cancels, 1);
  }
  {
    ToyRig rig;
    std::int64_t now = 1000 * kMs;
    auto t = make_task(80.0, now);
    now = run(rig, *t, now, [&] { return t->phase() == PourPhase::kWeigh; });
    const TaskOutput out = t->tick(now + 2000 * kMs);  // no state for 2 s
    EXPECT_TRUE(out.cancel_goal);
    EXPECT_EQ(t->phase(), PourPhase::kAborted);
  }
}

TEST(PourTask, LeaseLossDuringTheApproachEndsTheTaskButThePourIsAutonomous) {
  ToyRig rig;
  std::int64_t now = 1000 * kMs;
  auto t = make_task(80.0, now);
  rig.step(*t, now, 0.0);
  EXPECT_EQ(t->phase(), PourPhase::kApproach);
  EXPECT_FALSE(t->autonomous());
  now = run(rig, *t, now, [&] { return t->phase() == PourPhase::kPour; });
  EXPECT_TRUE(t->autonomous());
  t->abort("lease-lost", now);
  EXPECT_EQ(t->phase(), PourPhase::kAborted);
  EXPECT_EQ(t->progress(now).reason, "lease-lost");
}

TEST(PourTask, PoursFromPourEnvsPivotHeightNotFromTheStartHeight) {
  // The cup starts 0.25 m above the table; the stream should fall a short way (PourEnv's 0.17 m
  // pivot), so the approach lowers it. pour_height_m = 0 keeps the start height.
  for (const double h : {0.17, 0.0}) {
    ToyRig rig;
    std::int64_t now = 1000 * kMs;
    PourSettings st = toy_settings();
    st.pour_height_m = h;
    auto t = make_task(80.0, now, st);
    run(rig, *t, now, [&] { return t->phase() == PourPhase::kWeigh; });
    ASSERT_EQ(t->phase(), PourPhase::kWeigh);
    const double z = (t->pour_frame() * t->measured_pivot()).z();
    const double start_pivot_z = ToyRig().ee.translation().z();  // the pivot is at tool height
    EXPECT_NEAR(z, h > 0.0 ? h : start_pivot_z, 1e-6) << "pour_height_m " << h;
  }
}

// An arm that lags its goals (each 10 ms step covers 1% of the way to the goal).
struct LaggingRig : ToyRig {
  void step(PourTask& t, std::int64_t now) {
    t.on_state(snapshot(now));
    const TaskOutput out = t.tick(now);
    if (out.goal) {
      goal = *out.goal;
      goals.push_back(*out.goal);
    }
    if (goal) {
      const Eigen::Quaterniond q0(ee.linear()), q1(goal->linear());
      ee.linear() = q0.slerp(0.01, q1).toRotationMatrix();
      ee.translation() += 0.01 * (goal->translation() - ee.translation());
    }
    const double tilt = t.active() ? t.measured_tilt() : 0.0;
    const double d = std::min(std::max(0.0, tilt - 0.6) * 40.0 * 0.01, liquid_g);
    liquid_g -= d;
    poured_g += d;
  }
  std::optional<Eigen::Isometry3d> goal;
};

TEST(PourTask, TiltingBackStartsFromTheMeasuredTiltNotFromTheLead) {
  LaggingRig rig;
  std::int64_t now = 1000 * kMs;
  auto t = make_task(60.0, now);
  const Eigen::Vector3d axis_in_ee = ToyRig().ee.linear().transpose() * Eigen::Vector3d::UnitZ();
  auto goal_tilt = [&] {
    const Eigen::Vector3d a =
        t->pour_frame().linear().transpose() * (rig.goal->linear() * axis_in_ee);
    return std::atan2(a.x(), a.z());
  };
  double last = 0.0, lead = 0.0;
  bool checked = false;
  for (int i = 0; i < 6000 && t->active() && !checked; ++i) {
    now += 10 * kMs;
    const std::size_t n = rig.goals.size();
    rig.step(*t, now);
    if (t->phase() != PourPhase::kPour && t->phase() != PourPhase::kTiltBack) continue;
    if (!rig.goal || rig.goals.size() == n) continue;
    const double g = goal_tilt();
    lead = std::max(lead, g - t->measured_tilt());
    if (g < last - 1e-9) {
      // The first goal that tilts back is below the cup's measured tilt: the arm reverses at
      // once instead of tilting on (and pouring) until the goal has come back through the lead.
      EXPECT_LT(g, t->measured_tilt());
      EXPECT_GT(lead, 0.1);  // the goal did lead the lagging arm before
      checked = true;
    }
    last = g;
  }
  EXPECT_TRUE(checked) << "the goal never tilted back";
}

TEST(PourTask, PastFortyFiveDegreesThePivotMovesSoTheLipStaysOverTheReceiversCentre) {
  // A target the toy cup cannot reach tilts it to the limit. The lip (inner rim, spout side)
  // ahead of the receiver's centre, in the pour frame, at every pour goal (the ideal rig is
  // where its goal is): with lip_over_receiver it never falls behind the centre; without, the
  // handler's fixed pour position puts it 2-4 cm behind (a falling stream misses a 90 mm bowl).
  for (const bool follow : {true, false}) {
    ToyRig rig;
    std::int64_t now = 1000 * kMs;
    PourSettings st = toy_settings();
    st.lip_over_receiver = follow;
    st.onset_tilt_rate_radps = 0.0;  // straight to the limit
    st.max_pour_s = 6.0;
    auto t = make_task(1000.0, now, st);
    const ContainerGeometry c = toy_spec(1.0).container;
    double lip_min = 1.0, tilt_max = 0.0;
    for (int i = 0; i < 3000 && t->active(); ++i) {
      now += 10 * kMs;
      rig.step(*t, now, t->measured_tilt());
      if (t->phase() != PourPhase::kPour) continue;
      const double tilt = t->measured_tilt();
      const double lip = t->measured_pivot().x() + 0.5 * c.inner_diameter * std::cos(tilt) +
                         (c.depth - st.grasp_height) * std::sin(tilt);
      tilt_max = std::max(tilt_max, tilt);
      if (tilt > M_PI / 4) lip_min = std::min(lip_min, lip);
    }
    EXPECT_GT(tilt_max, 2.0) << follow;
    if (follow) {
      EXPECT_GT(lip_min, -1e-6);
    } else {
      EXPECT_LT(lip_min, -0.02);
    }
  }
}

// An ideal arm with joints: every goal is solved by IK from the joint positions it has
// (host/pour/reach.hpp's solve_pose), the end effector is where the joints put it.
struct JointRig : ToyRig {
  const robot::ArmModel& arm;
  std::vector<double> q;
  double min_sv = 1e9;
  explicit JointRig(const robot::ArmModel& a) : arm(a), q(a.home) { fk(); }
  void fk() {
    kinematics::ChainState s;
    arm.chain.forward(q, s);
    ee = s.ee;
  }
  void step(PourTask& t, std::int64_t now) {
    ArmSnapshot s = snapshot(now);
    s.base = arm.chain.base().translation();
    s.joints = q;
    t.on_state(s);
    const TaskOutput out = t.tick(now);
    if (out.goal) {
      solve_pose(arm, q, *out.goal);
      fk();
      if (t.phase() == PourPhase::kPour || t.phase() == PourPhase::kTiltBack) {
        min_sv = std::min(min_sv, min_singular_value(arm, q));
      }
    }
    const double flow = std::max(0.0, t.measured_tilt() - 0.6) * 40.0 * 0.01;
    const double d = std::min(flow, liquid_g);
    liquid_g -= d;
    poured_g += d;
  }
};

TEST(PourTask, NeverTiltsPastWhereTheArmCanHoldThePivot) {
  // The Jaco2 at the twin's pour position (the approach from home, 0.17 m above the bowl): near
  // 1.78 rad holding the pivot needs joint 4 straight (pi), a singularity where RMRC lost the
  // pivot by 25-40 mm (tests/unit/test_planner.cpp) and honey left the bowl. A target the toy cup
  // cannot reach drives the tilt to its limit: without the reach limit it passes the
  // singularity; with it the tilt stops where the Jacobian's smallest singular value is still
  // >= reach_min_singular_value.
  auto model = robot::load_robot(std::filesystem::path(SAI_CONFIG_DIR) / "robots" / "jaco2.yaml");
  ASSERT_TRUE(model.has_value()) << model.error().message;
  const robot::ArmModel& arm = model->arms[0];
  for (const double min_sv : {0.0, 0.03}) {
    JointRig rig(arm);
    std::int64_t now = 1000 * kMs;
    PourSettings st = toy_settings();
    st.reach_min_singular_value = min_sv;
    st.onset_tilt_rate_radps = 0.0;  // straight to the limit
    st.max_pour_s = 8.0;
    st.approach_timeout_s = 60.0;
    PourSpec spec = toy_spec(1000.0);
    spec.container = {"cup", 0.07, 0.09, 0.003, 0.004, 0.15};
    spec.arm_model = &arm;
    BaselineParams p;
    auto c = make_controller("pd", p);
    ASSERT_TRUE(c.has_value());
    PourTask t(spec, std::move(*c), st, now);
    double tilt_max = 0.0;
    for (int i = 0; i < 6000 && t.active(); ++i) {
      now += 10 * kMs;
      rig.step(t, now);
      if (t.phase() == PourPhase::kPour) tilt_max = std::max(tilt_max, t.measured_tilt());
    }
    EXPECT_EQ(t.phase(), PourPhase::kDone) << t.progress(now).reason;
    std::printf("reach_min_singular_value %.2f: peak tilt %.3f rad, smallest singular value %.4f\n",
                min_sv, tilt_max, rig.min_sv);
    if (min_sv == 0.0) {
      EXPECT_FALSE(t.reach().has_value());
      EXPECT_GT(tilt_max, 1.85);  // through the singularity
      EXPECT_LT(rig.min_sv, 0.01);
    } else {
      ASSERT_TRUE(t.reach().has_value());
      EXPECT_STREQ(t.reach()->stopped_by, "singular");
      EXPECT_GT(t.reach()->tilt_rad, 1.5);  // honey still pours (docs/pouring.md)
      EXPECT_LT(t.reach()->tilt_rad, 1.78);
      EXPECT_NEAR(t.max_tilt_rad(), t.reach()->tilt_rad, 1e-12);
      EXPECT_LE(tilt_max, t.reach()->tilt_rad + 0.01);
      EXPECT_GE(rig.min_sv, 0.025);
    }
  }
}

TEST(PourTask, PastTheGeometricOnsetTheTiltRisesNoFasterThanTheOnsetRate) {
  // 250 g of water in the 70 x 90 mm cup (120 g): a cylinder holding 250 ml starts to spill at
  // ~0.6 rad; past that less the margin the commanded tilt rises at most 0.1 rad/s.
  for (const double rate : {0.1, 0.0}) {
    ToyRig rig;
    std::int64_t now = 1000 * kMs;
    PourSettings st = toy_settings();
    st.onset_tilt_rate_radps = rate;
    PourSpec spec = toy_spec(80.0);
    spec.container.mass_kg = 0.12;
    auto c = make_controller("pd", BaselineParams{});
    ASSERT_TRUE(c.has_value());
    PourTask t(spec, std::move(*c), st, now);
    double last = -1.0, step_max = 0.0;
    for (int i = 0; i < 6000 && t.active(); ++i) {
      now += 10 * kMs;
      rig.step(t, now, t.measured_tilt());
      if (t.phase() != PourPhase::kPour) continue;
      const double tilt = t.measured_tilt();  // the ideal rig is at its goal
      if (last > t.slow_from_rad() + 1e-9) step_max = std::max(step_max, tilt - last);
      last = tilt;
    }
    EXPECT_EQ(t.phase(), PourPhase::kDone);
    if (rate > 0.0) {
      EXPECT_GT(t.slow_from_rad(), 0.3);
      EXPECT_LT(t.slow_from_rad(), 0.9);
      EXPECT_LE(step_max, rate * st.control_period_s + 1e-9);
    } else {
      EXPECT_GT(t.slow_from_rad(), 10.0);  // off
    }
  }
}

TEST(PourTask, PredictiveStopCountsTheOutflowThatTheWristHasNotSeenYet) {
  // Stop rule at target - tolerance (75 g) on weight + outflow * stop_lead_s.
  auto stop_weight = [](double lead, double& outflow) {
    ToyRig rig;
    std::int64_t now = 1000 * kMs;
    PourSettings st = toy_settings();
    st.stop_lead_s = lead;
    auto t = make_task(80.0, now, st);
    double w = -1.0;
    now = run(rig, *t, now, [&] {
      if (t->phase() == PourPhase::kTiltBack && w < 0.0) {
        w = rig.poured_g;
        outflow = t->outflow_gps();
        return true;
      }
      return !t->active();
    });
    return w;
  };
  double q0 = 0.0, q1 = 0.0;
  const double w0 = stop_weight(0.0, q0);
  const double w1 = stop_weight(0.5, q1);
  ASSERT_GT(w0, 0.0);
  ASSERT_GT(w1, 0.0);
  EXPECT_GE(w0, 75.0);  // the plain rule
  ASSERT_GT(q1, 1.0);   // the toy cup was pouring at the stop
  EXPECT_LT(w1, 75.0);
  EXPECT_NEAR(w1 + 0.5 * q1, 75.0, 0.5 * q1 * 0.05 + 2.0);  // fired as the prediction crossed it
}

TEST(PourTask, PredictiveStopCountsTheFlowWhileTheArmStillTiltsForward) {
  // With reversal_decel_radps2 the stop counts outflow * (stop_lead_s + tilt rate / decel): the
  // stop fires earlier while the cup still tilts forward, as that prediction crosses
  // target - tolerance (75 g). The regulator is still tilting forward at the stop.
  auto stop_weight = [](double decel, double& outflow, double& rate) {
    ToyRig rig;
    std::int64_t now = 1000 * kMs;
    PourSettings st = toy_settings();
    st.onset_tilt_rate_radps = 0.0;
    st.stop_lead_s = 0.2;
    st.reversal_decel_radps2 = decel;
    BaselineParams p;  // the regulator tilts on at its minimum speed up to the stop
    auto c = make_controller("regulator", p);
    EXPECT_TRUE(c.has_value());
    auto t = std::make_unique<PourTask>(toy_spec(80.0), std::move(*c), st, now);
    double w = -1.0;
    double last_rate = 0.0, last_q = 0.0;
    now = run(rig, *t, now, [&] {
      if (t->phase() == PourPhase::kTiltBack && w < 0.0) {
        w = rig.poured_g;
        outflow = last_q;  // what the last pour step saw
        rate = last_rate;
        return true;
      }
      last_rate = t->tilt_rate();
      last_q = t->outflow_gps();
      return !t->active();
    });
    return w;
  };
  double q0 = 0.0, r0 = 0.0, q1 = 0.0, r1 = 0.0;
  const double w0 = stop_weight(0.0, q0, r0);
  const double w1 = stop_weight(0.5, q1, r1);
  ASSERT_GT(w0, 0.0);
  ASSERT_GT(w1, 0.0);
  ASSERT_GT(r1, 0.05);  // still tilting forward at the stop
  EXPECT_LT(w1, w0 - 1.0);
  EXPECT_NEAR(w1 + q1 * (0.2 + r1 / 0.5), 75.0, 3.0);
}

TEST(PourTask, OutflowIsTheSlopeOfTheHeldMassDuringThePour) {
  ToyRig rig;
  std::int64_t now = 1000 * kMs;
  auto t = make_task(80.0, now);
  EXPECT_EQ(t->outflow_gps(), 0.0);
  now = run(rig, *t, now, [&] { return t->phase() == PourPhase::kPour; });
  // Hold the tilt fixed and feed a known outflow of 30 g/s at 100 Hz.
  double held = 300.0;
  for (int i = 0; i < 40; ++i) {
    now += 10 * kMs;
    ArmSnapshot s = rig.snapshot(now);
    s.held_mass_g = held;
    held -= 0.3;
    t->on_state(s);
  }
  EXPECT_NEAR(t->outflow_gps(), 30.0, 1e-6);
}

TEST(PourSettingsFile, ReadsThePourYamlAndNamesBadFields) {
  auto s = load_pour_settings(SAI_CONFIG_DIR "/host/pour.yaml");
  ASSERT_TRUE(s.has_value()) << s.error().message;
  EXPECT_GT(s->pour_height_m, 0.0);
  EXPECT_GE(s->stop_lead_s, 0.0);
  const auto dir = std::filesystem::temp_directory_path() / "sai_pour_settings_test";
  std::filesystem::create_directories(dir);
  const auto f = dir / "pour.yaml";
  EXPECT_TRUE(s->lip_over_receiver);
  for (const char* bad : {"stop_lead_s: -1\n", "pour_height_m: .nan\n", "flow_window_s: 9\n",
                          "lip_over_receiver: sometimes\n"}) {
    {
      std::ofstream o(f);
      o << bad;
    }
    auto r = load_pour_settings(f);
    ASSERT_FALSE(r.has_value()) << bad;
    const std::string key = std::string(bad).substr(0, std::string(bad).find(':'));
    EXPECT_NE(r.error().message.find(key), std::string::npos) << r.error().message;
  }
  std::filesystem::remove_all(dir);
}

// ---- PourService: validation ----

class PourServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    ASSERT_TRUE(m.has_value()) << m.error().message;
    model_ = std::make_unique<robot::RobotModel>(*m);
    PourServiceOptions o;
    o.config_dir = SAI_CONFIG_DIR;
    svc_ = std::make_unique<PourService>(*model_, o);
  }
  void feed(std::int64_t now, v1::SafetyState st = v1::SAFETY_ENABLED, bool estop = false) {
    v1::RobotState rs;
    auto* a = rs.add_arms();
    a->set_arm(model_->arms[0].name);
    a->set_state(st);
    a->set_estop_latched(estop);
    a->set_ft_valid(true);
    a->set_held_mass_g(370.0);
    a->mutable_ee_pose()->mutable_orientation()->set_w(1.0);
    svc_->on_state(rs, now);
  }
  v1::PourRequest req(const std::string& liquid, double target, const std::string& ctl = "pd") {
    v1::PourRequest r;
    r.set_liquid(liquid);
    r.set_target_g(target);
    r.set_controller(ctl);
    return r;
  }
  std::unique_ptr<robot::RobotModel> model_;
  std::unique_ptr<PourService> svc_;
};

TEST_F(PourServiceTest, BadRequestsGetTheirErrorCodes) {
  const std::int64_t now = 1000 * kMs;
  // No state from sai-rt yet.
  auto r = svc_->on_request(req("water", 80), now);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code(), v1::Error::RT_UNAVAILABLE);
  feed(now);
  struct Case {
    v1::PourRequest r;
    v1::Error::Code code;
  } cases[] = {{req("water", std::nan("")), v1::Error::NOT_FINITE},
               {req("water", 0.0), v1::Error::OUT_OF_RANGE},
               {req("water", 5000.0), v1::Error::OUT_OF_RANGE},
               {req("lava", 80.0), v1::Error::UNKNOWN_NAME},
               {req("../robots/jaco2", 80.0), v1::Error::UNKNOWN_NAME},
               {req("water", 80.0, "magic"), v1::Error::UNKNOWN_NAME}};
  for (const auto& c : cases) {
    auto e = svc_->on_request(c.r, now);
    ASSERT_FALSE(e.has_value()) << c.r.ShortDebugString();
    EXPECT_EQ(e.error().code(), c.code) << e.error().message();
  }
  auto pol = req("water", 80.0, "pd");
  pol.set_policy("x.policy");
  auto e = svc_->on_request(pol, now);
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code(), v1::Error::OUT_OF_RANGE);
  auto missing = req("water", 80.0, "policy");
  missing.set_policy("/nonexistent/pournet.policy");
  e = svc_->on_request(missing, now);
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code(), v1::Error::UNKNOWN_NAME);
  EXPECT_NE(e.error().message().find("/nonexistent/pournet.policy"), std::string::npos)
      << e.error().message();
  auto arm = req("water", 80.0);
  arm.set_arm("left");
  e = svc_->on_request(arm, now);
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code(), v1::Error::UNKNOWN_ARM);
  // An e-stopped arm is refused; a ready one accepted once, then BUSY.
  feed(now, v1::SAFETY_HOLD, true);
  e = svc_->on_request(req("water", 80.0), now);
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code(), v1::Error::RT_UNAVAILABLE);
  feed(now);
  auto ok = svc_->on_request(req("honey", 100.0, "policy"), now);
  ASSERT_TRUE(ok.has_value()) << ok.error().message();
  EXPECT_TRUE(svc_->active());
  e = svc_->on_request(req("water", 80.0), now);
  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code(), v1::Error::BUSY);
  // PourStatus telemetry: the policy's id, the phase.
  std::vector<v1::Frame> to_rt, tel;
  svc_->tick(now + kMs, to_rt, tel);
  ASSERT_FALSE(tel.empty());
  EXPECT_EQ(tel.back().pour_status().controller(), "policy");
  EXPECT_NE(tel.back().pour_status().policy_id().find("pournet.policy@"), std::string::npos);
  EXPECT_EQ(tel.back().pour_status().phase(), "approach");
  EXPECT_TRUE(tel.back().pour_status().active());
  // Cancel: Ok; a cancel without a pour afterwards is an Error.
  EXPECT_TRUE(svc_->on_cancel(v1::PourCancel{}, now).has_value());
}

}  // namespace
