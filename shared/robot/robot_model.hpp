// Robot models loaded from config/robots/*.yaml: one or more arms (kinematic chain, joint
// limits, collision capsules, home configuration), static collision boxes (e.g. the Movo
// torso) and the sai-rt servo parameters. See docs/robots.md for the file format.
// Loading errors name the file and the field path (e.g. "arms[0].joints[3].d").
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "shared/error.hpp"
#include "shared/kinematics/chain.hpp"

namespace sai::robot {

struct JointLimits {
  bool continuous = false;  // true: no position limits (Jaco2)
  double pos_min = -1e9;    // rad or m
  double pos_max = 1e9;
  double vel_max = 1.0;      // rad/s, > 0
  double acc_max = 10.0;     // rad/s^2, > 0
  double jerk_max = 1000.0;  // rad/s^3, > 0
  double effort_max = 0.0;   // Nm or N, >= 0; 0 = not specified (only written to URDF)
};

// Which collision model a capsule belongs to (`model:` in the YAML): both (default), only the
// capsule model (a coarse bound the sphere model replaces, e.g. Panda's wrist + hand capsule), or
// only the fine geometry the sphere set is generated from (written to the URDF).
enum class CapsuleUse { kBoth, kCapsulesOnly, kSpheresOnly };

// Capsule (segment p0-p1 swept by a sphere of `radius`) rigidly attached to `link`
// (0..dof, frames as in kinematics::ChainState::link); endpoints in that link's frame.
// A sphere is a capsule with p0 == p1.
struct Capsule {
  std::string name;
  int link = 0;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  double radius = 0.0;
  CapsuleUse use = CapsuleUse::kBoth;
};

// A box rigidly attached to `link` (hand and fingers, `hand:` in the YAML): pose of its centre
// in the link's frame, full edge lengths.
struct LinkBox {
  std::string name;
  int link = 0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
};

// One sphere of a per-link sphere set (the `spheres:` file, scripts/gen-spheres.py): centre in
// the frame of `link`; `source` names the URDF collision element it covers.
struct Sphere {
  std::string source;
  int link = 0;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

// `self_collision:` of an arm (issue 20 §3): its collision bodies must keep margin_m from one
// another, except bodies on the same or adjacent links (|link_a - link_b| <= 1) and the link
// pairs of `skip` (structurally touching, e.g. across a joint housing). Off without the section.
struct SelfCollision {
  bool enabled = false;
  double margin_m = 0.0;
  std::vector<std::pair<int, int>> skip;  // link pairs, first < second

  // Whether bodies on links a and b are checked against each other.
  bool checks(int link_a, int link_b) const;
};

// `collision_model:` of an arm. Capsules are the fast default.
enum class CollisionModel { kCapsules, kSpheres };
const char* to_string(CollisionModel m);

struct Box {
  std::string name;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // world frame, box centre
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          // full edge lengths, m
};

struct ArmModel {
  std::string name;
  kinematics::Chain chain;          // base() holds the arm's mount in the world frame
  std::vector<JointLimits> limits;  // size dof
  std::vector<Capsule> capsules;
  std::vector<double> home;  // size dof
  // URDF generated from the same parameters, if the YAML names one (relative to the YAML).
  std::optional<std::filesystem::path> urdf;
  CollisionModel collision_model = CollisionModel::kCapsules;
  std::vector<LinkBox> hand;    // hand and fingers (fine geometry, in the URDF)
  std::vector<Sphere> spheres;  // per-link sphere set (empty unless `spheres:` names a file)
  std::optional<std::filesystem::path> spheres_file;
  SelfCollision self_collision;

  // The collision bodies of the active model: the capsules (without the spheres-only ones) or
  // the sphere set as zero-length capsules.
  std::vector<Capsule> bodies() const;
  // Switches the model; an error (naming the YAML field) if `spheres` has no sphere set.
  Result<void> use_collision_model(CollisionModel m);
};

// sai-rt servo parameters (section `servo:`; all optional, defaults here).
struct ServoConfig {
  double rate_hz = 1000.0;
  double staleness_ms = 100.0;    // command older than this -> decelerate to zero (Hold)
  double stop_decel_scale = 1.0;  // fraction of acc_max used when stopping (0, 1]
  int flight_recorder_len = 2000;
  // F/T pipeline: Butterworth low-pass (paper: order 2, 1 Hz cut-off at 100 Hz).
  int ft_filter_order = 2;
  double ft_cutoff_hz = 1.0;
  double ft_sample_hz = 100.0;
  std::optional<std::filesystem::path> ft_calibration;  // YAML written by --calibrate-ft
};

// Wrist F/T sensor mount: the sensor frame is rigidly attached to `link` of arm `arm`.
struct FtSensorModel {
  int arm = 0;
  int link = 0;
  Eigen::Isometry3d pose_in_link = Eigen::Isometry3d::Identity();
};

// `workspace:` {min: [x, y, z], max: [x, y, z]} (m, world frame): the box that end-effector
// goals and teleop samples must lie in. sai-rt refuses a command outside it whatever sai-host
// let through (issue 13 §2, defence in depth) and will not serve a host without one.
struct WorkspaceBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d max = Eigen::Vector3d::Zero();
};

struct RobotModel {
  std::string name;
  std::filesystem::path source;  // the YAML file it came from
  std::vector<ArmModel> arms;
  std::vector<Box> static_boxes;
  ServoConfig servo;
  std::optional<FtSensorModel> ft_sensor;
  std::optional<WorkspaceBox> workspace;

  int total_dof() const;
  // Index of the arm with this name, or -1.
  int arm_index(const std::string& name) const;
};

Result<RobotModel> load_robot(const std::filesystem::path& yaml_file);
// `source` names the text in errors and is the base for relative paths (model:, urdf:, ...).
Result<RobotModel> load_robot_from_string(const std::string& yaml_text,
                                          const std::filesystem::path& source);

// URDF text of one arm, generated from the same parameters (Chain::to_urdf with the joint
// limits and the capsules as <collision> cylinder + end spheres). The arm's base transform is
// not included. config/robots/urdf/*.urdf are this text; tests/unit/test_robot_model.cpp checks
// they have not drifted (SAI_REGENERATE_URDF=1 rewrites them).
std::string urdf_text(const ArmModel& arm, const std::string& robot_name);
Result<void> write_urdf(const ArmModel& arm, const std::string& robot_name,
                        const std::filesystem::path& file);

}  // namespace sai::robot
