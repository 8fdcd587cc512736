// Waiting on observable state instead of the wall clock: tests poll a condition with a generous
// bound (this VM stalls tens of ms at random), never sleep a fixed time and then count.
#pragma once

#include <chrono>
#include <thread>

namespace sai::test {

// Polls `done()` every millisecond until it is true (returns true) or `timeout_s` passed (false).
template <class Pred>
bool wait_until(Pred&& done, double timeout_s = 20.0) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (std::chrono::steady_clock::now() >= end) return done();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

}  // namespace sai::test
