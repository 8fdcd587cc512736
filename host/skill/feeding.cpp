#include "host/skill/feeding.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <numbers>
#include <random>
#include <utility>

#include <Eigen/Dense>

#include "shared/io/atomic_file.hpp"

namespace sai::host::skill {

FeedingScene default_feeding_scene() {
  // Right arm (base at (0, -0.135, 1.0), home end effector at about (0.85, -0.49, 0.52)). The
  // bowl sits to the right of the table centre; the three cups are to the left-back, left and
  // forward of it, so the reaches differ in direction from their first centimetres.
  FeedingScene s;
  s.arm = "right";
  s.start = {0.75, -0.40, 0.58};
  s.destinations = {{"cup_a", {0.60, -0.20, 0.62}},
                    {"cup_b", {0.80, -0.14, 0.62}},
                    {"cup_c", {0.86, -0.30, 0.62}}};
  s.lift_m = 0.12;
  s.via_fraction = 0.45;
  return s;
}

double min_jerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

namespace {

// Per axis: segment 1 on [0, tv], segment 2 on [0, T - tv] (local time); returns the 6 + 6
// polynomial coefficients (ascending powers).
std::pair<Eigen::Matrix<double, 6, 1>, Eigen::Matrix<double, 6, 1>> via_coefficients(
    double a, double v, double b, double tv, double T) {
  const double t1 = tv, t2 = T - tv;
  // Unknowns: c3 c4 c5 d1 d2 d3 d4 d5 (c0 = a, c1 = c2 = 0, d0 = v).
  Eigen::Matrix<double, 8, 8> A = Eigen::Matrix<double, 8, 8>::Zero();
  Eigen::Matrix<double, 8, 1> r = Eigen::Matrix<double, 8, 1>::Zero();
  auto pw = [](double x, int k) { return std::pow(x, k); };
  // p1(t1) = v
  A(0, 0) = pw(t1, 3);
  A(0, 1) = pw(t1, 4);
  A(0, 2) = pw(t1, 5);
  r(0) = v - a;
  // p2(t2) = b, p2'(t2) = 0, p2''(t2) = 0
  for (int k = 1; k <= 5; ++k) {
    A(1, 2 + k) = pw(t2, k);
    A(2, 2 + k) = k * pw(t2, k - 1);
    if (k >= 2) A(3, 2 + k) = k * (k - 1) * pw(t2, k - 2);
  }
  r(1) = b - v;
  // Continuity of the 1st..4th derivatives at the via-point: p1^(n)(t1) = n! d_n.
  const double fact[5] = {1, 1, 2, 6, 24};
  for (int n = 1; n <= 4; ++n) {
    const int row = 3 + n;
    for (int k = 3; k <= 5; ++k) {
      if (k < n) continue;
      double c = 1.0;
      for (int j = 0; j < n; ++j) c *= (k - j);
      A(row, k - 3) = c * pw(t1, k - n);
    }
    A(row, 2 + n) = -fact[n];
  }
  const Eigen::Matrix<double, 8, 1> x = A.fullPivLu().solve(r);
  Eigen::Matrix<double, 6, 1> c, d;
  c << a, 0, 0, x(0), x(1), x(2);
  d << v, x(3), x(4), x(5), x(6), x(7);
  return {c, d};
}

double poly(const Eigen::Matrix<double, 6, 1>& c, double t) {
  double y = 0.0;
  for (int k = 5; k >= 0; --k) y = y * t + c(k);
  return y;
}

}  // namespace

Eigen::MatrixXd min_jerk_via(const Eigen::Vector3d& a, const Eigen::Vector3d& v,
                             const Eigen::Vector3d& b, double tv, double T,
                             const std::vector<double>& t) {
  Eigen::MatrixXd out(static_cast<Eigen::Index>(t.size()), 3);
  for (int ax = 0; ax < 3; ++ax) {
    const auto [c, d] = via_coefficients(a(ax), v(ax), b(ax), tv, T);
    for (size_t i = 0; i < t.size(); ++i) {
      const double ti = std::clamp(t[i], 0.0, T);
      out(static_cast<Eigen::Index>(i), ax) = ti <= tv ? poly(c, ti) : poly(d, ti - tv);
    }
  }
  return out;
}

Result<std::vector<Reach>> generate_feeding_reaches(const FeedingScene& scene,
                                                    const OperatorOptions& o) {
  if (o.per_destination < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "per-destination must be >= 1, got " + std::to_string(o.per_destination));
  }
  if (!(o.rate_hz > 0) || !(o.duration_s > 0.2) ||
      !(o.duration_jitter >= 0 && o.duration_jitter < 0.5) ||
      !(o.via_time_jitter >= 0 && o.via_time_jitter < 0.3) || !(o.via_jitter_m >= 0) ||
      !(o.end_jitter_m >= 0) || !(o.noise_m >= 0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "operator options out of range: rate > 0, duration > 0.2 s, duration jitter "
                      "in [0, 0.5), via time jitter in [0, 0.3), jitters and noise >= 0");
  }
  for (const auto& name : o.only) {
    bool found = false;
    for (const auto& d : scene.destinations) found = found || d.name == name;
    if (!found) {
      std::string known;
      for (const auto& d : scene.destinations) known += (known.empty() ? "" : ", ") + d.name;
      return make_error(ErrorCode::kInvalidArgument,
                        "unknown destination '" + name + "'; known: " + known);
    }
  }
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unif(-1.0, 1.0);
  auto jitter = [&](double s) {
    return Eigen::Vector3d(s * gauss(rng), s * gauss(rng), s * gauss(rng));
  };
  std::vector<Reach> out;
  for (const auto& dest : scene.destinations) {
    // Every destination draws the same number of random numbers, so the reaches of one
    // destination do not depend on which others are generated.
    const bool wanted =
        o.only.empty() || std::find(o.only.begin(), o.only.end(), dest.name) != o.only.end();
    for (int i = 0; i < o.per_destination; ++i) {
      Reach r;
      r.destination = dest.name;
      r.index = i;
      r.duration_s = o.duration_s * (1.0 + o.duration_jitter * unif(rng));
      const double via_frac = std::clamp(0.45 + o.via_time_jitter * unif(rng), 0.2, 0.8);
      r.via_time_s = via_frac * r.duration_s;
      r.start = scene.start + 0.5 * jitter(o.end_jitter_m);
      r.end = dest.position + jitter(o.end_jitter_m);
      Eigen::Vector3d via = scene.start + scene.via_fraction * (dest.position - scene.start);
      via.z() = std::max(scene.start.z(), dest.position.z()) + scene.lift_m;
      r.via = via + jitter(o.via_jitter_m);
      // Smooth noise: 3 sinusoids per axis, 0.5-2 Hz, windowed by sin^2(pi t / T).
      double amp[3][3], freq[3][3], phase[3][3];
      for (int ax = 0; ax < 3; ++ax) {
        for (int k = 0; k < 3; ++k) {
          amp[ax][k] = o.noise_m * gauss(rng) / std::sqrt(3.0) * std::sqrt(2.0);
          freq[ax][k] = 1.25 + 0.75 * unif(rng);
          phase[ax][k] = std::numbers::pi * unif(rng);
        }
      }
      if (!wanted) continue;
      const int n = static_cast<int>(std::ceil(r.duration_s * o.rate_hz)) + 1;
      r.t.resize(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k)
        r.t[static_cast<size_t>(k)] = std::min(k / o.rate_hz, r.duration_s);
      r.positions = min_jerk_via(r.start, r.via, r.end, r.via_time_s, r.duration_s, r.t);
      for (int k = 0; k < n; ++k) {
        const double tk = r.t[static_cast<size_t>(k)];
        const double w = std::pow(std::sin(std::numbers::pi * tk / r.duration_s), 2);
        for (int ax = 0; ax < 3; ++ax) {
          double e = 0.0;
          for (int j = 0; j < 3; ++j) {
            e += amp[ax][j] * std::sin(2 * std::numbers::pi * freq[ax][j] * tk + phase[ax][j]);
          }
          r.positions(k, ax) += w * e;
        }
      }
      out.push_back(std::move(r));
    }
  }
  return out;
}

Result<void> write_reach_csv(const Reach& reach, const std::filesystem::path& file) {
  std::string os = "t,x,y,z\n";
  char buf[128];
  for (Eigen::Index i = 0; i < reach.positions.rows(); ++i) {
    std::snprintf(buf, sizeof(buf), "%.4f,%.6f,%.6f,%.6f\n", reach.t[static_cast<size_t>(i)],
                  reach.positions(i, 0), reach.positions(i, 1), reach.positions(i, 2));
    os += buf;
  }
  return io::write_file_atomic(file, os);
}

// ---------------------------------------------------------------------------------------------
// A minimal JSON reader for `saictl record` lines (protobuf's JSON mapping: lowerCamelCase keys,
// 64-bit integers as strings, default values omitted).
namespace {

struct Json {
  enum class Type { kNull, kBool, kNumber, kString, kArray, kObject } type = Type::kNull;
  double number = 0.0;
  bool boolean = false;
  std::string string;
  std::vector<Json> array;
  // (A struct declared here and defined below Json: std::pair<std::string, Json> would need Json
  // complete here; GCC accepts it, clang rejects it.)
  struct Member;
  std::vector<Member> object;

  const Json* get(std::string_view key) const;
  // Numbers, or strings holding numbers (uint64 fields).
  bool as_number(double& out) const {
    if (type == Type::kNumber) {
      out = number;
      return true;
    }
    if (type == Type::kString) {
      const char* b = string.data();
      auto res = std::from_chars(b, b + string.size(), out);
      return res.ec == std::errc() && res.ptr == b + string.size();
    }
    return false;
  }
};

struct Json::Member {
  std::string key;
  Json value;
};

const Json* Json::get(std::string_view key) const {
  if (type != Type::kObject) return nullptr;
  for (const auto& [k, v] : object) {
    if (k == key) return &v;
  }
  return nullptr;
}

class JsonParser {
 public:
  explicit JsonParser(std::string_view s) : s_(s) {}

  Result<Json> parse() {
    Json v;
    if (auto r = value(v, 0); !r) return std::unexpected(r.error());
    skip_ws();
    if (pos_ != s_.size()) return err("trailing characters after the JSON value");
    return v;
  }

 private:
  std::unexpected<Error> err(const std::string& what) const {
    std::string m = what + " at column " + std::to_string(pos_ + 1);
    if (pos_ >= s_.size()) m += " (end of line: the line is truncated)";
    return std::unexpected(Error{ErrorCode::kParse, m});
  }
  void skip_ws() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\r')) ++pos_;
  }
  bool literal(std::string_view lit) {
    if (s_.substr(pos_, lit.size()) == lit) {
      pos_ += lit.size();
      return true;
    }
    return false;
  }
  Result<void> string_value(std::string& out) {
    ++pos_;  // opening quote
    while (pos_ < s_.size()) {
      const char c = s_[pos_++];
      if (c == '"') return {};
      if (c == '\\') {
        if (pos_ >= s_.size()) break;
        const char e = s_[pos_++];
        switch (e) {
          case 'n':
            out += '\n';
            break;
          case 't':
            out += '\t';
            break;
          case 'r':
            out += '\r';
            break;
          case 'b':
            out += '\b';
            break;
          case 'f':
            out += '\f';
            break;
          case 'u':
            if (pos_ + 4 > s_.size()) return err("truncated \\u escape");
            out += '?';  // not needed for telemetry: keep a placeholder
            pos_ += 4;
            break;
          default:
            out += e;
        }
      } else {
        out += c;
      }
    }
    return err("unterminated string");
  }
  Result<void> value(Json& v, int depth) {
    if (depth > 64) return err("nesting deeper than 64");
    skip_ws();
    if (pos_ >= s_.size()) return err("expected a value");
    const char c = s_[pos_];
    if (c == '{') {
      v.type = Json::Type::kObject;
      ++pos_;
      skip_ws();
      if (pos_ < s_.size() && s_[pos_] == '}') {
        ++pos_;
        return {};
      }
      while (true) {
        skip_ws();
        if (pos_ >= s_.size() || s_[pos_] != '"') return err("expected a quoted key");
        std::string key;
        if (auto r = string_value(key); !r) return r;
        skip_ws();
        if (pos_ >= s_.size() || s_[pos_] != ':') return err("expected ':'");
        ++pos_;
        Json child;
        if (auto r = value(child, depth + 1); !r) return r;
        v.object.push_back({std::move(key), std::move(child)});
        skip_ws();
        if (pos_ >= s_.size()) return err("expected ',' or '}'");
        if (s_[pos_] == ',') {
          ++pos_;
          continue;
        }
        if (s_[pos_] == '}') {
          ++pos_;
          return {};
        }
        return err(std::string("expected ',' or '}', got '") + s_[pos_] + "'");
      }
    }
    if (c == '[') {
      v.type = Json::Type::kArray;
      ++pos_;
      skip_ws();
      if (pos_ < s_.size() && s_[pos_] == ']') {
        ++pos_;
        return {};
      }
      while (true) {
        Json child;
        if (auto r = value(child, depth + 1); !r) return r;
        v.array.push_back(std::move(child));
        skip_ws();
        if (pos_ >= s_.size()) return err("expected ',' or ']'");
        if (s_[pos_] == ',') {
          ++pos_;
          continue;
        }
        if (s_[pos_] == ']') {
          ++pos_;
          return {};
        }
        return err(std::string("expected ',' or ']', got '") + s_[pos_] + "'");
      }
    }
    if (c == '"') {
      v.type = Json::Type::kString;
      return string_value(v.string);
    }
    if (literal("true")) {
      v.type = Json::Type::kBool;
      v.boolean = true;
      return {};
    }
    if (literal("false")) {
      v.type = Json::Type::kBool;
      return {};
    }
    if (literal("null")) return {};
    if (c == '-' || (c >= '0' && c <= '9')) {
      size_t end = pos_;
      while (end < s_.size() &&
             (std::isdigit(static_cast<unsigned char>(s_[end])) || s_[end] == '-' ||
              s_[end] == '+' || s_[end] == '.' || s_[end] == 'e' || s_[end] == 'E')) {
        ++end;
      }
      auto res = std::from_chars(s_.data() + pos_, s_.data() + end, v.number);
      if (res.ec != std::errc() || res.ptr != s_.data() + end) return err("malformed number");
      v.type = Json::Type::kNumber;
      pos_ = end;
      return {};
    }
    return err(std::string("unexpected character '") + c + "'");
  }

  std::string_view s_;
  size_t pos_ = 0;
};

// A Pose's position (missing components are 0: protobuf JSON omits default values).
bool position_of(const Json* pose, Eigen::Vector3d& p) {
  if (pose == nullptr || pose->type != Json::Type::kObject) return false;
  const Json* pos = pose->get("position");
  if (pos == nullptr || pos->type != Json::Type::kObject) return false;
  const char* names[3] = {"x", "y", "z"};
  for (int i = 0; i < 3; ++i) {
    p(i) = 0.0;
    if (const Json* c = pos->get(names[i])) {
      if (!c->as_number(p(i)) || !std::isfinite(p(i))) return false;
    }
  }
  return true;
}

}  // namespace

Result<std::vector<RecordSample>> read_record_jsonl(const std::filesystem::path& file,
                                                    const std::string& arm) {
  std::ifstream is(file);
  if (!is) {
    return make_error(ErrorCode::kNotFound, "cannot open recording '" + file.string() +
                                                "' (written by `saictl record FILE`)");
  }
  std::vector<RecordSample> out;
  std::string line;
  int line_no = 0;
  int states = 0;
  while (std::getline(is, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const std::string where = file.string() + ": line " + std::to_string(line_no) + ": ";
    auto js = JsonParser(line).parse();
    if (!js) {
      return make_error(ErrorCode::kParse, where + "not valid JSON: " + js.error().message +
                                               "; a recording cut off mid-line (saictl killed) "
                                               "can be repaired by deleting that line");
    }
    if (js->type != Json::Type::kObject) {
      return make_error(ErrorCode::kParse, where + "expected a JSON object (one telemetry Frame)");
    }
    const Json* rs = js->get("robotState");
    if (rs == nullptr) continue;  // TimingStats and other frames
    ++states;
    const Json* arms = rs->get("arms");
    if (arms == nullptr || arms->type != Json::Type::kArray) {
      return make_error(ErrorCode::kParse, where + "robotState has no 'arms' array");
    }
    const Json* a = nullptr;
    std::string known;
    for (const auto& cand : arms->array) {
      const Json* name = cand.get("arm");
      const std::string n =
          name != nullptr && name->type == Json::Type::kString ? name->string : "";
      known += (known.empty() ? "" : ", ") + n;
      if (n == arm) a = &cand;
    }
    if (a == nullptr) {
      return make_error(ErrorCode::kNotFound, where + "no arm '" + arm + "' in robotState (arms: " +
                                                  known + "); use --arm");
    }
    RecordSample s;
    double stamp = 0.0;
    const Json* st = a->get("servoStampNs");
    if (st == nullptr || !st->as_number(stamp)) {
      return make_error(ErrorCode::kParse, where + "arm '" + arm + "' has no numeric servoStampNs");
    }
    s.t = stamp * 1e-9;
    if (!position_of(a->get("eePose"), s.ee)) {
      return make_error(ErrorCode::kParse,
                        where + "arm '" + arm + "' has no finite eePose.position (x, y, z)");
    }
    const Json* ga = a->get("goalActive");
    s.goal_active = ga != nullptr && ga->type == Json::Type::kBool && ga->boolean;
    s.goal.setZero();
    if (s.goal_active && !position_of(a->get("goal"), s.goal)) {
      return make_error(ErrorCode::kParse,
                        where + "arm '" + arm + "' has goalActive but no finite goal.position");
    }
    if (const Json* sv = a->get("state"); sv != nullptr && sv->type == Json::Type::kString) {
      s.state = sv->string;
    }
    if (const Json* rv = a->get("reason"); rv != nullptr && rv->type == Json::Type::kString) {
      s.reason = rv->string;
    }
    out.push_back(s);
  }
  if (states == 0) {
    return make_error(ErrorCode::kParse,
                      file.string() + ": no robotState frames in " + std::to_string(line_no) +
                          " lines; was sai-host publishing telemetry while recording?");
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const RecordSample& x, const RecordSample& y) { return x.t < y.t; });
  // The same servo snapshot can be published twice: keep one sample per stamp.
  out.erase(std::unique(out.begin(), out.end(),
                        [](const RecordSample& x, const RecordSample& y) { return x.t == y.t; }),
            out.end());
  return out;
}

Result<Trajectory> import_record(const std::filesystem::path& file, const ImportOptions& o) {
  if (!(o.dt_s > 0)) {
    return make_error(ErrorCode::kInvalidArgument, "--dt must be > 0");
  }
  auto rec = read_record_jsonl(file, o.arm);
  if (!rec) return std::unexpected(rec.error());
  const auto& s = *rec;
  if (s.size() < 2) {
    return make_error(ErrorCode::kParse,
                      file.string() + ": fewer than 2 samples of arm '" + o.arm + "'");
  }
  size_t first = 0, last = s.size() - 1;
  if (o.trim) {
    size_t i0 = 0;
    while (i0 < s.size() && !s[i0].goal_active) ++i0;
    if (i0 == s.size()) {
      return make_error(ErrorCode::kNotFound,
                        file.string() + ": arm '" + o.arm +
                            "' never had an active goal; record while `saictl stream` runs "
                            "(or import with --no-trim)");
    }
    const Eigen::Vector3d g0 = s[i0].goal;
    size_t i1 = i0;
    while (i1 < s.size() && (!s[i1].goal_active || (s[i1].goal - g0).norm() <= o.goal_eps_m)) ++i1;
    if (i1 == s.size()) {
      return make_error(ErrorCode::kNotFound,
                        file.string() +
                            ": the goal never left its first position (the streamed "
                            "reach is missing: recording stopped too early?)");
    }
    size_t i2 = i1;
    for (size_t i = i1 + 1; i < s.size(); ++i) {
      if (s[i].goal_active && (s[i].goal - s[i - 1].goal).norm() > 1e-7) i2 = i;
    }
    const double t_last = s[i2].t;
    size_t i3 = i2;
    for (size_t i = i2 + 1; i < s.size(); ++i) {
      // saictl releases the lease when its settle time is over, which holds the arm: the
      // recording of this reach ends there.
      if (s[i].state != "SAFETY_ENABLED") break;
      i3 = i;
      if (s[i].t - t_last >= o.max_tail_s) break;
      // Speed over >= 20 ms.
      size_t j = i;
      while (j > i2 && s[i].t - s[j].t < 0.02) --j;
      const double dt = s[i].t - s[j].t;
      // Settled means arrived: a pause short of the goal (a VM stall, the planner creeping)
      // does not end the reach.
      if (dt >= 0.02 && (s[i].ee - s[j].ee).norm() / dt < o.settle_speed_m_s &&
          s[i].t - t_last > 0.1 && (s[i].ee - s[i2].goal).norm() <= o.settle_distance_m) {
        break;
      }
    }
    first = i1 > 0 ? i1 - 1 : 0;
    last = i3;
    if (o.require_enabled) {
      for (size_t i = first; i <= last; ++i) {
        if (s[i].state != "SAFETY_ENABLED") {
          char buf[160];
          std::snprintf(buf, sizeof(buf), "%.3f s into the reach", s[i].t - s[first].t);
          return make_error(
              ErrorCode::kFault,
              file.string() + ": arm '" + o.arm + "' was " +
                  (s[i].state.empty() ? std::string("in an unknown state") : s[i].state) +
                  " (reason '" + s[i].reason + "') " + buf +
                  "; the reach is incomplete: record it again");
        }
      }
    }
  }
  const double t0 = s[first].t, t1 = s[last].t;
  if (!(t1 - t0 >= 2 * o.dt_s)) {
    return make_error(ErrorCode::kParse,
                      file.string() + ": the reach spans only " + std::to_string(t1 - t0) + " s");
  }
  const int n = static_cast<int>(std::floor((t1 - t0) / o.dt_s + 1e-9)) + 1;
  Trajectory out(n, 3);
  size_t k = first;
  for (int i = 0; i < n; ++i) {
    const double t = t0 + i * o.dt_s;
    while (k + 1 < last && s[k + 1].t < t) ++k;
    const auto& a = s[k];
    const auto& b = s[std::min(k + 1, last)];
    const double u = b.t > a.t ? std::clamp((t - a.t) / (b.t - a.t), 0.0, 1.0) : 0.0;
    out.row(i) = (100.0 * ((1 - u) * a.ee + u * b.ee)).transpose();
  }
  return out;
}

Result<void> write_demos_csv(const std::vector<Trajectory>& demos,
                             const std::filesystem::path& file) {
  if (demos.empty()) return make_error(ErrorCode::kInvalidArgument, "no demonstrations to write");
  const int dim = static_cast<int>(demos.front().cols());
  if (dim != 2 && dim != 3) {
    return make_error(ErrorCode::kInvalidArgument, "demonstrations must have 2 or 3 columns");
  }
  std::string os = dim == 3 ? "demo,t,x,y,z\n" : "demo,t,x,y\n";
  char buf[160];
  for (size_t d = 0; d < demos.size(); ++d) {
    if (demos[d].cols() != dim) {
      return make_error(ErrorCode::kInvalidArgument,
                        "demonstration " + std::to_string(d) + " has a different dimension");
    }
    for (Eigen::Index i = 0; i < demos[d].rows(); ++i) {
      if (dim == 3) {
        std::snprintf(buf, sizeof(buf), "%zu,%ld,%.4f,%.4f,%.4f\n", d, static_cast<long>(i),
                      demos[d](i, 0), demos[d](i, 1), demos[d](i, 2));
      } else {
        std::snprintf(buf, sizeof(buf), "%zu,%ld,%.4f,%.4f\n", d, static_cast<long>(i),
                      demos[d](i, 0), demos[d](i, 1));
      }
      os += buf;
    }
  }
  return io::write_file_atomic(file, os);
}

}  // namespace sai::host::skill
