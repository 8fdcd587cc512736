#include "sim/train/calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlopt.hpp>

#include "shared/io/atomic_file.hpp"
#include "sim/pour/scripted_pour.hpp"

namespace sai::sim::train {

Result<PourTrace> load_trace_csv(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) return make_error(ErrorCode::kNotFound, file.string() + ": cannot open the trace");
  std::string line;
  std::getline(in, line);
  if (line.rfind("t_s,tilt_deg,source_g,receiver_g", 0) != 0) {
    return make_error(ErrorCode::kParse,
                      file.string() + ": header: expected t_s,tilt_deg,source_g,receiver_g,...");
  }
  PourTrace t;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::istringstream ss(line);
    double v[4];
    char comma;
    if (!(ss >> v[0] >> comma >> v[1] >> comma >> v[2] >> comma >> v[3]) ||
        !std::isfinite(v[0] + v[1] + v[2] + v[3])) {
      return make_error(ErrorCode::kParse,
                        file.string() + ": line " + std::to_string(n) + ": expected 4+ numbers");
    }
    t.t.push_back(v[0]);
    t.tilt_rad.push_back(v[1] * M_PI / 180.0);
    t.receiver_g.push_back(v[3]);
  }
  if (t.t.size() < 10) return make_error(ErrorCode::kParse, file.string() + ": fewer than 10 rows");
  return t;
}

Result<void> save_trace_csv(const std::filesystem::path& file, const PourTrace& trace) {
  std::ostringstream o;
  o << "t_s,tilt_deg,source_g,receiver_g,spilled_g,measured_receiver_g\n";
  for (std::size_t i = 0; i < trace.t.size(); ++i) {
    o << trace.t[i] << ',' << trace.tilt_rad[i] * 180.0 / M_PI << ",0," << trace.receiver_g[i]
      << ",0,0\n";
  }
  return io::write_file_atomic(file, o.str());
}

Result<PourTrace> rrs_pl_trace(const pour::SceneConfig& scene, const liquid::LiquidProfile& liquid,
                               const pour::TiltProfile& profile) {
  auto s = pour::PourScene::create(scene, liquid);
  if (!s) return std::unexpected(s.error());
  pour::run_scripted_pour(**s, profile);
  PourTrace t;
  for (const auto& h : (*s)->history()) {
    t.t.push_back(h.t);
    t.tilt_rad.push_back(h.tilt_rad);
    t.receiver_g.push_back(h.receiver_g);
  }
  return t;
}

Result<std::vector<double>> rom_trace(const pour::SceneConfig& scene,
                                      const liquid::LiquidProfile& liquid,
                                      const pour::RomCoefficients& coefficients,
                                      const pour::TiltProfile& profile,
                                      const std::vector<double>& times) {
  auto p = pour::RomPlant::create(scene, liquid, coefficients);
  if (!p) return std::unexpected(p.error());
  pour::RomPlant& rom = **p;
  const double dt = 1.0 / scene.sensor_rate_hz;
  std::vector<double> out;
  out.reserve(times.size());
  double prev_t = 0.0, prev_g = 0.0;
  for (double t : times) {
    while (rom.time() + 1e-9 < t) {
      prev_t = rom.time();
      prev_g = rom.true_receiver_g();
      rom.advance(dt, scene.pivot, profile.angle_at(rom.time() + dt));
    }
    const double span = rom.time() - prev_t;
    const double f = span > 0.0 ? std::clamp((t - prev_t) / span, 0.0, 1.0) : 1.0;
    out.push_back(prev_g + f * (rom.true_receiver_g() - prev_g));
  }
  return out;
}

namespace {

struct FitData {
  const pour::SceneConfig* scene;
  const liquid::LiquidProfile* liquid;
  const std::vector<PourTrace>* traces;
  const std::vector<pour::TiltProfile>* profiles;
  int evals = 0;
};

pour::RomCoefficients from_x(const std::vector<double>& x, const liquid::LiquidProfile& l) {
  pour::RomCoefficients c;
  c.discharge = std::exp(x[0]);
  c.yield_head_m = x[1] * 1e-3;
  c.onset_tau_s = std::exp(x[2]);
  c.film_fraction = x[3];
  c.fall_extra_s = x[4];
  c.ref_viscosity = std::max(1e-6, l.flex.viscosity);
  c.ref_cohesion = l.flex.cohesion;
  c.ref_adhesion = l.flex.adhesion;
  return c;
}

double sse(const pour::RomCoefficients& c, FitData& d, std::vector<double>* per_trace,
           std::size_t* samples) {
  double total = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < d.traces->size(); ++k) {
    const PourTrace& tr = (*d.traces)[k];
    auto sim = rom_trace(*d.scene, *d.liquid, c, (*d.profiles)[k], tr.t);
    if (!sim) return 1e12;
    double s = 0.0;
    for (std::size_t i = 0; i < tr.t.size(); ++i) {
      const double e = (*sim)[i] - tr.receiver_g[i];
      s += e * e;
    }
    total += s;
    n += tr.t.size();
    if (per_trace) per_trace->push_back(std::sqrt(s / static_cast<double>(tr.t.size())));
  }
  if (samples) *samples = n;
  return total;
}

double objective(const std::vector<double>& x, std::vector<double>&, void* data) {
  auto& d = *static_cast<FitData*>(data);
  ++d.evals;
  return sse(from_x(x, *d.liquid), d, nullptr, nullptr);
}

}  // namespace

Result<CalibrationResult> fit_rom(const pour::SceneConfig& scene,
                                  const liquid::LiquidProfile& liquid,
                                  const std::vector<PourTrace>& traces,
                                  const std::vector<pour::TiltProfile>& profiles,
                                  int max_evaluations) {
  if (traces.empty() || traces.size() != profiles.size()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "fit_rom: need one tilt profile per trace, got " +
                          std::to_string(traces.size()) + " traces and " +
                          std::to_string(profiles.size()) + " profiles");
  }
  FitData d{&scene, &liquid, &traces, &profiles};
  // x: log C_d, yield head (mm), log tau, film fraction, extra fall delay (s).
  const std::vector<double> lo{std::log(0.01), 0.0, std::log(0.005), 0.0, 0.0};
  const std::vector<double> hi{std::log(3.0), 25.0, std::log(3.0), 0.5, 1.0};
  // Start from a few points (viscous liquids sit far from water's optimum) and keep the best.
  const std::vector<std::vector<double>> starts{{std::log(0.6), 0.5, std::log(0.05), 0.01, 0.05},
                                                {std::log(0.1), 3.0, std::log(0.3), 0.05, 0.1},
                                                {std::log(0.02), 8.0, std::log(1.0), 0.15, 0.2}};
  double best = 1e300;
  std::vector<double> best_x = starts[0];
  for (const auto& x0 : starts) {
    nlopt::opt opt(nlopt::LN_BOBYQA, 5);
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    opt.set_min_objective(objective, &d);
    opt.set_maxeval(max_evaluations / static_cast<int>(starts.size()));
    opt.set_xtol_rel(1e-4);
    std::vector<double> x = x0;
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      f = objective(x, x, &d);  // NLopt gave up (e.g. roundoff): keep where it got to
    }
    if (f < best) {
      best = f;
      best_x = x;
    }
  }
  CalibrationResult r;
  r.coefficients = from_x(best_x, liquid);
  std::size_t n = 0;
  const double s = sse(r.coefficients, d, &r.rms_per_trace, &n);
  r.rms_g = std::sqrt(s / static_cast<double>(std::max<std::size_t>(n, 1)));
  r.evaluations = d.evals;
  return r;
}

}  // namespace sai::sim::train
