// RT process and thread set-up for sai-rt (DESIGN.md §3), in start-up order: kernel check
// (/sys/kernel/realtime, uname), mlockall, heap prefault (and malloc tuned not to give memory
// back), then per thread: name, CPU affinity, SCHED_FIFO priority, stack prefault.
// Every failure is explained as "what failed: errno -> cause -> fix". In best-effort mode
// failures become warnings and the process runs without the guarantee; in enforce mode they
// are errors.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "shared/error.hpp"

namespace sai::rt {

enum class RtMode { kBestEffort, kEnforce };

Result<RtMode> parse_rt_mode(const std::string& s);

// What the kernel says about itself: the first start-up check's input.
struct KernelFacts {
  std::string kernel;      // uname -r -v
  int realtime_flag = -1;  // /sys/kernel/realtime: 1, 0, or -1 when absent
};
// This machine's facts.
KernelFacts read_kernel_facts();
// /sys/kernel/realtime == 1 or PREEMPT_RT in the uname version.
bool is_preempt_rt(const KernelFacts& facts);

struct RtProcessOptions {
  RtMode mode = RtMode::kBestEffort;
  std::size_t heap_prefault_bytes = 64u << 20;       // heap budget touched before the loops start
  std::optional<KernelFacts> kernel = std::nullopt;  // empty: read_kernel_facts() (tests inject)
};

struct RtProcessReport {
  std::string kernel;       // uname -r -v
  bool preempt_rt = false;  // /sys/kernel/realtime == 1 or PREEMPT_RT in uname
  bool memory_locked = false;
  std::size_t heap_prefaulted = 0;
  std::vector<std::string> warnings;
};

struct RtThreadOptions {
  std::string name;  // <= 15 characters
  int priority = 0;  // SCHED_FIFO priority 1..99; 0 = leave SCHED_OTHER
  int cpu = -1;      // pin to this CPU; -1 = no pinning
  std::size_t stack_prefault_bytes = 256u << 10;
};

struct RtThreadReport {
  bool fifo = false;
  bool pinned = false;
  std::vector<std::string> warnings;
};

Result<RtProcessReport> setup_process(const RtProcessOptions& options);
// Applies to the calling thread.
Result<RtThreadReport> setup_current_thread(const RtThreadOptions& options, RtMode mode);

// "<what>: <strerror> (errno N) -> cause -> fix" for the errnos these calls produce.
std::string explain_errno(const std::string& what, int err);

}  // namespace sai::rt
