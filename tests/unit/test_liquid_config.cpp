// Liquid profiles and container files: every shipped file loads; bad files give errors that
// name the file and the field (issue 6 §5).
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "sim/liquid/container.hpp"
#include "sim/liquid/liquid_profile.hpp"
#include "sim/pour/tilt_profile.hpp"

namespace {

using namespace sai::sim;

std::filesystem::path write_tmp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "sai_test_liquid_config";
  std::filesystem::create_directories(dir);
  const auto p = dir / name;
  std::ofstream(p) << text;
  return p;
}

TEST(LiquidConfig, AllShippedProfilesLoadAndAreOrderedByViscosity) {
  const std::filesystem::path cfg = SAI_CONFIG_DIR;
  for (const char* n :
       {"water", "milk", "dish_soap", "honey", "ketchup", "hand_gel", "ink", "oil", "glycerine"}) {
    auto p = liquid::load_liquid_named(cfg, n);
    ASSERT_TRUE(p.has_value()) << p.error().message;
    EXPECT_EQ(p->name, n);
  }
  auto w = liquid::load_liquid_named(cfg, "water");
  auto m = liquid::load_liquid_named(cfg, "milk");
  auto d = liquid::load_liquid_named(cfg, "dish_soap");
  auto h = liquid::load_liquid_named(cfg, "honey");
  EXPECT_LT(w->viscosity_cp, m->viscosity_cp);
  EXPECT_LT(m->viscosity_cp, d->viscosity_cp);
  EXPECT_LT(d->viscosity_cp, h->viscosity_cp);
  EXPECT_LT(w->xsph_viscosity, m->xsph_viscosity);
  EXPECT_LT(m->xsph_viscosity, d->xsph_viscosity);
  EXPECT_LT(d->xsph_viscosity, h->xsph_viscosity);
  EXPECT_DOUBLE_EQ(h->density, 1500.0);  // Table 3.3
}

TEST(LiquidConfig, AllShippedContainersLoad) {
  for (const char* n : {"cup", "mug", "bottle", "bowl"}) {
    auto c = liquid::load_container_named(SAI_CONFIG_DIR, n);
    ASSERT_TRUE(c.has_value()) << c.error().message;
    liquid::ContainerShape shape(*c);
    EXPECT_GT(shape.volume_below(c->depth), 1e-4) << n;
  }
}

TEST(LiquidConfig, BadProfileNamesFileAndField) {
  const auto f1 =
      write_tmp("bad1.yaml", "name: x\ndensity: 1000\nviscosity_cp: 1\nxsph_viscosity: 3\n");
  auto r1 = liquid::load_liquid_profile(f1);
  ASSERT_FALSE(r1.has_value());
  EXPECT_NE(r1.error().message.find(f1.string()), std::string::npos) << r1.error().message;
  EXPECT_NE(r1.error().message.find("xsph_viscosity"), std::string::npos) << r1.error().message;
  EXPECT_NE(r1.error().message.find("[0"), std::string::npos) << r1.error().message;

  const auto f2 =
      write_tmp("bad2.yaml", "name: x\ndensity: abc\nviscosity_cp: 1\nxsph_viscosity: 0.1\n");
  auto r2 = liquid::load_liquid_profile(f2);
  ASSERT_FALSE(r2.has_value());
  EXPECT_NE(r2.error().message.find("density"), std::string::npos) << r2.error().message;
  EXPECT_NE(r2.error().message.find("abc"), std::string::npos) << r2.error().message;

  const auto f3 = write_tmp("bad3.yaml", "name: x\ndensity: 1000\nviscosity_cp: 1\n");
  auto r3 = liquid::load_liquid_profile(f3);
  ASSERT_FALSE(r3.has_value());
  EXPECT_NE(r3.error().message.find("xsph_viscosity"), std::string::npos) << r3.error().message;

  const auto f4 =
      write_tmp("bad4.yaml", "name: x\ndensity: 1000\nviscosity_cp: 1\nxsph_viscosty: 0.1\n");
  auto r4 = liquid::load_liquid_profile(f4);
  ASSERT_FALSE(r4.has_value());
  EXPECT_NE(r4.error().message.find("xsph_viscosty"), std::string::npos) << r4.error().message;

  auto r5 = liquid::load_liquid_named(SAI_CONFIG_DIR, "no_such_liquid");
  ASSERT_FALSE(r5.has_value());
  EXPECT_NE(r5.error().message.find("no_such_liquid.yaml"), std::string::npos);
}

TEST(LiquidConfig, BadContainerNamesFileAndField) {
  const auto f1 = write_tmp("c1.yaml", "inner_diameter: 0.07\ndepth: 0.09\nwall_thickness: -1\n");
  auto r1 = liquid::load_container(f1);
  ASSERT_FALSE(r1.has_value());
  EXPECT_NE(r1.error().message.find(f1.string()), std::string::npos) << r1.error().message;
  EXPECT_NE(r1.error().message.find("wall_thickness"), std::string::npos) << r1.error().message;

  const auto f2 = write_tmp("c2.yaml", "inner_diameter: 0.07\nwall_thickness: 0.003\n");
  auto r2 = liquid::load_container(f2);
  ASSERT_FALSE(r2.has_value());
  EXPECT_NE(r2.error().message.find("depth"), std::string::npos) << r2.error().message;

  const auto f3 = write_tmp("c3.yaml",
                            "inner_diameter: 0.07\ndepth: 0.09\nwall_thickness: 0.003\n"
                            "neck_diameter: 0.08\n");
  auto r3 = liquid::load_container(f3);
  ASSERT_FALSE(r3.has_value());
  EXPECT_NE(r3.error().message.find("neck_diameter"), std::string::npos) << r3.error().message;

  const auto f4 = write_tmp("t1.yaml", "points: [[0, 0], [0, 10]]\n");
  auto r4 = pour::TiltProfile::load(f4);
  ASSERT_FALSE(r4.has_value());
  EXPECT_NE(r4.error().message.find("points[1]"), std::string::npos) << r4.error().message;
}

TEST(Container, SignedDistanceAndCavity) {
  liquid::ContainerSpec s;  // 70 mm x 90 mm, 3 mm walls, 4 mm bottom
  liquid::ContainerShape c(s);
  float nx, ny, nz;
  // Middle of the wall: inside the solid by half the thickness.
  EXPECT_NEAR(c.signed_distance(0.0365f, 0, 0.05f, nx, ny, nz), -0.0015f, 1e-6f);
  // Inside the cavity, 5 mm from the inner wall: +5 mm, normal pointing inwards (-x).
  EXPECT_NEAR(c.signed_distance(0.030f, 0, 0.05f, nx, ny, nz), 0.005f, 1e-6f);
  EXPECT_NEAR(nx, -1.0f, 1e-5f);
  // Above the bottom centre: distance to the bottom.
  EXPECT_NEAR(c.signed_distance(0, 0, 0.01f, nx, ny, nz), 0.01f, 1e-6f);
  EXPECT_NEAR(nz, 1.0f, 1e-5f);
  EXPECT_TRUE(c.in_cavity(0.01f, 0.01f, 0.02f));
  EXPECT_FALSE(c.in_cavity(0.04f, 0.0f, 0.02f));
  EXPECT_FALSE(c.in_cavity(0.0f, 0.0f, 0.1f));
  EXPECT_NEAR(c.volume_below(0.09), 3.14159265 * 0.035 * 0.035 * 0.09, 1e-8);
}

}  // namespace
