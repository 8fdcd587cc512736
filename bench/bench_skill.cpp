// Skill-CPD micro-benchmarks (issue 5 §4): rigid CPD 200x200, non-rigid CPD 200x200 (direct and
// low-rank kernel), one recognition update for 26 skills, and the whole switch (deadline fired ->
// first refined goal: LQT reproduction + rigid/non-rigid CPD + closest step). Uses the letters2d
// data (SAI_DATA_DIR) when present for the 26 skills, synthetic curves otherwise.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "host/skill/arbitration.hpp"
#include "host/skill/cpd.hpp"
#include "host/skill/demo_io.hpp"
#include "host/skill/hsmm.hpp"
#include "host/skill/recognizer.hpp"
#include "host/skill/skill_config.hpp"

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

std::pair<Eigen::MatrixXd, Eigen::MatrixXd> similarity_pair() {
  const Eigen::MatrixXd y = curve(200);
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(0.5).toRotationMatrix();
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);
  Eigen::MatrixXd x = (1.2 * y * r.transpose()).rowwise() + Eigen::RowVector2d(3, -2);
  for (int i = 0; i < x.rows(); ++i) x.row(i) += Eigen::RowVector2d(noise(rng), noise(rng));
  return {x, y};
}

sk::CpdOptions options() {
  sk::CpdOptions o = sk::default_skill_config().params.rigid_cpd;
  o.time_budget_s = 0.0;  // measure the full run
  return o;
}

void BM_CpdRigid200(benchmark::State& state) {
  auto [x, y] = similarity_pair();
  int iters = 0;
  for (auto _ : state) {
    auto r = sk::cpd_register(x, y, sk::CpdTransform::kRigid, options());
    iters = r->iterations;
    benchmark::DoNotOptimize(r->transformed.data());
  }
  state.counters["em_iterations"] = iters;
}
BENCHMARK(BM_CpdRigid200)->Unit(benchmark::kMicrosecond);

void BM_CpdNonRigid200(benchmark::State& state) {
  const Eigen::MatrixXd y = curve(200);
  Eigen::MatrixXd x = y;
  for (int i = 0; i < x.rows(); ++i) x(i, 1) += 0.8 * std::sin(0.3 * y(i, 0));
  sk::CpdOptions o = options();
  o.kernel = state.range(0) == 0 ? sk::GaussKernel::kDirect : sk::GaussKernel::kLowRank;
  int iters = 0;
  for (auto _ : state) {
    auto r = sk::cpd_register(x, y, sk::CpdTransform::kNonRigid, o);
    iters = r->iterations;
    benchmark::DoNotOptimize(r->transformed.data());
  }
  state.counters["em_iterations"] = iters;
  state.SetLabel(state.range(0) == 0 ? "direct G" : "low-rank G (40)");
}
BENCHMARK(BM_CpdNonRigid200)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

struct Skills {
  std::vector<sk::HsmmModel> models;
  std::vector<sk::Trajectory> operators;
};

const Skills& skills() {
  static const Skills s = [] {
    Skills out;
    const char* env = std::getenv("SAI_DATA_DIR");
    const std::filesystem::path dir =
        std::filesystem::path(env ? env : SAI_DEFAULT_DATA_DIR) / "letters2d" / "csv";
    auto files = sk::list_files(dir, ".csv");
    if (files) {
      for (const auto& f : *files) {
        auto demos = sk::load_demos_csv(f);
        if (!demos) continue;
        auto train = sk::select_demos(*demos, "first:-2");
        auto m = sk::train_hsmm(f.stem().string(), *train, 0.01, {});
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
      out.models.push_back(*sk::train_hsmm("syn" + std::to_string(i), demos, 0.01, {}));
      out.operators.push_back(demos.front());
    }
    return out;
  }();
  return s;
}

void BM_RecognitionUpdate26(benchmark::State& state) {
  const auto& s = skills();
  auto rec = sk::SkillRecognizer::create(s.models, 0.9);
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
}
BENCHMARK(BM_RecognitionUpdate26)->Unit(benchmark::kMicrosecond);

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
