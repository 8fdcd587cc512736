#include "host/skill/demo_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace sai::host::skill {
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    out.push_back(cell);
  }
  return out;
}

}  // namespace

Result<std::vector<Trajectory>> load_demos_csv(const std::filesystem::path& file) {
  std::ifstream is(file);
  if (!is) {
    return make_error(ErrorCode::kNotFound, "cannot open demonstration file '" + file.string() +
                                                "'; check the --demos folder (SAI_DATA_DIR)");
  }
  std::string line;
  if (!std::getline(is, line)) {
    return make_error(ErrorCode::kParse, file.string() + ": empty file; expected a header "
                                                         "'demo,t,x,y[,z],...'");
  }
  const auto header = split(line);
  auto col = [&](const std::string& name) {
    auto it = std::find(header.begin(), header.end(), name);
    return it == header.end() ? -1 : static_cast<int>(it - header.begin());
  };
  const int c_demo = col("demo"), c_t = col("t"), c_x = col("x"), c_y = col("y"), c_z = col("z");
  if (c_demo < 0 || c_t < 0 || c_x < 0 || c_y < 0) {
    return make_error(ErrorCode::kParse, file.string() + ": header '" + line +
                                             "' lacks one of demo,t,x,y (letters2d format)");
  }
  const int dim = c_z >= 0 ? 3 : 2;
  std::map<long, std::vector<std::pair<double, Eigen::VectorXd>>> rows;
  int line_no = 1;
  while (std::getline(is, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto cells = split(line);
    auto num = [&](int c, double& v) {
      if (c >= static_cast<int>(cells.size())) return false;
      const std::string& s = cells[c];
      auto res = std::from_chars(s.data(), s.data() + s.size(), v);
      return res.ec == std::errc() && std::isfinite(v);
    };
    double demo = 0, t = 0;
    Eigen::VectorXd p(dim);
    bool ok = num(c_demo, demo) && num(c_t, t) && num(c_x, p(0)) && num(c_y, p(1));
    if (ok && dim == 3) ok = num(c_z, p(2));
    if (!ok) {
      return make_error(ErrorCode::kParse, file.string() + ": line " + std::to_string(line_no) +
                                               ": expected finite numbers in demo,t,x,y" +
                                               (dim == 3 ? ",z" : "") + ", got '" + line + "'");
    }
    rows[std::lround(demo)].emplace_back(t, p);
  }
  std::vector<Trajectory> out;
  for (auto& [id, samples] : rows) {
    std::stable_sort(samples.begin(), samples.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    Trajectory tr(static_cast<int>(samples.size()), dim);
    for (size_t i = 0; i < samples.size(); ++i) tr.row(static_cast<int>(i)) = samples[i].second.transpose();
    out.push_back(std::move(tr));
  }
  if (out.empty()) {
    return make_error(ErrorCode::kParse, file.string() + ": no samples after the header");
  }
  return out;
}

Result<std::vector<Trajectory>> select_demos(const std::vector<Trajectory>& demos,
                                             const std::string& spec) {
  const int n = static_cast<int>(demos.size());
  if (spec.empty() || spec == "all") return demos;
  auto colon = spec.find(':');
  int count = 0;
  bool parsed = false;
  std::string which;
  if (colon != std::string::npos) {
    which = spec.substr(0, colon);
    const std::string num = spec.substr(colon + 1);
    auto res = std::from_chars(num.data(), num.data() + num.size(), count);
    parsed = res.ec == std::errc() && res.ptr == num.data() + num.size() &&
             (which == "first" || which == "last");
  }
  if (!parsed) {
    return make_error(ErrorCode::kInvalidArgument,
                      "demo selection '" + spec +
                          "' not understood; use all, first:N, last:N, first:-N or last:-N");
  }
  int begin = 0, end = n;
  if (which == "first") {
    end = count >= 0 ? std::min(count, n) : std::max(0, n + count);
  } else {
    begin = count >= 0 ? std::max(0, n - count) : std::min(n, -count);
  }
  if (begin >= end) {
    return make_error(ErrorCode::kInvalidArgument,
                      "demo selection '" + spec + "' leaves no demonstrations out of " +
                          std::to_string(n));
  }
  return std::vector<Trajectory>(demos.begin() + begin, demos.begin() + end);
}

Result<std::vector<std::filesystem::path>> list_files(const std::filesystem::path& dir,
                                                      const std::string& suffix) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    std::string msg = "folder '";
    msg += dir.string();
    msg += "' does not exist or is not a directory; give an existing directory";
    return make_error(ErrorCode::kNotFound, msg);
  }
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (e.is_regular_file() && name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
      out.push_back(e.path());
    }
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) {
    std::string msg = "no *";
    msg += suffix;
    msg += " files in folder ";
    msg += dir.string();
    return make_error(ErrorCode::kNotFound, msg);
  }
  return out;
}

}  // namespace sai::host::skill
