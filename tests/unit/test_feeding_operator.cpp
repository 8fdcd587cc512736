// The 3-D feeding task's scripted operator (host/skill/feeding_operator.hpp); the importer of
// recordings is tested in test_record_import.cpp.
#include "host/skill/feeding_operator.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "host/skill/demo_io.hpp"
#include "tools/client/trajectory.hpp"

namespace {

using namespace sai::host::skill;
namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("sai_feeding_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

TEST(MinJerk, Profile) {
  EXPECT_DOUBLE_EQ(min_jerk(0.0), 0.0);
  EXPECT_DOUBLE_EQ(min_jerk(1.0), 1.0);
  EXPECT_NEAR(min_jerk(0.5), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(min_jerk(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(min_jerk(2.0), 1.0);
  for (double u = 0.0; u < 1.0; u += 0.01) EXPECT_LE(min_jerk(u), min_jerk(u + 0.01));
}

TEST(MinJerk, ViaPointEndpointsRestAndContinuity) {
  const Eigen::Vector3d a(0.75, -0.40, 0.58), v(0.69, -0.30, 0.74), b(0.60, -0.20, 0.62);
  const double T = 2.0, tv = 0.9, h = 1e-4;
  const std::vector<double> t = {0.0, h, 2 * h, tv - h, tv, tv + h, T - 2 * h, T - h, T};
  const Eigen::MatrixXd p = min_jerk_via(a, v, b, tv, T, t);
  EXPECT_LT((p.row(0).transpose() - a).norm(), 1e-12);
  EXPECT_LT((p.row(4).transpose() - v).norm(), 1e-9);
  EXPECT_LT((p.row(8).transpose() - b).norm(), 1e-9);
  // Zero velocity and acceleration at both ends (finite differences).
  const Eigen::Vector3d v0 = (p.row(1) - p.row(0)).transpose() / h;
  const Eigen::Vector3d vT = (p.row(8) - p.row(7)).transpose() / h;
  EXPECT_LT(v0.norm(), 1e-3);
  EXPECT_LT(vT.norm(), 1e-3);
  const Eigen::Vector3d acc0 = (p.row(2) - 2 * p.row(1) + p.row(0)).transpose() / (h * h);
  EXPECT_LT(acc0.norm(), 0.05);
  // Passes the via-point moving (not a stop-and-go), with a continuous velocity.
  const Eigen::Vector3d vl = (p.row(4) - p.row(3)).transpose() / h;
  const Eigen::Vector3d vr = (p.row(5) - p.row(4)).transpose() / h;
  EXPECT_GT(vl.norm(), 0.05);
  EXPECT_LT((vl - vr).norm(), 1e-3);
}

TEST(FeedingOperator, SeededDeterministicAndVariable) {
  const FeedingScene scene = default_feeding_scene();
  ASSERT_EQ(scene.destinations.size(), 3u);
  OperatorOptions o;
  o.per_destination = 5;
  o.seed = 7;
  auto a = generate_feeding_reaches(scene, o);
  auto b = generate_feeding_reaches(scene, o);
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE(b);
  ASSERT_EQ(a->size(), 15u);
  for (size_t i = 0; i < a->size(); ++i) {
    ASSERT_EQ((*a)[i].positions.rows(), (*b)[i].positions.rows());
    EXPECT_EQ((*a)[i].positions, (*b)[i].positions) << "reach " << i;
  }
  o.seed = 8;
  auto c = generate_feeding_reaches(scene, o);
  ASSERT_TRUE(c);
  EXPECT_GT(((*a)[0].end - (*c)[0].end).norm(), 1e-4);

  for (const auto& r : *a) {
    const Eigen::Index n = r.positions.rows();
    ASSERT_GT(n, 100);
    EXPECT_NEAR(r.t.back(), r.duration_s, 1e-9);
    EXPECT_EQ(r.positions.cols(), 3);
    // The ends are exact (the noise window vanishes there) and at rest.
    EXPECT_LT((r.positions.row(0).transpose() - r.start).norm(), 1e-12);
    EXPECT_LT((r.positions.row(n - 1).transpose() - r.end).norm(), 1e-9);
    const double dt = r.t[1] - r.t[0];
    EXPECT_LT((r.positions.row(1) - r.positions.row(0)).norm() / dt, 2e-3);
    // The lift: the via-point is well above both ends; the path goes up to near it.
    EXPECT_GT(r.via.z(), std::max(r.start.z(), r.end.z()) + 0.05);
    EXPECT_GT(r.positions.col(2).maxCoeff(), std::max(r.start.z(), r.end.z()) + 0.05);
    // Inside the Movo gateway's workspace box.
    EXPECT_GT(r.positions.col(2).minCoeff(), 0.3);
  }
  // Human-like variability within a destination: durations, end points and via-points differ by
  // millimetres to centimetres, not metres.
  for (int d = 0; d < 3; ++d) {
    const Reach& r0 = (*a)[static_cast<size_t>(d * 5)];
    for (int i = 1; i < 5; ++i) {
      const Reach& ri = (*a)[static_cast<size_t>(d * 5 + i)];
      EXPECT_EQ(ri.destination, r0.destination);
      EXPECT_NE(ri.duration_s, r0.duration_s);
      EXPECT_GT((ri.end - r0.end).norm(), 1e-4);
      EXPECT_LT((ri.end - r0.end).norm(), 0.12);
      EXPECT_LT((ri.via - r0.via).norm(), 0.2);
    }
  }
  // Destinations are apart by more than the jitter.
  EXPECT_GT(((*a)[0].end - (*a)[5].end).norm(), 0.1);
  EXPECT_GT(((*a)[5].end - (*a)[10].end).norm(), 0.1);
}

TEST(FeedingOperator, OnlySelectsWithoutChangingTheReaches) {
  const FeedingScene scene = default_feeding_scene();
  OperatorOptions o;
  o.per_destination = 2;
  auto all = generate_feeding_reaches(scene, o);
  o.only = {"cup_b"};
  auto some = generate_feeding_reaches(scene, o);
  ASSERT_TRUE(all && some);
  ASSERT_EQ(some->size(), 2u);
  EXPECT_EQ((*some)[0].destination, "cup_b");
  EXPECT_EQ((*some)[1].positions, (*all)[3].positions);
  o.only = {"spoon"};
  auto bad = generate_feeding_reaches(scene, o);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("unknown destination 'spoon'"), std::string::npos);
  o.only.clear();
  o.per_destination = 0;
  EXPECT_FALSE(generate_feeding_reaches(scene, o));
}

TEST(FeedingOperator, CsvIsWhatSaictlStreams) {
  TempDir tmp;
  OperatorOptions o;
  o.per_destination = 1;
  auto r = generate_feeding_reaches(default_feeding_scene(), o);
  ASSERT_TRUE(r);
  const fs::path f = tmp.path() / "reach.csv";
  ASSERT_TRUE(write_reach_csv(r->front(), f));
  auto traj = sai::client::load_trajectory(f, 0, sai::client::PlaneMapping{});
  ASSERT_TRUE(traj) << traj.error().message;
  ASSERT_EQ(traj->size(), static_cast<size_t>(r->front().positions.rows()));
  for (size_t i = 0; i < traj->size(); i += 17) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR((*traj)[i].position[static_cast<size_t>(k)],
                  r->front().positions(static_cast<Eigen::Index>(i), k), 1e-6);
    }
    EXPECT_NEAR((*traj)[i].t, r->front().t[i], 1e-4);
  }
}

}  // namespace
