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
    for (const auto& w : rep->warnings)
      warned = warned || w.find("PREEMPT_RT") != std::string::npos;
    EXPECT_TRUE(warned);
  }
}

TEST(RtSetup, ReadsPreemptRtFromTheFlagOrTheVersion) {
  EXPECT_FALSE(is_preempt_rt({"6.1.0-13-amd64 #1 SMP PREEMPT_DYNAMIC Debian 6.1.55-1", -1}));
  EXPECT_FALSE(is_preempt_rt({"6.1.0-13-amd64 #1 SMP PREEMPT_DYNAMIC Debian 6.1.55-1", 0}));
  EXPECT_TRUE(is_preempt_rt({"6.1.0-13-rt-amd64 #1 SMP PREEMPT_RT Debian 6.1.55-1", -1}));
  EXPECT_TRUE(is_preempt_rt({"6.1.0-13-amd64 #1 SMP", 1}));
  EXPECT_FALSE(read_kernel_facts().kernel.empty());
}

// Deterministic on any machine: the kernel facts are injected, not read from this VM.
TEST(RtSetup, EnforceFailsWithoutRtKernel) {
  RtProcessOptions o;
  o.mode = RtMode::kEnforce;
  o.heap_prefault_bytes = 0;
  o.kernel = KernelFacts{"6.1.0-13-amd64 #1 SMP PREEMPT_DYNAMIC Debian 6.1.55-1", 0};
  auto rep = setup_process(o);
  ASSERT_FALSE(rep.has_value()) << "enforce mode accepted a non-PREEMPT_RT kernel";
  EXPECT_EQ(rep.error().code, ErrorCode::kUnsupported);
  EXPECT_NE(rep.error().message.find("PREEMPT_RT"), std::string::npos) << rep.error().message;
  EXPECT_NE(rep.error().message.find("linux-image-rt-amd64"), std::string::npos)
      << rep.error().message;
  // Best effort on the same kernel: runs, with the same explanation as a warning.
  o.mode = RtMode::kBestEffort;
  auto best = setup_process(o);
  ASSERT_TRUE(best.has_value());
  EXPECT_FALSE(best->preempt_rt);
  ASSERT_FALSE(best->warnings.empty());
  EXPECT_NE(best->warnings.front().find("PREEMPT_RT"), std::string::npos);
}

TEST(RtSetup, EnforcePassesTheKernelCheckOnAnRtKernel) {
  RtProcessOptions o;
  o.mode = RtMode::kEnforce;
  o.heap_prefault_bytes = 0;
  o.kernel = KernelFacts{"6.1.0-13-rt-amd64 #1 SMP PREEMPT_RT Debian 6.1.55-1", 1};
  auto rep = setup_process(o);
  // What may still fail is mlockall (no permission here), never the kernel check.
  if (rep.has_value()) {
    EXPECT_TRUE(rep->preempt_rt);
    EXPECT_TRUE(rep->memory_locked);
  } else {
    // (kUnsupported: a sanitizer build, which never locks memory.)
    EXPECT_TRUE(rep.error().code == ErrorCode::kPermission ||
                rep.error().code == ErrorCode::kUnsupported)
        << rep.error().message;
    EXPECT_NE(rep.error().message.find("mlockall"), std::string::npos) << rep.error().message;
    EXPECT_EQ(rep.error().message.find("PREEMPT_RT"), std::string::npos) << rep.error().message;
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
