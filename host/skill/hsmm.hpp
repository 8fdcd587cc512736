// Hidden semi-Markov model of one skill (dissertation §2.6.1, §5.3.1; DESIGN.md §5).
//
// Promises:
//  * An observation is [p_t - p_0, v_t]: position relative to the trajectory's first sample (so a
//    translated operator trajectory is still recognised) and the backward-difference velocity at
//    the model's sample period `dt`. `origin` keeps the mean start of the demonstrations, so the
//    skill can be reproduced in its learned frame (origin + relative means).
//  * K states with full covariances and Gaussian state durations (in samples); the covariance
//    prior (HsmmTrainOptions) shrinks each towards a data-scaled diagonal. Transitions are
//    left-right with no self-transitions (durations are explicit).
//  * train_hsmm() runs EM (Baum-Welch, left-right initialisation by equal time segments) on the
//    demonstrations; the objective (log-likelihood plus the covariance prior term) never decreases.
//    Durations are then the mean / stddev over demonstrations of the expected state occupancy.
//  * train_hsmm() also keeps the demonstrations relative to their first sample (`templates`), which
//    recognition's nearest-demonstration term matches against (recognizer.hpp).
//  * Model files: hsmm_io.hpp.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "shared/error.hpp"

namespace sai::host::skill {

// A trajectory: one row per sample, one column per coordinate (2 or 3).
using Trajectory = Eigen::MatrixXd;

struct HsmmModel {
  std::string name;
  int position_dim = 2;
  double dt = 0.01;  // sample period [s] the durations and velocities refer to
  Eigen::VectorXd origin;
  Eigen::VectorXd priors;                    // K
  Eigen::MatrixXd transitions;               // K x K, zero diagonal; a zero row marks a final state
  std::vector<Eigen::VectorXd> means;        // K x (2 * position_dim)
  std::vector<Eigen::MatrixXd> covariances;  // K x (2d x 2d), symmetric positive definite
  Eigen::VectorXd duration_means;            // K, samples
  Eigen::VectorXd duration_stddevs;          // K, samples
  // Emission density used for recognition: 0 = Gaussian N(mu, Sigma); > 0 = multivariate
  // Student-t with this many degrees of freedom and scale matrix Sigma (heavy tails: one sample
  // far from every state costs O(log) instead of O(squared distance)).
  double emission_dof = 0.0;
  // The training demonstrations relative to their first sample (T_n x position_dim each), for the
  // recognizer's nearest-demonstration term; empty in model files written before it existed.
  std::vector<Trajectory> templates;

  int states() const { return static_cast<int>(priors.size()); }
  int observation_dim() const { return 2 * position_dim; }
  double expected_length() const { return duration_means.sum(); }  // samples
  // Checks sizes, finiteness, positive definiteness, stochastic rows; the message names the field.
  Result<void> validate() const;
};

struct HsmmTrainOptions {
  int states = 5;
  int max_iterations = 100;
  double tolerance = 1e-6;           // relative change of the EM objective
  double covariance_prior = 1e-2;    // eps in Sigma = (S + eps I) / N_k (MAP, keeps EM monotone)
  double min_duration_stddev = 2.0;  // samples
  // Conjugate (inverse-Wishart-like) covariance prior: Sigma_k = (S_k + eps I + n0 Sigma0) /
  // (N_k + n0), Sigma0 = shrinkage_scale * diag(variance of all observations of the skill), i.e.
  // n0 = shrinkage_count pseudo-samples of a data-scaled covariance (0 = off). MAP-EM, still
  // monotone in the penalised objective.
  double shrinkage_count = 0.0;
  double shrinkage_scale = 1.0;
  double emission_dof = 0.0;  // copied to HsmmModel::emission_dof
};

struct HsmmTrainReport {
  std::vector<double> objective;  // per EM iteration, for the parameters entering it
  int iterations = 0;
  bool converged = false;
};

// Observations [p - p_0, v] of a trajectory sampled every dt.
Eigen::MatrixXd observation_sequence(const Trajectory& positions, double dt);

Result<HsmmModel> train_hsmm(const std::string& name, const std::vector<Trajectory>& demos,
                             double dt, const HsmmTrainOptions& options,
                             HsmmTrainReport* report = nullptr);

// Log-density of each state's Gaussian, cached for repeated evaluation.
class StateGaussians {
 public:
  StateGaussians() = default;
  explicit StateGaussians(const HsmmModel& model);
  // out(i) = log N(x | mu_i, Sigma_i)
  void log_densities(const Eigen::VectorXd& x, Eigen::VectorXd& out) const;
  int states() const { return static_cast<int>(means_.size()); }

 private:
  std::vector<Eigen::VectorXd> means_;
  std::vector<Eigen::MatrixXd> inv_chol_;  // L^{-1}, Sigma = L L^T
  std::vector<double> log_norm_;
  double dof_ = 0.0;
  mutable Eigen::VectorXd work_;
};

}  // namespace sai::host::skill
