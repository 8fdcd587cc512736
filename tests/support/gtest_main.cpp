// main() of every gtest binary: like gtest_main, but a run in which a test was skipped (GTEST_SKIP)
// and none failed exits with kSkipExitCode, which tests/CMakeLists.txt declares as the tests'
// SKIP_RETURN_CODE, so ctest reports the binary as skipped instead of counting the skip as a pass.
// (A failure always wins: exit 1, whatever was skipped.)
#include <cstdio>

#include <gtest/gtest.h>

namespace {
constexpr int kSkipExitCode = 77;
}

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const int rc = RUN_ALL_TESTS();
  if (rc != 0) return rc;
  const auto* unit = ::testing::UnitTest::GetInstance();
  if (unit->skipped_test_count() > 0) {
    std::printf("sai: %d test(s) skipped and none failed -> exit %d (ctest: skipped, not passed)\n",
                unit->skipped_test_count(), kSkipExitCode);
    return kSkipExitCode;
  }
  return 0;
}
