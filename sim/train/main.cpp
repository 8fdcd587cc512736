// sai-train: PourNet's learning stack on the command line (issue 15, docs/pournet.md).
//   sai-train --config F --out DIR [--steps N] [--envs N] [--seed S] [--resume] [--no-icm]
//   sai-train calibrate --liquid NAME[,NAME...] [--reference-dir DIR] [--rom FILE] [--json]
//   sai-train eval --controller policy|pd|open_loop|regulator|flow [--policy FILE]
//                  [--liquids a,b] [--targets 50,100] [--pours N] [--seed S] [--plant rrs|rom]
//                  [--containers a,b] [--json]
// Under `mpirun -np K sai-train ...` the K processes train one policy (gradients all-reduced).
#include <dlfcn.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>

#include <ATen/Parallel.h>
#include <mpi.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "shared/config/search_path.hpp"
#include "sim/pour/render.hpp"
#include "sim/train/calibrate.hpp"
#include "sim/train/evaluate.hpp"
#include "sim/train/train_loop.hpp"

namespace {

using namespace sai;
using namespace sai::sim;

class MpiReducer final : public train::Reducer {
 public:
  MpiReducer() {
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  }
  int size() const override { return size_; }
  int rank() const override { return rank_; }
  void sum(double* d, int n) override {
    MPI_Allreduce(MPI_IN_PLACE, d, n, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  }
  void sum(float* d, int n) override {
    MPI_Allreduce(MPI_IN_PLACE, d, n, MPI_FLOAT, MPI_SUM, MPI_COMM_WORLD);
  }
  void broadcast(float* d, int n) override { MPI_Bcast(d, n, MPI_FLOAT, 0, MPI_COMM_WORLD); }

 private:
  int size_ = 1, rank_ = 0;
};

// One BLAS thread per process (Debian's libtorch calls the system BLAS: OpenBLAS when
// libopenblas0-pthread is installed), one LibTorch thread.
void single_threaded() {
  using SetThreads = void (*)(int);
  if (auto f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(1);
  at::set_num_threads(1);
  at::set_num_interop_threads(1);
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a <= s.size()) {
    const std::size_t b = s.find(',', a);
    const std::string t = s.substr(a, b == std::string::npos ? std::string::npos : b - a);
    if (!t.empty()) out.push_back(t);
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}

std::filesystem::path default_config_dir() {
  auto root = config::find_config_root("liquids");
  return root ? *root : std::filesystem::path("config");
}

// Table 6.3 (LSTM-based PourNet in RRS-PL), mean |error| in g; '-' cells are absent.
std::optional<double> paper_table_6_3(const std::string& liquid, double target) {
  static const std::map<std::string, std::array<double, 4>> t{
      {"water", {7.72, 2.3, 4.96, 4.76}},  {"ink", {4.44, 6.34, 8.38, 5.9}},
      {"oil", {4.66, 8.64, 6.44, 7.38}},   {"glycerine", {4.4, 7.66, 8.8, 6.9}},
      {"honey", {9.1, 5.26, 12.0, 10.54}}, {"ketchup", {11.66, 20.36, -1, -1}}};
  auto it = t.find(liquid);
  if (it == t.end()) return std::nullopt;
  for (int k = 0; k < 4; ++k) {
    if (std::abs(target - 50.0 * (k + 1)) < 1e-9 && it->second[static_cast<std::size_t>(k)] >= 0) {
      return it->second[static_cast<std::size_t>(k)];
    }
  }
  return std::nullopt;
}

int cmd_calibrate(const std::vector<std::string>& liquids, const std::filesystem::path& ref_dir,
                  const std::filesystem::path& rom_file, const std::filesystem::path& cfg_dir,
                  int threads, bool json) {
  pour::RomTable table;
  if (std::filesystem::exists(rom_file)) {
    auto t = pour::RomTable::load(rom_file);
    if (!t) {
      std::cerr << "sai-train calibrate: " << t.error().message << "\n";
      return 2;
    }
    table = *t;
  }
  std::vector<pour::TiltProfile> profiles;
  const std::vector<std::string> names{"fast", "slow"};
  for (const auto& n : names) {
    auto p = pour::TiltProfile::load(cfg_dir / "train" / ("calib_" + n + ".yaml"));
    if (!p) {
      std::cerr << "sai-train calibrate: " << p.error().message << "\n";
      return 2;
    }
    profiles.push_back(*p);
  }
  std::error_code ec;
  std::filesystem::create_directories(ref_dir, ec);
  nlohmann::json out = nlohmann::json::array();
  for (const auto& name : liquids) {
    auto lp = liquid::load_liquid_named(cfg_dir, name);
    auto src = liquid::load_container_named(cfg_dir, "cup");
    auto recv = liquid::load_container_named(cfg_dir, "bowl");
    if (!lp || !src || !recv) {
      std::cerr << "sai-train calibrate: "
                << (!lp    ? lp.error().message
                    : !src ? src.error().message
                           : recv.error().message)
                << "\n";
      return 2;
    }
    // The scene of `sai-sim pour` (docs/pouring.md defaults).
    pour::SceneConfig sc;
    sc.source = *src;
    sc.receiver = *recv;
    sc.solver.threads = threads;
    std::vector<train::PourTrace> traces;
    for (std::size_t k = 0; k < profiles.size(); ++k) {
      const auto f = ref_dir / (name + "-" + names[k] + ".csv");
      if (std::filesystem::exists(f)) {
        auto t = train::load_trace_csv(f);
        if (!t) {
          std::cerr << "sai-train calibrate: " << t.error().message << "\n";
          return 2;
        }
        traces.push_back(*t);
      } else {
        std::cerr << "sai-train calibrate: " << name << ": RRS-PL pour '" << names[k]
                  << "' (minutes) -> " << f.string() << "\n";
        auto t = train::rrs_pl_trace(sc, *lp, profiles[k]);
        if (!t) {
          std::cerr << "sai-train calibrate: " << t.error().message << "\n";
          return 2;
        }
        auto w = train::save_trace_csv(f, *t);
        if (!w) {
          std::cerr << "sai-train calibrate: " << w.error().message << "\n";
          return 2;
        }
        traces.push_back(*t);
      }
    }
    auto fit = train::fit_rom(sc, *lp, traces, profiles);
    if (!fit) {
      std::cerr << "sai-train calibrate: " << fit.error().message << "\n";
      return 2;
    }
    table.liquids[name] = fit->coefficients;
    table.rms_g[name] = fit->rms_g;
    // Plot: RRS-PL (solid colours 0/1) against the ROM (2/3) for both profiles.
    std::vector<pour::PlotSeries> series;
    double gmax = 50.0, tmax = 1.0;
    for (std::size_t k = 0; k < traces.size(); ++k) {
      auto rom = train::rom_trace(sc, *lp, fit->coefficients, profiles[k], traces[k].t);
      pour::PlotSeries a{"rrs-pl " + names[k], {}, pour::series_color(static_cast<int>(2 * k))};
      pour::PlotSeries b{"rom " + names[k], {}, pour::series_color(static_cast<int>(2 * k + 1))};
      for (std::size_t i = 0; i < traces[k].t.size(); ++i) {
        a.points.emplace_back(traces[k].t[i], traces[k].receiver_g[i]);
        if (rom) b.points.emplace_back(traces[k].t[i], (*rom)[i]);
        gmax = std::max(gmax, traces[k].receiver_g[i]);
        tmax = std::max(tmax, traces[k].t[i]);
      }
      series.push_back(a);
      series.push_back(b);
    }
    auto png = pour::plot_series(series, std::ceil(tmax), std::ceil(gmax / 50.0) * 50.0)
                   .write_png(ref_dir / (name + "-fit.png"));
    if (!png) std::cerr << "sai-train calibrate: " << png.error().message << "\n";
    const auto& c = fit->coefficients;
    if (!json) {
      std::printf(
          "%-10s RMS %6.2f g (fast %6.2f, slow %6.2f)  C_d %.4f  yield %.2f mm  tau %.3f s  "
          "film %.3f  fall +%.3f s  [%d evaluations]\n",
          name.c_str(), fit->rms_g, fit->rms_per_trace[0], fit->rms_per_trace[1], c.discharge,
          c.yield_head_m * 1e3, c.onset_tau_s, c.film_fraction, c.fall_extra_s, fit->evaluations);
    }
    out.push_back({{"liquid", name},
                   {"rms_g", fit->rms_g},
                   {"rms_fast_g", fit->rms_per_trace[0]},
                   {"rms_slow_g", fit->rms_per_trace[1]},
                   {"discharge", c.discharge},
                   {"yield_head_m", c.yield_head_m},
                   {"onset_tau_s", c.onset_tau_s},
                   {"film_fraction", c.film_fraction},
                   {"fall_extra_s", c.fall_extra_s},
                   {"plot", (ref_dir / (name + "-fit.png")).string()}});
  }
  auto w = table.save(rom_file);
  if (!w) {
    std::cerr << "sai-train calibrate: " << w.error().message << "\n";
    return 2;
  }
  if (json) std::cout << nlohmann::json{{"rom", rom_file.string()}, {"fits", out}}.dump(2) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "sai-train: PourNet training (PPO + ICM + curriculum on the ROM), ROM calibration "
      "and evaluation on RRS-PL (docs/pournet.md)"};
  app.require_subcommand(0, 1);
  std::string config_file, out_dir, config_dir_opt;
  long long steps = 0, seed = -1;
  int envs = 0;
  bool resume = false, no_icm = false, quiet = false;
  app.add_option("--config", config_file, "training config (config/train/pournet.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--out", out_dir, "run folder: log.csv, checkpoints, pournet.policy");
  app.add_option("--steps", steps, "environment steps (overrides the config)")
      ->check(CLI::Range(1LL, 100000000000LL));
  app.add_option("--envs", envs, "environments per process (overrides)")
      ->check(CLI::Range(1, 4096));
  app.add_option("--seed", seed, "seed (overrides)")->check(CLI::Range(0LL, 1LL << 53));
  app.add_flag("--resume", resume, "continue from --out's checkpoint");
  app.add_flag("--no-icm", no_icm, "train without the curiosity module (ablation)");
  app.add_flag("--quiet", quiet, "no progress line");
  long long stop_after = 0;
  app.add_option("--stop-after-updates", stop_after,
                 "checkpoint and exit after this many updates (continue with --resume)")
      ->check(CLI::Range(1LL, 1LL << 40));
  app.add_option("--config-dir", config_dir_opt, "folder with liquids/, containers/, train/");

  auto* cal = app.add_subcommand("calibrate", "fit the ROM to RRS-PL pours of one or more liquids");
  std::string cal_liquids, ref_dir = "build/pournet/calib", rom_out;
  int threads = 1;
  bool json = false;
  cal->add_option("--liquid", cal_liquids, "liquid name(s), comma-separated")->required();
  cal->add_option("--reference-dir", ref_dir,
                  "RRS-PL reference pours (reused if present) and plots");
  cal->add_option("--rom", rom_out, "coefficient table to update (default config/train/rom.yaml)");
  cal->add_option("--threads", threads, "RRS-PL solver threads")->check(CLI::Range(1, 64));
  cal->add_flag("--json", json, "JSON output");

  auto* ev = app.add_subcommand("eval", "evaluate a controller (RRS-PL by default)");
  std::string controller = "policy", policy_file, liquids = "water", targets = "50,100,150,200";
  std::string containers = "cup,mug", plant = "rrs", rom_file, receiver = "bowl";
  int pours = 10, max_steps = 300;
  long long eval_seed = 1;
  double container_scale = 0.1;
  ev->add_option("--controller", controller, "policy | pd | open_loop | regulator | flow")
      ->check(CLI::IsMember({"policy", "pd", "open_loop", "regulator", "flow"}));
  ev->add_option("--policy", policy_file, "policy file (default config/policies/pournet.policy)");
  ev->add_option("--liquids", liquids, "comma-separated liquid names");
  ev->add_option("--targets", targets, "comma-separated targets in g");
  ev->add_option("--pours", pours, "pours per (liquid, target)")->check(CLI::Range(1, 100000));
  ev->add_option("--seed", eval_seed, "seed")->check(CLI::Range(0LL, 1LL << 53));
  ev->add_option("--containers", containers, "source containers drawn per pour");
  ev->add_option("--container-scale", container_scale, "diameter/depth randomisation")
      ->check(CLI::Range(0.0, 0.45));
  ev->add_option("--receiver", receiver, "receiving container");
  ev->add_option("--plant", plant, "rrs (particle simulation) or rom")
      ->check(CLI::IsMember({"rrs", "rom"}));
  ev->add_option("--rom", rom_file, "ROM coefficients for --plant rom");
  ev->add_option("--threads", threads, "RRS-PL solver threads")->check(CLI::Range(1, 64));
  ev->add_option("--max-steps", max_steps, "episode length cap (steps of 0.05 s)")
      ->check(CLI::Range(10, 100000));
  host::pour::BaselineParams baseline;
  ev->add_option("--pd-kp", baseline.pd_kp, "pd: rad/s per g of remaining fill")
      ->check(CLI::Range(0.0, 1.0));
  ev->add_option("--pd-kd", baseline.pd_kd, "pd: rad/s per g/s of measured flow")
      ->check(CLI::Range(0.0, 10.0));
  ev->add_option("--stop-threshold-g", baseline.stop_threshold_g,
                 "regulator / pd: tilt back at target - this")
      ->check(CLI::Range(0.0, 100.0));
  std::string trace_csv;
  double settle_s = pour::EnvConfig{}.settle_s;
  ev->add_option("--settle-s", settle_s,
                 "seconds the liquid settles before the final weight is read (0: read at once)")
      ->check(CLI::Range(0.0, 30.0));
  ev->add_option("--trace", trace_csv, "CSV of every control step of every pour (diagnosis)");
  ev->add_flag("--json", json, "JSON output");
  CLI11_PARSE(app, argc, argv);

  single_threaded();
  const std::filesystem::path cfg_dir =
      config_dir_opt.empty() ? default_config_dir() : std::filesystem::path(config_dir_opt);
  const std::filesystem::path default_rom = cfg_dir / "train" / "rom.yaml";

  if (cal->parsed()) {
    return cmd_calibrate(split(cal_liquids), ref_dir,
                         rom_out.empty() ? default_rom : std::filesystem::path(rom_out), cfg_dir,
                         threads, json);
  }
  if (ev->parsed()) {
    train::EvalOptions o;
    o.controller = controller;
    std::optional<host::pour::PolicyFile> pf;
    if (controller == "policy") {
      const std::filesystem::path p = policy_file.empty() ? cfg_dir / "policies" / "pournet.policy"
                                                          : std::filesystem::path(policy_file);
      auto f = host::pour::PolicyFile::load(p);
      if (!f) {
        std::cerr << "sai-train eval: " << f.error().message << "\n";
        return 2;
      }
      pf = std::move(*f);
      o.policy = &*pf;
    }
    o.liquids = split(liquids);
    o.targets.clear();
    for (const auto& t : split(targets)) {
      try {
        std::size_t used = 0;
        o.targets.push_back(std::stod(t, &used));
        if (used != t.size()) throw std::invalid_argument(t);
      } catch (const std::exception&) {
        std::cerr << "sai-train eval: --targets: '" << t << "' is not a number\n";
        return 2;
      }
    }
    o.pours = pours;
    o.seed = static_cast<std::uint64_t>(eval_seed);
    o.containers = split(containers);
    o.container_scale = container_scale;
    o.receiver = receiver;
    o.config_dir = cfg_dir;
    o.env.max_steps = max_steps;
    o.trace_csv = trace_csv;
    o.baseline = baseline;
    o.env.settle_s = settle_s;
    o.env.scene.solver.threads = threads;
    std::optional<pour::RomTable> rom;
    if (plant == "rom") {
      auto t =
          pour::RomTable::load(rom_file.empty() ? default_rom : std::filesystem::path(rom_file));
      if (!t) {
        std::cerr << "sai-train eval: " << t.error().message << "\n";
        return 2;
      }
      rom = std::move(*t);
      o.rom = &*rom;
    }
    if (!json) o.progress = [](const std::string& l) { std::cerr << l << "\n"; };
    auto r = train::evaluate(o);
    if (!r) {
      std::cerr << "sai-train eval: " << r.error().message << "\n";
      return 2;
    }
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& row : r->rows) {
      nlohmann::json j{{"liquid", row.liquid},
                       {"target_g", row.target_g},
                       {"mean_abs_error_g", row.mean_abs_error_g},
                       {"std_g", row.std_g},
                       {"spill_g", row.spill_g},
                       {"pour_s", row.pour_s},
                       {"pours", row.pours},
                       {"controller", row.controller}};
      if (auto p = paper_table_6_3(row.liquid, row.target_g)) j["paper_lstm_g"] = *p;
      rows.push_back(j);
    }
    if (json) {
      std::cout << nlohmann::json{{"controller", controller},
                                  {"plant", plant},
                                  {"seed", eval_seed},
                                  {"pours", r->pours.size()},
                                  {"mean_abs_error_g", r->mean_abs_error_g},
                                  {"spill_g", r->spill_g},
                                  {"wall_s", r->wall_s},
                                  {"rows", rows}}
                       .dump(2)
                << "\n";
    } else {
      std::printf("%-10s %8s %10s %8s %8s %8s %8s\n", "liquid", "target", "|err| g", "std g",
                  "spill g", "pour s", "paper g");
      for (const auto& row : r->rows) {
        const auto p = paper_table_6_3(row.liquid, row.target_g);
        std::printf("%-10s %8.0f %10.2f %8.2f %8.2f %8.2f %8s\n", row.liquid.c_str(), row.target_g,
                    row.mean_abs_error_g, row.std_g, row.spill_g, row.pour_s,
                    p ? std::to_string(*p).substr(0, 5).c_str() : "-");
      }
      std::printf("%s on %s: mean |error| %.2f g over %zu pours, spill %.2f g, %.0f s wall\n",
                  controller.c_str(), plant.c_str(), r->mean_abs_error_g, r->pours.size(),
                  r->spill_g, r->wall_s);
    }
    return 0;
  }
  // Training.
  if (config_file.empty() || out_dir.empty()) {
    std::cerr << "sai-train: training needs --config FILE and --out DIR (or a subcommand: "
                 "calibrate, eval; --help)\n";
    return 2;
  }
  const bool under_mpi =
      std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr;
  std::unique_ptr<train::Reducer> reducer;
  if (under_mpi) {
    MPI_Init(&argc, &argv);
    reducer = std::make_unique<MpiReducer>();
  } else {
    reducer = std::make_unique<train::Reducer>();
  }
  train::TrainOptions o;
  o.config_file = config_file;
  o.out_dir = out_dir;
  o.config_dir = cfg_dir;
  o.steps = steps;
  o.envs = envs;
  o.seed = seed;
  o.resume = resume;
  o.icm_off = no_icm;
  o.progress = !quiet;
  o.stop_after_updates = stop_after;
  for (int i = 0; i < argc; ++i) o.command += (i ? " " : "") + std::string(argv[i]);
  auto r = train::run_training(o, *reducer);
  int rc = 0;
  if (!r) {
    std::cerr << "sai-train: " << r.error().message << "\n";
    rc = 2;
  } else if (reducer->rank() == 0) {
    std::printf(
        "trained %lld steps (%lld updates, %d process%s) in %.1f s: %.0f steps/min; "
        "policy %s\n",
        r->steps, r->updates, reducer->size(), reducer->size() > 1 ? "es" : "", r->wall_s,
        r->steps_per_min, r->policy.string().c_str());
  }
  if (under_mpi) {
    if (rc != 0) MPI_Abort(MPI_COMM_WORLD, rc);
    MPI_Finalize();
  }
  return rc;
}
