#include "shared/filters/butterworth.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <string>

#include "support/alloc_counter.hpp"

namespace sai::filters {
namespace {

// The paper's F/T filter (§3.2.3): order 2, 100 Hz sampling, 1 Hz cut-off.
constexpr int kPaperOrder = 2;
constexpr double kPaperFs = 100.0;
constexpr double kPaperFc = 1.0;

ButterworthDesign design_or_die(int order, double fs, double fc) {
  auto d = ButterworthDesign::lowpass(order, fs, fc);
  if (!d) ADD_FAILURE() << d.error().message;
  return *d;
}

// Closed-form |H| of the bilinear-transformed Butterworth (eq. 3.3 with pre-warping),
// computed independently of ButterworthDesign::analog_magnitude.
double expected_magnitude(int order, double fs, double fc, double f) {
  const double ratio = std::tan(std::numbers::pi * f / fs) / std::tan(std::numbers::pi * fc / fs);
  return 1.0 / std::sqrt(1.0 + std::pow(ratio, 2 * order));
}

TEST(ButterworthDesign, PaperSettingMatchesReferenceCoefficients) {
  // Reference (scipy.signal.butter(2, 1, fs=100)); re-derived from the bilinear formula with
  // w = tan(pi fc/fs): b0 = w^2/(1 + sqrt2 w + w^2), a1 = 2(w^2 - 1)/(..), a2 = (1 - sqrt2 w +
  // w^2)/(..).
  const auto d = design_or_die(kPaperOrder, kPaperFs, kPaperFc);
  ASSERT_EQ(d.sections().size(), 1u);
  const Biquad& s = d.sections()[0];
  EXPECT_NEAR(s.b0, 0.00094469, 5e-9);
  EXPECT_NEAR(s.b1, 0.00188938, 5e-9);
  EXPECT_NEAR(s.b2, 0.00094469, 5e-9);
  EXPECT_NEAR(s.a1, -1.91119707, 5e-9);
  EXPECT_NEAR(s.a2, 0.91497583, 5e-9);
  const double w = std::tan(std::numbers::pi / 100.0);
  const double a0 = 1.0 + std::numbers::sqrt2 * w + w * w;
  EXPECT_NEAR(s.b0, w * w / a0, 1e-15);
  EXPECT_NEAR(s.a1, 2.0 * (w * w - 1.0) / a0, 1e-15);
  EXPECT_NEAR(s.a2, (1.0 - std::numbers::sqrt2 * w + w * w) / a0, 1e-15);
  EXPECT_EQ(d.order(), 2);
}

TEST(ButterworthDesign, PaperSettingMagnitudeMatchesAnalytic) {
  const auto d = design_or_die(kPaperOrder, kPaperFs, kPaperFc);
  for (double f : {0.0, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 45.0}) {
    const double expected = expected_magnitude(kPaperOrder, kPaperFs, kPaperFc, f);
    EXPECT_NEAR(d.magnitude(f), expected, 1e-9 * expected + 1e-13) << "f = " << f;
    EXPECT_NEAR(d.analog_magnitude(f), expected, 1e-12 * expected + 1e-15) << "f = " << f;
  }
  // Spot values: about -40 dB per decade above the cut-off for order 2.
  EXPECT_NEAR(d.magnitude(10.0), 0.0095, 0.0005);
}

TEST(ButterworthDesign, OtherOrdersMagnitudeMatchesAnalytic) {
  for (int order : {1, 3, 4, 6, 7, 16}) {
    for (auto [fs, fc] :
         {std::pair{100.0, 1.0}, std::pair{1000.0, 30.0}, std::pair{800.0, 350.0}}) {
      const auto d = design_or_die(order, fs, fc);
      EXPECT_EQ(d.order(), order);
      EXPECT_EQ(d.sections().size(), static_cast<std::size_t>((order + 1) / 2));
      for (double rel : {0.0, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0}) {
        const double f = std::min(rel * fc, 0.49 * fs);
        const double expected = expected_magnitude(order, fs, fc, f);
        EXPECT_NEAR(d.magnitude(f), expected, 1e-8 * expected + 1e-13)
            << "order " << order << " fs " << fs << " fc " << fc << " f " << f;
        EXPECT_NEAR(d.analog_magnitude(f), expected, 1e-12 * expected + 1e-15);
      }
    }
  }
}

TEST(ButterworthDesign, MinusThreeDbAtCutoffAndUnityDcForAllOrders) {
  for (int order = 1; order <= 16; ++order) {
    const auto d = design_or_die(order, kPaperFs, kPaperFc);
    EXPECT_NEAR(d.magnitude(kPaperFc), 1.0 / std::numbers::sqrt2, 1e-9) << order;
    EXPECT_NEAR(20.0 * std::log10(d.magnitude(kPaperFc)), -3.0103, 1e-4) << order;
    EXPECT_NEAR(d.magnitude(0.0), 1.0, 1e-12) << order;
    for (const Biquad& s : d.sections()) {
      EXPECT_NEAR((s.b0 + s.b1 + s.b2) / (1.0 + s.a1 + s.a2), 1.0, 1e-9) << order;
      // Stable: poles strictly inside the unit circle (stability triangle).
      EXPECT_LT(std::abs(s.a2), 1.0);
      EXPECT_LT(std::abs(s.a1), 1.0 + s.a2);
    }
    // Nyquist is a zero of the bilinear design.
    EXPECT_LT(d.magnitude(kPaperFs / 2.0), 1e-9) << order;
  }
}

TEST(ButterworthDesign, OddOrderEndsWithFirstOrderSection) {
  const auto d = design_or_die(3, kPaperFs, kPaperFc);
  ASSERT_EQ(d.sections().size(), 2u);
  EXPECT_EQ(d.sections()[1].b2, 0.0);
  EXPECT_EQ(d.sections()[1].a2, 0.0);
  EXPECT_NE(d.sections()[0].a2, 0.0);
}

void expect_invalid(int order, double fs, double fc, const std::string& names,
                    const std::string& range) {
  const auto d = ButterworthDesign::lowpass(order, fs, fc);
  ASSERT_FALSE(d.has_value()) << order << " " << fs << " " << fc;
  EXPECT_EQ(d.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(d.error().message.find(names), std::string::npos) << d.error().message;
  EXPECT_NE(d.error().message.find(range), std::string::npos) << d.error().message;
}

TEST(ButterworthDesign, RejectsBadDesignsNamingTheValue) {
  expect_invalid(0, 100, 1, "order 0", "1..16");
  expect_invalid(17, 100, 1, "order 17", "1..16");
  expect_invalid(-2, 100, 1, "order -2", "1..16");
  expect_invalid(2, 0, 1, "sample_hz 0", "> 0");
  expect_invalid(2, -100, 1, "sample_hz -100", "> 0");
  expect_invalid(2, std::nan(""), 1, "sample_hz nan", "finite");
  expect_invalid(2, INFINITY, 1, "sample_hz inf", "finite");
  expect_invalid(2, 100, 0, "cutoff_hz 0", "(0, 50)");
  expect_invalid(2, 100, -1, "cutoff_hz -1", "(0, 50)");
  expect_invalid(2, 100, 50, "cutoff_hz 50", "(0, 50)");
  expect_invalid(2, 100, 60, "cutoff_hz 60", "Nyquist");
  expect_invalid(2, 100, std::nan(""), "cutoff_hz nan", "finite");
  EXPECT_TRUE(ButterworthDesign::lowpass(16, 100, 49.9).has_value());
  EXPECT_TRUE(ButterworthDesign::lowpass(1, 100, 1e-3).has_value());
}

TEST(ButterworthFilter, MatchesDirectDifferenceEquation) {
  const auto d = design_or_die(kPaperOrder, kPaperFs, kPaperFc);
  ButterworthFilter<1> filter(d);
  const Biquad& s = d.sections()[0];
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  for (int k = 0; k < 500; ++k) {
    const double x = std::sin(0.05 * k) + ((k % 7) == 0 ? 0.5 : 0.0);
    const double y = s.b0 * x + s.b1 * x1 + s.b2 * x2 - s.a1 * y1 - s.a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    EXPECT_NEAR(filter.apply_channel(0, x), y, 1e-12) << k;
  }
}

TEST(ButterworthFilter, SecondOrderStepResponse) {
  const auto d = design_or_die(kPaperOrder, kPaperFs, kPaperFc);
  ButterworthFilter<1> filter(d);
  double peak = 0.0;
  double y = 0.0;
  for (int k = 0; k < 3000; ++k) {  // 30 s = 30 time constants of a 1 Hz filter
    y = filter.apply_channel(0, 1.0);
    peak = std::max(peak, y);
  }
  EXPECT_NEAR(y, 1.0, 1e-9);  // settles to 1 (unity DC gain)
  // 2nd-order Butterworth (zeta = 1/sqrt2) overshoot: exp(-pi) = 4.32 %.
  EXPECT_NEAR(peak - 1.0, std::exp(-std::numbers::pi), 0.002);
}

TEST(ButterworthFilter, SineSteadyStateAmplitudeMatchesMagnitude) {
  const auto d = design_or_die(4, kPaperFs, 5.0);
  for (double f : {1.0, 5.0, 10.0}) {
    ButterworthFilter<1> filter(d);
    // After 20 s of settling, project 20 s (a whole number of periods) of output onto
    // sin/cos at f to get its amplitude.
    double s_sum = 0.0;
    double c_sum = 0.0;
    constexpr int kSettle = 2000;
    constexpr int kMeasure = 2000;
    for (int k = 0; k < kSettle + kMeasure; ++k) {
      const double phase = 2.0 * std::numbers::pi * f * k / kPaperFs;
      const double y = filter.apply_channel(0, std::sin(phase));
      if (k >= kSettle) {
        s_sum += y * std::sin(phase);
        c_sum += y * std::cos(phase);
      }
    }
    const double amplitude = 2.0 / kMeasure * std::hypot(s_sum, c_sum);
    EXPECT_NEAR(amplitude, d.magnitude(f), 1e-6 * d.magnitude(f) + 1e-9) << f;
  }
}

TEST(ButterworthFilter, ChannelsAreIndependent) {
  const auto d = design_or_die(3, kPaperFs, 2.0);
  ButterworthFilter<6> multi(d);
  std::array<ButterworthFilter<1>, 6> singles{ButterworthFilter<1>(d), ButterworthFilter<1>(d),
                                              ButterworthFilter<1>(d), ButterworthFilter<1>(d),
                                              ButterworthFilter<1>(d), ButterworthFilter<1>(d)};
  for (int k = 0; k < 300; ++k) {
    std::array<double, 6> in{};
    for (std::size_t c = 0; c < 6; ++c) {
      in[c] =
          (c == 2 && k == 0) ? 1.0 : (c == 4 ? std::cos(0.1 * k * static_cast<double>(c)) : 0.0);
    }
    std::array<double, 6> out = in;
    multi.apply(out);
    for (std::size_t c = 0; c < 6; ++c) {
      EXPECT_EQ(out[c], singles[c].apply_channel(0, in[c])) << "k " << k << " c " << c;
    }
    EXPECT_EQ(out[0], 0.0);  // untouched channels stay at zero
    EXPECT_EQ(out[5], 0.0);
  }
}

TEST(ButterworthFilter, ResetToGivesNoTransient) {
  for (int order = 1; order <= 16; ++order) {
    const auto d = design_or_die(order, kPaperFs, kPaperFc);
    ButterworthFilter<3> filter(d);
    const std::array<double, 3> steady{9.81, -2.5, 0.0};
    filter.reset_to(steady);
    for (int k = 0; k < 200; ++k) {
      std::array<double, 3> v = steady;
      filter.apply(v);
      for (std::size_t c = 0; c < 3; ++c) {
        ASSERT_NEAR(v[c], steady[c], 1e-9) << "order " << order << " k " << k << " c " << c;
      }
    }
  }
}

TEST(ButterworthFilter, ResetZeroesAndStepFromSteadyIsShiftedStep) {
  const auto d = design_or_die(kPaperOrder, kPaperFs, kPaperFc);
  ButterworthFilter<1> from_zero(d);
  ButterworthFilter<1> from_steady(d);
  for (int k = 0; k < 50; ++k) (void)from_zero.apply_channel(0, 3.0);
  from_zero.reset();
  from_steady.reset_to({10.0});
  for (int k = 0; k < 300; ++k) {
    // A step from 10 to 11 is 10 + the unit step response.
    EXPECT_NEAR(from_steady.apply_channel(0, 11.0), 10.0 + from_zero.apply_channel(0, 1.0), 1e-9);
  }
}

TEST(ButterworthFilter, ApplyDoesNotAllocate) {
  const auto d = design_or_die(6, kPaperFs, kPaperFc);
  ButterworthFilter<6> filter(d);
  std::array<double, 6> v{};
  test::AllocationGuard g;
  for (int k = 0; k < 1000; ++k) {
    v.fill(static_cast<double>(k));
    filter.apply(v);
    (void)filter.apply_channel(1, 0.5);
  }
  filter.reset();
  filter.reset_to(v);
  (void)d.magnitude(3.0);
  EXPECT_EQ(g.count(), 0u);
}

}  // namespace
}  // namespace sai::filters
