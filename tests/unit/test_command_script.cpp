#include <fstream>

#include <gtest/gtest.h>

#include "rt/servo/command_script.hpp"
#include "rt/servo/flight_recorder.hpp"
#include "support/test_arm.hpp"

namespace sai::rt {
namespace {

std::filesystem::path write_tmp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p) << text;
  return p;
}

TEST(CommandScript, InterpolatesKeyframesAndHoldsTheLast) {
  auto f = write_tmp("sai_script_ok.csv", "t,v0,v1\n0,0,0\n1,1,-1\n2,1,-1\n");
  auto s = CommandScript::from_csv(f, 2);
  ASSERT_TRUE(s.has_value()) << s.error().message;
  hal::JointArray v;
  s->velocity_at(0.5, v);
  EXPECT_DOUBLE_EQ(v[0], 0.5);
  EXPECT_DOUBLE_EQ(v[1], -0.5);
  s->velocity_at(10.0, v);
  EXPECT_DOUBLE_EQ(v[0], 1.0);
  EXPECT_DOUBLE_EQ(s->duration(), 2.0);
}

TEST(CommandScript, BadFilesNameFileAndLine) {
  auto cols = CommandScript::from_csv(write_tmp("sai_script_cols.csv", "t,v0\n0,1,2\n"), 1);
  ASSERT_FALSE(cols.has_value());
  EXPECT_NE(cols.error().message.find("sai_script_cols.csv:2"), std::string::npos);
  auto nan = CommandScript::from_csv(write_tmp("sai_script_nan.csv", "t,v0\n0,nan\n"), 1);
  ASSERT_FALSE(nan.has_value());
  EXPECT_NE(nan.error().message.find("not a finite number"), std::string::npos);
  auto order = CommandScript::from_csv(write_tmp("sai_script_ord.csv", "t,v0\n1,0\n0.5,1\n"), 1);
  ASSERT_FALSE(order.has_value());
  EXPECT_NE(order.error().message.find("increase"), std::string::npos);
  auto missing = CommandScript::from_csv("/nonexistent.csv", 1);
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
}

TEST(CommandScript, DemoStaysWithinVelocityLimits) {
  auto arm = test::make_test_arm(3, true, 0.6);
  auto demo = CommandScript::demo(arm);
  hal::JointArray v;
  for (double t = 0; t < 20; t += 0.013) {
    demo.velocity_at(t, v);
    for (int j = 0; j < 3; ++j)
      ASSERT_LE(std::abs(v[static_cast<std::size_t>(j)]), 0.4 * 0.6 + 1e-12);
  }
}

TEST(FlightRecorder, KeepsTheLastNAndFreezes) {
  FlightRecorder rec(5);
  for (std::uint64_t i = 1; i <= 12; ++i) {
    FlightRecord r;
    r.cycle = i;
    rec.append(r);
  }
  rec.freeze();
  FlightRecord late;
  late.cycle = 99;
  rec.append(late);  // dropped while frozen
  const auto snap = rec.snapshot();
  ASSERT_EQ(snap.size(), 5u);
  EXPECT_EQ(snap.front().cycle, 8u);
  EXPECT_EQ(snap.back().cycle, 12u);
  const auto file = std::filesystem::temp_directory_path() / "sai_flight.csv";
  ASSERT_TRUE(rec.dump_csv(file, 2).has_value());
  std::ifstream is(file);
  std::string header;
  std::getline(is, header);
  EXPECT_EQ(header, "cycle,stamp_ns,state,reason,q0,q1,dq0,dq1,cmd0,cmd1,hal_fault_code");
  auto bad = rec.dump_csv("/nonexistent/dir/x.csv", 2);
  EXPECT_FALSE(bad.has_value());
}

}  // namespace
}  // namespace sai::rt
