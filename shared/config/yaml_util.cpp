#include "shared/config/yaml_util.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string_view>

namespace sai::config {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool parse_plain(std::string_view s, double& out) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  auto res = std::from_chars(s.data(), s.data() + s.size(), out);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

// "1.5", "-2e-3", "pi", "-pi/2", "2*pi", "3*pi/2", "0.5*pi".
bool parse_number(std::string_view s, double& out) {
  s = trim(s);
  const size_t pi = s.find("pi");
  if (pi == std::string_view::npos) return parse_plain(s, out);
  std::string_view head = trim(s.substr(0, pi));
  std::string_view tail = trim(s.substr(pi + 2));
  double sign = 1.0;
  if (!head.empty() && (head.front() == '-' || head.front() == '+')) {
    sign = head.front() == '-' ? -1.0 : 1.0;
    head = trim(head.substr(1));
  }
  double factor = 1.0;
  if (!head.empty()) {
    if (head.back() != '*') return false;
    head.remove_suffix(1);
    if (!parse_plain(head, factor) || (!head.empty() && (head.front() == '-'))) return false;
  }
  double divisor = 1.0;
  if (!tail.empty()) {
    if (tail.front() != '/') return false;
    if (!parse_plain(tail.substr(1), divisor) || divisor == 0.0) return false;
  }
  out = sign * factor * std::numbers::pi / divisor;
  return true;
}

std::string kind(const YAML::Node& n) {
  if (!n.IsDefined()) return "nothing";
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "null (empty value)";
    case YAML::NodeType::Scalar:
      return "'" + n.Scalar() + "'";
    case YAML::NodeType::Sequence:
      return "a list";
    case YAML::NodeType::Map:
      return "a map";
    default:
      return "an undefined node";
  }
}

int line_of(const YAML::Node& n) {
  try {
    if (!n.IsDefined()) return -1;
    const YAML::Mark m = n.Mark();
    return m.is_null() ? -1 : m.line + 1;
  } catch (const YAML::Exception&) {
    return -1;
  }
}

}  // namespace

Result<Node> Node::load_string(const std::string& text, const std::string& source) {
  try {
    return Node(YAML::Load(text), source, "");
  } catch (const YAML::Exception& e) {
    const std::string where = e.mark.is_null()
                                  ? std::string()
                                  : " at line " + std::to_string(e.mark.line + 1) + ", column " +
                                        std::to_string(e.mark.column + 1);
    return make_error(ErrorCode::kParse, source + ": YAML syntax error" + where + ": " + e.msg);
  }
}

Result<Node> Node::load_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) {
    return make_error(ErrorCode::kNotFound,
                      file.string() +
                          ": cannot open file (does it exist? relative paths are "
                          "relative to the including file or the working directory)");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return load_string(ss.str(), file.string());
}

bool Node::has(const std::string& key) const {
  if (!node_.IsMap()) return false;
  const YAML::Node& n = node_;
  return n[key].IsDefined();
}

Error Node::error(ErrorCode code, const std::string& what) const {
  std::string msg = file_ + ": ";
  if (!path_.empty()) msg += path_ + ": ";
  msg += what;
  if (const int line = line_of(node_); line > 0) msg += " (line " + std::to_string(line) + ")";
  return Error{code, std::move(msg)};
}

Result<Node> Node::child(const std::string& key) const {
  const std::string path = path_.empty() ? key : path_ + "." + key;
  if (!node_.IsMap()) {
    return std::unexpected(error(ErrorCode::kInvalidArgument,
                                 "expected a map with field '" + key + "', got " + kind(node_)));
  }
  const YAML::Node& n = node_;
  YAML::Node c = n[key];
  if (!c.IsDefined()) {
    return std::unexpected(error(ErrorCode::kNotFound, "missing required field '" + key + "'"));
  }
  return Node(c, file_, path);
}

Result<Node> Node::at(size_t index) const {
  if (!node_.IsSequence()) {
    return std::unexpected(
        error(ErrorCode::kInvalidArgument, "expected a list, got " + kind(node_)));
  }
  if (index >= node_.size()) {
    return std::unexpected(
        error(ErrorCode::kNotFound, "index " + std::to_string(index) + " out of range (list has " +
                                        std::to_string(node_.size()) + " entries)"));
  }
  return Node(node_[index], file_, path_ + "[" + std::to_string(index) + "]");
}

Result<double> Node::as_double() const {
  double v = 0.0;
  if (!node_.IsScalar() || !parse_number(node_.Scalar(), v) || !std::isfinite(v)) {
    return std::unexpected(error(ErrorCode::kInvalidArgument,
                                 "expected a finite number (or a multiple of pi such as "
                                 "'-pi/2'), got " +
                                     kind(node_)));
  }
  return v;
}

Result<int> Node::as_int() const {
  int v = 0;
  if (node_.IsScalar()) {
    std::string_view s = trim(node_.Scalar());
    if (!s.empty() && s.front() == '+') s.remove_prefix(1);
    auto res = std::from_chars(s.data(), s.data() + s.size(), v);
    if (!s.empty() && res.ec == std::errc() && res.ptr == s.data() + s.size()) return v;
  }
  return std::unexpected(
      error(ErrorCode::kInvalidArgument, "expected an integer, got " + kind(node_)));
}

Result<bool> Node::as_bool() const {
  bool v = false;
  if (node_.IsScalar() && YAML::convert<bool>::decode(node_, v)) return v;
  return std::unexpected(
      error(ErrorCode::kInvalidArgument, "expected true or false, got " + kind(node_)));
}

Result<std::string> Node::as_string() const {
  if (!node_.IsScalar()) {
    return std::unexpected(
        error(ErrorCode::kInvalidArgument, "expected a string, got " + kind(node_)));
  }
  return node_.Scalar();
}

Result<std::vector<double>> Node::as_doubles() const {
  if (!node_.IsSequence()) {
    return std::unexpected(
        error(ErrorCode::kInvalidArgument, "expected a list of numbers, got " + kind(node_)));
  }
  std::vector<double> out;
  out.reserve(node_.size());
  for (size_t i = 0; i < node_.size(); ++i) {
    auto n = at(i);
    if (!n) return std::unexpected(n.error());
    auto v = n->as_double();
    if (!v) return std::unexpected(v.error());
    out.push_back(*v);
  }
  return out;
}

Result<Eigen::Vector3d> Node::as_vec3() const {
  if (!node_.IsSequence() || node_.size() != 3) {
    return std::unexpected(error(
        ErrorCode::kInvalidArgument,
        "expected a list of 3 numbers [x, y, z], got " +
            (node_.IsSequence() ? "a list of " + std::to_string(node_.size()) : kind(node_))));
  }
  auto v = as_doubles();
  if (!v) return std::unexpected(v.error());
  return Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
}

Result<double> Node::required_double(const std::string& key) const {
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_double();
}

Result<int> Node::required_int(const std::string& key) const {
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_int();
}

Result<std::string> Node::required_string(const std::string& key) const {
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_string();
}

Result<Eigen::Vector3d> Node::required_vec3(const std::string& key) const {
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_vec3();
}

Result<double> Node::get_double(const std::string& key, double fallback) const {
  if (!has(key)) return fallback;
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_double();
}

namespace {
std::string num_text(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

Result<double> Node::get_positive(const std::string& key, double fallback) const {
  auto v = get_double(key, fallback);
  if (!v || *v > 0.0) return v;
  const auto c = child(key);
  const std::string what = "expected a number > 0, got " + num_text(*v);
  return std::unexpected(c ? c->error(ErrorCode::kInvalidArgument, what)
                           : error(ErrorCode::kInvalidArgument, key + ": " + what));
}

Result<double> Node::get_in_range(const std::string& key, double fallback, double lo,
                                  double hi) const {
  auto v = get_double(key, fallback);
  if (!v || (*v >= lo && *v <= hi)) return v;
  const auto c = child(key);
  const std::string what =
      "expected a number in [" + num_text(lo) + ", " + num_text(hi) + "], got " + num_text(*v);
  return std::unexpected(c ? c->error(ErrorCode::kInvalidArgument, what)
                           : error(ErrorCode::kInvalidArgument, key + ": " + what));
}

Result<int> Node::get_int(const std::string& key, int fallback) const {
  if (!has(key)) return fallback;
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_int();
}

Result<bool> Node::get_bool(const std::string& key, bool fallback) const {
  if (!has(key)) return fallback;
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_bool();
}

Result<std::string> Node::get_string(const std::string& key, const std::string& fallback) const {
  if (!has(key)) return fallback;
  auto c = child(key);
  if (!c) return std::unexpected(c.error());
  return c->as_string();
}

}  // namespace sai::config

namespace sai::config {

int Node::line() const { return line_of(node_); }

Result<void> Node::expect_keys(std::initializer_list<std::string_view> allowed) const {
  if (!node_.IsMap()) {
    return std::unexpected(
        error(ErrorCode::kInvalidArgument, "expected a map, got " + kind(node_)));
  }
  for (const auto& kv : node_) {
    const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
    bool known = false;
    for (std::string_view a : allowed) known = known || key == a;
    if (!known) {
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      const std::string path = path_.empty() ? key : path_ + "." + key;
      Node at_key(kv.first, file_, path);
      return std::unexpected(
          at_key.error(ErrorCode::kInvalidArgument,
                       "unknown field '" + key + "' (expected one of: " + list + ")"));
    }
  }
  return {};
}

}  // namespace sai::config
