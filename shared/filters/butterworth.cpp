#include "shared/filters/butterworth.hpp"

#include <cmath>
#include <complex>
#include <numbers>
#include <sstream>

namespace sai::filters {

namespace {

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

sai::Result<ButterworthDesign> invalid(std::string message) {
  return sai::make_error(sai::ErrorCode::kInvalidArgument,
                         "ButterworthDesign::lowpass: " + std::move(message));
}

}  // namespace

sai::Result<ButterworthDesign> ButterworthDesign::lowpass(int order, double sample_hz,
                                                          double cutoff_hz) {
  if (order < kMinOrder || order > kMaxOrder) {
    return invalid("order " + std::to_string(order) + " is out of range; use " +
                   std::to_string(kMinOrder) + ".." + std::to_string(kMaxOrder));
  }
  if (!std::isfinite(sample_hz) || sample_hz <= 0.0) {
    return invalid("sample_hz " + fmt(sample_hz) + " must be finite and > 0");
  }
  const double nyquist = sample_hz / 2.0;
  if (!std::isfinite(cutoff_hz) || cutoff_hz <= 0.0 || cutoff_hz >= nyquist) {
    return invalid("cutoff_hz " + fmt(cutoff_hz) + " must be finite and in (0, " + fmt(nyquist) +
                   ") Hz, i.e. below the Nyquist frequency for sample_hz " + fmt(sample_hz));
  }

  ButterworthDesign d;
  d.order_ = order;
  d.sample_hz_ = sample_hz;
  d.cutoff_hz_ = cutoff_hz;

  // Pre-warped cut-off, normalised so that the bilinear map is s = (1/w)(1 - z^-1)/(1 + z^-1)
  // in units of the analog cut-off (the factor 2*fs cancels).
  const double w = std::tan(std::numbers::pi * cutoff_hz / sample_hz);
  const double w2 = w * w;
  const int pairs = order / 2;
  for (int k = 0; k < pairs; ++k) {
    // Prototype pole pair p = exp(j*pi*(2k + n + 1)/(2n)), conjugate: s^2 + c s + 1 with
    // c = -2 Re(p) = 2 sin(pi (2k + 1) / (2n)).
    const double c = 2.0 * std::sin(std::numbers::pi * (2.0 * k + 1.0) / (2.0 * order));
    const double a0 = 1.0 + c * w + w2;
    Biquad& s = d.sections_[d.num_sections_++];
    s.b0 = w2 / a0;
    s.b1 = 2.0 * s.b0;
    s.b2 = s.b0;
    s.a1 = 2.0 * (w2 - 1.0) / a0;
    s.a2 = (1.0 - c * w + w2) / a0;
  }
  if (order % 2 == 1) {
    // Real prototype pole p = -1: 1/(s + 1).
    Biquad& s = d.sections_[d.num_sections_++];
    s.b0 = w / (1.0 + w);
    s.b1 = s.b0;
    s.b2 = 0.0;
    s.a1 = (w - 1.0) / (w + 1.0);
    s.a2 = 0.0;
  }
  return d;
}

double ButterworthDesign::magnitude(double f_hz) const noexcept {
  const double omega = 2.0 * std::numbers::pi * f_hz / sample_hz_;
  const std::complex<double> z1 = std::polar(1.0, -omega);  // z^-1
  const std::complex<double> z2 = z1 * z1;
  std::complex<double> h{1.0, 0.0};
  for (const Biquad& s : sections()) {
    h *= (s.b0 + s.b1 * z1 + s.b2 * z2) / (1.0 + s.a1 * z1 + s.a2 * z2);
  }
  return std::abs(h);
}

double ButterworthDesign::analog_magnitude(double f_hz) const noexcept {
  const double warped = std::abs(std::tan(std::numbers::pi * f_hz / sample_hz_));
  const double warped_cutoff = std::tan(std::numbers::pi * cutoff_hz_ / sample_hz_);
  const double ratio = warped / warped_cutoff;
  return 1.0 / std::sqrt(1.0 + std::pow(ratio, 2.0 * order_));
}

}  // namespace sai::filters
