// Not a test of sai: the probe of tests/CMakeLists.txt's test_skip_policy. Its one test skips, so
// support/gtest_main.cpp must exit with the skip code that ctest reports as "skipped".
#include <gtest/gtest.h>

TEST(SkipProbe, SkipsItself) { GTEST_SKIP() << "this probe always skips"; }
