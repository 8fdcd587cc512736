// Gateway: sai-host's sockets around GatewayCore (issue 4 §3). Binds a ROUTER (requests; every
// request gets exactly one reply) and a PUB (telemetry re-published from sai-rt) for operators,
// and connects PUB (commands, heartbeat) / SUB (state) to sai-rt. Authentication is on by
// default: both operator sockets are CURVE servers and a ZAP handler admits only the public
// keys in KEYS/clients/operators/*.pub (may take the operator role) and
// KEYS/clients/observers/*.pub (observers only; the old flat KEYS/clients/*.pub counts as
// observers, with a warning). The ZAP User-Id (the client's key) is bound to its session.
// `insecure` turns CURVE off (plain TCP, for local development) and is refused with a listen
// address other than loopback. The sai-rt link is CURVE too when `rt_keys_dir` is set
// (host.key + rt.pub), and a non-loopback tcp:// link without it is refused.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "host/foxglove/foxglove_server.hpp"
#include "host/gateway/gateway_config.hpp"
#include "host/gateway/shared_mode.hpp"
#include "host/record/recorder.hpp"
#include "host/web/web_server.hpp"
#include "shared/error.hpp"
#include "shared/robot/robot_model.hpp"

namespace sai::host {

struct GatewayOptions {
  GatewayConfig config;
  bool insecure = false;
  std::filesystem::path keys_dir;     // server.key, server.pub, clients/{operators,observers}/*.pub
  std::filesystem::path rt_keys_dir;  // CURVE on the sai-rt link: host.key, rt.pub; empty: none
  // MODE_SHARED: skill models and config (its `config` is replaced by config.shared).
  std::optional<SharedModeOptions> shared;
  // Recording (issue 19, docs/recording.md): the recorder behind `saictl record start|stop`
  // (robot name and arms are filled in from the model) and, when record_dir is set, a rotating
  // recording from start-up (sai-host --record DIR).
  record::RecorderOptions recording;
  std::filesystem::path record_dir;
  // The Foxglove WebSocket server (issue 19 §2, docs/recording.md); unset: none.
  std::optional<foxglove::FoxgloveOptions> foxglove;
  // The web operator console (issue 19 §3, docs/web.md); unset: none. Its operator tokens are
  // derived from keys_dir/server.key (so it needs authentication on: not with `insecure`).
  std::optional<web::WebOptions> web;
};

struct GatewayStats {
  std::uint64_t requests = 0;
  std::uint64_t errors = 0;
  std::uint64_t malformed = 0;
  std::uint64_t to_rt = 0;
  std::uint64_t from_rt = 0;
  std::uint64_t zap_allowed = 0;
  std::uint64_t zap_denied = 0;
  std::uint64_t operator_keys = 0;  // allowlist sizes
  std::uint64_t observer_keys = 0;
  std::uint64_t lease_expiries = 0;
};

class Gateway {
 public:
  static Result<std::unique_ptr<Gateway>> create(GatewayOptions options,
                                                 const robot::RobotModel& model);
  ~Gateway();
  // Serves until `stop` is set.
  void run(const std::atomic<bool>& stop);
  GatewayStats stats() const;
  std::string describe() const;         // endpoints and security, for the start-up line
  std::uint16_t foxglove_port() const;  // 0: no Foxglove server
  std::uint16_t web_port() const;       // 0: no web console
  // Start-up warnings (e.g. the old flat allowlist folder), for the log.
  const std::vector<std::string>& warnings() const;

 private:
  struct Impl;
  explicit Gateway(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sai::host
