#include "hal/fault/fault_schedule.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace sai::hal::fault {

namespace {

struct KindName {
  FaultKind kind;
  const char* name;
};
constexpr KindName kKinds[] = {{FaultKind::kReadError, "read_error"},
                               {FaultKind::kFrozenEncoder, "frozen_encoder"},
                               {FaultKind::kNanSensor, "nan_sensor"},
                               {FaultKind::kWriteDropped, "write_dropped"},
                               {FaultKind::kPlannerFail, "planner_fail"}};

std::string kind_list() {
  std::string s;
  for (const auto& k : kKinds) s += (s.empty() ? "" : ", ") + std::string(k.name);
  return s;
}

bool parse_seconds(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end != s.c_str() && *end == '\0' && std::isfinite(out) && out >= 0.0 && out <= 1e6;
}

}  // namespace

const char* to_string(FaultKind k) {
  for (const auto& e : kKinds) {
    if (e.kind == k) return e.name;
  }
  return "unknown";
}

std::string FaultSpec::describe() const {
  char buf[200];
  if (duration_s < 0.0) {
    std::snprintf(buf, sizeof(buf), "%s from %.3f s after the first motion until the end",
                  to_string(kind), at_s);
  } else {
    std::snprintf(buf, sizeof(buf), "%s from %.3f s after the first motion for %.3f s",
                  to_string(kind), at_s, duration_s);
  }
  return std::string(buf) + (arm.empty() ? " on every arm" : " on arm '" + arm + "'");
}

Result<FaultSpec> parse_fault_spec(const std::string& text) {
  const std::string usage =
      "; expected KIND@T[+D][:ARM] (T, D in seconds, T after the arm's "
      "first motion), KIND one of " +
      kind_list();
  const auto at = text.find('@');
  if (at == std::string::npos) {
    return make_error(ErrorCode::kInvalidArgument, "--inject '" + text + "': no '@'" + usage);
  }
  FaultSpec spec;
  const std::string kind = text.substr(0, at);
  bool known = false;
  for (const auto& k : kKinds) {
    if (kind == k.name) {
      spec.kind = k.kind;
      known = true;
    }
  }
  if (!known) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--inject '" + text + "': unknown fault kind '" + kind + "'" + usage);
  }
  std::string rest = text.substr(at + 1);
  const auto colon = rest.find(':');
  if (colon != std::string::npos) {
    spec.arm = rest.substr(colon + 1);
    rest = rest.substr(0, colon);
    if (spec.arm.empty()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "--inject '" + text + "': empty arm name after ':'" + usage);
    }
  }
  const auto plus = rest.find('+');
  const std::string t = rest.substr(0, plus);
  if (!parse_seconds(t, spec.at_s)) {
    return make_error(ErrorCode::kInvalidArgument, "--inject '" + text + "': start time '" + t +
                                                       "' is not a number of "
                                                       "seconds >= 0" +
                                                       usage);
  }
  if (plus != std::string::npos) {
    const std::string d = rest.substr(plus + 1);
    if (!parse_seconds(d, spec.duration_s) || spec.duration_s <= 0.0) {
      return make_error(ErrorCode::kInvalidArgument, "--inject '" + text + "': duration '" + d +
                                                         "' is not a number of "
                                                         "seconds > 0" +
                                                         usage);
    }
  }
  return spec;
}

FaultWindow to_window(const FaultSpec& spec) {
  FaultWindow w;
  w.kind = spec.kind;
  w.start_ns = static_cast<std::int64_t>(spec.at_s * 1e9);
  w.end_ns = spec.duration_s < 0.0 ? std::numeric_limits<std::int64_t>::max()
                                   : w.start_ns + static_cast<std::int64_t>(spec.duration_s * 1e9);
  return w;
}

bool FaultTrigger::active(const std::vector<FaultWindow>& windows, FaultKind kind, std::int64_t t0,
                          std::int64_t now_ns) noexcept {
  if (t0 == 0) return false;
  const std::int64_t t = now_ns - t0;
  for (const auto& w : windows) {
    if (w.kind == kind && t >= w.start_ns && t < w.end_ns) return true;
  }
  return false;
}

}  // namespace sai::hal::fault
