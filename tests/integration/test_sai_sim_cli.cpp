// sai-sim CLI: `pour --json` reports the issue-6 keys and conserves mass, `--out` writes the
// mass curve, `render --frames` writes PNGs and the mass plot, bad inputs fail with messages
// naming the file and the field.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "support/json.hpp"

namespace {

const std::string kSim = std::string(SAI_BINARY_DIR) + "/sim/app/sai-sim";

struct Out {
  int rc = -1;
  std::string text;
};

Out run(const std::string& args) {
  Out o;
  FILE* p = popen((kSim + " " + args + " 2>&1").c_str(), "r");
  if (p == nullptr) return o;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), buf.size(), p) != nullptr) o.text += buf.data();
  const int st = pclose(p);
  o.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return o;
}

// A number of the --json report; -1e300 when the key is missing.
double field(const std::string& out, const std::string& key) {
  const auto j = sai::test::last_json_object(out);
  if (!j.is_object() || !j.contains(key) || !j[key].is_number()) return -1e300;
  return j[key].get<double>();
}

std::filesystem::path tmpdir() {
  const auto d = std::filesystem::temp_directory_path() / "sai_test_sai_sim_cli";
  std::filesystem::create_directories(d);
  return d;
}

std::filesystem::path short_profile() {
  const auto f = tmpdir() / "tilt.yaml";
  std::ofstream(f) << "points: [[0, 0], [0.1, 0], [1.0, 120]]\nduration_s: 1.4\n";
  return f;
}

TEST(SaiSimCli, PourJsonHasTheKeysAndConservesMass) {
  const auto csv = tmpdir() / "run.csv";
  const Out o = run("pour --liquid water --particles 400 --threads 2 --seed 3 --tilt-profile " +
                    short_profile().string() + " --out " + csv.string() + " --json");
  ASSERT_EQ(o.rc, 0) << o.text;
  for (const char* k : {"initial_g", "poured_g", "spilled_g", "remaining_g", "particles", "sim_s",
                        "wall_s", "realtime_factor"}) {
    EXPECT_GT(field(o.text, k), -1e300) << k << " missing in " << o.text;
  }
  EXPECT_EQ(field(o.text, "particles"), 400);
  EXPECT_EQ(field(o.text, "poured_particles") + field(o.text, "spilled_particles") +
                field(o.text, "remaining_particles"),
            400);
  EXPECT_NEAR(field(o.text, "sim_s"), 1.4, 1e-6);
  EXPECT_GT(field(o.text, "poured_g"), 0.0);
  std::ifstream f(csv);
  std::string header;
  std::getline(f, header);
  EXPECT_EQ(header, "t_s,tilt_deg,source_g,receiver_g,spilled_g,measured_receiver_g");
  int rows = 0;
  for (std::string line; std::getline(f, line);) ++rows;
  EXPECT_GE(rows, 140);  // 100 Hz for 1.4 s
}

TEST(SaiSimCli, SameSeedSameOutput) {
  const std::string args = "pour --liquid milk --particles 300 --seed 9 --tilt-profile " +
                           short_profile().string() + " --json";
  Out a = run(args), b = run(args + " --threads 2");
  ASSERT_EQ(a.rc, 0);
  ASSERT_EQ(b.rc, 0);
  for (const char* k : {"poured_g", "spilled_g", "remaining_g", "measured_g"})
    EXPECT_EQ(field(a.text, k), field(b.text, k)) << k;
}

TEST(SaiSimCli, RenderWritesPngFramesAndPlot) {
  const auto dir = tmpdir() / "frames";
  std::filesystem::remove_all(dir);
  const Out o =
      run("render --liquids water,honey --particles 300 --frame-every 0.5 --tilt-profile " +
          short_profile().string() + " --frames " + dir.string());
  ASSERT_EQ(o.rc, 0) << o.text;
  for (const char* f : {"water_0000.png", "water_0002.png", "honey_0001.png", "mass_vs_time.png"}) {
    std::ifstream in(dir / f, std::ios::binary);
    ASSERT_TRUE(in.good()) << f;
    char sig[8] = {};
    in.read(sig, 8);
    EXPECT_EQ(std::string(sig + 1, 3), "PNG") << f;
  }
}

TEST(SaiSimCli, BadInputsFailWithClearMessages) {
  Out o = run("pour --liquid no_such_liquid --json");
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.text.find("no_such_liquid.yaml"), std::string::npos) << o.text;

  // A config dir with a broken container file.
  const auto cfg = tmpdir() / "config";
  std::filesystem::create_directories(cfg / "liquids");
  std::filesystem::create_directories(cfg / "containers");
  std::filesystem::copy_file(std::string(SAI_CONFIG_DIR) + "/liquids/water.yaml",
                             cfg / "liquids" / "water.yaml",
                             std::filesystem::copy_options::overwrite_existing);
  std::filesystem::copy_file(std::string(SAI_CONFIG_DIR) + "/containers/bowl.yaml",
                             cfg / "containers" / "bowl.yaml",
                             std::filesystem::copy_options::overwrite_existing);
  std::ofstream(cfg / "containers" / "cup.yaml")
      << "inner_diameter: 0.07\ndepth: 2.0\nwall_thickness: 0.003\n";
  o = run("pour --liquid water --config-dir " + cfg.string());
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.text.find("cup.yaml"), std::string::npos) << o.text;
  EXPECT_NE(o.text.find("depth"), std::string::npos) << o.text;

  std::ofstream(cfg / "liquids" / "bad.yaml")
      << "density: 1000\nviscosity_cp: 1\nxsph_viscosity: 0.1\ncohesion: [1]\n";
  o = run("pour --liquid bad --config-dir " + cfg.string());
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.text.find("bad.yaml"), std::string::npos) << o.text;
  EXPECT_NE(o.text.find("cohesion"), std::string::npos) << o.text;

  o = run("pour --liquid water --particles lots");
  EXPECT_NE(o.rc, 0);
  EXPECT_NE(o.text.find("--particles"), std::string::npos) << o.text;
}

}  // namespace
