#include "shared/config/search_path.hpp"

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <set>
#include <system_error>

// Compiled into this file only (shared/CMakeLists.txt): the build and source trees and the
// checkout's data folder, used solely while the running binary is inside the build tree.
#ifndef SAI_BUILD_TREE_DIR
#error "SAI_BUILD_TREE_DIR must be defined by the build"
#endif
#ifndef SAI_SOURCE_TREE_DIR
#error "SAI_SOURCE_TREE_DIR must be defined by the build"
#endif
#ifndef SAI_DEFAULT_DATA_DIR
#error "SAI_DEFAULT_DATA_DIR must be defined by the build"
#endif

namespace sai::config {
namespace fs = std::filesystem;

namespace {

std::mutex& override_mutex() {
  static std::mutex m;
  return m;
}
std::optional<std::string>& override_value() {
  static std::optional<std::string> v;
  return v;
}
std::optional<std::string>& data_override_value() {
  static std::optional<std::string> v;
  return v;
}

// An empty value removes the override.
void set_override(std::optional<std::string>& slot, std::string value) {
  std::lock_guard lock(override_mutex());
  if (value.empty()) {
    slot.reset();
  } else {
    slot = std::move(value);
  }
}

std::vector<std::string> split_colons(const std::string& s) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t end = s.find(':', start);
    const std::string part =
        s.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!part.empty()) out.push_back(part);
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return out;
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

bool is_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}

fs::path canonical_or_self(const fs::path& p) {
  std::error_code ec;
  fs::path c = fs::weakly_canonical(p, ec);
  return ec ? p : c;
}

// The first folder of `dirs` holding the file `relative`.
std::optional<fs::path> first_file(const std::vector<SearchDir>& dirs, const fs::path& relative) {
  for (const auto& d : dirs) {
    fs::path p = d.dir / relative;
    if (is_file(p)) return p;
  }
  return std::nullopt;
}

// One line per folder ("  DIR (origin)"); a folder that does not exist is marked (the config
// path has left those out already, the data path lists them so a mistyped SAI_DATA_DIR shows).
std::string describe(const std::vector<SearchDir>& dirs, const char* when_empty) {
  std::string s;
  for (const auto& d : dirs) {
    s +=
        "  " + d.dir.string() + " (" + d.origin + (is_dir(d.dir) ? "" : "; does not exist") + ")\n";
  }
  if (s.empty()) s = std::string("  (no folder: ") + when_empty + ")\n";
  return s;
}

// `relative` in the first folder of `dirs` that holds it; else kNotFound naming every folder.
Result<fs::path> find_file(const std::vector<SearchDir>& dirs, std::string_view relative,
                           const char* what, const char* when_empty, const char* fix) {
  if (auto p = first_file(dirs, relative)) return *p;
  return make_error(ErrorCode::kNotFound, std::string("no ") + what + " file '" +
                                              std::string(relative) + "' in the " + what +
                                              " search path:\n" + describe(dirs, when_empty) + fix);
}

bool is_inside(const fs::path& child, const fs::path& parent) {
  const fs::path c = canonical_or_self(child);
  const fs::path p = canonical_or_self(parent);
  auto [pe, ce] = std::mismatch(p.begin(), p.end(), c.begin(), c.end());
  return pe == p.end();
}

}  // namespace

void set_search_path_override(std::string colon_separated) {
  set_override(override_value(), std::move(colon_separated));
}

fs::path executable_path() {
  std::error_code ec;
  fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : p;
}

bool running_from_build_tree() {
  const fs::path exe = executable_path();
  return !exe.empty() && is_inside(exe, SAI_BUILD_TREE_DIR);
}

std::optional<fs::path> install_prefix() {
  const fs::path exe = executable_path();
  if (exe.empty() || is_inside(exe, SAI_BUILD_TREE_DIR) || exe.parent_path().filename() != "bin") {
    return std::nullopt;
  }
  return exe.parent_path().parent_path();
}

std::vector<SearchDir> search_path() {
  std::vector<SearchDir> out;
  std::set<fs::path> seen;
  auto add = [&](const fs::path& d, const std::string& origin) {
    if (!is_dir(d)) return;
    const fs::path c = canonical_or_self(d);
    if (!seen.insert(c).second) return;
    out.push_back({d.lexically_normal(), origin});
  };
  std::optional<std::string> over;
  {
    std::lock_guard lock(override_mutex());
    over = override_value();
  }
  if (over) {
    for (const auto& d : split_colons(*over)) add(d, "--config-path");
  } else if (const char* env = std::getenv("SAI_CONFIG_PATH"); env && *env) {
    for (const auto& d : split_colons(env)) add(d, "SAI_CONFIG_PATH");
  }
  add("/etc/sai", "/etc");
  if (const auto prefix = install_prefix()) {
    add(*prefix / "etc" / "sai", "prefix");
    add(*prefix / "share" / "sai", "prefix");
  }
  if (running_from_build_tree()) add(fs::path(SAI_SOURCE_TREE_DIR) / "config", "source tree");
  return out;
}

constexpr const char* kNoConfigFolder = "set SAI_CONFIG_PATH or pass --config-path DIR";
constexpr const char* kNoDataFolder = "set SAI_DATA_DIR or pass --data-dir DIR";

std::string describe_search_path() { return describe(search_path(), kNoConfigFolder); }

Result<fs::path> find_config_file(std::string_view relative) {
  return find_file(search_path(), relative, "config", kNoConfigFolder,
                   "install sai (cmake --install, or the sai-rt / sai-host packages), set "
                   "SAI_CONFIG_PATH, or pass --config-path DIR");
}

Result<fs::path> resolve_config(std::string_view kind, std::string_view name_or_path) {
  const std::string arg(name_or_path);
  if (arg.empty()) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "empty " + std::string(kind) + " name: give a name (e.g. jaco2) or a YAML file");
  }
  const fs::path as_path(arg);
  const bool looks_like_path = arg.find('/') != std::string::npos ||
                               as_path.extension() == ".yaml" || as_path.extension() == ".yml";
  if (is_file(as_path) || looks_like_path) {
    if (!is_file(as_path)) {
      return make_error(ErrorCode::kNotFound, std::string(kind) + " file '" + arg +
                                                  "' does not exist (working directory " +
                                                  fs::current_path().string() +
                                                  "); give an existing file or a name");
    }
    return as_path;
  }
  const std::string rel = std::string(kind) + "/" + arg + ".yaml";
  const auto dirs = search_path();
  if (auto p = first_file(dirs, rel)) return *p;
  std::set<std::string> known;
  for (const auto& d : dirs) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d.dir / kind, ec)) {
      if (e.path().extension() == ".yaml") known.insert(e.path().stem().string());
    }
  }
  std::string names;
  for (const auto& k : known) names += (names.empty() ? "" : ", ") + k;
  return make_error(ErrorCode::kNotFound,
                    "no " + std::string(kind) + " named '" + arg + "' (" + rel +
                        ") in the config search path:\n" + describe_search_path() +
                        (names.empty() ? std::string("no ") + std::string(kind) + " there at all"
                                       : "known: " + names) +
                        "; give one of those, a YAML file, or add a folder with SAI_CONFIG_PATH");
}

Result<fs::path> find_config_root(std::string_view kind) {
  for (const auto& d : search_path()) {
    if (is_dir(d.dir / kind)) return d.dir;
  }
  return make_error(ErrorCode::kNotFound,
                    "no folder '" + std::string(kind) + "/' in the config search path:\n" +
                        describe_search_path() + "set SAI_CONFIG_PATH or pass --config-dir DIR");
}

void set_data_dir_override(std::string dir) { set_override(data_override_value(), std::move(dir)); }

std::vector<SearchDir> data_search_path() {
  std::vector<SearchDir> out;
  std::optional<std::string> over;
  {
    std::lock_guard lock(override_mutex());
    over = data_override_value();
  }
  if (over) {
    out.push_back({fs::path(*over).lexically_normal(), "--data-dir"});
  } else if (const char* env = std::getenv("SAI_DATA_DIR"); env && *env) {
    out.push_back({fs::path(env).lexically_normal(), "SAI_DATA_DIR"});
  }
  if (const auto prefix = install_prefix()) {
    out.push_back({*prefix / "share" / "sai" / "data", "prefix"});
  }
  if (running_from_build_tree()) {
    out.push_back({fs::path(SAI_DEFAULT_DATA_DIR).lexically_normal(), "build tree default"});
  }
  return out;
}

std::string describe_data_search_path() { return describe(data_search_path(), kNoDataFolder); }

Result<fs::path> find_data_file(std::string_view relative) {
  return find_file(data_search_path(), relative, "data", kNoDataFolder,
                   "point SAI_DATA_DIR or --data-dir at the folder holding the datasets (the "
                   "team's shared/data), or put them in <prefix>/share/sai/data");
}

}  // namespace sai::config
