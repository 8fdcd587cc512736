// Butterworth low-pass filters: a validated design (cascaded biquads) and a fixed-size,
// multi-channel filter that runs it.
//
// Promises:
//  * ButterworthDesign::lowpass() builds the order-n digital Butterworth low-pass from the
//    analog prototype poles by the bilinear transform with frequency pre-warping, so the
//    -3 dB point is exactly at cutoff_hz and the magnitude equals eq. 3.3 of the dissertation
//    evaluated at the pre-warped frequency: |H(f)| = 1/sqrt(1 + (tan(pi f/fs)/tan(pi fc/fs))^2n).
//    Every section has unity DC gain, so the cascade does too.
//  * Sections are second order (Direct Form II transposed, a0 normalised to 1); an odd order
//    adds one first-order section (b2 = a2 = 0) last. Invalid arguments give kInvalidArgument
//    with a message naming the value and its valid range.
//  * Storage is fixed (at most kMaxSections sections): no heap allocation anywhere, and
//    ButterworthFilter::apply / apply_channel / reset / reset_to are allocation-free and O(order).
// The paper's F/T setting (§3.2.3) is order 2, 100 Hz sampling, 1 Hz cut-off.
#pragma once

#include <array>
#include <cstddef>
#include <span>

#include "shared/error.hpp"

namespace sai::filters {

// y[k] = b0 x[k] + b1 x[k-1] + b2 x[k-2] - a1 y[k-1] - a2 y[k-2]   (a0 = 1).
struct Biquad {
  double b0 = 1.0;
  double b1 = 0.0;
  double b2 = 0.0;
  double a1 = 0.0;
  double a2 = 0.0;
};

class ButterworthDesign {
 public:
  static constexpr int kMinOrder = 1;
  static constexpr int kMaxOrder = 16;
  static constexpr std::size_t kMaxSections = (kMaxOrder + 1) / 2;

  // order in [1, 16]; sample_hz finite and > 0; cutoff_hz finite with 0 < cutoff < sample/2.
  static sai::Result<ButterworthDesign> lowpass(int order, double sample_hz, double cutoff_hz);

  std::span<const Biquad> sections() const noexcept { return {sections_.data(), num_sections_}; }
  int order() const noexcept { return order_; }
  double sample_hz() const noexcept { return sample_hz_; }
  double cutoff_hz() const noexcept { return cutoff_hz_; }

  // |H(e^{jw})|, w = 2 pi f / fs, from the digital sections.
  double magnitude(double f_hz) const noexcept;
  // Eq. 3.3 with pre-warping: 1/sqrt(1 + (W/Wc)^2n), W = tan(pi f/fs), Wc = tan(pi fc/fs).
  double analog_magnitude(double f_hz) const noexcept;

 private:
  ButterworthDesign() = default;

  std::array<Biquad, kMaxSections> sections_{};
  std::size_t num_sections_ = 0;
  int order_ = 0;
  double sample_hz_ = 0.0;
  double cutoff_hz_ = 0.0;
};

// Runs one ButterworthDesign independently on Channels signals (e.g. 6 for force/torque).
template <std::size_t Channels>
class ButterworthFilter {
 public:
  explicit ButterworthFilter(const ButterworthDesign& design) noexcept
      : num_sections_(design.sections().size()) {
    const auto src = design.sections();
    for (std::size_t i = 0; i < num_sections_; ++i) sections_[i] = src[i];
  }

  static constexpr std::size_t channels() { return Channels; }

  // Zero state: as if every input had been 0 forever.
  void reset() noexcept { state_ = {}; }

  // State as if channel c's input had been steady[c] forever: the next outputs equal steady
  // for a constant input (no start-up transient).
  void reset_to(const std::array<double, Channels>& steady) noexcept {
    for (std::size_t c = 0; c < Channels; ++c) {
      double x = steady[c];
      for (std::size_t i = 0; i < num_sections_; ++i) {
        const Biquad& s = sections_[i];
        const double y = x * (s.b0 + s.b1 + s.b2) / (1.0 + s.a1 + s.a2);  // DC gain (1 here)
        State& st = state_[c][i];
        st.s2 = s.b2 * x - s.a2 * y;
        st.s1 = s.b1 * x - s.a1 * y + st.s2;
        x = y;
      }
    }
  }

  // Filters one sample of every channel in place.
  void apply(std::array<double, Channels>& in_out) noexcept {
    for (std::size_t c = 0; c < Channels; ++c) in_out[c] = apply_channel(c, in_out[c]);
  }

  // Filters one sample of channel c (precondition: c < Channels) and returns the output.
  double apply_channel(std::size_t c, double x) noexcept {
    auto& states = state_[c];
    for (std::size_t i = 0; i < num_sections_; ++i) {
      const Biquad& s = sections_[i];
      State& st = states[i];
      const double y = s.b0 * x + st.s1;
      st.s1 = s.b1 * x - s.a1 * y + st.s2;
      st.s2 = s.b2 * x - s.a2 * y;
      x = y;
    }
    return x;
  }

 private:
  struct State {
    double s1 = 0.0;
    double s2 = 0.0;
  };

  std::array<Biquad, ButterworthDesign::kMaxSections> sections_{};
  std::size_t num_sections_;
  std::array<std::array<State, ButterworthDesign::kMaxSections>, Channels> state_{};
};

}  // namespace sai::filters
