// Where sai's binaries find their configuration (robots, scenes, host and skill settings), so the
// same binary works from a build tree, a `cmake --install` prefix and the Debian packages.
//
// Search path, first hit wins, file by file (so /etc/sai/host/gateway.yaml overrides the packaged
// one and everything else still comes from share/sai):
//   1. the --config-path flag (set_override), else $SAI_CONFIG_PATH: folders separated by ':'
//   2. /etc/sai
//   3. <prefix>/etc/sai and <prefix>/share/sai, <prefix> being the folder above the running
//      binary's bin/ (so a prefix install is relocatable)
//   4. the source tree's config/, only while the running binary lives in the build tree
//
// A robot or scene may be named instead of given as a file: `--robot jaco2` is
// <dir>/robots/jaco2.yaml in the first folder of the path that has it.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "shared/error.hpp"

namespace sai::config {

// Replaces $SAI_CONFIG_PATH for this process (from a --config-path flag): folders joined by ':'.
// An empty string removes the override.
void set_search_path_override(std::string colon_separated);

// The folders searched, in order, with the reason each is there ("SAI_CONFIG_PATH", "/etc",
// "prefix", "source tree"). Folders that do not exist are left out.
struct SearchDir {
  std::filesystem::path dir;
  std::string origin;
};
std::vector<SearchDir> search_path();

// One line per folder, for error messages and --help: "  /etc/sai (/etc)\n  ...".
std::string describe_search_path();

// A config file below the search path's folders, e.g. "host/gateway.yaml".
// Not found: kNotFound naming the file and every folder searched.
Result<std::filesystem::path> find_config_file(std::string_view relative);

// `name_or_path` as the user gave it for a config of `kind` ("robots", "scenes"): an existing
// file, or a path (has a '/' or ends in .yaml/.yml) is used as it is; a bare name is looked up as
// <kind>/<name>.yaml. Errors say which names exist.
Result<std::filesystem::path> resolve_config(std::string_view kind, std::string_view name_or_path);

// The first folder of the search path that holds a `kind` folder (e.g. "liquids"), for
// components that take a config root.
Result<std::filesystem::path> find_config_root(std::string_view kind);

// The datasets (DESIGN.md §2: read at run time, never installed with the code), e.g.
// "letters2d/csv/S.csv". Search path, first folder holding the file wins:
//   1. the --data-dir flag (set_data_dir_override), else $SAI_DATA_DIR: one folder each
//   2. <prefix>/share/sai/data, <prefix> as for configs (an installed binary only)
//   3. the checkout's ../shared/data (the build's SAI_DEFAULT_DATA_DIR), only while the running
//      binary lives in the build tree
// Unlike the config path, folders that do not exist are listed too, so an error shows a mistyped
// SAI_DATA_DIR.
void set_data_dir_override(std::string dir);  // an empty string removes the override
// The folders searched, in order ("--data-dir", "SAI_DATA_DIR", "prefix", "build tree default").
std::vector<SearchDir> data_search_path();
// One line per folder: "  /opt/sai/share/sai/data (prefix)\n", "... (SAI_DATA_DIR; does not
// exist)\n".
std::string describe_data_search_path();
// Not found: kNotFound naming the file and every folder searched.
Result<std::filesystem::path> find_data_file(std::string_view relative);

// The running binary (/proc/self/exe) and whether it lives in this project's build tree.
std::filesystem::path executable_path();
bool running_from_build_tree();
// The folder above the running binary's bin/ when it runs from outside the build tree (an
// installed binary, so the install is relocatable); nullopt otherwise.
std::optional<std::filesystem::path> install_prefix();

}  // namespace sai::config
