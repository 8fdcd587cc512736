// sai-skills train / eval end to end on a tiny synthetic demo folder (issue 5 §2): JSON keys,
// corrupt model files and unknown skill files are clear errors.
#include <gtest/gtest.h>

#include "support/json.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

const std::string kExe = std::string(SAI_BINARY_DIR) + "/host/skill/sai-skills";

struct CliRun {
  int rc;
  std::string out;
};

CliRun run(const std::string& args) {
  const std::string cmd = kExe + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  while (p && fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int status = p ? pclose(p) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

void write_csv(const fs::path& file, int shape, int demos, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::ofstream os(file);
  os << "demo,t,x,y,dx,dy,ddx,ddy\n";
  for (int n = 0; n < demos; ++n) {
    for (int t = 0; t < 150; ++t) {
      const double s = t / 149.0;
      double x, y;
      if (shape == 0) {
        x = 8 * std::cos(1.5 * std::numbers::pi * s);
        y = 8 * std::sin(1.5 * std::numbers::pi * s);
      } else {
        x = -8 + 16 * s;
        y = 4 * std::sin(2 * std::numbers::pi * s);
      }
      os << n << "," << t << "," << x + noise(rng) << "," << y + noise(rng) << ",0,0,0,0\n";
    }
  }
}

class SkillsCli : public ::testing::Test {
 protected:
  void SetUp() override {
    // ctest builds sai-skills before this test (tests/CMakeLists.txt): missing is a broken build.
    ASSERT_TRUE(fs::exists(kExe)) << kExe << " not built: cmake --build build --target sai-skills";
    dir_ = fs::temp_directory_path() / ("sai_skills_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_ / "demos");
    write_csv(dir_ / "demos" / "arc.csv", 0, 6, 1);
    write_csv(dir_ / "demos" / "wave.csv", 1, 6, 2);
  }
  void TearDown() override {
    std::error_code ec;
    if (!dir_.empty()) fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

TEST_F(SkillsCli, TrainThenEvalJson) {
  const auto d = dir_.string();
  CliRun t =
      run("train --demos " + d + "/demos --out " + d + "/models --states 6 --select first:-2");
  ASSERT_EQ(t.rc, 0) << t.out;
  EXPECT_NE(t.out.find("arc"), std::string::npos);
  EXPECT_TRUE(fs::exists(dir_ / "models" / "arc.hsmm.yaml"));
  CliRun e = run("eval --models " + d + "/models --demos " + d +
                 "/demos --select last:2 --json --random 1");
  ASSERT_EQ(e.rc, 0) << e.out;
  for (const char* key :
       {"\"recognition\"", "\"accuracy\"", "\"n\"", "\"mean_fraction_at_recognition\"", "\"rows\"",
        "\"transform\"", "\"mode\"", "\"max_displacement_cm\"", "\"rmse_cm\"", "\"skill_cpd\"",
        "\"standard\"", "\"none\"", "\"rotate_30deg\"", "\"translate_10cm\""}) {
    EXPECT_NE(e.out.find(key), std::string::npos) << key << " missing in " << e.out;
  }
  EXPECT_EQ(e.out.find("nan"), std::string::npos) << e.out;
  CliRun table =
      run("eval --models " + d + "/models --demos " + d + "/demos --select last:1 --random 0");
  ASSERT_EQ(table.rc, 0) << table.out;
  EXPECT_NE(table.out.find("paper_disp"), std::string::npos);

  // Fig. 5.5's trajectories (scripts/plot/sai_plot.py skill): per held-out operator trajectory,
  // every mode, untransformed, the fixed dropout.
  const fs::path tj = dir_ / "traj.json";
  CliRun tr = run("eval --models " + d + "/models --demos " + d +
                  "/demos --select last:1 --random 0 --trajectories " + tj.string());
  ASSERT_EQ(tr.rc, 0) << tr.out;
  std::ifstream is(tj);
  const auto j = nlohmann::json::parse(is);
  ASSERT_EQ(j["traces"].size(), 6u);  // 2 skills x 3 modes
  for (const auto& trace : j["traces"]) {
    const auto op = trace["operator"].size();
    EXPECT_GT(op, 10u);
    EXPECT_EQ(trace["output"].size(), op);  // one goal (or null) per step
    EXPECT_GT(trace["skill_reproduction"].size(), 10u);
    EXPECT_GE(trace["dropout_start"].get<int>(), 0);
    EXPECT_GT(trace["dropout_end"].get<int>(), trace["dropout_start"].get<int>());
    EXPECT_EQ(trace["operator"][0].size(), 2u);
    // Registration happens only with shared autonomy.
    EXPECT_EQ(trace["registered"].empty(), trace["mode"].get<std::string>() == "none")
        << trace["mode"].get<std::string>();
  }
}

// The paper's "identical skill" protocol (Table 5.1): each skill's own reproduction, transformed,
// is the operator. Where the right skill is recognised at the disconnection, Skill-CPD follows the
// operator's own Delta_d points exactly, so the time-indexed RMSE is zero up to rounding (the
// paper reports 0.0010-0.0014 cm).
TEST_F(SkillsCli, ReproductionOperatorIsFollowedExactlyWhenRecognised) {
  const auto d = dir_.string();
  ASSERT_EQ(run("train --demos " + d + "/demos --out " + d + "/models --states 6").rc, 0);
  CliRun e = run("eval --models " + d + "/models --operator reproduction --json --random 2");
  ASSERT_EQ(e.rc, 0) << e.out;
  const auto report = sai::test::last_json_object(e.out);
  ASSERT_TRUE(report.is_object()) << e.out;
  int rows = 0;
  for (const char* transform :
       {"identity", "translate_10cm", "rotate_30deg", "scale_1.3", "scale_1/1.3"}) {
    const nlohmann::json* row = nullptr;
    for (const auto& r : report.at("rows")) {
      if (r.at("transform") == transform && r.at("mode") == "skill_cpd") row = &r;
    }
    ASSERT_NE(row, nullptr) << transform << " / skill_cpd missing in " << e.out;
    if (row->at("n_recognised").get<int>() > 0) {
      ++rows;
      EXPECT_LT(row->at("rmse_recognised_cm").get<double>(), 1e-3) << *row;
    }
    EXPECT_LE(row->at("worst_displacement_cm").get<double>(), 0.6 + 1e-6) << *row;
  }
  EXPECT_GE(rows, 4) << "too few transforms recognised the right skill: " << e.out;
}

TEST_F(SkillsCli, ErrorsAreClear) {
  const auto d = dir_.string();
  ASSERT_EQ(run("train --demos " + d + "/demos --out " + d + "/models").rc, 0);
  // Unknown skill file in the eval folder.
  write_csv(dir_ / "demos" / "zigzag.csv", 1, 3, 3);
  CliRun unknown = run("eval --models " + d + "/models --demos " + d + "/demos");
  EXPECT_NE(unknown.rc, 0);
  EXPECT_NE(unknown.out.find("zigzag"), std::string::npos) << unknown.out;
  fs::remove(dir_ / "demos" / "zigzag.csv");
  // Corrupt model file.
  std::ofstream(dir_ / "models" / "arc.hsmm.yaml") << "format: sai-hsmm-1\nname: arc\nstates: x\n";
  CliRun corrupt = run("eval --models " + d + "/models --demos " + d + "/demos");
  EXPECT_NE(corrupt.rc, 0);
  EXPECT_NE(corrupt.out.find("arc.hsmm.yaml"), std::string::npos) << corrupt.out;
  // Bad selection, missing folder, unknown command.
  EXPECT_NE(run("train --demos " + d + "/demos --out " + d + "/m2 --select middle:3").rc, 0);
  EXPECT_NE(run("train --demos " + d + "/nope --out " + d + "/m2").rc, 0);
  EXPECT_NE(run("frobnicate").rc, 0);
}

TEST_F(SkillsCli, CrossValidationRecognisesEveryHeldOutDemoOnce) {
  const auto d = dir_.string();
  CliRun j = run("cv --demos " + d + "/demos --folds 3 --states 6 --json");
  ASSERT_EQ(j.rc, 0) << j.out;
  // 2 skills x 6 demos, each recognised once by models trained on the other two folds.
  const auto cv = sai::test::last_json_object(j.out);
  ASSERT_TRUE(cv.is_object()) << j.out;
  EXPECT_EQ(cv.at("n"), 12) << j.out;
  EXPECT_EQ(cv.at("accuracy"), 1.0) << j.out;
  EXPECT_TRUE(cv.at("confusions").empty()) << j.out;
  ASSERT_EQ(cv.at("folds").size(), 3u) << j.out;
  for (const auto& fold : cv.at("folds")) {
    EXPECT_EQ(fold.at("accuracy"), 1.0) << j.out;
    EXPECT_EQ(fold.at("n"), 4) << j.out;
  }
  CliRun table = run("cv --demos " + d + "/demos --folds 2 --states 6 --at 0.3");
  ASSERT_EQ(table.rc, 0) << table.out;
  EXPECT_NE(table.out.find("2-fold cross-validation"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("fold 1"), std::string::npos) << table.out;
  // --select cross-validates a subset only (e.g. the training split): 2 skills x 4 demos.
  CliRun subset = run("cv --demos " + d + "/demos --folds 2 --states 6 --select first:-2 --json");
  ASSERT_EQ(subset.rc, 0) << subset.out;
  EXPECT_EQ(sai::test::last_json_object(subset.out).at("n"), 8) << subset.out;
  // --nested: the template knobs chosen per outer fold by an inner 3-fold CV.
  CliRun nested = run("cv --demos " + d + "/demos --folds 3 --states 6 --nested --json");
  ASSERT_EQ(nested.rc, 0) << nested.out;
  const auto nj = sai::test::last_json_object(nested.out);
  ASSERT_TRUE(nj.is_object()) << nested.out;
  EXPECT_EQ(nj.at("nested"), true) << nested.out;
  EXPECT_EQ(nj.at("accuracy"), 1.0) << nested.out;
  EXPECT_EQ(nj.at("n"), 12) << nested.out;
  EXPECT_EQ(nj.at("candidates"), 96) << nested.out;
  ASSERT_EQ(nj.at("folds").size(), 3u) << nested.out;
  for (const auto& fold : nj.at("folds"))
    EXPECT_TRUE(fold.contains("template_memory_s")) << nested.out;
  CliRun nested_many = run("cv --demos " + d + "/demos --folds 7 --nested");
  EXPECT_NE(nested_many.rc, 0);
  EXPECT_NE(nested_many.out.find("too few for --folds 7"), std::string::npos) << nested_many.out;
  CliRun bad_select = run("cv --demos " + d + "/demos --select middle:3");
  EXPECT_NE(bad_select.rc, 0);
  EXPECT_NE(bad_select.out.find("arc.csv"), std::string::npos) << bad_select.out;
  // Clear errors: too few folds, more folds than demonstrations, a bad fraction, no folder.
  CliRun one = run("cv --demos " + d + "/demos --folds 1");
  EXPECT_EQ(one.rc, 2);
  EXPECT_NE(one.out.find("--folds must be at least 2"), std::string::npos) << one.out;
  CliRun many = run("cv --demos " + d + "/demos --folds 7");
  EXPECT_EQ(many.rc, 2);
  EXPECT_NE(many.out.find("fewer than --folds 7"), std::string::npos) << many.out;
  EXPECT_EQ(run("cv --demos " + d + "/demos --at 1.5").rc, 2);
  EXPECT_NE(run("cv --demos " + d + "/nope").rc, 0);
}

}  // namespace

namespace {

std::string file_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// train writes a whole model set or nothing (issue 13 §3): a failure half way (the second of
// three demonstration files is broken) leaves the previous set exactly as it was, and no
// staging folder behind; an --out holding other files is refused before anything is written.
TEST_F(SkillsCli, TrainWritesAWholeModelSetOrNothing) {
  const auto d = dir_.string();
  ASSERT_EQ(run("train --demos " + d + "/demos --out " + d + "/models --states 6").rc, 0);
  const std::string arc = file_text(dir_ / "models" / "arc.hsmm.yaml");
  const std::string wave = file_text(dir_ / "models" / "wave.hsmm.yaml");
  ASSERT_FALSE(arc.empty());
  // "b.csv" sorts between arc and wave: arc is retrained (other states) before the failure.
  std::ofstream(dir_ / "demos" / "b.csv") << "demo,t,x,y\n0,0,1\n";
  CliRun t = run("train --demos " + d + "/demos --out " + d + "/models --states 4");
  EXPECT_NE(t.rc, 0) << t.out;
  EXPECT_EQ(file_text(dir_ / "models" / "arc.hsmm.yaml"), arc) << "the old set was changed";
  EXPECT_EQ(file_text(dir_ / "models" / "wave.hsmm.yaml"), wave);
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir_ / "models")) entries += e.is_regular_file();
  EXPECT_EQ(entries, 2);
  for (const auto& e : fs::directory_iterator(dir_)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
  // A successful run replaces the whole set.
  fs::remove(dir_ / "demos" / "b.csv");
  ASSERT_EQ(run("train --demos " + d + "/demos --out " + d + "/models --states 4").rc, 0);
  EXPECT_NE(file_text(dir_ / "models" / "arc.hsmm.yaml"), arc);
  // An --out with other files in it is not a model set: refused, untouched.
  std::ofstream(dir_ / "demos" / "notes.txt") << "mine";
  CliRun other = run("train --demos " + d + "/demos --out " + d + "/demos --states 4");
  EXPECT_NE(other.rc, 0);
  EXPECT_NE(other.out.find("not a model"), std::string::npos) << other.out;
  EXPECT_TRUE(fs::exists(dir_ / "demos" / "arc.csv"));
}

}  // namespace
