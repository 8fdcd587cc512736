#include "rt/runtime/rt_setup.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

namespace sai::rt {
namespace {

void touch_stack(std::size_t bytes) {
  // A volatile buffer so the compiler cannot elide the writes.
  constexpr std::size_t kChunk = 16u << 10;
  volatile unsigned char buf[kChunk];
  for (std::size_t i = 0; i < kChunk; i += 4096) buf[i] = 0;
  if (bytes > kChunk) touch_stack(bytes - kChunk);
  buf[0] = buf[0];
}

}  // namespace

Result<RtMode> parse_rt_mode(const std::string& s) {
  if (s == "best-effort") return RtMode::kBestEffort;
  if (s == "enforce") return RtMode::kEnforce;
  return make_error(ErrorCode::kInvalidArgument,
                    "--rt: unknown mode '" + s + "'; use best-effort or enforce");
}

std::string explain_errno(const std::string& what, int err) {
  std::string msg = what + ": " + std::strerror(err) + " (errno " + std::to_string(err) + ")";
  switch (err) {
    case EPERM:
      msg +=
          " -> the process lacks CAP_SYS_NICE / CAP_IPC_LOCK or its RLIMIT_RTPRIO / "
          "RLIMIT_MEMLOCK is too low -> run as root, or `setcap cap_sys_nice,cap_ipc_lock+ep "
          "sai-rt`, or add `@realtime - rtprio 95` and `@realtime - memlock unlimited` to "
          "/etc/security/limits.conf; inside a container also allow SYS_NICE";
      break;
    case ENOMEM:
      msg +=
          " -> RLIMIT_MEMLOCK is smaller than the memory to lock -> raise it (`ulimit -l "
          "unlimited`, limits.conf memlock) or lower the heap prefault budget";
      break;
    case EINVAL:
      msg +=
          " -> the requested priority or CPU is invalid on this machine -> use a priority in "
          "1..99 and a CPU listed by `nproc`/isolcpus";
      break;
    case EAGAIN:
      msg += " -> the memory could not be locked right now -> raise RLIMIT_MEMLOCK or retry";
      break;
    default:
      break;
  }
  return msg;
}

KernelFacts read_kernel_facts() {
  KernelFacts k;
  utsname u{};
  if (uname(&u) == 0) k.kernel = std::string(u.release) + " " + u.version;
  std::ifstream rt_flag("/sys/kernel/realtime");
  int flag = 0;
  if (rt_flag >> flag) k.realtime_flag = flag;
  return k;
}

bool is_preempt_rt(const KernelFacts& facts) {
  return facts.realtime_flag == 1 || facts.kernel.find("PREEMPT_RT") != std::string::npos;
}

Result<RtProcessReport> setup_process(const RtProcessOptions& options) {
  RtProcessReport rep;
  const bool enforce = options.mode == RtMode::kEnforce;

  const KernelFacts facts = options.kernel ? *options.kernel : read_kernel_facts();
  rep.kernel = facts.kernel;
  rep.preempt_rt = is_preempt_rt(facts);
  if (!rep.preempt_rt) {
    std::string msg = "kernel '" + rep.kernel +
                      "' is not PREEMPT_RT (/sys/kernel/realtime absent or 0) -> scheduling "
                      "latency is not bounded -> boot a PREEMPT_RT kernel (Debian: "
                      "linux-image-rt-amd64) for deployment";
    if (enforce) return make_error(ErrorCode::kUnsupported, msg);
    rep.warnings.push_back(msg);
  }

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // ASan/TSan reserve terabytes of shadow memory: locking it all (as root, with no memlock
  // limit) would exhaust RAM. Sanitizer builds are for tests, never for a robot.
  {
    const std::string msg =
        "mlockall skipped: this is a sanitizer build (SAI_SANITIZE), whose shadow memory cannot be "
        "locked -> memory is not locked -> use a normal build on the robot";
    if (enforce) return make_error(ErrorCode::kUnsupported, msg);
    rep.warnings.push_back(msg);
  }
#else
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    const std::string msg = explain_errno("mlockall(MCL_CURRENT|MCL_FUTURE)", errno);
    if (enforce) return make_error(ErrorCode::kPermission, msg);
    rep.warnings.push_back(msg);
  } else {
    rep.memory_locked = true;
  }
#endif

  // Keep freed memory in the process and never serve allocations from fresh mmaps, then touch
  // the heap budget once so later allocations find resident, locked pages.
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_MMAP_MAX, 0);
  if (options.heap_prefault_bytes > 0) {
    auto* p = static_cast<unsigned char*>(std::malloc(options.heap_prefault_bytes));
    if (p == nullptr) {
      const std::string msg = "heap prefault of " + std::to_string(options.heap_prefault_bytes) +
                              " bytes failed -> not enough memory -> lower the budget";
      if (enforce) return make_error(ErrorCode::kIo, msg);
      rep.warnings.push_back(msg);
    } else {
      const long page = sysconf(_SC_PAGESIZE);
      for (std::size_t i = 0; i < options.heap_prefault_bytes;
           i += static_cast<std::size_t>(page)) {
        p[i] = 1;
      }
      std::free(p);
      rep.heap_prefaulted = options.heap_prefault_bytes;
    }
  }
  return rep;
}

Result<RtThreadReport> setup_current_thread(const RtThreadOptions& options, RtMode mode) {
  RtThreadReport rep;
  const bool enforce = mode == RtMode::kEnforce;
  if (options.name.size() > 15) {
    return make_error(ErrorCode::kInvalidArgument,
                      "thread name '" + options.name + "' is longer than 15 characters");
  }
  if (!options.name.empty()) pthread_setname_np(pthread_self(), options.name.c_str());

  if (options.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<unsigned>(options.cpu), &set);
    const int err = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
    if (err != 0) {
      const std::string msg = explain_errno(
          "pinning thread '" + options.name + "' to CPU " + std::to_string(options.cpu), err);
      if (enforce) return make_error(ErrorCode::kInvalidArgument, msg);
      rep.warnings.push_back(msg);
    } else {
      rep.pinned = true;
    }
  }

  if (options.priority > 0) {
    sched_param sp{};
    sp.sched_priority = options.priority;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (err != 0) {
      const std::string msg = explain_errno(
          "SCHED_FIFO priority " + std::to_string(options.priority) + " for '" + options.name + "'",
          err);
      if (enforce) return make_error(ErrorCode::kPermission, msg);
      rep.warnings.push_back(msg);
    } else {
      rep.fifo = true;
    }
  }
  touch_stack(options.stack_prefault_bytes);
  return rep;
}

}  // namespace sai::rt
