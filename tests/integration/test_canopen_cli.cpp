// sai-rt --hal canopen and sai-canopen as processes (issue 17 §3, §4): the Jaco2 reaches a
// Cartesian goal through the full CANopen path on emulated drives; a bad --hal-config gets an
// error naming the file and the field; the bring-up tool scans, reads and writes SDOs and dumps
// decoded frames on in-process emulated drives, and fails clearly where PF_CAN is missing.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include <gtest/gtest.h>

#include "support/json.hpp"

namespace {

const std::string kRt = SAI_BINARY_DIR "/rt/sai-rt";
const std::string kTool = SAI_BINARY_DIR "/tools/sai-canopen";
const std::string kRobot = SAI_CONFIG_DIR "/robots/jaco2.yaml";
const std::string kHal = SAI_CONFIG_DIR "/hal/jaco2-emulated.yaml";

struct Run {
  int rc = -1;
  std::string out;
};

Run run(const std::string& cmd) {
  Run r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) r.out += buf.data();
  const int st = pclose(p);
  r.rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::filesystem::path write_temp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / name;
  std::ofstream(p) << text;
  return p;
}

TEST(CanopenCli, Jaco2ReachesTheGoalThroughCanopen) {
  const auto r = run(kRt + " --robot " + kRobot + " --hal canopen --hal-config " + kHal +
                     " --goal 0.3,0.3,0.6 --duration 6 --json");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("7 drives on 'emulator'"), std::string::npos) << r.out;
  const auto j = sai::test::last_json_object(r.out);
  ASSERT_TRUE(j.is_object()) << r.out;
  EXPECT_EQ(j.at("hal"), "canopen") << r.out;
  const auto& arm = j.at("arms").at(0);
  EXPECT_LE(arm.at("goal_error_m").get<double>(), 0.02) << r.out;
  EXPECT_NE(arm.at("state"), "fault") << r.out;
}

TEST(CanopenCli, BadConfigNamesFileAndField) {
  auto r = run(kRt + " --robot " + kRobot + " --hal canopen --duration 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--hal canopen needs --hal-config FILE"), std::string::npos) << r.out;

  r = run(kRt + " --robot " + kRobot +
          " --hal canopen --hal-config /nonexistent/hal.yaml --duration 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("/nonexistent/hal.yaml"), std::string::npos) << r.out;

  std::ifstream in(kHal);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string bad_node = std::regex_replace(text, std::regex("\\{node: 3,"), "{node: 300,");
  const auto f1 = write_temp("sai_canopen_bad_node.yaml", bad_node);
  r = run(kRt + " --robot " + kRobot + " --hal canopen --hal-config " + f1.string() +
          " --duration 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find(f1.string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("canopen.arms[0].joints[2].node"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("300"), std::string::npos) << r.out;

  const std::string bad_mode = std::regex_replace(text, std::regex("mode: csv"), "mode: torque");
  const auto f2 = write_temp("sai_canopen_bad_mode.yaml", bad_mode);
  r = run(kRt + " --robot " + kRobot + " --hal canopen --hal-config " + f2.string() +
          " --duration 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find(f2.string() + ": canopen.mode"), std::string::npos) << r.out;

  // The Movo's arms are 'left' and 'right': the Jaco2 file has no entry for them.
  r = run(kRt + " --robot " + SAI_CONFIG_DIR "/robots/movo.yaml --hal canopen --hal-config " +
          kHal + " --duration 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find(kHal + ": canopen.arms: no entry for arm 'left'"), std::string::npos)
      << r.out;

  r = run(kRt + " --robot " + kRobot + " --hal sim --hal-config " + kHal + " --duration 1");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--hal-config is only read by --hal canopen"), std::string::npos) << r.out;
}

TEST(CanopenCli, ToolScansReadsWritesAndDumpsOnEmulatedDrives) {
  auto r = run(kTool + " scan --iface emulator --nodes 1-9");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("7 node(s) found"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("node   3  device type 0x00020192 (CiA 402)"), std::string::npos) << r.out;

  r = run(kTool + " sdo read 4 0x1008 0 --string --iface emulator");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("sai emulated CiA 402 drive"), std::string::npos) << r.out;
  r = run(kTool + " sdo write 2 0x1017 0 100 --size 2 --iface emulator");
  EXPECT_EQ(r.rc, 0) << r.out;
  r = run(kTool + " sdo write 2 0x6041 0 1 --size 2 --iface emulator");
  EXPECT_EQ(r.rc, 3) << r.out;
  EXPECT_NE(r.out.find("0x06010002 (attempt to write a read only object)"), std::string::npos)
      << r.out;

  r = run(kTool + " nmt reset-comm all --iface emulator --emulate-nodes 1-2");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("NMT reset communication all nodes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("boot-up node 2"), std::string::npos) << r.out;

  r = run(kTool + " dump --iface emulator --count 3");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("boot-up node 1"), std::string::npos) << r.out;
}

TEST(CanopenCli, ToolErrorsAreClear) {
  auto r = run(kTool + " scan");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("--iface IF is required"), std::string::npos) << r.out;
  r = run(kTool + " frobnicate --iface emulator");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("unknown command 'frobnicate'"), std::string::npos) << r.out;
  r = run(kTool + " scan --iface emulator --nodes 0-300");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.out.find("within 1..127"), std::string::npos) << r.out;
  // No vcan0 on this machine (no PF_CAN in this VM's kernel): a readable error, exit 3.
  r = run(kTool + " emulate --iface vcan0 --nodes 1-7 --seconds 1");
  if (r.rc == 0) GTEST_SKIP() << "vcan0 exists here";
  EXPECT_EQ(r.rc, 3) << r.out;
  EXPECT_NE(r.out.find("vcan0"), std::string::npos) << r.out;
}

}  // namespace
