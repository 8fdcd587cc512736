// ROM calibration (issue 15 §2): fit the reduced-order model's coefficients for one liquid to
// RRS-PL scripted pours (mass in the receiver vs time), by bounded derivative-free least squares
// (NLopt BOBYQA over C_d, yield head, onset lag, film, fall delay).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "sim/pour/rom.hpp"
#include "sim/pour/tilt_profile.hpp"

namespace sai::sim::train {

struct PourTrace {
  std::vector<double> t, tilt_rad, receiver_g;  // true mass in the receiver (particle count)
};

// The CSV of `sai-sim pour --out` (t_s,tilt_deg,source_g,receiver_g,spilled_g,measured_receiver_g).
Result<PourTrace> load_trace_csv(const std::filesystem::path& file);
Result<void> save_trace_csv(const std::filesystem::path& file, const PourTrace& trace);
// Runs the scripted pour on RRS-PL (slow: minutes).
Result<PourTrace> rrs_pl_trace(const pour::SceneConfig& scene, const liquid::LiquidProfile& liquid,
                               const pour::TiltProfile& profile);
// The same scripted pour on the ROM, receiver mass sampled at `times`.
Result<std::vector<double>> rom_trace(const pour::SceneConfig& scene,
                                      const liquid::LiquidProfile& liquid,
                                      const pour::RomCoefficients& coefficients,
                                      const pour::TiltProfile& profile,
                                      const std::vector<double>& times);

struct CalibrationResult {
  pour::RomCoefficients coefficients;
  double rms_g = 0.0;  // over every sample of every trace
  std::vector<double> rms_per_trace;
  int evaluations = 0;
};

Result<CalibrationResult> fit_rom(const pour::SceneConfig& scene,
                                  const liquid::LiquidProfile& liquid,
                                  const std::vector<PourTrace>& traces,
                                  const std::vector<pour::TiltProfile>& profiles,
                                  int max_evaluations = 600);

}  // namespace sai::sim::train
