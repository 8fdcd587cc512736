#include "proto/endpoint.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace sai::proto {

namespace fs = std::filesystem;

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

fs::path default_run_dir() {
  const char* x = std::getenv("XDG_RUNTIME_DIR");
  if (x != nullptr && *x == '/') return fs::path(x) / "sai";
  return fs::path("/tmp") / ("sai-" + std::to_string(::geteuid()));
}

std::string default_rt_endpoint() { return "ipc://" + (default_run_dir() / "rt").string(); }

bool is_loopback(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) == 0 || endpoint.rfind("inproc://", 0) == 0) return true;
  if (endpoint.rfind("tcp://", 0) != 0) return false;
  std::string host = endpoint.substr(6);
  const auto colon = host.rfind(':');
  if (colon == std::string::npos) return false;
  host = host.substr(0, colon);
  // tcp://SOURCE;HOST:PORT (a connect with a source address): the destination decides.
  if (const auto semi = host.find(';'); semi != std::string::npos) host = host.substr(semi + 1);
  if (host == "localhost" || host == "lo" || host == "[::1]" || host == "::1") return true;
  unsigned a = 0, b = 0, c = 0, d = 0;
  char tail = 0;
  if (std::sscanf(host.c_str(), "%u.%u.%u.%u%c", &a, &b, &c, &d, &tail) == 4) {
    return a == 127 && b < 256 && c < 256 && d < 256;
  }
  return false;
}

Result<void> ensure_private_ipc_dir(const std::string& endpoint) {
  if (endpoint.rfind("ipc://", 0) != 0) return {};
  const fs::path sock(endpoint.substr(6));
  const fs::path dir = sock.has_parent_path() ? sock.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(dir, ec))) {
    // Create what is missing, each new folder private.
    fs::path p;
    for (const auto& part : dir) {
      p /= part;
      if (::mkdir(p.c_str(), 0700) != 0 && errno != EEXIST) {
        return make_error(ErrorCode::kIo, "cannot create the folder '" + p.string() + "' for " +
                                              endpoint + ": " + std::strerror(errno));
      }
    }
  }
  struct stat st {};
  if (::lstat(dir.c_str(), &st) != 0) {
    return make_error(ErrorCode::kIo, "cannot inspect '" + dir.string() + "' for " + endpoint +
                                          ": " + std::strerror(errno));
  }
  const std::string why_it_matters =
      ": another local user could then connect to the robot's command socket " + endpoint;
  if (!S_ISDIR(st.st_mode)) {
    return make_error(ErrorCode::kPermission,
                      "'" + dir.string() + "' is not a folder (a symlink?)" + why_it_matters +
                          "; give an ipc:// path in a folder of your own");
  }
  if (st.st_uid != ::geteuid()) {
    return make_error(ErrorCode::kPermission,
                      "folder '" + dir.string() + "' belongs to uid " + std::to_string(st.st_uid) +
                          ", not to this user (uid " + std::to_string(::geteuid()) + ")" +
                          why_it_matters + "; use a folder of your own (mkdir -m 700 DIR)");
  }
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%03o", static_cast<unsigned>(st.st_mode & 0777));
    return make_error(ErrorCode::kPermission, "folder '" + dir.string() + "' has mode " + mode +
                                                  why_it_matters + "; run `chmod 700 " +
                                                  dir.string() + "` or use another folder");
  }
  return {};
}

}  // namespace sai::proto
