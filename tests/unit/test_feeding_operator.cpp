// The 3-D feeding task's scripted operator and telemetry importer (host/skill/feeding_operator.hpp,
// record_import.hpp).
#include "host/skill/feeding_operator.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "host/skill/demo_io.hpp"
#include "host/skill/record_import.hpp"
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

// A synthetic `saictl record` file: TimingStats and RobotState lines; the right arm's goal holds
// at `a` for 1 s, moves linearly to `b` over 1 s, then holds; the end effector follows with a
// first-order lag. Stamps 4 ms apart.
std::string state_line(double t, const Eigen::Vector3d& ee, bool goal, const Eigen::Vector3d& g,
                       bool held = false) {
  char buf[1200];
  std::snprintf(
      buf, sizeof(buf),
      "{\"header\":{\"stampNs\":\"%lld\",\"seq\":\"1\",\"source\":\"sai-rt\",\"version\":1},"
      "\"robotState\":{\"robot\":\"movo\",\"arms\":[{\"arm\":\"left\",\"eePose\":{\"position\":"
      "{\"x\":0.85,\"y\":0.49,\"z\":0.52}},\"servoStampNs\":\"%lld\"},{\"arm\":\"right\","
      "\"state\":\"%s\",\"reason\":\"%s\",\"position\":[0.5,1.77,0,-2.94,0,-3.15,0],"
      "\"eePose\":{\"position\":{\"x\":%.6f,\"y\":%.6f,\"z\":%.6f},\"orientation\":{\"w\":1}},"
      "\"servoStampNs\":\"%lld\"%s%.6f,\"y\":%.6f,\"z\":%.6f}},\"goalActive\":%s}],"
      "\"hostLinkOk\":true}}",
      static_cast<long long>(t * 1e9), static_cast<long long>(t * 1e9),
      held ? "SAFETY_HOLD" : "SAFETY_ENABLED", held ? "user-hold" : "none", ee.x(), ee.y(), ee.z(),
      static_cast<long long>(t * 1e9), ",\"goal\":{\"position\":{\"x\":", g.x(), g.y(), g.z(),
      goal ? "true" : "false");
  return buf;
}

// `lag_s`: the first-order lag's time constant; [pause_from, pause_to): the end effector stands
// still (a VM stall, the planner creeping) while the stamps go on.
fs::path write_recording(const fs::path& f, bool with_goal = true, double hold_at = 1e9,
                         double lag_s = 0.1, double pause_from = 1e9, double pause_to = 1e9) {
  std::ofstream os(f);
  const Eigen::Vector3d a(0.75, -0.40, 0.58), b(0.60, -0.20, 0.62);
  Eigen::Vector3d ee = a;
  for (int i = 0; i <= 1000; ++i) {
    const double t = 100.0 + i * 0.004;
    const double u = std::clamp((t - 101.0) / 1.0, 0.0, 1.0);
    const Eigen::Vector3d g = a + u * (b - a);
    if (t < pause_from || t >= pause_to) ee += (g - ee) * (0.004 / lag_s);
    if (i % 250 == 0) os << "{\"header\":{\"seq\":\"3\"},\"timing\":{\"servoCycles\":\"1000\"}}\n";
    os << state_line(t, ee, with_goal && t > 100.2, g, t >= hold_at) << "\n";
  }
  return f;
}

TEST(ImportRecord, TrimsToTheReachAndResamples) {
  TempDir tmp;
  const fs::path f = write_recording(tmp.path() / "rec.jsonl");
  ImportOptions o;
  auto tr = import_record(f, o);
  ASSERT_TRUE(tr) << tr.error().message;
  ASSERT_EQ(tr->cols(), 3);
  // Starts just before the goal leaves the plateau (t = 101 s) at the start, in cm...
  EXPECT_NEAR((*tr)(0, 0), 75.0, 0.05);
  EXPECT_NEAR((*tr)(0, 1), -40.0, 0.05);
  // ...and ends once the arm has settled (within 1.5 s of the last goal change at 102 s).
  const Eigen::Index n = tr->rows();
  EXPECT_GT(n, 100);
  EXPECT_LE(n, 1 + 250);
  EXPECT_LT((tr->row(n - 1).transpose() - Eigen::Vector3d(60, -20, 62)).norm(), 1.5);
  // dt = 0.01 s: consecutive samples at most v_max * dt apart (v_max ~ 0.25 m/s).
  for (Eigen::Index i = 1; i < n; ++i) EXPECT_LT((tr->row(i) - tr->row(i - 1)).norm(), 0.5);

  o.trim = false;
  auto whole = import_record(f, o);
  ASSERT_TRUE(whole);
  EXPECT_EQ(whole->rows(), 401);  // 4 s at 0.01 s
  o.dt_s = 0.02;
  auto coarse = import_record(f, o);
  ASSERT_TRUE(coarse);
  EXPECT_EQ(coarse->rows(), 201);
}

// A pause short of the goal is not the end of the reach: the arm (lag 0.3 s, ~5 cm behind when
// the goal stops) stands still for 0.1 s right after the last goal change, then arrives.
TEST(ImportRecord, APauseShortOfTheGoalDoesNotEndTheReach) {
  TempDir tmp;
  const fs::path f = write_recording(tmp.path() / "rec.jsonl", true, 1e9, 0.3, 102.1, 102.2);
  auto tr = import_record(f, ImportOptions{});
  ASSERT_TRUE(tr) << tr.error().message;
  const Eigen::Index n = tr->rows();
  EXPECT_LT((tr->row(n - 1).transpose() - Eigen::Vector3d(60, -20, 62)).norm(), 1.0)
      << "the reach was cut at the pause, " << n << " samples";
  EXPECT_LE(n, 1 + 250);  // still within max_tail_s (1.5 s) of the last goal change
}

TEST(ImportRecord, DemosCsvRoundTripsThroughTheReader) {
  TempDir tmp;
  const fs::path f = write_recording(tmp.path() / "rec.jsonl");
  auto tr = import_record(f, ImportOptions{});
  ASSERT_TRUE(tr);
  const fs::path csv = tmp.path() / "cup_a.csv";
  ASSERT_TRUE(write_demos_csv({*tr, *tr}, csv));
  auto demos = load_demos_csv(csv);
  ASSERT_TRUE(demos) << demos.error().message;
  ASSERT_EQ(demos->size(), 2u);
  EXPECT_EQ((*demos)[1].cols(), 3);
  EXPECT_EQ((*demos)[1].rows(), tr->rows());
  EXPECT_LT(((*demos)[1] - *tr).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_FALSE(write_demos_csv({}, csv));
}

// Recordings are protobuf JSON of sai.v1.Frame: fields this build does not know (a newer saictl;
// the protocol only adds fields) are ignored, known fields keep their meaning.
TEST(ImportRecord, FieldsOfANewerProtocolAreIgnored) {
  TempDir tmp;
  const fs::path f = write_recording(tmp.path() / "rec.jsonl");
  std::ifstream is(f);
  std::string line, text;
  while (std::getline(is, line)) {
    const auto p = line.find("\"goalActive\"");
    if (p != std::string::npos) line.insert(p, "\"futureField\":{\"x\":1},");
    text += line + "\n";
  }
  is.close();
  const fs::path g = tmp.path() / "newer.jsonl";
  std::ofstream(g) << text;
  auto a = import_record(f, ImportOptions{});
  auto b = import_record(g, ImportOptions{});
  ASSERT_TRUE(a && b) << (b ? "" : b.error().message);
  ASSERT_EQ(a->rows(), b->rows());
  EXPECT_EQ((*a - *b).cwiseAbs().maxCoeff(), 0.0);
}

std::string import_error(const fs::path& f, const ImportOptions& o = ImportOptions{}) {
  auto r = import_record(f, o);
  return r ? std::string() : r.error().message;
}

TEST(ImportRecord, BadInputGivesClearErrors) {
  TempDir tmp;
  const fs::path good = write_recording(tmp.path() / "good.jsonl");
  std::string line;
  std::ifstream is(good);
  std::vector<std::string> lines;
  while (std::getline(is, line)) lines.push_back(line);
  auto write = [&](const std::string& name, std::vector<std::string> ls) {
    const fs::path p = tmp.path() / name;
    std::ofstream os(p);
    for (const auto& l : ls) os << l << "\n";
    return p;
  };
  // A line cut off mid-write (saictl killed): names the line, says why (protobuf's JSON parser)
  // and how to repair the recording; the message is one line.
  {
    auto ls = lines;
    ls[5] = ls[5].substr(0, ls[5].size() / 2);
    const std::string e = import_error(write("cut.jsonl", ls));
    EXPECT_NE(e.find("line 6: not valid JSON"), std::string::npos) << e;
    EXPECT_NE(e.find("cut off mid-line"), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  {
    auto ls = lines;
    ls.back() = ls.back().substr(0, 40);
    const std::string e = import_error(write("tail.jsonl", ls));
    EXPECT_NE(e.find("line " + std::to_string(ls.size()) + ": not valid JSON"), std::string::npos)
        << e;
  }
  {
    auto ls = lines;
    ls[2] = "not json at all";
    const std::string e = import_error(write("garbage.jsonl", ls));
    EXPECT_NE(e.find("line 3"), std::string::npos) << e;
    EXPECT_NE(e.find("not valid JSON"), std::string::npos) << e;
  }
  {
    auto ls = lines;
    ls[1] += "}";
    EXPECT_NE(import_error(write("trailing.jsonl", ls)).find("line 2: not valid JSON"),
              std::string::npos);
  }
  {
    auto ls = lines;
    ls[1] = "[1, 2]";
    EXPECT_NE(import_error(write("array.jsonl", ls)).find("line 2: not valid JSON"),
              std::string::npos);
  }
  {
    ImportOptions o;
    o.arm = "middle";
    const std::string e = import_error(good, o);
    EXPECT_NE(e.find("no arm 'middle'"), std::string::npos) << e;
    EXPECT_NE(e.find("left, right"), std::string::npos) << e;
  }
  {
    auto ls = lines;
    const auto p = ls[7].find("\"eePose\":{\"position\":{\"x\":0.7");
    ASSERT_NE(p, std::string::npos);
    ls[7].replace(p, 8, "\"eeXose\"");
    const std::string e = import_error(write("noee.jsonl", ls));
    EXPECT_NE(e.find("line 8"), std::string::npos) << e;
    EXPECT_NE(e.find("eePose"), std::string::npos) << e;
  }
  EXPECT_NE(import_error(write("timing.jsonl", {lines[0]})).find("no robotState"),
            std::string::npos);
  EXPECT_NE(import_error(tmp.path() / "missing.jsonl").find("cannot open"), std::string::npos);
  const fs::path nogoal = write_recording(tmp.path() / "nogoal.jsonl", false);
  EXPECT_NE(import_error(nogoal).find("never had an active goal"), std::string::npos);
  ImportOptions raw;
  raw.trim = false;
  EXPECT_EQ(import_error(nogoal, raw), "");
  // A hold in the middle of the reach (lease expired, host link lost): incomplete.
  {
    const fs::path held = write_recording(tmp.path() / "held.jsonl", true, 101.5);
    const std::string e = import_error(held);
    EXPECT_NE(e.find("SAFETY_HOLD (reason 'user-hold')"), std::string::npos) << e;
    EXPECT_NE(e.find("record it again"), std::string::npos) << e;
    ImportOptions lax;
    lax.require_enabled = false;
    EXPECT_EQ(import_error(held, lax), "");
  }
  // Only the plateau recorded: the reach is missing.
  {
    std::vector<std::string> ls(lines.begin(), lines.begin() + 240);
    EXPECT_NE(import_error(write("plateau.jsonl", ls)).find("never left"), std::string::npos);
  }
}

}  // namespace
