// Waiting on observable state instead of the wall clock: tests poll a condition with a generous
// bound (this VM stalls tens of ms at random), never sleep a fixed time and then count.
//
// Every bound scales with SAI_TEST_TIME_SCALE (a number in [1, 100], default 1): the sanitizer
// stages of scripts/test.sh set it (ASan + UBSan and TSan slow code down several times), so a
// bound that is generous at full speed stays generous there. Tests with their own wait loops
// scale their bounds with scaled() / scaled_ms().
#pragma once

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <thread>

namespace sai::test {

// The value of SAI_TEST_TIME_SCALE: nullopt when it is not a number in [1, 100].
inline std::optional<double> parse_time_scale(const char* text) {
  if (text == nullptr || *text == '\0') return 1.0;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v) || v < 1.0 || v > 100.0) return std::nullopt;
  return v;
}

// SAI_TEST_TIME_SCALE, read once; a malformed value stops the test binary with the reason.
inline double time_scale() {
  static const double scale = [] {
    const char* env = std::getenv("SAI_TEST_TIME_SCALE");
    const auto v = parse_time_scale(env);
    if (!v) {
      std::fprintf(stderr, "SAI_TEST_TIME_SCALE='%s' is not a number in [1, 100]\n", env);
      std::exit(2);
    }
    return *v;
  }();
  return scale;
}

inline double scaled(double seconds) { return seconds * time_scale(); }
inline int scaled_ms(int ms) { return static_cast<int>(std::lround(ms * time_scale())); }

// Polls `done()` every millisecond until it is true (returns true) or `timeout_s` (times
// SAI_TEST_TIME_SCALE) passed (false).
template <class Pred>
bool wait_until(Pred&& done, double timeout_s = 20.0) {
  const auto end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(scaled(timeout_s));
  while (!done()) {
    if (std::chrono::steady_clock::now() >= end) return done();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

// True when the test binary runs under an emulator (SAI_TEST_EMULATED=1: tests/CMakeLists.txt
// sets it on every test of a cross build, which ctest starts through
// CMAKE_CROSSCOMPILING_EMULATOR, e.g. qemu-aarch64). Emulated code computes 40-65x slower, so a
// test whose subject is real-time compute throughput (a planner or a simulation keeping up with
// the wall clock) skips itself there, saying why; it runs natively.
inline bool under_emulator() {
  const char* env = std::getenv("SAI_TEST_EMULATED");
  return env != nullptr && env[0] == '1' && env[1] == '\0';
}

}  // namespace sai::test
