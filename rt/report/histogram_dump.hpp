// The raw timing distributions of one sai-rt run, for scripts/latency.sh (docs/deployment.md
// "Latency"): servo wake-up latency and execution time, each planner thread's step time and the
// end-to-end latency operator sample -> servo command applied, as measured by sai-rt itself.
//
// Promises:
//  * One JSON object {"histograms": {NAME: {...}}, "meta": {...}} per file, written atomically
//    (shared/io/atomic_file.hpp): a reader sees the old file or the whole new one.
//  * Per histogram: "bin_us" (1: bins are 1 us wide), "bins" = [[i, count], ...] for every
//    non-empty bin [i, i + 1) us, "overflow" (samples at or past "range_us"), and the
//    LatencyHistogram summary ("count", "min_us", "p50_us", "p99_us", "p999_us", "max_us",
//    "mean_us": the one nearest-rank percentile definition of shared/realtime).
//  * Called after the writing threads have stopped (LatencyHistogram is single-writer); runs off
//    the RT path, so it may allocate.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "shared/error.hpp"
#include "shared/realtime/latency_histogram.hpp"

namespace sai::rt {

struct NamedHistogram {
  std::string name;  // e.g. "servo_wakeup", "plan_time/right", "end_to_end"
  const realtime::LatencyHistogram* histogram = nullptr;
};

// `meta`: string facts about the run (robot, hal, rate, kernel, ...), copied as given.
Result<void> write_histograms(const std::filesystem::path& file,
                              const std::vector<NamedHistogram>& histograms,
                              const std::map<std::string, std::string>& meta);

// The JSON text write_histograms puts in the file (tests, other writers).
std::string histograms_json(const std::vector<NamedHistogram>& histograms,
                            const std::map<std::string, std::string>& meta);

}  // namespace sai::rt
