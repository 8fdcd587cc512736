// Benchmark / test scenes (docs/scenes.md): robot, start configuration, obstacles with linear
// motion, extra geometry (triangle meshes, OctoMaps), a timed sequence of goal poses, run length,
// NMPC overrides (`nmpc:`, read by NmpcPlanner::params_for) and the paper's figures to print
// beside ours. Errors name the file and the field, e.g.
//   "config/scenes/x.yaml: obstacles[1].size: radius must be > 0, got -0.1".
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "rt/nmpc/collision_world.hpp"
#include "rt/nmpc/nmpc_params.hpp"
#include "rt/plan/targets.hpp"
#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::rt::nmpc {

struct SceneGoal {
  int arm = 0;
  double t = 0.0;  // s after the start when the goal is issued
  GoalPose pose{};
};

struct Scene {
  std::string name;
  std::filesystem::path source;
  std::string task;                            // "i", "ii", "iii", ... (free text)
  std::optional<std::filesystem::path> robot;  // resolved against the scene's folder
  std::vector<std::vector<double>> start;      // per arm; empty: the arm's home
  ObstacleSet obstacles{};                     // poses at t = 0 (stamp 0 = scene start)
  std::vector<StaticGeometry> geometry;        // meshes, OctoMaps (static)
  std::vector<SceneGoal> goals;                // sorted by t
  double duration_s = 10.0;
  double planner_rate_hz = 100.0;
  double pos_tol = 0.01;                // m, success: final position error below this
  double ori_tol = 0.05;                // |Delta p| (eq. 4.46) below this
  bool orientation = true;              // false: only the position counts (Table 4.5 baselines)
  std::map<std::string, double> paper;  // figures from Tables 4.3-4.5 (printed beside ours)
};

// `robot` is needed to resolve relative goals (offset from the start end-effector pose) and arm
// names; load the robot first (Scene::robot names a default, see peek_scene_robot).
Result<Scene> load_scene(const std::filesystem::path& file, const robot::RobotModel& robot);
// The scene's `robot:` field resolved against its folder, if present.
Result<std::optional<std::filesystem::path>> peek_scene_robot(const std::filesystem::path& file);

}  // namespace sai::rt::nmpc
