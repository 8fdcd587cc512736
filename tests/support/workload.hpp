// The reduced workload of the slow CI stages: under ASan + UBSan (scripts/test.sh --asan) and
// under qemu-user (scripts/ci-cross.sh) code computes 10-60x slower than natively, and the few
// cases built around a big input (EM on whole datasets, dozens of random closed-loop scenes)
// dominate those stages. Those stages set SAI_TEST_REDUCED=1, and such a case then runs a smaller
// input that goes through the same code (fewer EM iterations or demonstrations, fewer scenes),
// checking the same properties. The default suite never sets it: the full input always runs there.
#pragma once

#include <cstdio>
#include <cstdlib>

namespace sai::test {

// True when SAI_TEST_REDUCED is exactly "1" (read on every call: a test may change it).
inline bool reduced_workload() {
  const char* env = std::getenv("SAI_TEST_REDUCED");
  return env != nullptr && env[0] == '1' && env[1] == '\0';
}

// `full` normally, `reduced` under SAI_TEST_REDUCED=1; says so on stderr when it picks `reduced`,
// so a log shows which input a case ran.
template <class T>
T workload(const char* what, T full, T reduced) {
  if (!reduced_workload()) return full;
  std::fprintf(stderr, "SAI_TEST_REDUCED=1: %s reduced\n", what);
  return reduced;
}

}  // namespace sai::test
