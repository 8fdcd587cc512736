// The shipped robot YAMLs for tests (config/robots/<file>, through SAI_CONFIG_DIR, which
// tests/CMakeLists.txt defines for every test). A file that does not load fails the test that
// asked for it and returns an empty model.
#pragma once

#include <string>

#include <gtest/gtest.h>

#include "shared/robot/robot_model.hpp"

namespace sai::test {

inline robot::RobotModel config_robot(const std::string& file) {
  auto m = robot::load_robot(std::string(SAI_CONFIG_DIR "/robots/") + file);
  EXPECT_TRUE(m.has_value()) << file << ": " << m.error().message;
  return m.has_value() ? *m : robot::RobotModel{};
}

}  // namespace sai::test
