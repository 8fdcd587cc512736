// The CPD benchmark problems (bench/bench_skill.cpp), shared with tests/unit/test_cpd.cpp, which
// checks that they are solved to the accuracy the benchmark reports: letter N, demonstration 0,
// of letters2d resampled to points equally spaced along the path (as Skill-CPD's Delta_d
// resampling does; a polyline N when the data are not there), then a known similarity or a smooth
// deformation, with 0.05 cm noise per axis; and the run-time CPD options without the time budget.
#pragma once

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "host/skill/cpd.hpp"
#include "host/skill/demo_io.hpp"
#include "host/skill/skill_config.hpp"
#include "tests/support/data_dir.hpp"

namespace sai::bench {

inline Eigen::MatrixXd letter_n(int m) {
  const std::filesystem::path file = test::letters_dir() / "N.csv";
  Eigen::MatrixXd p;
  if (auto demos = host::skill::load_demos_csv(file); demos && !demos->empty()) {
    p = demos->front().leftCols(2);
  } else {
    p.resize(4, 2);  // a polyline N, 10 cm x 8 cm
    p << -4, -5, -4, 5, 4, -5, 4, 5;
  }
  std::vector<double> s(static_cast<std::size_t>(p.rows()), 0.0);
  for (int i = 1; i < p.rows(); ++i) s[i] = s[i - 1] + (p.row(i) - p.row(i - 1)).norm();
  Eigen::MatrixXd out(m, 2);
  int j = 0;
  for (int i = 0; i < m; ++i) {
    const double t = s.back() * i / (m - 1);
    while (j + 2 < p.rows() && s[j + 1] < t) ++j;
    const double a = s[j + 1] > s[j] ? std::clamp((t - s[j]) / (s[j + 1] - s[j]), 0.0, 1.0) : 0.0;
    out.row(i) = (1 - a) * p.row(j) + a * p.row(j + 1);
  }
  return out;
}

struct SimilarityProblem {
  Eigen::MatrixXd x, y;  // target, source (x = s R y + t + noise)
  Eigen::Matrix2d rotation = Eigen::Rotation2Dd(0.5).toRotationMatrix();
  double scale = 1.2;
  Eigen::Vector2d translation{3.0, -2.0};
};

inline SimilarityProblem similarity_problem() {
  SimilarityProblem b;
  b.y = letter_n(200);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.05);  // cm
  b.x = (b.scale * b.y * b.rotation.transpose()).rowwise() + b.translation.transpose();
  for (int i = 0; i < b.x.rows(); ++i) b.x.row(i) += Eigen::RowVector2d(noise(rng), noise(rng));
  return b;
}

// {target x, source y}: a smooth deformation of 0.7 cm on average.
inline std::pair<Eigen::MatrixXd, Eigen::MatrixXd> deformation_problem() {
  const Eigen::MatrixXd y = letter_n(200);
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0.0, 0.05);
  Eigen::MatrixXd x = y;
  for (int i = 0; i < x.rows(); ++i) {
    x(i, 0) += 0.8 * std::sin(0.3 * y(i, 1)) + noise(rng);
    x(i, 1) += 0.6 * std::cos(0.25 * y(i, 0)) + noise(rng);
  }
  return {x, y};
}

// config/skills/skill_cpd.yaml's CPD options without the time budget (runs to convergence).
inline host::skill::CpdOptions runtime_cpd_options() {
  namespace sk = host::skill;
  auto c = sk::load_skill_config(sk::default_skill_config_path());
  sk::CpdOptions o = c ? c->params.rigid_cpd : sk::default_skill_config().params.rigid_cpd;
  o.time_budget_s = 0.0;
  return o;
}

}  // namespace sai::bench
