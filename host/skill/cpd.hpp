// Coherent Point Drift registration (Myronenko & Song 2010; dissertation §5.3.3, eq. 5.3-5.8).
// Design notes and the measurements behind the defaults: docs/studies/cpd.md.
//
// Promises:
//  * Registers the source Y (M x D, the GMM centroids) onto the target X (N x D), D = 2 or 3,
//    with a similarity (cpd_rigid: rotation, scale, translation), an affine map (cpd_affine) or a
//    non-rigid displacement field (cpd_nonrigid: Y + G W, Gaussian kernel width beta,
//    regularisation lambda). w in [0, 1) is the outlier weight. Each returns its own result type.
//  * The E-step is a Gauss transform (gauss_transform.hpp) streamed over the target points:
//    memory O(M + N), never an N x M matrix. `truncation` > 0 skips the terms below truncation / M
//    of their row's largest (each row's skipped mass <= truncation x its kept mass; 0 = the direct
//    transform, every term).
//  * The non-rigid M-step uses the kernel G (gauss_kernel.hpp) dense (Cholesky per iteration) or
//    as a Nystroem low-rank factor G ~ F F^T (`low_rank` landmarks, Woodbury identity); with
//    low_rank >= M both give the same result.
//  * Coarse-to-fine (rigid and affine; `coarse_levels`, cpd_schedule.hpp): while sigma is wide the
//    EM iterations run on every 2^l-th target and source point. The stopping rule is tested only
//    on the full sets, so the result is a fixed point of the full problem's EM; the result
//    (transformed, apply) is always for the full source, also when stopped on a coarse level.
//    Non-rigid always runs on the full sets.
//  * SQUAREM (rigid and affine on the full sets, `accelerate`, default off; cpd_squarem.hpp): an
//    extrapolated point is kept only if its objective does not exceed the last EM step's, and a
//    registration never ends on one (the rigid result is always an M-step's similarity).
//  * Stops on the relative change of the negative log-likelihood (`tolerance`), `max_iterations`,
//    or `time_budget_s` (0 = none); `stop` says which. `iterations` counts every E-step,
//    `coarse_iterations` those on subsampled sets.
//  * Errors (never NaN) for empty / mismatched / non-finite input or bad parameters, and for an
//    affine fit of a collinear / coplanar source.
//  * apply() evaluates the recovered transformation at any points (the non-rigid displacement
//    field is smooth, so a dense trajectory can be registered from a subsampled one).
#pragma once

#include <string_view>

#include <Eigen/Core>

#include "shared/error.hpp"

namespace sai::host::skill {

enum class GaussKernel { kDirect, kLowRank };
enum class CpdStop { kConverged, kIterations, kTimeBudget, kDegenerate };

std::string_view to_string(CpdStop stop);

struct CpdOptions {
  double w = 0.0;  // outlier weight
  int max_iterations = 100;
  double tolerance = 1e-6;     // relative change of the objective (Myronenko's default: 1e-5)
  double time_budget_s = 0.0;  // 0 = unlimited
  bool scale = true;           // rigid: estimate the scale (similarity)
  double beta = 3.0;           // non-rigid kernel width (data units)
  double lambda = 3.0;         // non-rigid regularisation
  GaussKernel kernel = GaussKernel::kDirect;
  int low_rank = 40;  // Nystroem landmarks for GaussKernel::kLowRank
  double min_sigma2 = 1e-14;
  // E-step truncation: per target point, the Gauss-transform terms skipped sum to at most
  // `truncation` times the terms kept (0 = evaluate every term).
  double truncation = 1e-12;
  // Coarse-to-fine: up to `coarse_levels` subsampled levels (every 2^l-th target and source
  // point, l = coarse_levels..1, 0..8; 0 = off) run the rigid / affine EM iterations while sigma
  // is wide; level l is left once sigma < coarse_switch (> 0) x 2^l x the full sets' mean
  // nearest-neighbour spacing (cpd_schedule.hpp).
  int coarse_levels = 2;
  double coarse_switch = 1.0;
  // SQUAREM extrapolation of the rigid / affine EM steps on the full sets (cpd_squarem.hpp).
  // Off by default: on Skill-CPD's partial registrations it reached other optima
  // (docs/studies/cpd.md).
  bool accelerate = false;
};

// What every registration reports, whatever its transformation.
struct CpdFit {
  Eigen::MatrixXd transformed;  // T(Y), M x D
  double sigma2 = 0.0;
  double objective = 0.0;     // negative log-likelihood at the last E-step
  int iterations = 0;         // E-steps, the coarse levels' included
  int coarse_iterations = 0;  // of which on subsampled levels
  CpdStop stop = CpdStop::kConverged;
};

// T(y) = s R y + t.
struct RigidCpdResult : CpdFit {
  Eigen::MatrixXd rotation;  // D x D, det +1
  double scale = 1.0;
  Eigen::VectorXd translation;
  Eigen::MatrixXd linear() const { return scale * rotation; }
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const;
};

// T(y) = B y + t.
struct AffineCpdResult : CpdFit {
  Eigen::MatrixXd b;  // D x D
  Eigen::VectorXd translation;
  const Eigen::MatrixXd& linear() const { return b; }
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const;
};

// T(p) = p + G(p, Y) W with G(a, b) = exp(-|a - b|^2 / (2 beta^2)).
struct NonRigidCpdResult : CpdFit {
  Eigen::MatrixXd centres;       // Y, M x D
  Eigen::MatrixXd coefficients;  // W, M x D
  double beta = 0.0;
  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const;
};

Result<RigidCpdResult> cpd_rigid(const Eigen::MatrixXd& target, const Eigen::MatrixXd& source,
                                 const CpdOptions& options = {});
Result<AffineCpdResult> cpd_affine(const Eigen::MatrixXd& target, const Eigen::MatrixXd& source,
                                   const CpdOptions& options = {});
Result<NonRigidCpdResult> cpd_nonrigid(const Eigen::MatrixXd& target, const Eigen::MatrixXd& source,
                                       const CpdOptions& options = {});

}  // namespace sai::host::skill
