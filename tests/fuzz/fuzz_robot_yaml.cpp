// Fuzzes the robot model loader (load_robot): kinematics, limits, capsules: any bytes give a value
// or an Error, never a crash, hang, leak or UB.
#include <cstddef>
#include <cstdint>

#include "fuzz_util.hpp"
#include "shared/robot/robot_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto r = sai::robot::load_robot(sai::fuzz::write_input(data, size, ".yaml"));
  return 0;
}
