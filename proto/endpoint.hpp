// Endpoints of the sai-host <-> sai-rt link (DESIGN.md §1): one base endpoint names both
// directions. tcp://H:P -> commands host->rt on tcp://H:P, state rt->host on tcp://H:(P+1);
// ipc://PATH -> ipc://PATH.cmd and ipc://PATH.state. sai-rt binds both, sai-host connects.
#pragma once

#include <string>

#include "shared/error.hpp"

namespace sai::proto {

inline constexpr const char* kDefaultRtEndpoint = "tcp://127.0.0.1:7600";
inline constexpr const char* kDefaultListen = "tcp://127.0.0.1:7500";  // ROUTER; PUB on port+1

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

}  // namespace sai::proto
