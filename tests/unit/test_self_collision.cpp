// Self-collision of one arm (issue 20 §3): the robot YAML's `self_collision:` (parsing and its
// errors), the shipped scenes' starts are clear, the horizon constraint's gradient against finite
// differences, and a goal that folds the Panda's elbow shut: without self-collision the planner
// drives the hand into the arm, with it the arm stops at the margin.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/nmpc/scene.hpp"
#include "rt/nmpc/self_collision.hpp"
#include "shared/robot/robot_model.hpp"
#include "tests/support/finite_difference.hpp"
#include "tests/support/nmpc_access.hpp"
#include "tests/support/robot_config.hpp"

namespace sai::rt::nmpc {
namespace {

namespace fs = std::filesystem;

// panda.yaml with its self_collision line replaced by `line` (empty: removed), written to a
// temporary folder (without the sphere set, which it names relative to itself).
Result<robot::RobotModel> panda_with(const std::string& line) {
  std::ifstream in(SAI_CONFIG_DIR "/robots/panda.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto pos = text.find("    self_collision:");
  EXPECT_NE(pos, std::string::npos);
  const auto end = text.find('\n', pos);
  text.replace(pos, end - pos, line);
  const auto sp = text.find("    spheres: panda-spheres.yaml\n");
  EXPECT_NE(sp, std::string::npos);
  text.erase(sp, std::string("    spheres: panda-spheres.yaml\n").size());
  const fs::path dir =
      fs::temp_directory_path() / ("sai_self_collision_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / "panda.yaml";
  std::ofstream(file) << text;
  auto m = robot::load_robot(file);
  fs::remove_all(dir);
  return m;
}

TEST(SelfCollision, ParsesMarginAndSkipAndRejectsBadEntriesNamingTheField) {
  auto ok = panda_with("    self_collision: {margin_m: 0.02, skip: [[3, 1], [5, 7]]}");
  ASSERT_TRUE(ok.has_value()) << ok.error().message;
  const auto& sc = ok->arms[0].self_collision;
  EXPECT_TRUE(sc.enabled);
  EXPECT_DOUBLE_EQ(sc.margin_m, 0.02);
  ASSERT_EQ(sc.skip.size(), 2u);
  EXPECT_EQ(sc.skip[0], (std::pair<int, int>{1, 3}));  // ordered
  EXPECT_FALSE(sc.checks(1, 3));
  EXPECT_FALSE(sc.checks(3, 1));
  EXPECT_FALSE(sc.checks(3, 4));  // adjacent
  EXPECT_FALSE(sc.checks(4, 4));  // same link
  EXPECT_TRUE(sc.checks(1, 7));
  auto off = panda_with("");
  ASSERT_TRUE(off.has_value()) << off.error().message;
  EXPECT_FALSE(off->arms[0].self_collision.enabled);
  EXPECT_FALSE(off->arms[0].self_collision.checks(1, 7));

  const std::pair<const char*, const char*> bad[] = {
      {"    self_collision: {margin_m: -0.01}", "margin_m"},
      {"    self_collision: {margin_m: .nan}", "margin_m"},
      {"    self_collision: {skip: []}", "margin_m"},
      {"    self_collision: {margin_m: 0.01, skip: [[1, 9]]}", "out of range"},
      {"    self_collision: {margin_m: 0.01, skip: [[2, 2]]}", "two different links"},
      {"    self_collision: {margin_m: 0.01, skip: [[1, 3], [3, 1]]}", "duplicate link pair"},
      {"    self_collision: {margin_m: 0.01, skip: [[1, 3, 4]]}", "link pair"},
      {"    self_collision: {margin_m: 0.01, skipp: []}", "skipp"},
  };
  for (const auto& [line, what] : bad) {
    auto r = panda_with(line);
    ASSERT_FALSE(r.has_value()) << line;
    EXPECT_NE(r.error().message.find(what), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("panda.yaml"), std::string::npos) << r.error().message;
  }
}

// Every shipped scene (config/scenes/*.yaml and the MBM scenes) starts clear of self-collision,
// in each collision model its robot has.
TEST(SelfCollision, ShippedSceneStartsAreNotInSelfCollision) {
  std::vector<fs::path> files;
  for (const auto* dir : {SAI_CONFIG_DIR "/scenes", SAI_CONFIG_DIR "/scenes/mbm"}) {
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.path().extension() == ".yaml") files.push_back(e.path());
    }
  }
  ASSERT_GE(files.size(), 6u + 21u);
  int checked = 0;
  for (const auto& f : files) {
    auto rp = peek_scene_robot(f);
    ASSERT_TRUE(rp.has_value()) << rp.error().message;
    ASSERT_TRUE(rp->has_value()) << f;
    auto robot = robot::load_robot(**rp);
    ASSERT_TRUE(robot.has_value()) << robot.error().message;
    auto scene = load_scene(f, *robot);
    ASSERT_TRUE(scene.has_value()) << scene.error().message;
    for (std::size_t a = 0; a < robot->arms.size(); ++a) {
      auto arm = robot->arms[a];
      ASSERT_TRUE(arm.self_collision.enabled) << f << " arm " << arm.name;
      std::vector<double> q = arm.home;
      if (a < scene->start.size() && !scene->start[a].empty()) q = scene->start[a];
      for (auto model : {robot::CollisionModel::kCapsules, robot::CollisionModel::kSpheres}) {
        if (model == robot::CollisionModel::kSpheres && arm.spheres.empty()) continue;
        ASSERT_TRUE(arm.use_collision_model(model).has_value());
        const auto bodies = make_capsules(arm);
        const auto pairs = make_self_pairs(arm, bodies);
        EXPECT_FALSE(pairs.empty()) << f;
        kinematics::ChainState fk;
        arm.chain.forward(q, fk);
        const double d = min_self_distance(fk, bodies, pairs, 1e9);
        EXPECT_GE(d, arm.self_collision.margin_m)
            << f << " arm " << arm.name
            << (model == robot::CollisionModel::kSpheres ? " spheres" : " capsules");
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 27);
}

// Panda at home with the elbow half shut (joint 4 at -2.8: upper arm / forearm 4.4 cm apart).
std::vector<double> folded_start(const robot::ArmModel& arm) {
  std::vector<double> q(arm.home.begin(), arm.home.end());
  q[3] = -2.8;
  return q;
}

// The self-collision constraints of the horizon against central differences.
TEST(SelfCollision, HorizonConstraintGradientMatchesFiniteDifferences) {
  auto model = test::config_robot("panda.yaml");
  const auto& arm = model.arms[0];
  NmpcParams p = *params_for(model);
  p.ph = 8;
  p.ch = 4;
  p.aggregation = Aggregation::kPair;
  NmpcPlanner planner(model, 0, p);
  NmpcPlannerTestAccess t(planner);
  std::vector<double> q0 = folded_start(arm);
  q0[3] = -2.9;  // 1.5 cm: inside the screen
  kinematics::ChainState fk;
  arm.chain.forward(q0, fk);
  GoalPose g;
  g.position = {0.1, 0.0, 0.2};
  g.orientation = {1, 0, 0, 0};
  const std::vector<double> v0(7, 0.0);
  t.prepare(q0, v0, g, ObstacleSet{}, 0);
  ASSERT_GT(planner.last_stats().self_constraints, 0);
  const int n = planner.variables();
  const int m = t.num_constraints();
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> dist(-0.05, 0.05);
  std::vector<double> x(static_cast<std::size_t>(n));
  for (auto& v : x) v = dist(rng);
  std::vector<double> gv(static_cast<std::size_t>(m));
  std::vector<double> gr(static_cast<std::size_t>(m * n));
  t.constraints(x.data(), gv.data(), gr.data());
  const int ng = planner.last_stats().collision_constraints;
  const auto values = [&](const std::vector<double>& v, std::vector<double>& out) {
    t.constraints(v.data(), out.data(), nullptr);
  };
  for (int i = 0; i < n; ++i) {
    const auto col = test::central_difference_column(values, x, static_cast<std::size_t>(i),
                                                     static_cast<std::size_t>(m));
    for (int c = 0; c < ng; ++c) {
      const double fd = col[static_cast<std::size_t>(c)];
      EXPECT_NEAR(gr[static_cast<std::size_t>(c * n + i)], fd, 1e-6 + 1e-4 * std::abs(fd))
          << "constraint " << c << " var " << i;
    }
  }
}

struct FoldRun {
  double min_self = 1e9;  // over the executed states
  double pos_end = 0.0;
  int failed_steps = 0;
};

// Closed kinematic loop at 100 Hz from the half-folded start towards a TCP goal that needs the
// elbow shut (joint 4 at -3.05: the hand then is 3.6 cm inside the upper arm).
FoldRun fold(const robot::RobotModel& model, const robot::ArmModel& measure) {
  const auto& arm = model.arms[0];
  auto p = params_for(model);
  EXPECT_TRUE(p.has_value());
  p->time_budget_ms = 0;
  NmpcPlanner planner(model, 0, *p);
  const auto bodies = make_capsules(measure);
  const auto pairs = make_self_pairs(measure, bodies);
  kinematics::ChainState fk;
  std::vector<double> qg = folded_start(arm);
  qg[3] = -3.05;
  arm.chain.forward(qg, fk);
  EXPECT_LT(min_self_distance(fk, bodies, pairs, 1e9), 0.0) << "the goal configuration folds";
  const Eigen::Vector3d goal = fk.ee.translation();
  const std::vector<double> qs = folded_start(arm);
  arm.chain.forward(qs, fk);
  const Eigen::Quaterniond r(fk.ee.linear());
  GoalPose g;
  g.position = {goal.x(), goal.y(), goal.z()};
  g.orientation = {r.w(), r.x(), r.y(), r.z()};
  hal::JointArray q{};
  for (std::size_t j = 0; j < 7; ++j) q[j] = qs[j];
  ServoSnapshot st;
  st.dof = 7;
  ObstacleSet none;
  FoldRun out;
  for (int s = 0; s < 400; ++s) {
    st.position = q;
    PlannerInput in;
    in.now_ns = s * 10'000'000LL;
    in.state = &st;
    in.goal = &g;
    in.obstacles = &none;
    Plan plan;
    if (planner.plan(in, plan) == PlanStatus::kFailed) {
      ++out.failed_steps;
      st.command.fill(0.0);
      continue;
    }
    for (std::size_t j = 0; j < 7; ++j) {
      q[j] += plan.velocity[0][j] * 0.01;
      st.command[j] = plan.velocity[0][j];
    }
    arm.chain.forward(std::span<const double>(q.data(), 7), fk);
    out.min_self = std::min(out.min_self, min_self_distance(fk, bodies, pairs, 1e9));
  }
  out.pos_end = (fk.ee.translation() - goal).norm();
  return out;
}

TEST(SelfCollision, GoalThatFoldsTheArmIsApproachedOnlyToTheMargin) {
  auto model = test::config_robot("panda.yaml");
  const robot::ArmModel measure = model.arms[0];  // self_collision as shipped
  auto off = model;
  off.arms[0].self_collision.enabled = false;
  const FoldRun without = fold(off, measure);
  const FoldRun with = fold(model, measure);
  std::cout << "[ self ] without self-collision: min self distance " << without.min_self << " m, "
            << without.pos_end << " m from the goal; with: " << with.min_self << " m, "
            << with.pos_end << " m, " << with.failed_steps << " failed steps\n";
  EXPECT_LT(without.min_self, 0.0) << "the test goal must drive the arm into itself";
  const double margin = measure.self_collision.margin_m;
  EXPECT_GE(with.min_self, margin - 1e-4);
  EXPECT_GT(with.pos_end, without.pos_end) << "it stops short of the goal instead";
}

}  // namespace
}  // namespace sai::rt::nmpc
