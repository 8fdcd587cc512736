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
  int iterations = 0;
  CpdStop stop = CpdStop::kConverged;

  Eigen::MatrixXd apply(const Eigen::MatrixXd& points) const;
};

Result<CpdResult> cpd_register(const Eigen::MatrixXd& target, const Eigen::MatrixXd& source,
                               CpdTransform transform, const CpdOptions& options = {});

}  // namespace sai::host::skill
