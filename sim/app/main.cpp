// sai-sim: the digital twin's liquid simulator (RRS-PL) on the command line.
//   sai-sim pour --liquid NAME [--container NAME] [--receiver NAME] [--particles N]
//                [--tilt-profile FILE|default] [--seed S] [--threads T] [--fill-ml V]
//                [--spacing M] [--iterations K] [--arm] [--out run.csv] [--json]
//   sai-sim render [pour options] [--liquids a,b,c] --frames DIR [--frame-every S]
// See docs/pouring.md.
#include <cstdio>
#include <cstdlib>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "shared/cli/cli.hpp"
#include "shared/config/search_path.hpp"
#include "shared/io/atomic_file.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/pour/render.hpp"
#include "sim/pour/scripted_pour.hpp"

namespace {

using namespace sai;
using namespace sai::sim;

int usage(const std::string& why) {
  std::cerr << "sai-sim: " << why << " (see sai-sim --help)\n";
  return 2;
}

struct Options {
  std::map<std::string, std::string> kv;  // option name -> value, checked where it is used
  bool json = false, arm = false;
};

// The command line (CLI11: unknown options are errors, --help from this definition). nullopt:
// exit with *rc.
std::optional<Options> parse(int argc, char** argv, std::string& command, int& rc) {
  Options o;
  CLI::App app{"sai-sim: the digital twin's liquid simulator (RRS-PL; docs/pouring.md)", "sai-sim"};
  app.require_subcommand(1, 1);
  auto* pour = app.add_subcommand("pour", "one scripted pour; prints the masses");
  auto* render = app.add_subcommand(
      "render", "the pour of each liquid as side-view PNG frames plus mass_vs_time.png");
  const auto value = [&o](CLI::App* sub, const std::string& name, const std::string& what) {
    sub->add_option_function<std::string>(
        name, [&o, name](const std::string& v) { o.kv[name] = v; }, what);
  };
  for (CLI::App* sub : {pour, render}) {
    value(sub, "--liquid", "liquid profile (liquids/NAME.yaml; default water)");
    value(sub, "--container", "source container (containers/NAME.yaml; default cup)");
    value(sub, "--receiver", "receiving container (default bowl)");
    value(sub, "--particles", "particle count, [0, 2e6] (default 0: from --fill-ml)");
    value(sub, "--tilt-profile", "tilt profile CSV, or default");
    value(sub, "--seed", "seed, >= 0 (default 1)");
    value(sub, "--threads", "solver threads, [1, 256] (default 1)");
    value(sub, "--fill-ml", "liquid in the source, > 0 (default 250)");
    value(sub, "--spacing", "particle rest distance in m (default 0.005)");
    value(sub, "--iterations", "solver iterations per substep, [1, 100] (default 4)");
    value(sub, "--substep", "substep in s, (0, 0.01] (default 0.002)");
    value(sub, "--config-dir",
          "config root of liquids/, containers/, robots/ (default: the "
          "config search path)");
    sub->add_flag("--arm", o.arm, "the Jaco2 arm holds the source and follows the tilt");
  }
  value(pour, "--out", "CSV of the pour's history (written atomically)");
  pour->add_flag("--json", o.json, "the result as one JSON object");
  value(render, "--liquids",
        "liquids to render, a,b,... (default --liquid, else water,milk,dish_soap,honey)");
  value(render, "--frames", "output folder (required)");
  value(render, "--frame-every", "seconds between frames (default 0.1)");
  if (auto r = sai::cli::parse(app, argc, argv)) {
    rc = *r;
    return std::nullopt;
  }
  command = app.get_subcommands().front()->get_name();
  return o;
}

std::optional<double> number(const Options& o, const std::string& key, double fallback,
                             std::string& err) {
  auto it = o.kv.find(key);
  if (it == o.kv.end()) return fallback;
  char* end = nullptr;
  const double v = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || *end != '\0' || !std::isfinite(v)) {
    err = key + ": expected a number, got '" + it->second + "'";
    return std::nullopt;
  }
  return v;
}

std::string get(const Options& o, const std::string& key, const std::string& fallback) {
  auto it = o.kv.find(key);
  return it == o.kv.end() ? fallback : it->second;
}

// The config root of liquids/, containers/, robots/: the first folder of the config search path
// (shared/config/search_path.hpp) that has liquids/; "config" when none has (the error then
// names config/liquids/...).
std::string default_config_dir() {
  auto root = sai::config::find_config_root("liquids");
  return root ? root->string() : std::string("config");
}

struct Run {
  liquid::LiquidProfile liquid;
  pour::SceneConfig scene;
  pour::TiltProfile tilt;
};

std::optional<Run> prepare(const Options& o, const std::string& liquid_name, std::string& err,
                           const robot::ArmModel* arm) {
  const std::filesystem::path cfg = get(o, "--config-dir", default_config_dir());
  Run r;
  auto lp = liquid::load_liquid_named(cfg, liquid_name);
  if (!lp) {
    err = lp.error().message;
    return std::nullopt;
  }
  r.liquid = *lp;
  auto src = liquid::load_container_named(cfg, get(o, "--container", "cup"));
  if (!src) {
    err = src.error().message;
    return std::nullopt;
  }
  auto recv = liquid::load_container_named(cfg, get(o, "--receiver", "bowl"));
  if (!recv) {
    err = recv.error().message;
    return std::nullopt;
  }
  r.scene.source = *src;
  r.scene.receiver = *recv;
  auto particles = number(o, "--particles", 0, err);
  auto seed = number(o, "--seed", 1, err);
  auto threads = number(o, "--threads", 1, err);
  auto fill = number(o, "--fill-ml", 250, err);
  auto spacing = number(o, "--spacing", 0.005, err);
  auto iters = number(o, "--iterations", 4, err);
  auto substep = number(o, "--substep", 0.002, err);
  if (!particles || !seed || !threads || !fill || !spacing || !iters || !substep)
    return std::nullopt;
  if (*particles < 0 || *particles > 2e6 || *threads < 1 || *threads > 256 || *iters < 1 ||
      *iters > 100 || *substep <= 0 || *substep > 0.01 || *fill <= 0 || *seed < 0) {
    err =
        "out of range: --particles [0, 2e6], --threads [1, 256], --iterations [1, 100], "
        "--substep (0, 0.01] s, --fill-ml > 0, --seed >= 0";
    return std::nullopt;
  }
  r.scene.particles = static_cast<int>(*particles);
  r.scene.seed = static_cast<std::uint64_t>(*seed);
  r.scene.fill_ml = *fill;
  r.scene.solver.rest_distance = *spacing;
  r.scene.solver.iterations = static_cast<int>(*iters);
  r.scene.solver.substep_s = *substep;
  r.scene.solver.threads = static_cast<int>(*threads);
  r.scene.arm_model = arm;
  const std::string tp = get(o, "--tilt-profile", "default");
  if (tp == "default") {
    r.tilt = pour::TiltProfile::default_profile();
  } else {
    auto t = pour::TiltProfile::load(tp);
    if (!t) {
      err = t.error().message;
      return std::nullopt;
    }
    r.tilt = *t;
  }
  return r;
}

void print_json(const pour::PourResult& r, const Run& run, const pour::PourScene& scene) {
  const nlohmann::ordered_json j{
      {"liquid", run.liquid.name},
      {"container", run.scene.source.name},
      {"receiver", run.scene.receiver.name},
      {"initial_g", r.initial_g},
      {"poured_g", r.poured_g},
      {"spilled_g", r.spilled_g},
      {"remaining_g", r.remaining_g},
      {"measured_g", r.measured_g},
      {"particles", r.initial_particles},
      {"poured_particles", r.poured_particles},
      {"spilled_particles", r.spilled_particles},
      {"remaining_particles", r.remaining_particles},
      {"spacing_m", run.scene.solver.rest_distance},
      {"substep_s", run.scene.solver.substep_s},
      {"iterations", run.scene.solver.iterations},
      {"threads", run.scene.solver.threads},
      {"sim_s", r.sim_s},
      {"wall_s", r.wall_s},
      {"realtime_factor", r.realtime_factor()},
      {"particle_steps_per_s",
       r.wall_s > 0 ? r.initial_particles * (r.sim_s / run.scene.solver.substep_s) / r.wall_s
                    : 0.0},
      {"arm_tracking_error_m", scene.arm_tracking_error_m()}};
  std::cout << j.dump() << std::endl;
}

bool write_csv(const std::string& file, const pour::PourScene& scene, std::string& err) {
  std::ostringstream f;
  f << "t_s,tilt_deg,source_g,receiver_g,spilled_g,measured_receiver_g\n";
  for (const auto& s : scene.history()) {
    f << s.t << ',' << s.tilt_rad * 180.0 / 3.141592653589793 << ',' << s.source_g << ','
      << s.receiver_g << ',' << s.spilled_g << ',' << s.measured_g << '\n';
  }
  auto w = io::write_file_atomic(file, f.str());
  if (!w) err = w.error().message;
  return w.has_value();
}

std::optional<robot::RobotModel> load_arm(const Options& o, std::string& err) {
  const std::filesystem::path cfg = get(o, "--config-dir", default_config_dir());
  auto m = robot::load_robot(cfg / "robots" / "jaco2.yaml");
  if (!m) {
    err = m.error().message;
    return std::nullopt;
  }
  return *m;
}

int cmd_pour(const Options& o) {
  std::string err;
  std::optional<robot::RobotModel> robot;
  if (o.arm) {
    robot = load_arm(o, err);
    if (!robot) return usage(err), 1;
  }
  auto run = prepare(o, get(o, "--liquid", "water"), err, robot ? &robot->arms[0] : nullptr);
  if (!run) {
    std::cerr << "sai-sim pour: " << err << "\n";
    return 1;
  }
  auto scene = pour::PourScene::create(run->scene, run->liquid);
  if (!scene) {
    std::cerr << "sai-sim pour: " << scene.error().message << "\n";
    return 1;
  }
  const pour::PourResult r = pour::run_scripted_pour(**scene, run->tilt);
  if (o.kv.count("--out") && !write_csv(o.kv.at("--out"), **scene, err)) {
    std::cerr << "sai-sim pour: " << err << "\n";
    return 1;
  }
  if (o.json) {
    print_json(r, *run, **scene);
  } else {
    std::printf(
        "%s: initial %.1f g, poured %.1f g (sensor %.1f g), spilled %.1f g, remaining %.1f g; "
        "%d particles, %.2f s simulated in %.2f s (x%.2f real time)\n",
        run->liquid.name.c_str(), r.initial_g, r.poured_g, r.measured_g, r.spilled_g, r.remaining_g,
        r.initial_particles, r.sim_s, r.wall_s, r.realtime_factor());
  }
  return 0;
}

int cmd_render(const Options& o) {
  std::string err;
  if (!o.kv.count("--frames")) return usage("render needs --frames DIR");
  const std::filesystem::path dir = o.kv.at("--frames");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    std::cerr << "sai-sim render: " << dir.string() << ": " << ec.message() << "\n";
    return 1;
  }
  auto every = number(o, "--frame-every", 0.1, err);
  if (!every || *every <= 0) return usage("--frame-every: expected a positive number of seconds");
  std::vector<std::string> names;
  {
    std::stringstream ss(get(o, "--liquids", get(o, "--liquid", "water,milk,dish_soap,honey")));
    for (std::string n; std::getline(ss, n, ',');)
      if (!n.empty()) names.push_back(n);
  }
  std::vector<pour::PlotSeries> series;
  double t_max = 0, g_max = 50;
  std::ostringstream legend;
  legend << "mass_vs_time.png: receiver mass (true, thin lines at the top: colour boxes in this "
            "order)\n";
  for (std::size_t k = 0; k < names.size(); ++k) {
    auto run = prepare(o, names[k], err, nullptr);
    if (!run) {
      std::cerr << "sai-sim render: " << err << "\n";
      return 1;
    }
    auto scene = pour::PourScene::create(run->scene, run->liquid);
    if (!scene) {
      std::cerr << "sai-sim render: " << scene.error().message << "\n";
      return 1;
    }
    int frame = 0;
    bool ok = true;
    const auto r = pour::run_scripted_pour(
        **scene, run->tilt, 0.01,
        [&](const pour::PourScene& s) {
          char name[256];
          std::snprintf(name, sizeof name, "%s_%04d.png", names[k].c_str(), frame++);
          auto w = pour::render_side_view(s).write_png(dir / name);
          if (!w) {
            std::cerr << "sai-sim render: " << w.error().message << "\n";
            ok = false;
          }
        },
        *every);
    if (!ok) return 1;
    pour::PlotSeries ps{names[k], {}, pour::series_color(static_cast<int>(k))};
    for (const auto& s : (*scene)->history()) ps.points.emplace_back(s.t, s.receiver_g);
    series.push_back(ps);
    t_max = std::max(t_max, r.sim_s);
    g_max = std::max(g_max, r.initial_g);
    const auto c = ps.color;
    legend << k << ": " << names[k] << " rgb(" << int(c.r) << "," << int(c.g) << "," << int(c.b)
           << ") poured " << r.poured_g << " g of " << r.initial_g << " g, spilled " << r.spilled_g
           << " g\n";
    std::printf("%s: %d frames, poured %.1f g, spilled %.1f g, remaining %.1f g\n",
                names[k].c_str(), frame, r.poured_g, r.spilled_g, r.remaining_g);
  }
  if (auto lw = io::write_file_atomic(dir / "mass_vs_time.txt", legend.str()); !lw) {
    std::cerr << "sai-sim render: " << lw.error().message << "\n";
    return 1;
  }
  auto w = pour::plot_series(series, std::ceil(t_max), std::ceil(g_max / 50.0) * 50.0)
               .write_png(dir / "mass_vs_time.png");
  if (!w) {
    std::cerr << "sai-sim render: " << w.error().message << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // On a shared machine spinning OpenMP workers stall every barrier when a core is taken by
  // another process; sleeping workers do not. libgomp reads OMP_WAIT_POLICY when it is loaded,
  // so set it and re-execute once; an explicit OMP_WAIT_POLICY (e.g. active) wins.
  if (std::getenv("OMP_WAIT_POLICY") == nullptr) {
    setenv("OMP_WAIT_POLICY", "passive", 1);
    execv("/proc/self/exe", argv);  // only returns on failure: then run as we are
  }
  std::string cmd;
  int rc = 0;
  auto o = parse(argc, argv, cmd, rc);
  if (!o) return rc;
  if (cmd == "pour") return cmd_pour(*o);
  return cmd_render(*o);
}
