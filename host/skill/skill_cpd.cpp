#include "host/skill/skill_cpd.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Geometry>

namespace sai::host::skill {

void DistanceResampler::push(const Eigen::VectorXd& p, std::vector<Eigen::VectorXd>& out) {
  if (!has_last_) {
    last_ = p;
    has_last_ = true;
    out.push_back(p);
    return;
  }
  double dist = (p - last_).norm();
  while (dist >= step_ && step_ > 0.0) {
    last_ = last_ + (step_ / dist) * (p - last_);
    out.push_back(last_);
    dist = (p - last_).norm();
  }
}

Trajectory to_trajectory(const std::vector<Eigen::VectorXd>& points, int dim) {
  Trajectory t(static_cast<int>(points.size()), dim);
  for (size_t i = 0; i < points.size(); ++i) t.row(static_cast<int>(i)) = points[i].transpose();
  return t;
}

Trajectory resample_from(const Eigen::VectorXd& start, const Trajectory& path, double step,
                         bool include_end) {
  DistanceResampler rs(step);
  std::vector<Eigen::VectorXd> out;
  rs.start_at(start);
  out.push_back(start);
  for (int i = 0; i < path.rows(); ++i) rs.push(path.row(i).transpose(), out);
  if (include_end && path.rows() > 0) {
    const Eigen::VectorXd end = path.row(path.rows() - 1).transpose();
    if ((end - out.back()).norm() > 1e-9) out.push_back(end);
  }
  return to_trajectory(out, static_cast<int>(start.size()));
}

Trajectory resample_by_distance(const Trajectory& path, double step, bool include_end) {
  if (path.rows() == 0) return path;
  return resample_from(path.row(0).transpose(), path.bottomRows(path.rows() - 1), step,
                       include_end);
}

double distance_to_polyline(const Eigen::VectorXd& p, const Trajectory& poly) {
  if (poly.rows() == 0) return std::numeric_limits<double>::infinity();
  double best = (poly.row(0).transpose() - p).norm();
  for (int i = 0; i + 1 < poly.rows(); ++i) {
    const Eigen::VectorXd a = poly.row(i).transpose();
    const Eigen::VectorXd ab = poly.row(i + 1).transpose() - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + t * ab - p).norm());
  }
  return best;
}

namespace {

double mean_distance(const Trajectory& points, const Trajectory& poly) {
  double s = 0.0;
  for (int i = 0; i < points.rows(); ++i)
    s += distance_to_polyline(points.row(i).transpose(), poly);
  return s / std::max<Eigen::Index>(points.rows(), 1);
}

// ICP refinement of a similarity: every operator point is matched to its closest point of the
// whole registered dense skill up to `max_index` (not just the prefix CPD used, so the prefix's
// loose end does not bias the scale), then Umeyama's closed form. Keeps the CPD result if the
// refinement does not lower the error.
void refine_similarity(const Trajectory& h, const Trajectory& skill, int max_index,
                       RigidCpdResult& r) {
  const int d = static_cast<int>(h.cols());
  const int n = static_cast<int>(h.rows());
  max_index = std::clamp(max_index, 1, static_cast<int>(skill.rows()) - 1);
  const Trajectory candidates = skill.topRows(max_index + 1);
  RigidCpdResult best = r;
  double best_e = mean_distance(h, r.apply(candidates));
  RigidCpdResult cur = r;
  for (int it = 0; it < 8; ++it) {
    const Trajectory t = cur.apply(candidates);
    Eigen::MatrixXd src(d, n), dst(d, n);
    for (int i = 0; i < n; ++i) {
      int j = 0;
      (t.rowwise() - h.row(i)).rowwise().squaredNorm().minCoeff(&j);
      src.col(i) = candidates.row(j).transpose();
      dst.col(i) = h.row(i).transpose();
    }
    const Eigen::MatrixXd tf = Eigen::umeyama(src, dst, true);
    if (!tf.allFinite()) break;
    const Eigen::MatrixXd lin = tf.topLeftCorner(d, d);
    const double scale = std::pow(std::abs(lin.determinant()), 1.0 / d);
    if (!(scale > 1e-6)) break;
    cur.scale = scale;
    cur.rotation = lin / scale;
    cur.translation = tf.topRightCorner(d, 1);
    const double e = mean_distance(h, cur.apply(candidates));
    if (e < best_e - 1e-12) {
      best_e = e;
      best = cur;
    } else {
      break;
    }
  }
  best.transformed = best.apply(skill);
  r = best;
}

}  // namespace

Trajectory SkillRegistration::apply(const Trajectory& points) const {
  Trajectory r = rigid.apply(points);
  if (non_rigid) r = nonrigid.apply(r);
  return r;
}

Result<SkillRegistration> register_skill(const Trajectory& h, const Trajectory& skill,
                                         double progress, const SkillCpdParams& p,
                                         const Trajectory* timed) {
  const int d = static_cast<int>(h.cols());
  if (h.rows() < 2 || skill.rows() < 2 || skill.cols() != d) {
    return make_error(ErrorCode::kInvalidArgument,
                      "Skill-CPD: need at least 2 operator points and 2 skill points of the same "
                      "dimension (operator " +
                          std::to_string(h.rows()) + ", skill " + std::to_string(skill.rows()) +
                          "); hold instead");
  }
  if (!h.allFinite() || !skill.allFinite()) {
    return make_error(ErrorCode::kInvalidArgument, "Skill-CPD: non-finite trajectory points");
  }
  if (!(p.resample_step > 0.0) || p.window < 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "Skill-CPD: resample_step must be > 0 and window >= 0");
  }
  progress = std::clamp(progress, 0.0, 1.0);
  // Skill resampled at Delta_d, and the dense index of every resampled point.
  std::vector<Eigen::VectorXd> a_pts;
  std::vector<int> a_dense;  // dense index at which each resampled point was emitted
  {
    DistanceResampler rs(p.resample_step);
    for (int i = 0; i < skill.rows(); ++i) {
      const size_t before = a_pts.size();
      rs.push(skill.row(i).transpose(), a_pts);
      for (size_t j = before; j < a_pts.size(); ++j) a_dense.push_back(i);
    }
  }
  const Trajectory a = to_trajectory(a_pts, d);
  const int m = static_cast<int>(a.rows());
  if (m < 2) {
    return make_error(ErrorCode::kInvalidArgument,
                      "Skill-CPD: the skill reproduction is shorter than one resample step; hold");
  }
  // The prefix to register: first from the HSMM progress, then (scale and prefix length are
  // coupled) from the operator's path length divided by the recovered scale, until it settles.
  int split = std::clamp(static_cast<int>(std::lround(progress * (m - 1))), 1, m - 1);
  Result<RigidCpdResult> rigid;
  for (int pass = 0; pass < 4; ++pass) {
    rigid = cpd_rigid(h, a.topRows(split + 1), p.rigid_cpd);
    if (!rigid) return std::unexpected(rigid.error());
    const double s = rigid->scale > 1e-6 ? rigid->scale : 1.0;
    const int next = std::clamp(static_cast<int>(std::lround((h.rows() - 1) / s)), 1, m - 1);
    if (next == split) break;
    split = next;
  }
  int dense_split = a_dense[split];
  const double dense_per_step = static_cast<double>(skill.rows()) / std::max(m, 1);
  const int half = static_cast<int>(std::ceil(p.window * dense_per_step));
  refine_similarity(h, skill, dense_split + half, *rigid);
  // The time-aligned similarity (see the header): the similarity candidate when it fits the path
  // better than the CPD one, and the registration when it fits the timed samples (on_skill).
  std::optional<RigidCpdResult> aligned;
  double timed_residual = std::numeric_limits<double>::infinity();
  if (timed != nullptr && timed->rows() >= 3 && timed->rows() <= skill.rows() &&
      timed->cols() == d && timed->allFinite()) {
    const int n = static_cast<int>(timed->rows());
    const Eigen::MatrixXd tf =
        Eigen::umeyama(skill.topRows(n).transpose(), timed->transpose(), true);
    const Eigen::MatrixXd lin = tf.topLeftCorner(d, d);
    const double scale = std::pow(std::abs(lin.determinant()), 1.0 / d);
    if (tf.allFinite() && scale > 1e-6) {
      aligned = *rigid;
      aligned->scale = scale;
      aligned->rotation = lin / scale;
      aligned->translation = tf.topRightCorner(d, 1);
      aligned->transformed = aligned->apply(skill);
      timed_residual = (aligned->transformed.topRows(n) - *timed).rowwise().norm().mean();
    }
  }
  const bool on_skill = aligned && timed_residual <= p.on_skill_error;
  {
    // Model selection: the untransformed skill unless the similarity explains the operator's path
    // better by more than P_rigid_error (a short, nearly straight prefix constrains rotation and
    // scale poorly, and a wrong similarity is amplified along the rest of the skill).
    const Trajectory cand =
        skill.topRows(std::clamp(dense_split + half, 1, static_cast<int>(skill.rows()) - 1) + 1);
    const int dd = static_cast<int>(h.cols());
    const double e_id = mean_distance(h, cand);
    // Translation only: start points aligned, then ICP on the translation.
    Eigen::VectorXd shift = (h.row(0) - skill.row(0)).transpose();
    for (int it = 0; it < 8; ++it) {
      const Trajectory t = cand.rowwise() + shift.transpose();
      Eigen::VectorXd acc = Eigen::VectorXd::Zero(dd);
      for (int i = 0; i < h.rows(); ++i) {
        int j = 0;
        (t.rowwise() - h.row(i)).rowwise().squaredNorm().minCoeff(&j);
        acc += (h.row(i) - t.row(j)).transpose();
      }
      shift += acc / static_cast<double>(h.rows());
    }
    const double e_tr = mean_distance(h, cand.rowwise() + shift.transpose());
    const double e_aligned =
        aligned ? mean_distance(h, aligned->apply(cand)) : std::numeric_limits<double>::infinity();
    if (e_aligned < mean_distance(h, rigid->apply(cand))) *rigid = *aligned;
    const double e_sim = mean_distance(h, rigid->apply(cand));
    const double penalty = p.rigid_error;
    int choice = 2;  // similarity
    if (e_tr <= e_sim + penalty) choice = 1;
    if (e_id <= std::min(e_tr, e_sim) + penalty) choice = 0;
    // The operator draws the transformed skill itself, at its pace: the time-aligned similarity
    // is exact, and the simpler candidates (or a CPD similarity that fits the Delta_d chords a
    // hair better) only approximate it.
    if (on_skill) {
      *rigid = *aligned;
      choice = 2;
    }
    if (choice < 2) {
      rigid->rotation = Eigen::MatrixXd::Identity(dd, dd);
      rigid->scale = 1.0;
      rigid->translation = choice == 1 ? shift : Eigen::VectorXd::Zero(dd);
      rigid->transformed = rigid->apply(skill);
    }
  }
  {
    const double s = rigid->scale > 1e-6 ? rigid->scale : 1.0;
    split = std::clamp(static_cast<int>(std::lround((h.rows() - 1) / s)), 1, m - 1);
    dense_split = a_dense[split];
  }
  const Trajectory prefix = a.topRows(split + 1);
  SkillRegistration out;
  out.rigid = *rigid;
  Trajectory registered = rigid->apply(skill);
  Trajectory reg_prefix =
      registered.topRows(std::clamp(dense_split + 1, 2, static_cast<int>(skill.rows())));
  out.rigid_error = mean_distance(h, reg_prefix);
  out.error = out.rigid_error;
  out.on_skill = on_skill;
  out.timed_residual = timed_residual;
  if (out.rigid_error > p.rigid_error && !on_skill) {
    const Trajectory src = rigid->apply(prefix);
    auto nr = cpd_nonrigid(h, src, p.nonrigid_cpd);
    if (nr) {
      const Trajectory candidate = nr->apply(registered);
      reg_prefix = candidate.topRows(reg_prefix.rows());
      const double e = mean_distance(h, reg_prefix);
      if (e < out.rigid_error && candidate.allFinite()) {
        registered = candidate;
        out.nonrigid = *nr;
        out.error = e;
        out.non_rigid = true;
      }
    }
  }
  // Closest step (eq. 5.9) in a +-w window (in Delta_d steps) around the estimated index.
  const Eigen::VectorXd robot = h.row(h.rows() - 1).transpose();
  const int lo = std::max(0, dense_split - half);
  const int hi = std::min(static_cast<int>(skill.rows()) - 1, dense_split + half);
  int best = lo;
  double best_d = std::numeric_limits<double>::infinity();
  for (int i = lo; i <= hi; ++i) {
    const double dist = (registered.row(i).transpose() - robot).norm();
    if (dist < best_d) {
      best_d = dist;
      best = i;
    }
  }
  if (on_skill && (timed->bottomRows(1).transpose() - robot).norm() < p.resample_step) {
    // The robot is at the operator's last Delta_d point, so the skill continues from the
    // operator's last sample: a closest step would be ambiguous where the skill passes the same
    // place twice (a stroke drawn back over itself).
    best = static_cast<int>(timed->rows()) - 1;
  }
  out.closest_dense_index = best;
  const Trajectory rest = registered.bottomRows(registered.rows() - best);
  Trajectory refined = resample_from(robot, rest, p.resample_step, true);
  out.refined = refined.bottomRows(std::max<Eigen::Index>(refined.rows() - 1, 1));
  if (!out.refined.allFinite()) {
    return make_error(ErrorCode::kInternal, "Skill-CPD: the refined trajectory is not finite");
  }
  return out;
}

}  // namespace sai::host::skill
