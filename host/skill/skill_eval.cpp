#include "host/skill/skill_eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <numbers>
#include <random>

#include "host/skill/lqt.hpp"

namespace sai::host::skill {
namespace {

struct Variant {
  std::string group;
  Eigen::Matrix2d linear = Eigen::Matrix2d::Identity();
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();
};

std::vector<Variant> variants(double translate_cm) {
  auto rot = [](double deg) {
    const double a = deg * std::numbers::pi / 180.0;
    Eigen::Matrix2d r;
    r << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    return r;
  };
  std::vector<Variant> v;
  v.push_back({"identity", Eigen::Matrix2d::Identity(), {0, 0}});
  char tr[32];
  std::snprintf(tr, sizeof(tr), "translate_%gcm", translate_cm);
  v.push_back({tr, Eigen::Matrix2d::Identity(), {translate_cm, 0}});
  v.push_back({tr, Eigen::Matrix2d::Identity(), {-translate_cm, 0}});
  v.push_back({"rotate_30deg", rot(30), {0, 0}});
  v.push_back({"rotate_30deg", rot(-30), {0, 0}});
  v.push_back({"scale_1.3", 1.3 * Eigen::Matrix2d::Identity(), {0, 0}});
  v.push_back({"scale_1/1.3", Eigen::Matrix2d::Identity() / 1.3, {0, 0}});
  return v;
}

Trajectory apply_variant(const Trajectory& p, const Variant& v) {
  const int d = static_cast<int>(p.cols());
  Eigen::MatrixXd lin = Eigen::MatrixXd::Identity(d, d);
  lin.topLeftCorner(2, 2) = v.linear;
  Eigen::VectorXd shift = Eigen::VectorXd::Zero(d);
  shift.head(2) = v.shift;
  const Eigen::RowVectorXd c = p.colwise().mean();
  return (((p.rowwise() - c) * lin.transpose()).rowwise() + c).rowwise() + shift.transpose();
}

struct RunResult {
  double max_step = 0.0;
  double rmse = 0.0;
  bool recognised = false;
  bool wrong = false;
};

Trajectory rows_of(const std::vector<Eigen::VectorXd>& pts, int dim) {
  Trajectory t(static_cast<Eigen::Index>(pts.size()), dim);
  for (size_t i = 0; i < pts.size(); ++i) t.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  return t;
}

RunResult run_one(Arbitrator& arb, const Trajectory& raw, const std::string& truth,
                  double resample_step, double start_fraction, int dropout_steps,
                  EvalTrace* trace = nullptr) {
  // Ground truth: the operator's trajectory resampled at Delta_d, and the raw sample index at
  // which each resampled point is emitted (the operator advances one point per Delta_t step).
  std::vector<Eigen::VectorXd> truth_pts;
  std::vector<int> emitted_at;
  DistanceResampler rs(resample_step);
  for (int i = 0; i < raw.rows(); ++i) {
    const size_t before = truth_pts.size();
    rs.push(raw.row(i).transpose(), truth_pts);
    for (size_t j = before; j < truth_pts.size(); ++j) emitted_at.push_back(i);
  }
  const int steps = static_cast<int>(truth_pts.size());
  arb.reset();
  RunResult res;
  if (trace != nullptr) {
    trace->operator_path = rows_of(truth_pts, static_cast<int>(raw.cols()));
    trace->output.resize(steps, raw.cols());
    trace->registered.resize(0, raw.cols());
  }
  const int earliest = static_cast<int>(std::ceil(start_fraction * steps));
  const int latest = std::max(earliest, static_cast<int>(0.8 * steps));
  int drop_start = -1, drop_end = -1;
  bool switching = false;
  int next_raw = 0;
  Eigen::VectorXd prev_goal;
  double sq = 0.0;
  int counted = 0;
  for (int k = 0; k < steps; ++k) {
    if (drop_start < 0 && k >= earliest && (arb.recognizer().recognised() >= 0 || k >= latest)) {
      drop_start = k;
      drop_end = k + dropout_steps;
      const int s = arb.recognizer().recognised();
      res.recognised = s >= 0;
      res.wrong = s >= 0 && arb.recognizer().name(s) != truth;
      if (trace != nullptr) {
        trace->recognised = s >= 0 ? arb.recognizer().name(s) : "";
        trace->dropout_start = drop_start;
        trace->dropout_end = std::min(drop_end, steps);
      }
      arb.on_dropout(0);
    }
    const bool disconnected = drop_start >= 0 && k < drop_end;
    if (disconnected) {
      next_raw = emitted_at[k] + 1;  // these samples never arrive
    } else {
      for (; next_raw <= emitted_at[k]; ++next_raw) {
        (void)arb.push_sample(0, raw.row(next_raw).transpose());
      }
    }
    if (k == drop_start) switching = true;
    const Goal g = arb.tick(0);
    if (trace != nullptr) {
      trace->output.row(k).setConstant(std::numeric_limits<double>::quiet_NaN());
      if (g.valid) trace->output.row(k) = g.position.transpose();
      if (disconnected && trace->registered.rows() == 0 && arb.refined().rows() > 0) {
        trace->registered = arb.refined();
      }
    }
    if (!g.valid) continue;
    // Displacement "at the switch" (§5.4.5): the largest step of the robot's goal from the
    // disconnection (the switch to the skill, or the hold) through the skill and the hand-back, up
    // to and including the first direct-teleoperation goal after the reconnection; not the
    // direct-teleoperation steps before and after.
    const bool at_switch = switching;
    if (switching && k >= drop_end && g.mode == ArbitrationMode::kDirect) switching = false;
    if (prev_goal.size() > 0 && at_switch) {
      res.max_step = std::max(res.max_step, (g.position - prev_goal).norm());
    }
    prev_goal = g.position;
    sq += (g.position - truth_pts[k]).squaredNorm();
    ++counted;
  }
  res.rmse = counted > 0 ? std::sqrt(sq / counted) : 0.0;
  return res;
}

int skill_index(const std::vector<HsmmModel>& models, const std::string& name) {
  for (size_t i = 0; i < models.size(); ++i) {
    if (models[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace

RecognitionScore score_recognition(SkillRecognizer& rec, const Trajectory& positions,
                                   const std::string& truth, double at_fraction) {
  RecognitionScore sc;
  rec.reset();
  const int t_len = static_cast<int>(positions.rows());
  if (t_len == 0) return sc;
  const int at = std::clamp(static_cast<int>(std::ceil(at_fraction * t_len)), 1, t_len);
  int stays_from = -1;
  for (int t = 0; t < t_len; ++t) {
    (void)rec.update(positions.row(t).transpose());
    const int r = rec.recognised();
    const bool ok = r >= 0 && rec.name(r) == truth;
    if (ok && stays_from < 0) stays_from = t;
    if (!ok) stays_from = -1;
    if (t + 1 == at) {
      sc.correct_at = ok;
      sc.recognised_at = r;
    }
  }
  if (stays_from >= 0) sc.stays_from = static_cast<double>(stays_from + 1) / t_len;
  return sc;
}

namespace {

// Whether the recognised skill at at_fraction of the trajectory is `truth` (stops there).
bool recognised_at(SkillRecognizer& rec, const Trajectory& positions, int truth,
                   double at_fraction) {
  rec.reset();
  const int t_len = static_cast<int>(positions.rows());
  if (t_len == 0) return false;
  const int at = std::clamp(static_cast<int>(std::ceil(at_fraction * t_len)), 1, t_len);
  for (int t = 0; t < at; ++t) (void)rec.update(positions.row(t).transpose());
  return rec.recognised() == truth;
}

Result<std::vector<HsmmModel>> train_all(const std::vector<std::string>& names,
                                         const std::vector<std::vector<Trajectory>>& demos,
                                         double dt, const HsmmTrainOptions& train) {
  std::vector<HsmmModel> models;
  for (size_t s = 0; s < demos.size(); ++s) {
    auto m = train_hsmm(names[s], demos[s], dt, train);
    if (!m) return std::unexpected(m.error());
    models.push_back(std::move(*m));
  }
  return models;
}

// Demonstration i of every skill goes to `in` when i mod folds == fold, else to `out`.
void split_folds(const std::vector<std::vector<Trajectory>>& demos, int folds, int fold,
                 std::vector<std::vector<Trajectory>>& in,
                 std::vector<std::vector<Trajectory>>& out) {
  in.assign(demos.size(), {});
  out.assign(demos.size(), {});
  for (size_t s = 0; s < demos.size(); ++s) {
    for (size_t i = 0; i < demos[s].size(); ++i) {
      (static_cast<int>(i % folds) == fold ? in : out)[s].push_back(demos[s][i]);
    }
  }
}

}  // namespace

Result<CrossValReport> cross_validate_recognition(const std::vector<std::string>& names,
                                                  const std::vector<std::vector<Trajectory>>& demos,
                                                  double dt, const HsmmTrainOptions& train,
                                                  const CrossValOptions& options) {
  if (names.size() != demos.size() || names.size() < 2) {
    return make_error(ErrorCode::kInvalidArgument,
                      "cv: need at least 2 skills, each with a name and its demonstrations");
  }
  if (options.folds < 2) {
    return make_error(ErrorCode::kInvalidArgument,
                      "cv: --folds must be at least 2, got " + std::to_string(options.folds));
  }
  if (!(options.at_fraction > 0.0 && options.at_fraction <= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument, "cv: --at must be in (0, 1]");
  }
  for (size_t s = 0; s < demos.size(); ++s) {
    if (static_cast<int>(demos[s].size()) < options.folds) {
      return make_error(ErrorCode::kInvalidArgument,
                        "cv: skill '" + names[s] + "' has " + std::to_string(demos[s].size()) +
                            " demonstrations, fewer than --folds " + std::to_string(options.folds) +
                            "; lower --folds");
    }
  }
  CrossValReport report;
  int correct = 0, frac_n = 0;
  double frac_sum = 0.0;
  std::vector<std::vector<Trajectory>> test, rest;
  for (int f = 0; f < options.folds; ++f) {
    split_folds(demos, options.folds, f, test, rest);
    auto models = train_all(names, rest, dt, train);
    if (!models) return std::unexpected(models.error());
    auto rec = SkillRecognizer::create(*models, options.recognition);
    if (!rec) return std::unexpected(rec.error());
    int fold_correct = 0, fold_n = 0;
    for (size_t s = 0; s < demos.size(); ++s) {
      for (const auto& q : test[s]) {
        const RecognitionScore sc = score_recognition(*rec, q, names[s], options.at_fraction);
        ++fold_n;
        if (sc.correct_at) {
          ++fold_correct;
        } else {
          ++report
                .confusions[{names[s], sc.recognised_at >= 0 ? rec->name(sc.recognised_at) : "-"}];
        }
        if (sc.stays_from >= 0.0) {
          frac_sum += sc.stays_from;
          ++frac_n;
        } else {
          ++report.never_recognised;
        }
      }
    }
    correct += fold_correct;
    report.n += fold_n;
    report.fold_n.push_back(fold_n);
    report.fold_accuracy.push_back(static_cast<double>(fold_correct) / std::max(fold_n, 1));
  }
  report.accuracy = static_cast<double>(correct) / std::max(report.n, 1);
  report.mean_fraction_at_recognition = frac_n > 0 ? frac_sum / frac_n : 1.0;
  return report;
}

std::vector<RecognitionOptions> template_search_grid(const RecognitionOptions& base) {
  std::vector<RecognitionOptions> grid;
  for (double sigma : {0.2, 0.3, 0.5, 0.7}) {
    for (double memory : {0.0, 0.05, 0.2, 1000.0}) {
      for (int band : {5, 10, 20}) {
        for (double tau : {0.1, 0.2}) {
          RecognitionOptions o = base;
          o.template_sigma = sigma;
          o.template_memory_s = memory;
          o.template_band = band;
          o.template_velocity_s = tau;
          grid.push_back(o);
        }
      }
    }
  }
  return grid;
}

Result<NestedCrossValReport> nested_cross_validate_recognition(
    const std::vector<std::string>& names, const std::vector<std::vector<Trajectory>>& demos,
    double dt, const HsmmTrainOptions& train, const CrossValOptions& options,
    const std::vector<RecognitionOptions>& grid, int inner_folds) {
  if (grid.empty() || inner_folds < 2) {
    return make_error(ErrorCode::kInvalidArgument,
                      "cv --nested: need candidates and at least 2 inner folds");
  }
  // The outer checks (skills, folds, fraction) are cross_validate_recognition's.
  if (names.size() != demos.size() || names.size() < 2 || options.folds < 2 ||
      !(options.at_fraction > 0.0 && options.at_fraction <= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "cv --nested: need at least 2 skills, --folds >= 2 and --at in (0, 1]");
  }
  for (size_t s = 0; s < demos.size(); ++s) {
    // The smallest outer-training set has n - ceil(n / folds) demonstrations.
    const int n = static_cast<int>(demos[s].size());
    if (n - (n + options.folds - 1) / options.folds < inner_folds || n < options.folds) {
      return make_error(ErrorCode::kInvalidArgument,
                        "cv --nested: skill '" + names[s] + "' has " + std::to_string(n) +
                            " demonstrations, too few for --folds " +
                            std::to_string(options.folds) + " with " + std::to_string(inner_folds) +
                            " inner folds");
    }
  }
  NestedCrossValReport report;
  report.candidates = static_cast<int>(grid.size());
  RecognitionOptions hsmm_only = options.recognition;
  hsmm_only.template_sigma = 0.0;
  int correct = 0, correct_hsmm = 0;
  std::vector<std::vector<Trajectory>> test, rest, inner_test, inner_train;
  for (int f = 0; f < options.folds; ++f) {
    split_folds(demos, options.folds, f, test, rest);
    std::vector<int> score(grid.size(), 0);
    for (int g = 0; g < inner_folds; ++g) {
      split_folds(rest, inner_folds, g, inner_test, inner_train);
      auto models = train_all(names, inner_train, dt, train);
      if (!models) return std::unexpected(models.error());
      for (size_t c = 0; c < grid.size(); ++c) {
        auto rec = SkillRecognizer::create(*models, grid[c]);
        if (!rec) return std::unexpected(rec.error());
        for (size_t s = 0; s < inner_test.size(); ++s) {
          for (const auto& q : inner_test[s]) {
            score[c] += recognised_at(*rec, q, static_cast<int>(s), options.at_fraction);
          }
        }
      }
    }
    const size_t best =
        static_cast<size_t>(std::max_element(score.begin(), score.end()) - score.begin());
    auto models = train_all(names, rest, dt, train);
    if (!models) return std::unexpected(models.error());
    auto rec = SkillRecognizer::create(*models, grid[best]);
    auto rec_hsmm = SkillRecognizer::create(*models, hsmm_only);
    if (!rec) return std::unexpected(rec.error());
    if (!rec_hsmm) return std::unexpected(rec_hsmm.error());
    int fold_correct = 0, fold_n = 0;
    for (size_t s = 0; s < test.size(); ++s) {
      for (const auto& q : test[s]) {
        fold_correct += recognised_at(*rec, q, static_cast<int>(s), options.at_fraction);
        correct_hsmm += recognised_at(*rec_hsmm, q, static_cast<int>(s), options.at_fraction);
        ++fold_n;
      }
    }
    correct += fold_correct;
    report.n += fold_n;
    report.chosen.push_back(grid[best]);
    report.fold_n.push_back(fold_n);
    report.fold_accuracy.push_back(static_cast<double>(fold_correct) / std::max(fold_n, 1));
  }
  report.accuracy = static_cast<double>(correct) / std::max(report.n, 1);
  report.hsmm_only_accuracy = static_cast<double>(correct_hsmm) / std::max(report.n, 1);
  return report;
}

Result<EvalReport> run_dropout_eval(const std::vector<HsmmModel>& models,
                                    const std::vector<OperatorDemo>& demos,
                                    const SkillCpdParams& params, const EvalOptions& options) {
  if (demos.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "eval: no operator trajectories given");
  }
  std::vector<Arbitrator> arbs;
  const SharedAutonomy policies[] = {SharedAutonomy::kNone, SharedAutonomy::kStandard,
                                     SharedAutonomy::kSkillCpd};
  for (auto policy : policies) {
    auto a = Arbitrator::create(models, params, policy);
    if (!a) return std::unexpected(a.error());
    arbs.push_back(std::move(*a));
  }
  auto rec = SkillRecognizer::create(models, params.recognition);
  if (!rec) return std::unexpected(rec.error());
  EvalReport report;
  double frac_sum = 0.0;
  int frac_n = 0, correct = 0;
  for (const auto& demo : demos) {
    if (demo.positions.rows() < 2 || demo.positions.cols() != models.front().position_dim) {
      return make_error(ErrorCode::kInvalidArgument,
                        "eval: operator trajectory of '" + demo.truth +
                            "' needs at least 2 samples of the models' dimension");
    }
    const RecognitionScore sc =
        score_recognition(*rec, demo.positions, demo.truth, options.disconnect_fraction);
    ++report.n;
    if (sc.correct_at) ++correct;
    if (sc.stays_from >= 0.0) {
      frac_sum += sc.stays_from;
      ++frac_n;
    } else {
      ++report.never_recognised;
    }
  }
  report.accuracy = static_cast<double>(correct) / report.n;
  report.mean_fraction_at_recognition = frac_n > 0 ? frac_sum / frac_n : 1.0;

  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> start_u(options.disconnect_fraction, 0.8);
  std::uniform_real_distribution<double> dur_u(0.1, options.max_dropout_s);
  std::map<std::pair<std::string, std::string>, EvalRow> rows;
  std::vector<std::pair<std::string, std::string>> order;
  for (const auto& demo : demos) {
    for (const auto& v : variants(options.translate_cm)) {
      const Trajectory raw = apply_variant(demo.positions, v);
      std::vector<std::pair<double, double>> scenarios = {
          {options.disconnect_fraction, options.fixed_dropout_s}};
      for (int i = 0; i < options.random_dropouts; ++i)
        scenarios.push_back({start_u(rng), dur_u(rng)});
      for (const auto& [frac, dur] : scenarios) {
        const int drop_steps =
            std::max(1, static_cast<int>(std::lround(dur / params.update_period_s)));
        // Fig. 5.5: the untransformed trajectory with the fixed dropout, every mode.
        const bool traced = options.traces && v.group == "identity" && &frac == &scenarios[0].first;
        for (size_t p = 0; p < arbs.size(); ++p) {
          EvalTrace tr;
          const RunResult r = run_one(arbs[p], raw, demo.truth, params.resample_step, frac,
                                      drop_steps, traced ? &tr : nullptr);
          if (traced) {
            tr.truth = demo.truth;
            tr.mode = to_string(policies[p]);
            const int m = skill_index(models, tr.recognised.empty() ? demo.truth : tr.recognised);
            if (m >= 0) {
              Eigen::VectorXd x0 = Eigen::VectorXd::Zero(2 * raw.cols());
              x0.head(raw.cols()) = raw.row(0).transpose();
              auto sk = reproduce_skill(models[static_cast<size_t>(m)], x0, 0.0,
                                        params.lqt_control_weight);
              if (sk) tr.skill = std::move(*sk);
            }
            report.traces.push_back(std::move(tr));
          }
          const auto key = std::make_pair(v.group, std::string(to_string(policies[p])));
          auto it = rows.find(key);
          if (it == rows.end()) {
            order.push_back(key);
            it = rows.emplace(key, EvalRow{key.first, key.second}).first;
          }
          EvalRow& row = it->second;
          row.max_displacement_cm += r.max_step;
          row.worst_displacement_cm = std::max(row.worst_displacement_cm, r.max_step);
          row.rmse_cm += r.rmse;
          if (r.recognised && !r.wrong) {
            row.rmse_recognised_cm += r.rmse;
            ++row.n_recognised;
          }
          row.n += 1;
          row.unrecognised += r.recognised ? 0 : 1;
          row.wrong += r.wrong ? 1 : 0;
        }
      }
    }
  }
  for (const auto& key : order) {
    EvalRow row = rows[key];
    row.max_displacement_cm /= std::max(row.n, 1);
    row.rmse_cm /= std::max(row.n, 1);
    row.rmse_recognised_cm /= std::max(row.n_recognised, 1);
    report.rows.push_back(row);
  }
  return report;
}

}  // namespace sai::host::skill
