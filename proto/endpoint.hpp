// Endpoints of the sai-host <-> sai-rt link (DESIGN.md §1): one base endpoint names both
// directions. tcp://H:P -> commands host->rt on tcp://H:P, state rt->host on tcp://H:(P+1);
// ipc://PATH -> ipc://PATH.cmd and ipc://PATH.state. sai-rt binds both, sai-host connects.
// Who may command the robot (issue 13 §2, docs/safety.md): the default link is ipc:// in a
// folder only the user running sai-rt may enter (mode 0700, created by sai-rt); a tcp:// link
// to anything but loopback needs CURVE (--rt-keys).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "shared/error.hpp"

namespace sai::proto {

inline constexpr const char* kDefaultListen = "tcp://127.0.0.1:7500";  // ROUTER; PUB on port+1
// Header.source of every frame sai-host sends to sai-rt; sai-rt drops frames from any other.
inline constexpr const char* kHostSource = "sai-host";
// ZMQ_MAXMSGSIZE of sai-rt's command socket and sai-host's state socket.
inline constexpr std::int64_t kRtLinkMaxMessageBytes = 64 * 1024;

struct EndpointPair {
  std::string first;   // rt link: commands; operator side: requests (ROUTER)
  std::string second;  // rt link: state;    operator side: telemetry (PUB)
};

// tcp://H:P -> (tcp://H:P, tcp://H:P+1); ipc://X -> (ipc://X.<a>, ipc://X.<b>).
Result<EndpointPair> split_endpoint(const std::string& base, const std::string& ipc_first,
                                    const std::string& ipc_second);
inline Result<EndpointPair> rt_endpoints(const std::string& base) {
  return split_endpoint(base, ".cmd", ".state");
}
inline Result<EndpointPair> operator_endpoints(const std::string& base) {
  return split_endpoint(base, ".req", ".pub");
}

// sai's per-user run folder: $XDG_RUNTIME_DIR/sai, else /tmp/sai-UID.
std::filesystem::path default_run_dir();
// The default sai-host <-> sai-rt link: ipc://<default_run_dir()>/rt.
std::string default_rt_endpoint();

// ipc:// and inproc:// (same machine), and tcp:// to 127.0.0.0/8, localhost, [::1] or the
// loopback interface `lo`. Anything else (tcp://*, 0.0.0.0, another address or interface, a
// host name) is not loopback.
bool is_loopback(const std::string& endpoint);

// For an ipc:// endpoint: makes sure the socket's folder exists (missing folders are created
// with mode 0700) and that no one else may enter it: a real folder (not a symlink) owned by this
// user with no group/other permissions. An error names the folder, what is wrong and the fix.
// Other transports: nothing to do.
Result<void> ensure_private_ipc_dir(const std::string& endpoint);

}  // namespace sai::proto
