#include "host/gateway/gateway_config.hpp"

#include "shared/config/yaml_util.hpp"

namespace sai::host {

std::filesystem::path default_gateway_config() {
  return std::filesystem::path(SAI_SOURCE_DIR) / "config" / "host" / "gateway.yaml";
}

Result<GatewayConfig> load_gateway_config(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  auto keys = root->expect_keys({"listen", "rt", "lease_timeout_s", "max_frame_bytes",
                                 "requests_per_s", "request_burst", "teleop_max_rate_hz",
                                 "heartbeat_hz", "rt_timeout_ms", "max_sessions", "workspace"});
  if (!keys) return std::unexpected(keys.error());
  GatewayConfig c;
  auto str = [&](const char* k, std::string& out) -> Result<void> {
    auto v = root->get_string(k, out);
    if (!v) return std::unexpected(v.error());
    out = *v;
    return {};
  };
  auto positive = [&](const char* k, double& out) -> Result<void> {
    auto v = root->get_double(k, out);
    if (!v) return std::unexpected(v.error());
    if (!(*v > 0.0)) {
      return make_error(ErrorCode::kInvalidArgument, file.string() + ": " + k + ": " +
                                                         std::to_string(*v) +
                                                         " must be > 0");
    }
    out = *v;
    return {};
  };
  for (auto r : {str("listen", c.listen), str("rt", c.rt)}) {
    if (!r) return std::unexpected(r.error());
  }
  double max_bytes = static_cast<double>(c.max_frame_bytes);
  double sessions = c.max_sessions;
  for (auto r : {positive("lease_timeout_s", c.lease_timeout_s), positive("max_frame_bytes", max_bytes),
                 positive("requests_per_s", c.requests_per_s), positive("request_burst", c.request_burst),
                 positive("teleop_max_rate_hz", c.teleop_max_rate_hz),
                 positive("heartbeat_hz", c.heartbeat_hz), positive("rt_timeout_ms", c.rt_timeout_ms),
                 positive("max_sessions", sessions)}) {
    if (!r) return std::unexpected(r.error());
  }
  c.max_frame_bytes = static_cast<std::size_t>(max_bytes);
  c.max_sessions = static_cast<int>(sessions);
  if (root->has("workspace")) {
    auto ws = root->child("workspace");
    if (!ws) return std::unexpected(ws.error());
    for (const auto& kv : ws->raw()) {
      const std::string name = kv.first.as<std::string>();
      auto box = ws->child(name);
      if (!box) return std::unexpected(box.error());
      auto mn = box->required_vec3("min");
      if (!mn) return std::unexpected(mn.error());
      auto mx = box->required_vec3("max");
      if (!mx) return std::unexpected(mx.error());
      WorkspaceBox b;
      for (int i = 0; i < 3; ++i) {
        b.min[static_cast<std::size_t>(i)] = (*mn)[i];
        b.max[static_cast<std::size_t>(i)] = (*mx)[i];
        if (!(b.min[static_cast<std::size_t>(i)] < b.max[static_cast<std::size_t>(i)])) {
          return make_error(ErrorCode::kInvalidArgument,
                            file.string() + ": workspace." + name + ": min must be < max on every "
                                                                    "axis");
        }
      }
      c.workspace[name] = b;
    }
  }
  return c;
}

}  // namespace sai::host
