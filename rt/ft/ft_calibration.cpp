#include "rt/ft/ft_calibration.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <Eigen/Dense>

#include "shared/config/yaml_util.hpp"
#include "shared/io/atomic_file.hpp"
#include "shared/math/quaternion.hpp"

namespace sai::rt {

Result<FtCalibration> calibrate_ft(std::span<const FtPoseSample> samples,
                                   const Eigen::Vector3d& gravity_world) {
  const auto n = static_cast<Eigen::Index>(samples.size());
  if (n < 3) {
    return make_error(ErrorCode::kInvalidArgument,
                      "F/T calibration needs at least 3 static poses, got " + std::to_string(n) +
                          "; use 12 or more with the wrist in different orientations");
  }
  Eigen::MatrixXd af(3 * n, 4);
  Eigen::VectorXd bf(3 * n);
  Eigen::MatrixXd at(3 * n, 6);
  Eigen::VectorXd bt(3 * n);
  Eigen::MatrixXd gs(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto& s = samples[static_cast<std::size_t>(k)];
    if (!s.force.allFinite() || !s.torque.allFinite() || !s.r_world_sensor.allFinite()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "F/T calibration: pose " + std::to_string(k) + " has non-finite values");
    }
    const Eigen::Vector3d g = s.r_world_sensor.transpose() * gravity_world;
    gs.col(k) = g.normalized();
    af.block<3, 1>(3 * k, 0) = g;
    af.block<3, 3>(3 * k, 1).setIdentity();
    bf.segment<3>(3 * k) = s.force;
    at.block<3, 3>(3 * k, 0) = -math::skew(g);
    at.block<3, 3>(3 * k, 3).setIdentity();
    bt.segment<3>(3 * k) = s.torque;
  }
  // The gravity directions must span R^3, or bias and mass (and c) are not separable.
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(gs);
  const double spread = svd.singularValues()(2) / std::sqrt(static_cast<double>(n));
  if (spread < 0.1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "F/T calibration: the " + std::to_string(n) +
                          " poses' gravity directions are too similar (spread " +
                          std::to_string(spread) +
                          " < 0.1); tilt the wrist about at least two different axes");
  }
  const Eigen::VectorXd xf = af.colPivHouseholderQr().solve(bf);
  const Eigen::VectorXd xt = at.colPivHouseholderQr().solve(bt);
  FtCalibration cal;
  cal.gravity_world = gravity_world;
  cal.mass_kg = xf(0);
  cal.force_bias = xf.segment<3>(1);
  if (std::abs(cal.mass_kg) < 1e-6) {
    return make_error(ErrorCode::kInvalidArgument,
                      "F/T calibration: estimated payload mass is ~0 kg; the centre of mass "
                      "is undefined (is a payload mounted?)");
  }
  cal.com_m = xt.segment<3>(0) / cal.mass_kg;
  cal.torque_bias = xt.segment<3>(3);
  cal.force_rms = std::sqrt((af * xf - bf).squaredNorm() / static_cast<double>(3 * n));
  cal.torque_rms = std::sqrt((at * xt - bt).squaredNorm() / static_cast<double>(3 * n));
  cal.poses = static_cast<int>(n);
  return cal;
}

namespace {

void write_vec(std::ostream& os, const char* key, const Eigen::Vector3d& v) {
  os << key << ": [" << v.x() << ", " << v.y() << ", " << v.z() << "]\n";
}

}  // namespace

Result<void> save_ft_calibration(const FtCalibration& cal, const std::filesystem::path& file) {
  std::ostringstream os;
  os.precision(10);
  os << "# F/T calibration written by sai-rt --calibrate-ft (static least squares, " << cal.poses
     << " poses)\n";
  os << "mass_kg: " << cal.mass_kg << "\n";
  write_vec(os, "com_m", cal.com_m);
  write_vec(os, "force_bias", cal.force_bias);
  write_vec(os, "torque_bias", cal.torque_bias);
  write_vec(os, "gravity_world", cal.gravity_world);
  os << "force_rms: " << cal.force_rms << "\ntorque_rms: " << cal.torque_rms << "\n";
  os << "poses: " << cal.poses << "\n";
  auto w = io::write_file_atomic(file, os.str());
  if (!w) return make_error(w.error().code, "F/T calibration: " + w.error().message);
  return {};
}

Result<FtCalibration> load_ft_calibration(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  FtCalibration cal;
  auto mass_node = root->child("mass_kg");
  if (!mass_node) return std::unexpected(mass_node.error());
  auto mass = mass_node->as_double();
  if (!mass) return std::unexpected(mass.error());
  if (*mass <= 0.0) {
    return make_error(ErrorCode::kInvalidArgument,
                      file.string() + ": mass_kg: must be > 0, got " + std::to_string(*mass));
  }
  cal.mass_kg = *mass;
  for (auto [key, dst] : {std::pair{"com_m", &cal.com_m}, std::pair{"force_bias", &cal.force_bias},
                          std::pair{"torque_bias", &cal.torque_bias}}) {
    auto node = root->child(key);
    if (!node) return std::unexpected(node.error());
    auto v = node->as_vec3();
    if (!v) return std::unexpected(v.error());
    *dst = *v;
  }
  if (root->has("gravity_world")) {
    auto node = root->child("gravity_world");
    if (!node) return std::unexpected(node.error());
    auto g = node->as_vec3();
    if (!g) return std::unexpected(g.error());
    cal.gravity_world = *g;
  }
  auto poses = root->get_int("poses", 0);
  if (!poses) return std::unexpected(poses.error());
  cal.poses = *poses;
  return cal;
}

}  // namespace sai::rt
