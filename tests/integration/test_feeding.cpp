// The 3-D feeding task's recording path end to end (issue 5 §3, scripts/feeding-demos.sh): the
// scripted operator's reaches streamed by saictl to sai-rt (simulated Movo, right arm) through
// sai-host (CURVE), recorded by sai-host in MCAP (`saictl record start/stop`), imported by
// `sai-skills import-record`; the demonstration is well-formed and follows the commanded reach.
// Two reaches, ~30 s.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "host/skill/demo_io.hpp"
#include "host/skill/feeding_operator.hpp"
#include "support/json.hpp"
#include "support/process.hpp"

namespace {

using namespace sai::host::skill;
namespace fs = std::filesystem;

const std::string kBin = SAI_BINARY_DIR;
const std::string kRobot = SAI_CONFIG_DIR "/robots/movo.yaml";

using sai::test::run_cmd;
using sai::test::slurp;

// Distance from p to the polyline through the rows of `path` (same units).
double distance_to_path(const Eigen::MatrixXd& path, const Eigen::RowVector3d& p) {
  double best = 1e300;
  for (Eigen::Index i = 0; i + 1 < path.rows(); ++i) {
    const Eigen::RowVector3d a = path.row(i), b = path.row(i + 1);
    const double ab2 = (b - a).squaredNorm();
    const double u = ab2 > 0 ? std::clamp((p - a).dot(b - a) / ab2, 0.0, 1.0) : 0.0;
    best = std::min(best, (a + u * (b - a) - p).norm());
  }
  return best;
}

// Copies `from` to `to` with every occurrence of each `what` replaced by its `with`; false if a
// `what` does not occur or the copy cannot be written.
bool write_with(const fs::path& from, const fs::path& to,
                const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string text = slurp(from);
  for (const auto& [what, with] : edits) {
    std::size_t at = text.find(what);
    if (at == std::string::npos) return false;
    for (; at != std::string::npos; at = text.find(what, at + with.size())) {
      text.replace(at, what.size(), with);
    }
  }
  FILE* f = std::fopen(to.c_str(), "w");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  return std::fclose(f) == 0 && ok;
}

class Feeding : public sai::test::ProcessTest {
 protected:
  Feeding() : ProcessTest("sai_feeding_it") {}
};

TEST_F(Feeding, RecordedReachesAreWellFormedAndFollowTheCommand) {
  const std::string saictl_bin = kBin + "/tools/saictl";
  const std::string skills_bin = kBin + "/host/skill/sai-skills";
  ASSERT_TRUE(fs::exists(skills_bin)) << "build sai-skills first";
  ASSERT_EQ(run_cmd(saictl_bin + " keygen " + (dir_ / "keys/server").string()).find("wrote"), 0u);
  ASSERT_EQ(run_cmd(saictl_bin + " keygen " + (dir_ / "keys/clients/operators/op").string())
                .find("wrote"),
            0u);
  const std::string rt_ep = "ipc://" + (dir_ / "rt").string();
  const std::string op_ep = "ipc://" + (dir_ / "op").string();
  // This test is about the recording path, not the watchdogs: a stall of this VM (tens of ms,
  // sometimes more) must not hold the arm mid-reach, which the importer rightly rejects. So the
  // robot's command staleness, sai-rt's host timeout and the lease timeout are raised far above
  // any stall (copies of the shipped files with those values changed, the arm models' paths made
  // absolute) instead of retrying a reach.
  const fs::path robot = dir_ / "movo.yaml";
  const fs::path gateway = dir_ / "gateway.yaml";
  ASSERT_TRUE(write_with(kRobot, robot,
                         {{"staleness_ms: 100", "staleness_ms: 3000"},
                          {"model: jaco2.yaml", "model: " SAI_CONFIG_DIR "/robots/jaco2.yaml"}}));
  ASSERT_TRUE(write_with(SAI_CONFIG_DIR "/host/gateway.yaml", gateway,
                         {{"lease_timeout_s: 1.0", "lease_timeout_s: 10.0"}}));
  rt_.start({kBin + "/rt/sai-rt", "--robot", robot.string(), "--hal", "sim", "--duration", "0",
             "--planner", "rmrc", "--host-timeout", "10000", "--host-endpoint", rt_ep},
            dir_ / "rt.log");
  host_.start(
      {kBin + "/host/sai-host", "serve", "--robot", robot.string(), "--config", gateway.string(),
       "--keys", (dir_ / "keys").string(), "--listen", op_ep, "--rt", rt_ep},
      dir_ / "host.log");
  const std::string saictl = saictl_bin + " --connect " + op_ep + " --server-key " +
                             (dir_ / "keys/server.pub").string() + " --key " +
                             (dir_ / "keys/clients/operators/op.key").string();
  bool up = false;
  for (int i = 0; i < 50 && !up; ++i) {
    int rc = -1;
    run_cmd(saictl + " status", &rc);
    up = rc == 0;
    if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_TRUE(up) << "sai-host did not answer";

  int rc = -1;
  const std::string gen = run_cmd(skills_bin + " feeding-operator --out " + (dir_ / "op").string() +
                                      " --per-destination 1 --seed 3 --destinations cup_a,cup_c",
                                  &rc);
  ASSERT_EQ(rc, 0) << gen;
  OperatorOptions oo;
  oo.per_destination = 1;
  oo.seed = 3;
  oo.only = {"cup_a", "cup_c"};
  auto reaches = generate_feeding_reaches(default_feeding_scene(), oo);
  ASSERT_TRUE(reaches);
  ASSERT_EQ(reaches->size(), 2u);

  for (const auto& r : *reaches) {
    const std::string name = r.destination + "_0";
    const fs::path csv = dir_ / "op" / (name + ".csv");
    ASSERT_TRUE(fs::exists(csv)) << gen;
    char start[96];
    std::snprintf(start, sizeof(start), "%.4f,%.4f,%.4f", r.start.x(), r.start.y(), r.start.z());
    const fs::path rec = dir_ / (name + ".mcap");
    const fs::path demo = dir_ / (r.destination + ".csv");
    // To the reach's start: saictl goal returns 0 once the hand is within 5 mm (bounded at 30 s,
    // not a fixed 3 s that a loaded machine can overrun, which started the reach elsewhere).
    const std::string at_start = run_cmd(saictl + " goal " + start + " --arm right --wait 30", &rc);
    ASSERT_EQ(rc, 0) << at_start;
    // sai-host records what it relays (MCAP, issue 19 §1) from the moment it answers.
    const std::string started = run_cmd(saictl + " record start " + rec.string(), &rc);
    ASSERT_EQ(rc, 0) << started;
    const std::string out =
        run_cmd(saictl + " stream " + csv.string() + " --arm right --settle 1.5 --json", &rc);
    std::printf("%s: %s", name.c_str(), out.c_str());
    ASSERT_EQ(rc, 0) << out;
    EXPECT_EQ(sai::test::last_json_object(out).value("errors", -1), 0) << out;
    const std::string stopped = run_cmd(saictl + " record stop", &rc);
    ASSERT_EQ(rc, 0) << stopped;
    EXPECT_NE(stopped.find(" 0 dropped"), std::string::npos) << stopped;
    const std::string imp = run_cmd(
        skills_bin + " import-record --arm right --out " + demo.string() + " " + rec.string(), &rc);
    ASSERT_EQ(rc, 0) << imp;
    auto demos = load_demos_csv(demo);
    ASSERT_TRUE(demos) << demos.error().message;
    ASSERT_EQ(demos->size(), 1u);
    const Trajectory& d = demos->front();
    ASSERT_EQ(d.cols(), 3);
    // 0.01 s samples: the reach (~2 s) plus the arm's lag and settling (< 1.5 s), no plateau.
    EXPECT_GT(d.rows(), static_cast<Eigen::Index>(0.9 * r.duration_s / 0.01)) << imp;
    EXPECT_LT(d.rows(), static_cast<Eigen::Index>((r.duration_s + 2.0) / 0.01)) << imp;
    const Eigen::MatrixXd cmd_cm = 100.0 * r.positions;
    const Eigen::RowVector3d cmd_start = cmd_cm.row(0), cmd_end = cmd_cm.row(cmd_cm.rows() - 1);
    const double start_err = (d.row(0) - cmd_start).norm();
    const double end_err = (d.row(d.rows() - 1) - cmd_end).norm();
    double sq = 0.0, worst = 0.0;
    for (Eigen::Index i = 0; i < d.rows(); ++i) {
      const double e = distance_to_path(cmd_cm, d.row(i));
      sq += e * e;
      worst = std::max(worst, e);
    }
    const double rms = std::sqrt(sq / static_cast<double>(d.rows()));
    std::printf(
        "%s: %ld samples, start error %.2f cm, end error %.2f cm, distance to the commanded "
        "path rms %.2f cm max %.2f cm, lift %.1f cm\n",
        name.c_str(), static_cast<long>(d.rows()), start_err, end_err, rms, worst,
        d.col(2).maxCoeff() - d(0, 2));
    // Loose bounds (the VM stalls; the resolved-rate planner lags ~0.3 s and cuts the lift's
    // corner), far below the reach's 25-30 cm.
    EXPECT_LT(start_err, 2.0);
    EXPECT_LT(end_err, 2.0);
    EXPECT_LT(rms, 4.0);
    EXPECT_LT(worst, 9.0);
    EXPECT_GT(d.col(2).maxCoeff() - d(0, 2), 5.0);  // the lift is in the recording
    // Consecutive samples move at most ~1 m/s * 0.01 s.
    for (Eigen::Index i = 1; i < d.rows(); ++i) ASSERT_LT((d.row(i) - d.row(i - 1)).norm(), 1.0);
  }
  EXPECT_TRUE(rt_.alive());
  EXPECT_TRUE(host_.alive());
}

}  // namespace
