#include "rt/report/histogram_dump.hpp"

#include <nlohmann/json.hpp>

#include "shared/io/atomic_file.hpp"

namespace sai::rt {
namespace {

nlohmann::json histogram_object(const realtime::LatencyHistogram& h) {
  nlohmann::json bins = nlohmann::json::array();
  for (std::int64_t i = 0; i < h.max_us(); ++i) {
    if (const std::uint64_t c = h.bin(i); c != 0) bins.push_back({i, c});
  }
  const auto s = h.summary();
  return {{"bin_us", 1},
          {"range_us", h.max_us()},
          {"bins", std::move(bins)},
          {"overflow", s.overflow},
          {"count", s.count},
          {"min_us", s.min_us},
          {"p50_us", s.p50_us},
          {"p99_us", s.p99_us},
          {"p999_us", s.p999_us},
          {"max_us", s.max_us},
          {"mean_us", s.mean_us}};
}

}  // namespace

std::string histograms_json(const std::vector<NamedHistogram>& histograms,
                            const std::map<std::string, std::string>& meta) {
  nlohmann::json out;
  out["meta"] = nlohmann::json::object();
  for (const auto& [k, v] : meta) out["meta"][k] = v;
  out["histograms"] = nlohmann::json::object();
  for (const auto& nh : histograms) {
    if (nh.histogram != nullptr) out["histograms"][nh.name] = histogram_object(*nh.histogram);
  }
  return out.dump() + "\n";
}

Result<void> write_histograms(const std::filesystem::path& file,
                              const std::vector<NamedHistogram>& histograms,
                              const std::map<std::string, std::string>& meta) {
  auto r = io::write_file_atomic(file, histograms_json(histograms, meta));
  if (!r) {
    return make_error(r.error().code, "--histograms " + file.string() + ": " + r.error().message);
  }
  return {};
}

}  // namespace sai::rt
