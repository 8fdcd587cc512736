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
