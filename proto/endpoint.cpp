#include "proto/endpoint.hpp"

#include <cstdlib>

namespace sai::proto {

Result<EndpointPair> split_endpoint(const std::string& base, const std::string& ipc_first,
                                    const std::string& ipc_second) {
  if (base.rfind("ipc://", 0) == 0 && base.size() > 6) {
    return EndpointPair{base + ipc_first, base + ipc_second};
  }
  if (base.rfind("tcp://", 0) == 0) {
    const auto colon = base.rfind(':');
    if (colon != std::string::npos && colon > 5) {
      const std::string port_s = base.substr(colon + 1);
      char* end = nullptr;
      const long port = std::strtol(port_s.c_str(), &end, 10);
      if (end != port_s.c_str() && *end == '\0' && port > 0 && port < 65535) {
        const std::string host = base.substr(0, colon);
        return EndpointPair{base, host + ":" + std::to_string(port + 1)};
      }
    }
  }
  return make_error(ErrorCode::kInvalidArgument,
                    "endpoint '" + base +
                        "' is not tcp://HOST:PORT (PORT < 65535; PORT+1 is used too) or "
                        "ipc://PATH; e.g. tcp://127.0.0.1:7600 or ipc:///tmp/sai-rt");
}

}  // namespace sai::proto
