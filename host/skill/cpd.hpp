// Coherent Point Drift registration (Myronenko & Song 2010; dissertation §5.3.3, eq. 5.3-5.8).
//
// Promises:
//  * Registers the source Y (M x D, the GMM centroids) onto the target X (N x D), D = 2 or 3,
//    with a similarity (rotation, scale, translation), affine, or non-rigid (Y + G W, Gaussian
//    kernel width beta, regularisation lambda) transformation. w in [0, 1) is the outlier weight.
//  * The E-step is a direct Gauss transform streamed over the target points: memory is O(M + N)
//    (never an N x M posterior matrix). Terms below `truncation` / M of their row's largest term
//    are skipped (each row's skipped mass <= truncation x its kept mass; 1e-12 by default, 0 =
//    every term): the centroids are sorted along one axis and each target point evaluates the
//    contiguous run within reach, so the cost falls from N M towards N log M as sigma shrinks.
//    Exponentials are vectorised (relative error < 1e-14; AVX2 picked at run time on x86-64).
//    The non-rigid M-step uses the kernel G either directly
//    (dense M x M Cholesky per iteration) or as a Nystroem low-rank factor G ~ F F^T (rank
//    `low_rank`), solved with the Woodbury identity; with low_rank >= M both give the same result.
//  * Coarse-to-fine (rigid and affine; `coarse_levels`, default 2): while sigma is wide the EM
//    iterations run on every 2^l-th target and source point (l = coarse_levels..1, coarsest
//    first), where an iteration costs 1/4^l of a full one. Level l is used only while
//    sigma > coarse_switch x 2^l x h (h: the larger of the two sets' mean nearest-neighbour
//    spacing; default coarse_switch = 1) and both subsampled sets keep >= 32 points; it is left
//    once sigma^2 falls below that, or its objective's relative change is below
//    max(tolerance, 1e-4). For an evenly sampled curve 2^l h is the subsample's own spacing, and
//    a Gaussian of that width smooths the subsample into the same density as the full set to
//    ~1e-8 relative (Poisson summation, 2 exp(-2 pi^2)); irregular clouds, whose subsamples have
//    a smaller spacing than 2^l h, leave the coarse levels earlier. The stopping rule is tested
//    only on the full sets, so the result is a fixed point of the full problem's EM; on the test
//    problems (noise + outliers, 2-D and 3-D) it agrees with the full-resolution path to 1e-6
//    relative when both run to tolerance 1e-10 (it starts the full EM from a different point, so
//    on a problem with several optima it may reach another one: for an affine fit of a random 2-D
//    cloud the coarse path found the right map where the plain one did not). `iterations` counts
//    every EM iteration, `coarse_iterations` those on subsampled sets; the result (transformed,
//    apply) is always for the full source, also when stopped on a coarse level. Non-rigid always
//    runs on the full sets (a coarse start moved its fixed point along the curve: 55 instead of
//    29 iterations, residual 0.25 instead of 0.22 cm on the benchmark's problem).
//  * SQUAREM (Varadhan & Roland 2008, SqS3; rigid and affine on the full sets, `accelerate`,
//    default off): after two EM steps theta0 -> theta1 -> theta2 (theta = linear map, translation,
//    log sigma^2) the E-step is evaluated at theta0 - 2 a r + a^2 v (r = theta1 - theta0,
//    v = theta2 - 2 theta1 + theta0, a = -max(1, min(4, |r| / |v|))) and the point is accepted
//    only if its objective is <= the one at theta1; otherwise EM goes on from theta2 (one E-step
//    lost). So the objectives of the accepted E-steps never increase. The stopping rule is
//    tested only at plain EM steps, and a registration never ends on an extrapolated point (the
//    rigid result is always an M-step's similarity). `iterations` counts every E-step. With
//    tolerance 1e-10 the result agrees with plain EM to ~1e-5 relative (plain EM itself stops
//    about step / (1 - rate) short of the fixed point); affine fits need 2-3x fewer E-steps.
//  * Stops on the relative change of the negative log-likelihood (`tolerance`), `max_iterations`,
//    or `time_budget_s` (0 = none); `stop` says which.
//  * Errors (never NaN) for empty / mismatched / non-finite input or bad parameters.
//  * CpdResult::apply() evaluates the recovered transformation at any points (the non-rigid
//    displacement field is smooth, so a dense trajectory can be registered from a subsampled one).
#pragma once

#include <string_view>

#include <Eigen/Core>

#include "shared/error.hpp"

namespace sai::host::skill {

enum class CpdTransform { kRigid, kAffine, kNonRigid };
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
  // nearest-neighbour spacing (see the header).
  int coarse_levels = 2;
  double coarse_switch = 1.0;
  // SQUAREM extrapolation of the rigid / affine EM steps on the full sets (see the header). Off by
  // default: on Skill-CPD's partial registrations it reached other optima (docs/skills.md).
  bool accelerate = false;
};

struct CpdResult {
  CpdTransform transform = CpdTransform::kRigid;
  Eigen::MatrixXd transformed;   // T(Y), M x D
  Eigen::MatrixXd linear;        // rigid: s R (D x D); affine: B
  Eigen::MatrixXd rotation;      // rigid only
  double scale = 1.0;            // rigid only
  Eigen::VectorXd translation;   // rigid / affine
  Eigen::MatrixXd centres;       // non-rigid: Y
  Eigen::MatrixXd coefficients;  // non-rigid: W (M x D)
  double beta = 0.0;
  double sigma2 = 0.0;
  double objective = 0.0;
  int iterations = 0;         // EM iterations, the coarse levels' included
  int coarse_iterations = 0;  // of which on subsampled levels
  CpdStop stop = CpdStop::kConverged;

  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const;
};

Result<CpdResult> cpd_register(const Eigen::MatrixXd& target, const Eigen::MatrixXd& source,
                               CpdTransform transform, const CpdOptions& options = {});

}  // namespace sai::host::skill
