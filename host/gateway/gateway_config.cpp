#include "host/gateway/gateway_config.hpp"

#include "shared/config/search_path.hpp"
#include "shared/config/yaml_util.hpp"

namespace sai::host {

std::filesystem::path default_gateway_config() {
  // Not found: the bare relative name, so loading it fails naming the file.
  return config::find_config_file("host/gateway.yaml").value_or("host/gateway.yaml");
}

Result<WorkspaceBox> workspace_for(const GatewayConfig& config, const std::string& robot) {
  auto it = config.workspace.find(robot);
  if (it == config.workspace.end()) {
    std::string known;
    for (const auto& [name, box] : config.workspace) known += (known.empty() ? "" : ", ") + name;
    return make_error(ErrorCode::kInvalidArgument,
                      "gateway config: no workspace box for robot '" + robot +
                          "' (boxes for: " + (known.empty() ? std::string("none") : known) +
                          "); add `workspace: {" + robot +
                          ": {min: [x, y, z], max: [x, y, z]}}` (world frame, m) to the gateway "
                          "config (config/host/gateway.yaml)");
  }
  return it->second;
}

Result<GatewayConfig> load_gateway_config(const std::filesystem::path& file) {
  auto root = config::Node::load_file(file);
  if (!root) return std::unexpected(root.error());
  auto keys =
      root->expect_keys({"listen", "rt", "lease_timeout_s", "max_frame_bytes", "requests_per_s",
                         "request_burst", "teleop_max_rate_hz", "heartbeat_hz", "rt_timeout_ms",
                         "max_sessions", "workspace", "shared", "estop_ack_timeout_ms"});
  if (!keys) return std::unexpected(keys.error());
  GatewayConfig c;
  auto str = [&](const char* k, std::string& out) -> Result<void> {
    auto v = root->get_string(k, out);
    if (!v) return std::unexpected(v.error());
    out = *v;
    return {};
  };
  auto positive = [&](const char* k, double& out) -> Result<void> {
    auto v = root->get_positive(k, out);
    if (!v) return std::unexpected(v.error());
    out = *v;
    return {};
  };
  for (auto r : {str("listen", c.listen), str("rt", c.rt)}) {
    if (!r) return std::unexpected(r.error());
  }
  double max_bytes = static_cast<double>(c.max_frame_bytes);
  double sessions = c.max_sessions;
  for (auto r :
       {positive("lease_timeout_s", c.lease_timeout_s), positive("max_frame_bytes", max_bytes),
        positive("requests_per_s", c.requests_per_s), positive("request_burst", c.request_burst),
        positive("teleop_max_rate_hz", c.teleop_max_rate_hz),
        positive("heartbeat_hz", c.heartbeat_hz), positive("rt_timeout_ms", c.rt_timeout_ms),
        positive("estop_ack_timeout_ms", c.estop_ack_timeout_ms),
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
          return make_error(ErrorCode::kInvalidArgument, file.string() + ": workspace." + name +
                                                             ": min must be < max on every "
                                                             "axis");
        }
      }
      c.workspace[name] = b;
    }
  }
  if (root->has("shared")) {
    auto sh = root->child("shared");
    if (!sh) return std::unexpected(sh.error());
    auto k = sh->expect_keys({"plane", "scale", "max_autonomy_s", "status_hz"});
    if (!k) return std::unexpected(k.error());
    auto plane = sh->get_string("plane", c.shared.plane);
    if (!plane) return std::unexpected(plane.error());
    const bool two_axes = plane->size() == 2 && (*plane)[0] != (*plane)[1] && (*plane)[0] >= 'x' &&
                          (*plane)[0] <= 'z' && (*plane)[1] >= 'x' && (*plane)[1] <= 'z';
    if (!two_axes) {
      return make_error(ErrorCode::kInvalidArgument,
                        file.string() + ": shared.plane: '" + *plane +
                            "' must name two world axes (xy, xz, yz, yx, zx, zy)");
    }
    c.shared.plane = *plane;
    struct Field {
      const char* key;
      double* out;
      double lo, hi;
    };
    for (const Field& f : {Field{"scale", &c.shared.scale, 1e-6, 1.0},
                           Field{"max_autonomy_s", &c.shared.max_autonomy_s, 0.01, 600.0},
                           Field{"status_hz", &c.shared.status_hz, 0.1, 1000.0}}) {
      auto v = sh->get_double(f.key, *f.out);
      if (!v) return std::unexpected(v.error());
      if (!(*v >= f.lo && *v <= f.hi)) {
        return make_error(ErrorCode::kInvalidArgument,
                          file.string() + ": shared." + f.key + ": " + std::to_string(*v) +
                              " is outside " + std::to_string(f.lo) + ".." + std::to_string(f.hi));
      }
      *f.out = *v;
    }
  }
  return c;
}

}  // namespace sai::host
