// Helpers for reading YAML config with errors that name the file, the field path and the
// offending value, e.g.
//   "config/robots/jaco2.yaml: arms[0].joints[2].d: expected a finite number, got 'abc' (line 14)".
// Numbers may also be written as multiples of pi: "pi", "-pi/2", "2*pi", "pi/4".
#pragma once

#include <filesystem>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include <yaml-cpp/yaml.h>
#include <Eigen/Core>

#include "shared/error.hpp"

namespace sai::config {

// A YAML node together with where it is (file + field path) for error messages.
class Node {
 public:
  Node(YAML::Node node, std::string file, std::string path)
      : node_(std::move(node)), file_(std::move(file)), path_(std::move(path)) {}

  static Result<Node> load_file(const std::filesystem::path& file);
  static Result<Node> load_string(const std::string& text, const std::string& source);

  bool has(const std::string& key) const;
  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  size_t size() const { return node_.size(); }
  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  const YAML::Node& raw() const { return node_; }

  Result<Node> child(const std::string& key) const;  // required field
  Result<Node> at(size_t index) const;               // sequence element
  Result<double> as_double() const;                  // finite
  Result<int> as_int() const;
  Result<bool> as_bool() const;
  Result<std::string> as_string() const;
  Result<Eigen::Vector3d> as_vec3() const;         // [x, y, z], finite
  Result<std::vector<double>> as_doubles() const;  // [a, b, ...], finite

  // Required fields in one step (std::expected::and_then is missing from gcc 12's libstdc++).
  Result<double> required_double(const std::string& key) const;
  Result<int> required_int(const std::string& key) const;
  Result<std::string> required_string(const std::string& key) const;
  Result<Eigen::Vector3d> required_vec3(const std::string& key) const;

  // Optional fields: the default when absent, an error when present but malformed.
  Result<double> get_double(const std::string& key, double fallback) const;
  Result<int> get_int(const std::string& key, int fallback) const;
  Result<bool> get_bool(const std::string& key, bool fallback) const;
  Result<std::string> get_string(const std::string& key, const std::string& fallback) const;
  // Shared validators: the optional number must also be > 0 (get_positive) or in [lo, hi]
  // (get_in_range); the error names the file, the field, the value and the range.
  Result<double> get_positive(const std::string& key, double fallback) const;
  Result<double> get_in_range(const std::string& key, double fallback, double lo, double hi) const;

  // A map whose keys are all in `allowed`; otherwise an error naming the unknown key (typos).
  Result<void> expect_keys(std::initializer_list<std::string_view> allowed) const;
  // 1-based line of this node in its file, or -1 if unknown.
  int line() const;

  // "<file>: <path>: <what>" (+ line), as an Error with the given code.
  Error error(ErrorCode code, const std::string& what) const;

 private:
  YAML::Node node_;
  std::string file_;
  std::string path_;
};

}  // namespace sai::config
