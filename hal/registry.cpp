#include "hal/registry.hpp"

#include <algorithm>
#include <map>
#include <mutex>

#include "hal/mock/mock_arm.hpp"
#include "hal/mock/mock_ft_sensor.hpp"
#include "hal/socketcan/canopen_backend.hpp"

namespace sai::hal {
namespace {

struct Entry {
  std::string summary;
  ArmFactory factory;
};

Result<ArmBackend> make_mock(const ArmBackendConfig& c) {
  const auto& arm = c.robot->arms[static_cast<std::size_t>(c.arm_index)];
  ArmBackend b;
  auto m = std::make_unique<MockArm>(arm.chain.dof(), 0);
  m->set_position(arm.home);
  b.arm = std::move(m);
  if (c.robot->ft_sensor && c.robot->ft_sensor->arm == c.arm_index) {
    b.ft = std::make_unique<MockFtSensor>();
  }
  return b;
}

struct Registry {
  std::mutex mutex;
  std::map<std::string, Entry, std::less<>> entries;
  Registry() {
    entries["mock"] = {"ideal plant that integrates the commanded velocity (tests)", make_mock};
    entries["canopen"] = {"CiA 402 drives over SocketCAN / CANopen (--hal-config FILE)",
                          socketcan::make_canopen_arm};
  }
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

bool register_arm_backend(const std::string& name, const std::string& summary, ArmFactory factory) {
  auto& r = registry();
  std::lock_guard lock(r.mutex);
  r.entries[name] = {summary, std::move(factory)};
  return true;
}

std::vector<std::string> arm_backend_names() {
  auto& r = registry();
  std::lock_guard lock(r.mutex);
  std::vector<std::string> names;
  for (const auto& [k, v] : r.entries) names.push_back(k);
  return names;
}

bool has_arm_backend(std::string_view kind) {
  auto& r = registry();
  std::lock_guard lock(r.mutex);
  return r.entries.find(kind) != r.entries.end();
}

Result<ArmBackend> make_arm(std::string_view kind, const ArmBackendConfig& config) {
  ArmFactory factory;
  {
    auto& r = registry();
    std::lock_guard lock(r.mutex);
    auto it = r.entries.find(kind);
    if (it == r.entries.end()) {
      std::string known;
      for (const auto& [k, v] : r.entries) known += (known.empty() ? "" : ", ") + k;
      return make_error(ErrorCode::kInvalidArgument,
                        "unknown HAL backend '" + std::string(kind) + "'; available: " + known);
    }
    factory = it->second.factory;
  }
  if (config.robot == nullptr || config.arm_index < 0 ||
      config.arm_index >= static_cast<int>(config.robot->arms.size())) {
    return make_error(ErrorCode::kInvalidArgument,
                      "HAL backend '" + std::string(kind) + "': arm index " +
                          std::to_string(config.arm_index) + " is not an arm of the robot model");
  }
  return factory(config);
}

}  // namespace sai::hal
