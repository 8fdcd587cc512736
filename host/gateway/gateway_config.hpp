// GatewayConfig: sai-host's gateway settings (config/host/gateway.yaml), with errors naming the
// file, the field and the value.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <string>

#include "shared/error.hpp"

namespace sai::host {

struct WorkspaceBox {
  std::array<double, 3> min{-1e9, -1e9, -1e9};
  std::array<double, 3> max{1e9, 1e9, 1e9};
  bool contains(double x, double y, double z) const {
    return x >= min[0] && x <= max[0] && y >= min[1] && y <= max[1] && z >= min[2] && z <= max[2];
  }
};

// `shared:`: MODE_SHARED defaults (docs/skills.md "Shared mode").
struct SharedModeConfig {
  std::string plane = "yz";      // skill axes for 2D skills (xy, xz, yz); 3D skills use xyz
  double scale = 0.01;           // m per skill unit (1 unit = 1 cm)
  double max_autonomy_s = 10.0;  // a skill drives through dropouts up to this long (lease kept)
  double status_hz = 10.0;       // SkillStatus telemetry rate
};

struct GatewayConfig {
  std::string listen = "tcp://127.0.0.1:7500";
  std::string rt;  // sai-rt's endpoint; empty: proto::default_rt_endpoint() (private ipc://)
  double lease_timeout_s = 1.0;
  std::size_t max_frame_bytes = 65536;
  double requests_per_s = 5000.0;
  double request_burst = 500.0;
  double teleop_max_rate_hz = 2000.0;
  double heartbeat_hz = 50.0;
  double rt_timeout_ms = 500.0;
  int max_sessions = 64;
  std::map<std::string, WorkspaceBox> workspace;  // by robot name
  SharedModeConfig shared;
};

Result<GatewayConfig> load_gateway_config(const std::filesystem::path& file);

// The installed default (SAI_SOURCE_DIR/config/host/gateway.yaml).
std::filesystem::path default_gateway_config();

}  // namespace sai::host
