// Fuzzes the NMPC scene loader (load_scene) against the Jaco2 model: obstacles, goals, weights.
// Any bytes give a scene or an Error, never a crash, hang, leak or UB.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fuzz_util.hpp"
#include "rt/nmpc/scene.hpp"
#include "shared/robot/robot_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const sai::robot::RobotModel robot = [] {
    auto r = sai::robot::load_robot(SAI_CONFIG_DIR "/robots/jaco2.yaml");
    if (!r) std::abort();
    return *r;
  }();
  const auto file = sai::fuzz::write_input(data, size, ".yaml");
  auto s = sai::rt::nmpc::load_scene(file, robot);
  (void)s;
  auto peek = sai::rt::nmpc::peek_scene_robot(file);
  (void)peek;
  return 0;
}
