#include "host/skill/demo_io.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "shared/io/demo_csv.hpp"

namespace sai::host::skill {

Result<std::vector<Trajectory>> load_demos_csv(const std::filesystem::path& file) {
  auto csv = io::read_demo_csv(file);  // the one letters2d reader (shared/io/demo_csv.hpp)
  if (!csv) {
    Error e = csv.error();
    if (e.code == ErrorCode::kNotFound) e.message += "; check the --demos folder (SAI_DATA_DIR)";
    return std::unexpected(e);
  }
  std::vector<Trajectory> out;
  for (const auto& [id, samples] : csv->demos) {
    Trajectory tr(static_cast<int>(samples.size()), csv->dim);
    for (size_t i = 0; i < samples.size(); ++i) {
      for (int k = 0; k < csv->dim; ++k) {
        tr(static_cast<int>(i), k) = samples[i].p[static_cast<std::size_t>(k)];
      }
    }
    out.push_back(std::move(tr));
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
    return make_error(
        ErrorCode::kInvalidArgument,
        "demo selection '" + spec + "' leaves no demonstrations out of " + std::to_string(n));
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
