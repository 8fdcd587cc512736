// CPD (Myronenko & Song 2010): similarity exact noise-free, tolerant to noise and outliers, affine,
// non-rigid smooth deformation, low-rank kernel agrees with the direct one, degenerate inputs,
// the truncated vectorised E-step against the exact one, coarse-to-fine and SQUAREM against plain
// full-resolution EM, and the benchmark's problems
// (bench/bench_skill.cpp) solved with the run-time options of config/skills/skill_cpd.yaml.
#include "host/skill/cpd.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "support/cpd_problems.hpp"

#include "host/skill/demo_io.hpp"
#include "host/skill/skill_config.hpp"

namespace sai::host::skill {
namespace {

Eigen::MatrixXd letter_like(int m, int d, unsigned seed) {
  // A curve with no symmetry (so the similarity is unique), plus jitter in 3-D.
  std::mt19937 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  Eigen::MatrixXd y(m, d);
  for (int i = 0; i < m; ++i) {
    const double s = static_cast<double>(i) / (m - 1);
    y(i, 0) = 8 * std::cos(3.5 * s) + 2 * s;
    y(i, 1) = 6 * std::sin(5.0 * s) - 3 * s * s;
    if (d == 3) y(i, 2) = 4 * s + 0.5 * z(rng);
  }
  return y;
}

Eigen::MatrixXd rotation(int d, double angle) {
  if (d == 2) return Eigen::Rotation2Dd(angle).toRotationMatrix();
  return Eigen::AngleAxisd(angle, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
}

Eigen::MatrixXd cloud(int m, int d, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-8.0, 8.0);
  Eigen::MatrixXd y(m, d);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < d; ++j) y(i, j) = u(rng);
  return y;
}

double set_distance(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  double s = 0.0;
  for (int i = 0; i < a.rows(); ++i) s += (b.rowwise() - a.row(i)).rowwise().norm().minCoeff();
  return s / a.rows();
}

class CpdDim : public ::testing::TestWithParam<int> {};

TEST_P(CpdDim, RecoversASimilarityExactlyWithoutNoise) {
  const int d = GetParam();
  const Eigen::MatrixXd y = letter_like(80, d, 1);
  const Eigen::MatrixXd r = rotation(d, 0.5);
  const double s = 1.3;
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(d, 10.0, -4.0);
  const Eigen::MatrixXd x = ((s * y * r.transpose()).rowwise() + t.transpose());
  CpdOptions o;
  o.max_iterations = 500;
  o.tolerance = 1e-12;
  auto res = cpd_rigid(x, y, o);
  ASSERT_TRUE(res.has_value()) << res.error().message;
  EXPECT_NEAR(res->scale, s, 1e-6);
  EXPECT_LT((res->rotation - r).norm(), 1e-6);
  EXPECT_LT((res->translation - t).norm(), 1e-5);
  EXPECT_LT((res->transformed - x).rowwise().norm().maxCoeff(), 1e-5);
}

TEST_P(CpdDim, SimilarityWithNoiseAndTenPercentOutliers) {
  const int d = GetParam();
  const Eigen::MatrixXd y = letter_like(100, d, 2);
  const Eigen::MatrixXd r = rotation(d, -0.4);
  const double s = 0.8;
  Eigen::VectorXd t = Eigen::VectorXd::Constant(d, 3.0);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> box(-15.0, 15.0);
  Eigen::MatrixXd x(110, d);
  x.topRows(100) = (s * y * r.transpose()).rowwise() + t.transpose();
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < d; ++j) x(i, j) += noise(rng);
  for (int i = 100; i < 110; ++i)
    for (int j = 0; j < d; ++j) x(i, j) = box(rng);
  CpdOptions o;
  o.w = 0.1;
  o.max_iterations = 300;
  auto res = cpd_rigid(x, y, o);
  ASSERT_TRUE(res.has_value());
  EXPECT_NEAR(res->scale, s, 0.02);
  EXPECT_LT((res->rotation - r).norm(), 0.03);
  EXPECT_LT((res->translation - t).norm(), 0.15);
}

TEST_P(CpdDim, RecoversAnAffineMap) {
  const int d = GetParam();
  const Eigen::MatrixXd y = cloud(80, d, 3);
  Eigen::MatrixXd b = Eigen::MatrixXd::Identity(d, d);
  b(0, 1) = 0.3;
  b(1, 1) = 1.2;
  const Eigen::MatrixXd x =
      (y * b.transpose()).rowwise() + Eigen::VectorXd::Constant(d, 1.0).transpose();
  CpdOptions o;
  o.max_iterations = 500;
  o.tolerance = 1e-12;
  auto res = cpd_affine(x, y, o);
  ASSERT_TRUE(res.has_value()) << res.error().message;
  EXPECT_LT((res->b - b).norm(), 1e-4);
}

TEST_P(CpdDim, NonRigidRecoversASmoothDeformation) {
  const int d = GetParam();
  const Eigen::MatrixXd y = cloud(80, d, 4);
  Eigen::MatrixXd x = y;
  for (int i = 0; i < x.rows(); ++i) {
    x(i, 0) += 1.0 * std::sin(0.3 * y(i, 1));
    x(i, 1) += 0.8 * std::cos(0.2 * y(i, 0));
  }
  CpdOptions o;
  o.beta = 3.0;
  o.lambda = 1.0;
  o.max_iterations = 200;
  auto res = cpd_nonrigid(x, y, o);
  ASSERT_TRUE(res.has_value()) << res.error().message;
  const double before = (y - x).rowwise().norm().mean();
  const double after = (res->transformed - x).rowwise().norm().mean();
  EXPECT_LT(after, 0.1 * before) << "before " << before << " after " << after;
  EXPECT_LT(set_distance(res->transformed, x), 0.05) << "before " << before << " after " << after;
  // The field is smooth: applying it to the source points reproduces transformed.
  EXPECT_LT((res->apply(y) - res->transformed).norm(), 1e-8);
}

TEST_P(CpdDim, LowRankKernelAgreesWithDirect) {
  const int d = GetParam();
  const Eigen::MatrixXd y = letter_like(60, d, 5);
  Eigen::MatrixXd x = y;
  for (int i = 0; i < x.rows(); ++i) x(i, 1) += 0.7 * std::sin(0.25 * y(i, 0));
  CpdOptions o;
  o.max_iterations = 50;
  o.tolerance = 0.0;
  auto direct = cpd_nonrigid(x, y, o);
  o.kernel = GaussKernel::kLowRank;
  o.low_rank = 60;  // full rank: the Nystroem factor is exact
  auto full = cpd_nonrigid(x, y, o);
  o.low_rank = 20;
  auto low = cpd_nonrigid(x, y, o);
  ASSERT_TRUE(direct && full && low);
  // Same up to the eigenvalues the factor drops (< 1e-10 of the largest).
  EXPECT_LT((direct->transformed - full->transformed).cwiseAbs().maxCoeff(), 5e-3);
  EXPECT_LT((direct->transformed - low->transformed).rowwise().norm().maxCoeff(), 0.05);
}

INSTANTIATE_TEST_SUITE_P(TwoAndThreeD, CpdDim, ::testing::Values(2, 3));

TEST(Cpd, StopsOnTheIterationCapAndReportsIt) {
  const Eigen::MatrixXd y = letter_like(50, 2, 6);
  const Eigen::MatrixXd x = y.rowwise() + Eigen::RowVector2d(1, 2);
  CpdOptions o;
  o.max_iterations = 3;
  o.tolerance = 0.0;
  auto res = cpd_rigid(x, y, o);
  ASSERT_TRUE(res.has_value());
  EXPECT_EQ(res->iterations, 3);
  EXPECT_EQ(res->stop, CpdStop::kIterations);
}

TEST(Cpd, DegenerateInputsAreErrorsOrSafe) {
  const Eigen::MatrixXd y = letter_like(20, 2, 7);
  EXPECT_FALSE(cpd_rigid(Eigen::MatrixXd(0, 2), y).has_value());
  EXPECT_FALSE(cpd_rigid(y, Eigen::MatrixXd(0, 2)).has_value());
  EXPECT_FALSE(cpd_rigid(y, Eigen::MatrixXd::Zero(20, 3)).has_value());
  Eigen::MatrixXd nan = y;
  nan(3, 1) = std::nan("");
  EXPECT_FALSE(cpd_rigid(nan, y).has_value());
  CpdOptions bad;
  bad.w = 1.0;
  EXPECT_FALSE(cpd_rigid(y, y, bad).has_value());
  // Identical points: a translation, finite.
  const Eigen::MatrixXd same = Eigen::MatrixXd::Constant(10, 2, 2.0);
  const Eigen::MatrixXd src = Eigen::MatrixXd::Constant(5, 2, -1.0);
  EXPECT_FALSE(cpd_affine(same, src).has_value());  // rank-0 source: a clear error, not a NaN
  auto check = [](const auto& res) {
    ASSERT_TRUE(res.has_value());
    EXPECT_TRUE(res->transformed.allFinite());
    EXPECT_LT((res->transformed.rowwise() - Eigen::RowVector2d(2, 2)).norm(), 1e-8);
  };
  check(cpd_rigid(same, src));
  check(cpd_nonrigid(same, src));
  // Every point the same: nothing to fit, the shift (here 0) for each transformation.
  const Eigen::MatrixXd one_place = Eigen::MatrixXd::Constant(6, 2, 1.5);
  auto rigid0 = cpd_rigid(one_place, one_place.topRows(3));
  auto nonrigid0 = cpd_nonrigid(one_place, one_place.topRows(3));
  ASSERT_TRUE(rigid0 && nonrigid0);
  EXPECT_EQ(rigid0->stop, CpdStop::kDegenerate);
  EXPECT_EQ(nonrigid0->stop, CpdStop::kDegenerate);
  EXPECT_LT((nonrigid0->apply(one_place) - one_place).norm(), 1e-12);
  // One point each.
  auto one = cpd_rigid(Eigen::MatrixXd::Constant(1, 2, 1.0), Eigen::MatrixXd::Constant(1, 2, 0.0));
  ASSERT_TRUE(one.has_value());
  EXPECT_TRUE(one->transformed.allFinite());
  // Collinear source for affine: an error naming the problem.
  Eigen::MatrixXd line(10, 2);
  for (int i = 0; i < 10; ++i) line.row(i) << i, 2 * i;
  auto aff = cpd_affine(letter_like(10, 2, 8), line);
  ASSERT_FALSE(aff.has_value());
  EXPECT_NE(aff.error().message.find("collinear"), std::string::npos);
}

// --- The benchmark's problems (support/cpd_problems.hpp, shared with bench_skill) are solved to
// the accuracy it reports ---

TEST(CpdBench, RigidProblemIsSolvedWithTheRuntimeOptions) {
  const sai::bench::SimilarityProblem b = sai::bench::similarity_problem();
  auto res = cpd_rigid(b.x, b.y, sai::bench::runtime_cpd_options());
  ASSERT_TRUE(res.has_value()) << res.error().message;
  EXPECT_EQ(res->stop, CpdStop::kConverged);
  EXPECT_NEAR(res->scale, b.scale, 0.005);
  EXPECT_LT((res->rotation - b.rotation).norm(), 0.005);
  EXPECT_LT((res->translation - b.translation).norm(), 0.02);
  // Residuals at the noise level (0.05 cm per axis: mean norm ~0.063).
  EXPECT_LT((res->transformed - b.x).rowwise().norm().mean(), 0.08);
  // The coarse levels ran the wide iterations; the full-resolution path gives the same answer.
  EXPECT_GT(res->coarse_iterations, 0);
  // The run-time options (coarse-to-fine) against plain full-resolution EM: the same answer, to
  // well within the accuracy above.
  CpdOptions plain = sai::bench::runtime_cpd_options();
  plain.coarse_levels = 0;
  plain.accelerate = false;
  auto ref = cpd_rigid(b.x, b.y, plain);
  ASSERT_TRUE(ref.has_value());
  EXPECT_EQ(ref->stop, CpdStop::kConverged);
  EXPECT_NEAR(res->scale, ref->scale, 1e-4);
  EXPECT_LT((res->rotation - ref->rotation).norm(), 1e-4);
  EXPECT_LT((res->translation - ref->translation).norm(), 1e-3);
}

TEST(CpdBench, NonRigidProblemIsSolvedWithTheRuntimeOptionsAndBothKernels) {
  auto [x, y] = sai::bench::deformation_problem();
  CpdOptions o = sai::bench::runtime_cpd_options();
  const double before = (y - x).rowwise().norm().mean();
  Eigen::MatrixXd results[2];
  for (GaussKernel kernel : {GaussKernel::kDirect, GaussKernel::kLowRank}) {
    o.kernel = kernel;
    auto res = cpd_nonrigid(x, y, o);
    ASSERT_TRUE(res.has_value()) << res.error().message;
    EXPECT_EQ(res->stop, CpdStop::kConverged);
    const double after = set_distance(res->transformed, x);
    EXPECT_LT(after, 0.1) << "before " << before;  // the deformation is 0.7 cm on average
    EXPECT_LT((res->transformed - x).rowwise().norm().mean(), 0.5 * before);
    results[kernel == GaussKernel::kLowRank] = res->transformed;
  }
  EXPECT_LT((results[0] - results[1]).rowwise().norm().maxCoeff(), 0.02);
}

// --- Coarse-to-fine (CpdOptions::coarse_levels) ---------------------------------------------

// 200 source points (so both coarse levels, every 4th and every 2nd point, are used), a map with
// scale 0.8, noise 0.1 per axis and 20 outliers in a box.
struct NoisyProblem {
  Eigen::MatrixXd x, y, linear;
};

NoisyProblem noisy_problem(int d, bool curve, bool affine) {
  NoisyProblem p;
  p.y = curve ? letter_like(200, d, 2) : cloud(200, d, 3);
  p.linear = 0.8 * rotation(d, -0.4);
  if (affine) p.linear(0, 1) += 0.3;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::uniform_real_distribution<double> box(-15.0, 15.0);
  p.x.resize(220, d);
  p.x.topRows(200) = (p.y * p.linear.transpose()).rowwise() + Eigen::RowVectorXd::Constant(d, 3.0);
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < d; ++j) p.x(i, j) += noise(rng);
  for (int i = 200; i < 220; ++i)
    for (int j = 0; j < d; ++j) p.x(i, j) = box(rng);
  return p;
}

// A rigid or affine registration through what both results have (linear map, translation, the
// common fit), so the coarse-to-fine and SQUAREM tests run both.
struct LinearResult : CpdFit {
  Eigen::MatrixXd linear;
  Eigen::VectorXd translation;
  Eigen::MatrixXd applied;  // apply(source)
};

Result<LinearResult> register_linear(bool affine, const Eigen::MatrixXd& x,
                                     const Eigen::MatrixXd& y, const CpdOptions& o) {
  LinearResult out;
  auto take = [&](const auto& r) -> Result<LinearResult> {
    if (!r) return std::unexpected(r.error());
    static_cast<CpdFit&>(out) = *r;
    out.linear = r->linear();
    out.translation = r->translation;
    out.applied = r->apply(y);
    return out;
  };
  return affine ? take(cpd_affine(x, y, o)) : take(cpd_rigid(x, y, o));
}

// Outlier weight 0.1, run to tolerance 1e-10 (the fixed point, for comparing two EM paths).
CpdOptions to_fixed_point(int max_iterations) {
  CpdOptions o;
  o.w = 0.1;
  o.max_iterations = max_iterations;
  o.tolerance = 1e-10;
  return o;
}

TEST_P(CpdDim, CoarseToFineConvergesToTheFullResolutionFixedPoint) {
  // Rigid on the curve; affine on the curve in 2-D and on the cloud in 3-D (an affine map of the
  // 3-D curve, nearly planar, is ill-posed either way).
  const int d = GetParam();
  for (bool affine : {false, true}) {
    const NoisyProblem p = noisy_problem(d, !(affine && d == 3), affine);
    CpdOptions o = to_fixed_point(1000);  // both run to the fixed point
    o.accelerate = false;                 // coarse-to-fine alone (SQUAREM: the next test)
    o.coarse_levels = 0;
    auto plain = register_linear(affine, p.x, p.y, o);
    o.coarse_levels = 2;
    auto coarse = register_linear(affine, p.x, p.y, o);
    ASSERT_TRUE(plain && coarse);
    EXPECT_EQ(plain->coarse_iterations, 0);
    EXPECT_GT(coarse->coarse_iterations, 0);
    EXPECT_EQ(coarse->stop, CpdStop::kConverged);
    EXPECT_EQ(coarse->transformed.rows(), p.y.rows());
    EXPECT_LT((coarse->linear - plain->linear).norm(), 1e-6 * plain->linear.norm())
        << "affine " << affine;
    EXPECT_LT((coarse->translation - plain->translation).norm(),
              1e-6 * (1.0 + plain->translation.norm()));
    EXPECT_NEAR(coarse->sigma2, plain->sigma2, 1e-5 * plain->sigma2);
    EXPECT_LT((coarse->transformed - plain->transformed).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_LT((coarse->transformed - coarse->applied).norm(), 1e-9);
    EXPECT_LT((coarse->linear - p.linear).norm(), 0.02) << "affine " << affine;
  }
}

TEST_P(CpdDim, SquaremReachesTheSameFixedPoint) {
  // Everything on against plain full-resolution EM, both to tolerance 1e-10. Plain
  // EM itself stops about step / (1 - rate) short of the fixed point, so 1e-5 relative.
  const int d = GetParam();
  for (bool affine : {false, true}) {
    const NoisyProblem p = noisy_problem(d, !(affine && d == 3), affine);
    CpdOptions o = to_fixed_point(2000);
    o.accelerate = true;  // off by default (see cpd.hpp)
    auto fast = register_linear(affine, p.x, p.y, o);
    o.accelerate = false;
    o.coarse_levels = 0;
    auto plain = register_linear(affine, p.x, p.y, o);
    ASSERT_TRUE(plain && fast);
    EXPECT_EQ(fast->stop, CpdStop::kConverged);
    EXPECT_LT((fast->linear - plain->linear).norm(), 1e-5 * plain->linear.norm())
        << "affine " << affine;
    EXPECT_LT((fast->translation - plain->translation).norm(),
              1e-5 * (1.0 + plain->translation.norm()));
    EXPECT_NEAR(fast->sigma2, plain->sigma2, 1e-4 * plain->sigma2);
    EXPECT_LE(fast->objective, plain->objective + 1e-8 * std::abs(plain->objective));
    EXPECT_LT((fast->transformed - fast->applied).norm(), 1e-9);
    if (affine) {
      EXPECT_LT(fast->iterations, plain->iterations);  // slow EM: SQUAREM pays most
    }
  }
}

TEST_P(CpdDim, CoarseToFineAndSquaremLeaveNonRigidUnchanged) {
  const int d = GetParam();
  const NoisyProblem p = noisy_problem(d, true, false);
  CpdOptions o;
  o.w = 0.1;
  o.max_iterations = 40;
  o.accelerate = true;
  auto fast = cpd_nonrigid(p.x, p.y, o);
  o.coarse_levels = 0;
  o.accelerate = false;
  auto plain = cpd_nonrigid(p.x, p.y, o);
  ASSERT_TRUE(plain && fast);
  EXPECT_EQ(fast->coarse_iterations, 0);
  EXPECT_EQ(fast->iterations, plain->iterations);
  EXPECT_EQ((fast->transformed - plain->transformed).cwiseAbs().maxCoeff(), 0.0);
}

TEST(CpdSquarem, EveryStopGivesAnEmStepsSimilarity) {
  // Whatever the iteration cap (including a stop right after an extrapolation), the rigid result
  // is a similarity from an M-step, consistent with transformed / apply.
  const sai::bench::SimilarityProblem b = sai::bench::similarity_problem();
  CpdOptions o = sai::bench::runtime_cpd_options();
  o.coarse_levels = 0;
  o.accelerate = true;
  for (int cap = 1; cap <= 30; ++cap) {
    o.max_iterations = cap;
    auto res = cpd_rigid(b.x, b.y, o);
    ASSERT_TRUE(res.has_value());
    const Eigen::Matrix2d rot = res->rotation;
    EXPECT_LT((rot * rot.transpose() - Eigen::Matrix2d::Identity()).norm(), 1e-12) << cap;
    EXPECT_NEAR(rot.determinant(), 1.0, 1e-12) << cap;
    EXPECT_LT((res->transformed - res->apply(b.y)).norm(), 1e-9) << cap;
    EXPECT_TRUE(std::isfinite(res->sigma2) && res->sigma2 > 0.0) << cap;
  }
}

TEST(CpdCoarse, StoppingOnACoarseLevelReturnsTheFullSourceTransformed) {
  const NoisyProblem p = noisy_problem(2, true, false);
  CpdOptions o;
  o.w = 0.1;
  o.max_iterations = 3;  // still on the every-4th-point level
  auto res = cpd_rigid(p.x, p.y, o);
  ASSERT_TRUE(res.has_value());
  EXPECT_EQ(res->stop, CpdStop::kIterations);
  EXPECT_EQ(res->iterations, 3);
  EXPECT_EQ(res->coarse_iterations, 3);
  ASSERT_EQ(res->transformed.rows(), p.y.rows());
  EXPECT_LT((res->transformed - res->apply(p.y)).norm(), 1e-9);
}

TEST(CpdCoarse, SmallSetsRunAtFullResolution) {
  // Fewer than 2 x 32 points in either set: no coarse level.
  const Eigen::MatrixXd y = letter_like(60, 2, 15);
  const Eigen::MatrixXd x = y.rowwise() + Eigen::RowVector2d(0.5, 1.0);
  auto res = cpd_rigid(x, y);
  ASSERT_TRUE(res.has_value());
  EXPECT_EQ(res->coarse_iterations, 0);
}

TEST(CpdCoarse, BadCoarseOptionsAreErrorsNamingThem) {
  const Eigen::MatrixXd y = letter_like(20, 2, 14);
  for (int levels : {-1, 9}) {
    CpdOptions o;
    o.coarse_levels = levels;
    auto res = cpd_rigid(y, y, o);
    ASSERT_FALSE(res.has_value());
    EXPECT_NE(res.error().message.find("coarse_levels"), std::string::npos) << res.error().message;
  }
  for (double sw : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    CpdOptions o;
    o.coarse_switch = sw;
    auto res = cpd_rigid(y, y, o);
    ASSERT_FALSE(res.has_value());
    EXPECT_NE(res.error().message.find("coarse_switch"), std::string::npos) << res.error().message;
  }
}

// --- The truncated, vectorised E-step --------------------------------------------------------

TEST(CpdEStep, TruncationChangesTheResultByLessThanItsBound) {
  const sai::bench::SimilarityProblem b = sai::bench::similarity_problem();
  CpdOptions o;
  o.w = 0.1;
  o.max_iterations = 60;
  o.tolerance = 0.0;  // same number of iterations for both
  o.truncation = 0.0;
  auto exact = cpd_rigid(b.x, b.y, o);
  o.truncation = 1e-12;
  auto truncated = cpd_rigid(b.x, b.y, o);
  ASSERT_TRUE(exact && truncated);
  EXPECT_LT((exact->transformed - truncated->transformed).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_NEAR(exact->sigma2, truncated->sigma2, 1e-9 * exact->sigma2);
  auto [x, y] = sai::bench::deformation_problem();
  o.truncation = 0.0;
  auto nr_exact = cpd_nonrigid(x, y, o);
  o.truncation = 1e-12;
  auto nr_truncated = cpd_nonrigid(x, y, o);
  ASSERT_TRUE(nr_exact && nr_truncated);
  EXPECT_LT((nr_exact->transformed - nr_truncated->transformed).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(CpdEStep, ObjectiveMatchesAScalarReferenceIn2DAnd3D) {
  // One iteration: the objective is the negative log-likelihood at the initial sigma^2 and T(Y) =
  // Y, here recomputed with std::exp term by term.
  for (int d : {2, 3}) {
    const Eigen::MatrixXd y = letter_like(37, d, 11);  // odd sizes: the kernels' scalar tails
    Eigen::MatrixXd x = (y * rotation(d, 0.3).transpose()).array() + 0.5;
    x.conservativeResize(41, d);
    x.bottomRows(4) = cloud(4, d, 12);
    for (double w : {0.0, 0.2}) {
      CpdOptions o;
      o.w = w;
      o.max_iterations = 1;
      auto res = cpd_rigid(x, y, o);
      ASSERT_TRUE(res.has_value());
      const double n = x.rows(), m = y.rows();
      double sigma2 = 0.0;
      for (int i = 0; i < n; ++i) sigma2 += (y.rowwise() - x.row(i)).rowwise().squaredNorm().sum();
      sigma2 /= d * m * n;
      const double c = std::pow(2.0 * std::numbers::pi * sigma2, 0.5 * d) * w / (1.0 - w) * m / n;
      double nll = 0.5 * n * d * std::log(sigma2);
      for (int i = 0; i < n; ++i) {
        double s = c;
        for (int j = 0; j < m; ++j)
          s += std::exp(-(x.row(i) - y.row(j)).squaredNorm() / (2 * sigma2));
        nll -= std::log(s);
      }
      EXPECT_NEAR(res->objective, nll, 1e-12 * std::abs(nll)) << "D = " << d << ", w = " << w;
    }
  }
}

TEST(CpdEStep, AFarPointGivesFiniteResults) {
  // A target 1e4 cm away: once sigma has shrunk, every Gauss term of its row underflows in a
  // naive E-step (0/0 with w = 0); rows are scaled by their largest term, so nothing is NaN.
  const Eigen::MatrixXd y = letter_like(60, 2, 13);
  Eigen::MatrixXd x = y.rowwise() + Eigen::RowVector2d(0.5, -0.3);
  x.conservativeResize(61, 2);
  x.row(60) << 1e4, 1e4;
  for (double w : {0.0, 0.1}) {
    CpdOptions o;
    o.w = w;
    o.max_iterations = 200;
    auto check = [](const auto& res) {
      ASSERT_TRUE(res.has_value()) << res.error().message;
      EXPECT_TRUE(res->transformed.allFinite());
      EXPECT_TRUE(std::isfinite(res->objective));
      EXPECT_TRUE(std::isfinite(res->sigma2));
    };
    check(cpd_rigid(x, y, o));
    check(cpd_nonrigid(x, y, o));
  }
}

TEST(CpdEStep, BadTruncationIsAnError) {
  const Eigen::MatrixXd y = letter_like(20, 2, 14);
  CpdOptions o;
  o.truncation = 1.0;
  EXPECT_FALSE(cpd_rigid(y, y, o).has_value());
  o.truncation = -1e-3;
  EXPECT_FALSE(cpd_rigid(y, y, o).has_value());
}

}  // namespace
}  // namespace sai::host::skill
