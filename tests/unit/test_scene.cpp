// Scene files (docs/scenes.md): the shipped scenes load; bad files give errors naming the file and
// the field (unknown shape, NaN pose, negative radius, missing goals).
#include <fstream>

#include <gtest/gtest.h>

#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/nmpc/scene.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {
namespace {

std::filesystem::path write(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("sai_scene_" + name + ".yaml");
  std::ofstream(p) << text;
  return p;
}

robot::RobotModel jaco() {
  auto m = robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
  EXPECT_TRUE(m.has_value());
  return *m;
}

TEST(Scene, ShippedScenesLoad) {
  for (const char* s : {"jogging", "far-goals", "static-obstacle", "dynamic-obstacle", "movo-dual",
                        "panda-limits"}) {
    const std::filesystem::path f = std::string(SAI_CONFIG_DIR "/scenes/") + s + ".yaml";
    auto rp = peek_scene_robot(f);
    ASSERT_TRUE(rp.has_value()) << rp.error().message;
    ASSERT_TRUE(rp->has_value()) << s;
    auto robot = robot::load_robot(**rp);
    ASSERT_TRUE(robot.has_value()) << robot.error().message;
    auto scene = load_scene(f, *robot);
    ASSERT_TRUE(scene.has_value()) << scene.error().message;
    EXPECT_FALSE(scene->goals.empty()) << s;
    auto p = NmpcPlanner::params_for(*robot, &f);
    ASSERT_TRUE(p.has_value()) << p.error().message;
  }
}

void expect_error(const std::string& name, const std::string& text, const std::string& field) {
  const auto f = write(name, text);
  auto robot = jaco();
  auto s = load_scene(f, robot);
  ASSERT_FALSE(s.has_value()) << name;
  EXPECT_NE(s.error().message.find(f.filename().string()), std::string::npos) << s.error().message;
  EXPECT_NE(s.error().message.find(field), std::string::npos) << s.error().message;
}

TEST(Scene, BadFilesNameFileAndField) {
  const std::string goals = "goals:\n  - {t: 0, offset: [0.1, 0, 0]}\n";
  expect_error("shape", "obstacles:\n  - {shape: torus, xyz: [0, 0, 1], radius: 0.1}\n" + goals,
               "obstacles[0].shape");
  expect_error("nan", "obstacles:\n  - {shape: sphere, xyz: [0, .nan, 1], radius: 0.1}\n" + goals,
               "obstacles[0].xyz");
  expect_error("radius",
               "obstacles:\n  - {shape: sphere, xyz: [0, 0, 1], radius: 0.1}\n"
               "  - {shape: capsule, xyz: [0, 0, 1], radius: -0.1, length: 0.2}\n" +
                   goals,
               "obstacles[1].radius");
  expect_error("box", "obstacles:\n  - {shape: box, xyz: [0, 0, 1], size: [0.1, 0, 0.1]}\n" + goals,
               "obstacles[0].size");
  expect_error("nogoals", "duration_s: 3\n", "goals");
  expect_error("typo", "duraton_s: 3\n" + goals, "duraton_s");
  expect_error("nmpc", "nmpc: {ph: 0}\n" + goals, "nmpc.ph");
  expect_error("start", "start: [1, 2, 3]\n" + goals, "start");
}

TEST(Scene, MeshAndOctomapObstaclesLoad) {
  const auto f = write(
      "geom",
      "obstacles:\n"
      "  - {shape: mesh, xyz: [0.5, 0, 0.3], vertices: [[0,0,0],[0.1,0,0],[0,0.1,0],[0,0,0.1]],\n"
      "     triangles: [[0,1,2],[0,1,3],[0,2,3],[1,2,3]]}\n"
      "  - {shape: octomap, resolution: 0.05, points: [[0.6, 0.2, 0.2], [0.6, 0.25, 0.2]]}\n"
      "goals:\n  - {t: 0, offset: [0.1, 0, 0]}\n");
  auto robot = jaco();
  auto s = load_scene(f, robot);
  ASSERT_TRUE(s.has_value()) << s.error().message;
  EXPECT_EQ(s->geometry.size(), 2u);
  EXPECT_EQ(s->obstacles.count, 0);
  // The monitor measures against both.
  ClearanceMonitor mon(robot);
  for (const auto& g : s->geometry) mon.add_geometry(g);
  std::vector<hal::JointArray> q(1);
  for (std::size_t j = 0; j < 7; ++j) q[0][j] = robot.arms[0].home[j];
  const double d = mon.min_distance(q, s->obstacles, 0.0);
  EXPECT_TRUE(std::isfinite(d));
  EXPECT_LT(d, 1.0);
}

}  // namespace
}  // namespace sai::rt::nmpc

namespace sai::rt::nmpc {
namespace {

// The MotionBenchMaker-like scenes (config/scenes/mbm, issue 20 §4): every one loads, with its
// pre-grasp goal 0.1 m back from the grasp along the tool z and the target as allowed contact.
TEST(Scene, MbmScenesLoad) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(SAI_CONFIG_DIR "/scenes/mbm")) {
    if (e.path().extension() != ".yaml") continue;
    auto rp = peek_scene_robot(e.path());
    ASSERT_TRUE(rp.has_value() && rp->has_value()) << e.path();
    auto robot = robot::load_robot(**rp);
    ASSERT_TRUE(robot.has_value()) << robot.error().message;
    auto scene = load_scene(e.path(), *robot);
    ASSERT_TRUE(scene.has_value()) << scene.error().message;
    ASSERT_EQ(scene->goals.size(), 1u) << e.path();
    EXPECT_EQ(scene->goals[0].pose.allowed_contacts_count, 1) << e.path();
    EXPECT_GT(scene->obstacles.count, 1) << e.path();
    ++n;
  }
  EXPECT_EQ(n, 21) << "7 families x 3 instances";
}

// Goal keys q (joint configuration), approach (pre-grasp) and allowed_contacts, and their errors.
TEST(Scene, GoalByJointsApproachAndContacts) {
  auto robot = robot::load_robot(SAI_CONFIG_DIR "/robots/panda.yaml");
  ASSERT_TRUE(robot.has_value()) << robot.error().message;
  const auto& arm = robot->arms[0];
  const std::string head =
      "name: t\nduration_s: 1\nobstacles:\n  - {id: 4, shape: sphere, xyz: [0.5, 0.5, 0.5], "
      "radius: 0.05}\ngoals:\n";
  auto ok = load_scene(write("q", head + "  - {q: [0, -0.5, 0, -2.2, 0, 1.7, 0.8], approach: 0.1, "
                                         "allowed_contacts: [4]}\n"),
                       *robot);
  ASSERT_TRUE(ok.has_value()) << ok.error().message;
  kinematics::ChainState fk;
  arm.chain.forward(std::vector<double>{0, -0.5, 0, -2.2, 0, 1.7, 0.8}, fk);
  const Eigen::Vector3d expect = fk.ee.translation() - 0.1 * fk.ee.linear().col(2);
  const auto& g = ok->goals[0].pose;
  EXPECT_NEAR((Eigen::Vector3d(g.position[0], g.position[1], g.position[2]) - expect).norm(), 0.0,
              1e-12);
  EXPECT_EQ(g.allowed_contacts_count, 1);
  EXPECT_EQ(g.allowed_contacts[0], 4u);
  const std::pair<const char*, const char*> bad[] = {
      {"  - {q: [0, 0, 0]}\n", "expected 7"},
      {"  - {q: [0, 0, 0, 0, 0, 0, 0]}\n", "outside its limits"},
      {"  - {q: [0, -0.5, 0, -2.2, 0, 1.7, 0.8], xyz: [0, 0, 0]}\n", "not both"},
      {"  - {offset: [0, 0, 0], approach: 0.7}\n", "approach"},
      {"  - {offset: [0, 0, 0], allowed_contacts: [9]}\n", "unknown obstacle id 9"},
  };
  for (const auto& [text, what] : bad) {
    auto r = load_scene(write("bad_goal", head + text), *robot);
    ASSERT_FALSE(r.has_value()) << text;
    EXPECT_NE(r.error().message.find(what), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("sai_scene_bad_goal"), std::string::npos) << r.error().message;
  }
}

}  // namespace
}  // namespace sai::rt::nmpc
