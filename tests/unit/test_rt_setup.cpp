#include <gtest/gtest.h>

#include <cerrno>

#include "rt/runtime/rt_setup.hpp"

namespace sai::rt {
namespace {

TEST(RtSetup, ParsesModes) {
  EXPECT_EQ(*parse_rt_mode("best-effort"), RtMode::kBestEffort);
  EXPECT_EQ(*parse_rt_mode("enforce"), RtMode::kEnforce);
  auto bad = parse_rt_mode("fast");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("'fast'"), std::string::npos);
}

TEST(RtSetup, ExplainsErrnoWithCauseAndFix) {
  const auto eperm = explain_errno("SCHED_FIFO", EPERM);
  EXPECT_NE(eperm.find("errno 1"), std::string::npos);
  EXPECT_NE(eperm.find("CAP_SYS_NICE"), std::string::npos);
  EXPECT_NE(eperm.find("setcap"), std::string::npos);
  EXPECT_NE(explain_errno("mlockall", ENOMEM).find("RLIMIT_MEMLOCK"), std::string::npos);
}

TEST(RtSetup, BestEffortNeverFailsAndReportsKernel) {
  RtProcessOptions o;
  o.heap_prefault_bytes = 1u << 20;
  auto rep = setup_process(o);
  ASSERT_TRUE(rep.has_value());
  EXPECT_FALSE(rep->kernel.empty());
  EXPECT_EQ(rep->heap_prefaulted, 1u << 20);
  // Either it is a PREEMPT_RT kernel, or a warning says it is not and how to fix it.
  if (!rep->preempt_rt) {
    bool warned = false;
    for (const auto& w : rep->warnings) warned = warned || w.find("PREEMPT_RT") != std::string::npos;
    EXPECT_TRUE(warned);
  }
}

TEST(RtSetup, EnforceFailsWithoutRtKernel) {
  RtProcessOptions o;
  o.mode = RtMode::kEnforce;
  o.heap_prefault_bytes = 0;
  auto rep = setup_process(o);
  if (rep.has_value()) {
    EXPECT_TRUE(rep->preempt_rt);
    EXPECT_TRUE(rep->memory_locked);
  } else {
    EXPECT_FALSE(rep.error().message.empty());
  }
}

TEST(RtSetup, ThreadNameAndCpuValidation) {
  RtThreadOptions t;
  t.name = "sai-test";
  t.cpu = 1000;  // no such CPU (within CPU_SETSIZE)
  auto best = setup_current_thread(t, RtMode::kBestEffort);
  ASSERT_TRUE(best.has_value());
  EXPECT_FALSE(best->pinned);
  ASSERT_FALSE(best->warnings.empty());
  auto enforce = setup_current_thread(t, RtMode::kEnforce);
  EXPECT_FALSE(enforce.has_value());
}

}  // namespace
}  // namespace sai::rt
