// kCacheLineSize: the cache-line size the real-time primitives pad to, so that data written by
// different threads never shares a line (false sharing). 64 bytes on x86-64 and most ARMv8
// cores. (std::hardware_destructive_interference_size is avoided: gcc warns it is ABI-unstable.)
#pragma once

#include <cstddef>

namespace sai::realtime {

inline constexpr std::size_t kCacheLineSize = 64;

}  // namespace sai::realtime
