#include "sim/train/evaluate.hpp"

#include "shared/io/atomic_file.hpp"

#include <chrono>
#include <cmath>
#include <random>
#include <sstream>

namespace sai::sim::train {

Result<EvalResult> evaluate(const EvalOptions& o) {
  if (o.pours < 1) {
    return make_error(ErrorCode::kInvalidArgument,
                      "eval: --pours must be >= 1, got " + std::to_string(o.pours));
  }
  for (double t : o.targets) {
    if (!(t > 0.0 && t < 1e4)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "eval: targets must be in (0, 1e4) g, got " + std::to_string(t));
    }
  }
  std::vector<liquid::LiquidProfile> liquids;
  for (const auto& n : o.liquids) {
    auto l = liquid::load_liquid_named(o.config_dir, n);
    if (!l) return std::unexpected(l.error());
    liquids.push_back(*l);
  }
  std::vector<liquid::ContainerSpec> containers;
  for (const auto& n : o.containers) {
    auto c = liquid::load_container_named(o.config_dir, n);
    if (!c) return std::unexpected(c.error());
    containers.push_back(*c);
  }
  if (containers.empty()) return make_error(ErrorCode::kInvalidArgument, "eval: no containers");
  auto recv = liquid::load_container_named(o.config_dir, o.receiver);
  if (!recv) return std::unexpected(recv.error());
  auto ctrl = host::pour::make_controller(o.controller, o.baseline, o.policy);
  if (!ctrl) return std::unexpected(ctrl.error());
  pour::EnvConfig ec = o.env;
  ec.stop_rule = (*ctrl)->uses_stop_rule();
  if (o.rom != nullptr) ec.plant = pour::rom_plant(*o.rom);
  pour::PourEnv env(ec);
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> scale(1.0 - o.container_scale, 1.0 + o.container_scale);
  EvalResult res;
  const auto t0 = std::chrono::steady_clock::now();
  double all = 0.0, spill = 0.0;
  std::ostringstream trace;
  const bool tracing = !o.trace_csv.empty();
  if (tracing) {
    trace.precision(6);
    trace << "pour,liquid,container,target_g,t_s,tilt_rad,omega_cmd,measured_g,receiver_g,"
             "in_flight_g,spilled_g,source_g,done\n";
  }
  for (const auto& lq : liquids) {
    for (double target : o.targets) {
      EvalRow row;
      row.liquid = lq.name;
      row.controller = o.controller;
      row.target_g = target;
      std::vector<double> errs;
      for (int k = 0; k < o.pours; ++k) {
        liquid::ContainerSpec src = containers[rng() % containers.size()];
        src.inner_diameter *= scale(rng);
        src.depth *= scale(rng);
        if (src.neck_diameter > 0.0)
          src.neck_diameter = std::min(src.neck_diameter, 0.9 * src.inner_diameter);
        const std::uint64_t seed = rng();
        // Each evaluation pour starts with no history (Algorithm 5's average error = 0).
        env.set_error_history({});
        auto obs = env.reset(lq, src, *recv, target, seed);
        if (!obs) return std::unexpected(obs.error());
        (*ctrl)->reset();
        host::pour::PourObservation hob{};
        pour::StepResult r;
        r.observation = *obs;
        do {
          for (std::size_t i = 0; i < hob.size(); ++i) hob[i] = r.observation[i];
          const host::pour::PourCommand c = (*ctrl)->act(hob, ec.control_period_s);
          r = env.step({c.rotation_speed, c.translation_speed});
          if (tracing) {
            const pour::PlantMasses m = env.plant()->masses();
            trace << res.pours.size() << ',' << lq.name << ',' << src.name << ',' << target << ','
                  << env.plant()->time() << ',' << env.plant()->tilt() << ',' << c.rotation_speed
                  << ',' << r.info.measured_g << ',' << m.receiver_g << ',' << m.in_flight_g << ','
                  << m.spilled_g - m.in_flight_g << ',' << m.source_g << ',' << (r.done ? 1 : 0)
                  << '\n';
          }
        } while (!r.done);
        EvalPour p;
        p.liquid = lq.name;
        p.container = src.name;
        p.target_g = target;
        p.measured_g = r.info.measured_g;
        p.error_g = std::abs(r.info.measured_g - target);
        p.spill_g = r.info.spilled_g;
        p.pour_s = r.info.step * ec.control_period_s;
        p.collision = r.info.collision;
        errs.push_back(p.error_g);
        row.spill_g += p.spill_g;
        row.pour_s += p.pour_s;
        all += p.error_g;
        spill += p.spill_g;
        res.pours.push_back(p);
        if (o.progress) {
          std::ostringstream line;
          line.precision(4);
          line << o.controller << ' ' << lq.name << ' ' << target << " g (" << src.name
               << "): weighed " << p.measured_g << " g, error " << p.error_g << " g, spill "
               << p.spill_g << " g, " << p.pour_s << " s" << (p.collision ? ", collision" : "");
          o.progress(line.str());
        }
      }
      double m = 0.0;
      for (double e : errs) m += e;
      m /= static_cast<double>(errs.size());
      double var = 0.0;
      for (double e : errs) var += (e - m) * (e - m);
      row.pours = static_cast<int>(errs.size());
      row.mean_abs_error_g = m;
      row.std_g = errs.size() > 1 ? std::sqrt(var / static_cast<double>(errs.size() - 1)) : 0.0;
      row.spill_g /= static_cast<double>(errs.size());
      row.pour_s /= static_cast<double>(errs.size());
      res.rows.push_back(row);
    }
  }
  if (tracing) {
    auto w = io::write_file_atomic(o.trace_csv, trace.str());
    if (!w) return std::unexpected(w.error());
  }
  const double n = static_cast<double>(res.pours.size());
  res.mean_abs_error_g = all / n;
  res.spill_g = spill / n;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace sai::sim::train
