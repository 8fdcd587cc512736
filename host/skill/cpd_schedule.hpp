// CPD's coarse-to-fine schedule (internal to cpd.cpp; rigid and affine, CpdOptions::
// coarse_levels): while sigma is wide the EM iterations run on every 2^l-th target and source
// point (l = coarse_levels..1, coarsest first), where an iteration costs 1/4^l of a full one.
//
// Promises:
//  * Level l is used only while sigma^2 > (coarse_switch 2^l h)^2 (h: the larger of the two sets'
//    mean nearest-neighbour spacing) and both subsampled sets keep >= 32 points. For an evenly
//    sampled curve 2^l h is the subsample's own spacing, and a Gaussian of that width smooths the
//    subsample into the same density as the full set (docs/studies/cpd.md); irregular clouds,
//    whose subsamples have a smaller spacing than 2^l h, leave the coarse levels earlier.
//  * A coarse level is also left once its objective's relative change is below
//    max(tolerance, kCoarseTolerance): it only provides a starting point. The stopping rule of
//    the registration is tested on the full level only (the last one).
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace sai::host::skill {

class CoarseToFine {
 public:
  static constexpr double kCoarseTolerance = 1e-4;
  static constexpr long kCoarseMinPoints = 32;

  // coarse_levels 0: the full level only. The inputs must outlive the schedule.
  CoarseToFine(const Eigen::MatrixXd& x, const Eigen::MatrixXd& y, int coarse_levels,
               double coarse_switch, double sigma2);

  bool coarse() const { return current_ + 1 < levels_.size(); }
  bool has_coarse_levels() const { return levels_.size() > 1; }
  const Eigen::MatrixXd& x() const { return x_of(current_); }
  const Eigen::MatrixXd& y() const { return y_of(current_); }
  // The next finer level's source (only while coarse()).
  const Eigen::MatrixXd& next_y() const { return y_of(current_ + 1); }
  // Leave this coarse level once sigma^2 is below this.
  double refine_sigma2() const { return levels_[current_].refine_sigma2; }
  // The stopping tolerance on this level.
  double tolerance(double full_tolerance) const;
  void refine() { ++current_; }

 private:
  struct Level {
    Eigen::MatrixXd x, y;  // empty for the full level (factor 1): the inputs
    double refine_sigma2 = 0.0;
    int factor = 1;
  };
  const Eigen::MatrixXd& x_of(std::size_t i) const {
    return levels_[i].factor == 1 ? full_x_ : levels_[i].x;
  }
  const Eigen::MatrixXd& y_of(std::size_t i) const {
    return levels_[i].factor == 1 ? full_y_ : levels_[i].y;
  }

  const Eigen::MatrixXd& full_x_;
  const Eigen::MatrixXd& full_y_;
  std::vector<Level> levels_;
  std::size_t current_ = 0;
};

// Mean nearest-neighbour distance within p (a sweep along the first axis: O(n log n) for curves).
double mean_spacing(const Eigen::MatrixXd& p);

}  // namespace sai::host::skill
