// The dissertation's §5.4.2 dropout experiment (issue 5 §2), shared by the CLI and the tests.
//
// For every held-out operator trajectory: recognition on the untransformed trajectory, then per
// transform (identity, +-translate_cm translation (10 cm), +-30 deg rotation about the centroid,
// x1.3, x1/1.3 about the centroid) and per disconnection scenario (one at 40 % lasting
// `fixed_dropout_s`, plus `random_dropouts` starting uniformly in 40-80 % and lasting up to 5 s; a
// disconnection waits until a skill is recognised, at most until 80 %), each mode (none / standard
// / skill_cpd) runs through Arbitrator in steps of Delta_t, the operator advancing Delta_d per
// step. Metrics:
//  * displacement at the switch (§5.4.5: the jump of the robot's goal at the disconnection point,
//    which the paper reports when it exceeds Delta_d): the largest Euclidean step between
//    consecutive goals from the tick of the disconnection (the switch to the skill, or the hold)
//    through the skill and the hand-back, up to and including the first Direct goal after the
//    reconnection (the end of the hand-back as the Arbitrator reports it, however long it takes);
//    direct-teleoperation steps before and after are not counted. Per row: mean over runs of each
//    run's maximum, and the worst run.
//  * RMSE of the goals over the whole run against the operator's own Delta_d-resampled trajectory,
//    time-indexed (goal of tick k vs the operator's k-th resampled point), mean over runs, and the
//    same over the runs that recognised the right skill at the disconnection. After a reconnection
//    the arbitrator re-samples the operator from the robot's goal when the skill kept up, else
//    from the first new sample (a phase offset < Delta_d there, in every mode).
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "host/skill/arbitration.hpp"
#include "host/skill/hsmm.hpp"
#include "host/skill/recognizer.hpp"
#include "host/skill/skill_cpd.hpp"

namespace sai::host::skill {

struct EvalOptions {
  bool traces = false;  // fill EvalReport::traces (Fig. 5.5's trajectories)
  double disconnect_fraction = 0.4;
  double fixed_dropout_s = 1.0;
  int random_dropouts = 2;
  double max_dropout_s = 5.0;
  double translate_cm = 10.0;  // the +-translation transform (the paper: 10 cm in 2D, 15 cm in 3D)
  unsigned seed = 1;
};

struct OperatorDemo {
  std::string truth;  // skill name
  Trajectory positions;
};

struct EvalRow {
  std::string transform;
  std::string mode;
  double max_displacement_cm = 0.0;  // mean over runs of the run's largest goal step at the switch
  double worst_displacement_cm = 0.0;  // largest over runs
  double rmse_cm = 0.0;                // mean over runs
  // Mean RMSE over the runs whose recognised skill at the disconnection was the truth (Table 5.1's
  // premise: "assuming ... the predicted skill from HSMMs is correct"); 0 when there is none.
  double rmse_recognised_cm = 0.0;
  int n_recognised = 0;
  int n = 0;
  int unrecognised = 0;  // runs where no skill was recognised at the disconnection
  int wrong = 0;         // runs where the recognised skill was not the truth
};

// One run's trajectories (EvalOptions::traces: the untransformed operator trajectory with the
// fixed dropout, every mode): what Fig. 5.5 draws. Rows are points in skill units (cm).
struct EvalTrace {
  std::string truth;       // the operator's skill
  std::string mode;        // none, standard, skill_cpd
  std::string recognised;  // at the disconnection ("" none)
  int dropout_start = -1;  // step index (rows of `operator_path` / `output`)
  int dropout_end = -1;
  Trajectory operator_path;  // the operator's own trajectory resampled at Delta_d (ground truth)
  Trajectory output;         // the goal of every step (the system's output; NaN rows: no goal)
  Trajectory skill;          // the recognised skill's LQT reproduction from the operator's start
  Trajectory registered;     // the skill as registered onto the operator at the switch (if any)
};

struct EvalReport {
  double accuracy = 0.0;  // recognised skill == truth at disconnect_fraction of the trajectory
  int n = 0;
  double mean_fraction_at_recognition =
      0.0;  // first fraction from which the truth stays recognised
  int never_recognised = 0;
  std::vector<EvalRow> rows;
  std::vector<EvalTrace> traces;  // EvalOptions::traces
};

// Recognition of one operator trajectory: is the truth recognised (posterior > lambda_minconf) at
// `at_fraction` of it, and the first fraction from which it stays recognised (-1: never).
struct RecognitionScore {
  bool correct_at = false;
  int recognised_at = -1;  // skill recognised at at_fraction (-1: none)
  double stays_from = -1.0;
};
RecognitionScore score_recognition(SkillRecognizer& recognizer, const Trajectory& positions,
                                   const std::string& truth, double at_fraction);

// K-fold cross-validation of recognition (`sai-skills cv`): demonstration i of every skill is in
// fold i mod `folds`; each fold trains one HSMM per skill on the other folds and recognises the
// fold's demonstrations, so every demonstration is recognised once, by models that never saw it.
struct CrossValOptions {
  int folds = 4;
  double at_fraction = 0.4;
  RecognitionOptions recognition;
};
struct CrossValReport {
  double accuracy = 0.0;  // recognised skill == truth at at_fraction
  int n = 0;
  double mean_fraction_at_recognition = 0.0;
  int never_recognised = 0;
  std::vector<double> fold_accuracy;
  std::vector<int> fold_n;
  std::map<std::pair<std::string, std::string>, int> confusions;  // (truth, recognised or "-")
};
Result<CrossValReport> cross_validate_recognition(const std::vector<std::string>& names,
                                                  const std::vector<std::vector<Trajectory>>& demos,
                                                  double dt, const HsmmTrainOptions& train,
                                                  const CrossValOptions& options);

// Nested cross-validation of the recognition procedure "pick the recognition options by CV, then
// train on everything" (`sai-skills cv --nested`): the outer folds are those of
// cross_validate_recognition; in each, every candidate of `grid` is scored by an inner
// `inner_folds`-fold CV on the outer fold's training demonstrations only (the HSMMs trained once
// per inner fold), the best (first on ties) is used with HSMMs trained on all of them, and scored
// on the outer fold. The accuracy is an unbiased estimate of that procedure on unseen
// demonstrations; `hsmm_only_accuracy` is the HSMM alone (template_sigma 0) on the same folds.
struct NestedCrossValReport {
  double accuracy = 0.0;
  double hsmm_only_accuracy = 0.0;
  int n = 0;
  int candidates = 0;
  std::vector<RecognitionOptions> chosen;  // per outer fold
  std::vector<double> fold_accuracy;
  std::vector<int> fold_n;
};
Result<NestedCrossValReport> nested_cross_validate_recognition(
    const std::vector<std::string>& names, const std::vector<std::vector<Trajectory>>& demos,
    double dt, const HsmmTrainOptions& train, const CrossValOptions& options,
    const std::vector<RecognitionOptions>& grid, int inner_folds = 3);
// The candidates `cv --nested` searches: base with template_sigma_cm {0.2, 0.3, 0.5, 0.7} x
// template_memory_s {0, 0.05, 0.2, 1000} x template_band {5, 10, 20} x template_velocity_s
// {0.1, 0.2} (docs/skills.md, Known limitations).
std::vector<RecognitionOptions> template_search_grid(const RecognitionOptions& base);

Result<EvalReport> run_dropout_eval(const std::vector<HsmmModel>& models,
                                    const std::vector<OperatorDemo>& demos,
                                    const SkillCpdParams& params, const EvalOptions& options);

}  // namespace sai::host::skill
