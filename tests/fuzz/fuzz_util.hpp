// Helpers of the libFuzzer harnesses (tests/fuzz, built with clang++-16, SAI_FUZZ=ON).
// The YAML and model loaders take file paths: the input goes to one temp file per process.
// An invariant broken by an input the loader accepted is a crash (SAI_FUZZ_CHECK), so libFuzzer
// keeps the input as an artifact.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace sai::fuzz {

// Writes the input to <tmp>/sai-fuzz-<pid>/input<suffix> and returns that path.
inline std::filesystem::path write_input(const std::uint8_t* data, std::size_t size,
                                         const std::string& suffix) {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("sai-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  const auto file = dir / ("input" + suffix);
  FILE* f = std::fopen(file.c_str(), "wb");
  if (f == nullptr || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
    std::fprintf(stderr, "sai fuzz: cannot write %s\n", file.c_str());
    std::abort();
  }
  return file;
}

[[noreturn]] inline void invariant_failed(const char* what, const char* file, int line) {
  std::fprintf(stderr, "sai fuzz: invariant broken at %s:%d: %s\n", file, line, what);
  std::abort();
}

}  // namespace sai::fuzz

#define SAI_FUZZ_CHECK(cond) \
  ((cond) ? (void)0 : ::sai::fuzz::invariant_failed(#cond, __FILE__, __LINE__))
