// Skill-CPD micro-benchmarks (issue 5 §4): rigid CPD 200x200, non-rigid CPD 200x200 (direct and
// low-rank kernel; run to convergence with the run-time options, iterations and accuracy as
// counters, an error when the transformation is not recovered), one recognition update for 26
// skills, and the whole switch (deadline fired -> first refined goal: LQT reproduction +
// rigid/non-rigid CPD + closest step). Uses the letters2d data (SAI_DATA_DIR) when present for the
// 26 skills, synthetic curves otherwise.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "host/skill/arbitration.hpp"
#include "host/skill/cpd.hpp"
#include "host/skill/demo_io.hpp"
#include "host/skill/hsmm.hpp"
#include "host/skill/recognizer.hpp"
#include "host/skill/skill_config.hpp"
#include "tests/support/cpd_problems.hpp"
#include "tests/support/data_dir.hpp"

namespace sk = sai::host::skill;

namespace {

Eigen::MatrixXd curve(int m) {
  Eigen::MatrixXd y(m, 2);
  for (int i = 0; i < m; ++i) {
    const double s = static_cast<double>(i) / (m - 1);
    y.row(i) << 8 * std::cos(3.5 * s) + 2 * s, 6 * std::sin(5.0 * s) - 3 * s * s;
  }
  return y;
}

double set_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  double s = 0.0;
  for (int i = 0; i < a.rows(); ++i) s += (b.rowwise() - a.row(i)).rowwise().norm().minCoeff();
  return s / static_cast<double>(a.rows());
}

void BM_CpdRigid200(benchmark::State& state) {
  const sai::bench::SimilarityProblem b = sai::bench::similarity_problem();
  const Eigen::MatrixXd& x = b.x;
  const Eigen::MatrixXd& y = b.y;
  const Eigen::Matrix2d& rot = b.rotation;
  const double scale = b.scale;
  const Eigen::Vector2d& shift = b.translation;
  const sk::CpdOptions o = sai::bench::runtime_cpd_options();
  sai::Result<sk::RigidCpdResult> r;
  for (auto _ : state) {
    r = sk::cpd_rigid(x, y, o);
    benchmark::DoNotOptimize(r->transformed.data());
  }
  const double angle = std::atan2(r->rotation(1, 0), r->rotation(0, 0));
  state.counters["em_iterations"] = r->iterations;
  state.counters["coarse_iterations"] = r->coarse_iterations;  // of em_iterations, subsampled
  state.counters["rot_err_deg"] = std::abs(angle - 0.5) * 180.0 / std::numbers::pi;
  state.counters["scale_err"] = std::abs(r->scale - scale);
  state.counters["shift_err_cm"] = (r->translation - shift).norm();
  state.counters["residual_cm"] = (r->transformed - x).rowwise().norm().mean();
  // The accuracy tests/unit/test_cpd.cpp (CpdBench) requires.
  if (r->stop != sk::CpdStop::kConverged || std::abs(r->scale - scale) > 0.005 ||
      (r->rotation - rot).norm() > 0.005 || (r->translation - shift).norm() > 0.02) {
    state.SkipWithError("rigid CPD did not recover the similarity");
  }
}
BENCHMARK(BM_CpdRigid200)->Unit(benchmark::kMicrosecond);

void BM_CpdNonRigid200(benchmark::State& state) {
  const auto [x, y] = sai::bench::deformation_problem();
  sk::CpdOptions o = sai::bench::runtime_cpd_options();
  const sk::GaussKernel kernel =
      state.range(0) == 0 ? sk::GaussKernel::kDirect : sk::GaussKernel::kLowRank;
  std::string label =
      state.range(0) == 0 ? "direct G" : "low-rank G (" + std::to_string(o.low_rank) + ")";
  if (kernel == o.kernel) label += ", the config's kernel";
  o.kernel = kernel;
  sai::Result<sk::NonRigidCpdResult> r;
  for (auto _ : state) {
    r = sk::cpd_nonrigid(x, y, o);
    benchmark::DoNotOptimize(r->transformed.data());
  }
  const double before = (y - x).rowwise().norm().mean();
  const double residual = (r->transformed - x).rowwise().norm().mean();
  const double set_err = set_distance(r->transformed, x);
  state.counters["em_iterations"] = r->iterations;
  state.counters["before_cm"] = before;
  state.counters["residual_cm"] = residual;
  state.counters["set_dist_cm"] = set_err;
  // The accuracy tests/unit/test_cpd.cpp (CpdBench) requires.
  if (r->stop != sk::CpdStop::kConverged || set_err > 0.1 || residual > 0.5 * before) {
    state.SkipWithError("non-rigid CPD did not recover the deformation");
  }
  state.SetLabel(label);
}
BENCHMARK(BM_CpdNonRigid200)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

struct Skills {
  std::vector<sk::HsmmModel> models;
  std::vector<sk::Trajectory> operators;
};

const Skills& skills() {
  static const Skills s = [] {
    Skills out;
    const auto cfg = sk::default_skill_config();  // = config/skills/skill_cpd.yaml (K = 15, prior)
    const std::filesystem::path dir = sai::test::letters_dir();
    auto files = sk::list_files(dir, ".csv");
    if (files) {
      for (const auto& f : *files) {
        auto demos = sk::load_demos_csv(f);
        if (!demos) continue;
        auto train = sk::select_demos(*demos, "first:-2");
        auto m = sk::train_hsmm(f.stem().string(), *train, cfg.sample_period_s, cfg.hsmm);
        if (!m) continue;
        out.models.push_back(*m);
        out.operators.push_back(demos->back());
      }
    }
    for (int i = static_cast<int>(out.models.size()); i < 26; ++i) {  // synthetic fallback
      std::vector<sk::Trajectory> demos;
      for (int n = 0; n < 4; ++n) {
        sk::Trajectory t = curve(200);
        t.col(0) *= 1.0 + 0.02 * i + 0.01 * n;
        demos.push_back(t);
      }
      out.models.push_back(
          *sk::train_hsmm("syn" + std::to_string(i), demos, cfg.sample_period_s, cfg.hsmm));
      out.operators.push_back(demos.front());
    }
    return out;
  }();
  return s;
}

// Arg 0: HSMM only (template_sigma 0); 1: with the nearest-demonstration term (the default).
void BM_RecognitionUpdate26(benchmark::State& state) {
  const auto& s = skills();
  sk::RecognitionOptions opt = sk::default_skill_config().params.recognition;
  if (state.range(0) == 0) opt.template_sigma = 0.0;
  auto rec = sk::SkillRecognizer::create(s.models, opt);
  const sk::Trajectory& op = s.operators.front();
  int t = 0;
  for (auto _ : state) {
    if (t == op.rows()) {
      state.PauseTiming();
      rec->reset();
      t = 0;
      state.ResumeTiming();
    }
    auto ok = rec->update(op.row(t++).transpose());
    benchmark::DoNotOptimize(ok);
  }
  state.counters["skills"] = rec->skills();
  std::size_t templates = 0;
  for (const auto& m : s.models) templates += m.templates.size();
  state.counters["templates"] = state.range(0) == 0 ? 0.0 : static_cast<double>(templates);
}
BENCHMARK(BM_RecognitionUpdate26)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_SwitchDeadlineToFirstGoal(benchmark::State& state) {
  const auto& s = skills();
  const sk::SkillCpdParams params = sk::default_skill_config().params;
  auto arb = sk::Arbitrator::create(s.models, params, sk::SharedAutonomy::kSkillCpd);
  const sk::Trajectory& op = s.operators.front();
  const int td = static_cast<int>(0.4 * op.rows());
  int non_rigid = 0, switched = 0;
  for (auto _ : state) {
    state.PauseTiming();
    arb->reset();
    for (int t = 0; t <= td; ++t) (void)arb->push_sample(t, op.row(t).transpose());
    (void)arb->tick(td);
    arb->on_dropout(td);
    state.ResumeTiming();
    const sk::Goal g = arb->tick(td + 1);  // deadline fired -> first refined goal
    benchmark::DoNotOptimize(g.position.data());
    switched += arb->mode() == sk::ArbitrationMode::kSkill;
    non_rigid += arb->status().non_rigid;
  }
  state.counters["switched"] = benchmark::Counter(switched, benchmark::Counter::kAvgIterations);
  state.counters["non_rigid"] = benchmark::Counter(non_rigid, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_SwitchDeadlineToFirstGoal)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
