// Registers the `sim` HAL backend (the digital twin's arm and wrist F/T sensor) with the HAL
// registry. Built into the object library sai_sim_backend, so that a binary linking it (sai-rt)
// gets the backend without including sim/ headers.
#include "hal/registry.hpp"
#include "sim/arm/sim_arm.hpp"
#include "sim/arm/sim_ft_sensor.hpp"

namespace sai::sim {
namespace {

Result<hal::ArmBackend> make_sim(const hal::ArmBackendConfig& c) {
  const auto& arm = c.robot->arms[static_cast<std::size_t>(c.arm_index)];
  const auto i = static_cast<std::uint64_t>(c.arm_index);
  hal::ArmBackend b;
  SimArmParams p;
  p.seed = c.seed + i;
  auto s = std::make_unique<SimArm>(arm, p);
  if (c.robot->ft_sensor && c.robot->ft_sensor->arm == c.arm_index) {
    SimFtParams fp;
    fp.seed = c.seed + 100 + i;
    b.ft = std::make_unique<SimFtSensor>(*s, arm, *c.robot->ft_sensor, fp);
  }
  b.arm = std::move(s);
  return b;
}

const hal::ArmBackendRegistrar kRegistrar(
    "sim", "digital twin: actuator lag, limits, encoder noise, wrist F/T sensor", make_sim);

}  // namespace
}  // namespace sai::sim
