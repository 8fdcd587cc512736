// sai-rt: the real-time process. Owns the robot: runs the servo loop of every arm on the chosen
// HAL backend (sim | mock | canopen, from the hal/registry.hpp registry), with RT set-up per
// DESIGN.md §3. Without a host connection it plays a scripted joint-velocity sequence (--script),
// or runs the F/T calibration (--calibrate-ft). On exit (end of --duration, SIGINT, SIGTERM)
// every arm is brought to zero velocity first; then the timing report is printed.
//
// main() is the composition root: parse the command line, load the configuration, set the
// process up for RT, build the arms (HAL + servo loop) and their planners, start the threads,
// run one of the three drivers (calibration, host link, script), stop everything through one
// teardown (Threads::stop), report. Each step is one function below.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <expected>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "hal/fault/fault_injecting_arm.hpp"
#include "hal/registry.hpp"
#include "proto/endpoint.hpp"
#include "rt/comms/comms_thread.hpp"
#include "rt/ft/ft_calibration_run.hpp"
#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/nmpc/scene.hpp"
#include "rt/plan/fault_injecting_planner.hpp"
#include "rt/plan/planner_thread.hpp"
#include "rt/plan/rmrc_planner.hpp"
#include "rt/report/histogram_dump.hpp"
#include "rt/runtime/rt_setup.hpp"
#include "rt/servo/command_script.hpp"
#include "rt/servo/servo_thread.hpp"
#include "shared/cli/cli.hpp"
#include "shared/config/search_path.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/robot/robot_model.hpp"

namespace {

using namespace sai;
using json = nlohmann::ordered_json;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// Why sai-rt stops early: its exit code (2 bad arguments or config, 3 RT set-up refused, 4
// calibration failed) and the message printed as "sai-rt: <message>".
struct Exit {
  int code;
  std::string message;
};
template <typename T>
using Step = std::expected<T, Exit>;
Exit exit_with(int code, std::string message) { return Exit{code, std::move(message)}; }

struct Args {
  std::string robot;
  std::string hal = "sim";
  std::string hal_config;
  std::optional<double> rate;
  double duration = 5.0;
  std::string rt_mode = "best-effort";
  int cpu = -1;
  int priority = 90;
  std::optional<std::string> script;
  std::optional<std::vector<double>> goal;
  std::string goal_arm;
  std::string planner = "nmpc";
  std::optional<bool> guidance;  // --guidance on|off (default: the robot YAML's nmpc.guidance)
  std::optional<std::string> scene;
  double plan_rate = 100.0;
  double horizon_rate = 10.0;
  std::optional<std::string> ft_calibration;
  std::optional<std::string> calibrate_ft;
  std::string flight_dump = "sai-rt-fault";
  std::optional<std::string> histograms;
  std::uint64_t seed = 1;
  bool json = false;
  std::optional<std::string> host_endpoint;
  std::optional<std::string> rt_keys;
  double state_rate = 250.0;
  std::optional<double> host_timeout_ms;
  std::vector<hal::fault::FaultSpec> inject;
  std::map<std::string, std::string> sim_options;  // --liquid, --container, --fill-g
};

// "X,Y,Z" or "X,Y,Z,QW,QX,QY,QZ" (quaternion normalised).
Result<std::vector<double>> parse_goal(const std::string& text) {
  std::vector<double> g;
  std::stringstream ss(text);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    char* end = nullptr;
    const double d = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0' || !std::isfinite(d)) {
      return make_error(ErrorCode::kInvalidArgument, "--goal: '" + cell + "' is not a number");
    }
    g.push_back(d);
  }
  if (g.size() != 3 && g.size() != 7) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--goal: expected X,Y,Z or X,Y,Z,QW,QX,QY,QZ, got " +
                          std::to_string(g.size()) + " numbers");
  }
  if (g.size() == 7) {
    const double n = std::sqrt(g[3] * g[3] + g[4] * g[4] + g[5] * g[5] + g[6] * g[6]);
    if (n < 1e-6) return make_error(ErrorCode::kInvalidArgument, "--goal: zero quaternion");
    for (std::size_t k = 3; k < 7; ++k) g[k] /= n;
  }
  return g;
}

// Step 1: the command line (CLI11; --help from this definition); an Exit with code 0 and no
// message after --help.
Step<Args> parse_args(int argc, char** argv) {
  Args a;
  CLI::App app{
      "sai-rt: the real-time process; owns the robot (servo loop per arm, planner "
      "threads, host link). Exit codes: 0 ok, 2 bad arguments or config, 3 RT set-up "
      "refused (--rt enforce), 4 calibration failed, 5 an arm ended in Fault, 6 the "
      "comms thread failed",
      "sai-rt"};
  app.add_option("--robot", a.robot,
                 "robot model: a name (jaco2, panda, movo: robots/NAME.yaml in the config search "
                 "path) or a YAML file");
  app.add_option_function<std::string>(
      "--config-path", [](const std::string& v) { config::set_search_path_override(v); },
      "folders searched for configs before /etc/sai and <prefix>/share/sai, joined by ':' "
      "(default $SAI_CONFIG_PATH; docs/deployment.md)");
  app.add_option("--hal", a.hal,
                 "hardware backend from the HAL registry: sim (the digital twin), mock (ideal "
                 "plant), canopen (CiA 402 drives over SocketCAN, needs --hal-config)")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            if (hal::has_arm_backend(v)) return {};
            std::string known;
            for (const auto& n : hal::arm_backend_names()) known += (known.empty() ? "" : ", ") + n;
            return "unknown backend '" + v + "'; available: " + known;
          },
          "BACKEND"));
  app.add_option("--hal-config", a.hal_config,
                 "backend configuration (canopen: config/hal/*.yaml, docs/canopen.md)");
  for (const auto& [name, what] : std::vector<std::pair<std::string, std::string>>{
           {"liquid",
            "sim only: the arm with the wrist F/T sensor holds a container of this "
            "liquid (liquids/NAME.yaml), simulated by RRS-PL in its own thread "
            "(docs/liquids.md \"The twin pours\"); a receiving bowl on the table"},
           {"container", "the held container (containers/NAME.yaml; default cup)"},
           {"fill-g", "liquid in it at start (default 250 g)"},
           {"liquid-model",
            "the twin's liquid model: pbf (RRS-PL particles, default) or rom (the reduced-order "
            "pour model sim/pour/rom.*, real time on any machine)"}}) {
    app.add_option_function<std::string>(
        "--" + name, [&a, key = name](const std::string& v) { a.sim_options[key] = v; }, what);
  }
  app.add_option("--rate", a.rate, "servo rate in Hz (default: the robot's servo.rate_hz)")
      ->check(cli::in_range(1.0, 20000.0));
  app.add_option("--duration", a.duration,
                 "run S seconds, then stop the arms and exit (0 = until SIGINT/SIGTERM)")
      ->check(cli::non_negative())
      ->capture_default_str();
  app.add_option("--rt", a.rt_mode,
                 "best-effort: RT set-up failures are warnings; enforce: they are errors (exit 3)")
      ->capture_default_str();
  app.add_option("--cpu", a.cpu, "pin the servo thread to CPU N (default: no pinning)");
  app.add_option("--priority", a.priority, "SCHED_FIFO priority of the servo thread (0 = none)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  app.add_option("--script", a.script,
                 "joint-velocity sequence to play: demo, none or a CSV t,v0..vn-1 (default demo, "
                 "none with --goal or a host link)");
  std::string goal_text;
  app.add_option("--goal", goal_text,
                 "end-effector goal X,Y,Z[,QW,QX,QY,QZ] (world frame, m; orientation default: the "
                 "home orientation) for --arm, reached by the planner");
  app.add_option("--arm", a.goal_arm, "arm the goal is for (default: the first arm)");
  app.add_option("--planner", a.planner,
                 "nmpc = NMPC-MP with hard collision constraints, rmrc = resolved-rate "
                 "pseudo-inverse without obstacles (baseline)")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            return v == "nmpc" || v == "rmrc"
                       ? std::string{}
                       : "unknown planner '" + v + "'; available: nmpc, rmrc";
          },
          "nmpc|rmrc"));
  app.add_option_function<std::string>(
         "--guidance", [&a](const std::string& v) { a.guidance = v == "on"; },
         "NMPC-MP global guidance (docs/nmpc.md): on a stall, RRT-Connect in a normal-priority "
         "worker thread plans a joint path the planner tracks (default: the robot YAML's "
         "nmpc.guidance, false if absent)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--scene", a.scene,
                 "scene (scenes/NAME.yaml in the config search path, or a YAML file; "
                 "docs/scenes.md): nmpc: parameters, static meshes / OctoMaps and, without a host "
                 "link, its obstacles");
  app.add_option("--plan-rate", a.plan_rate, "planning rate in Hz")
      ->check(cli::in_range(1.0, 1000.0))
      ->capture_default_str();
  app.add_option("--horizon-rate", a.horizon_rate,
                 "planned-horizon telemetry (PlanHorizon) per arm in Hz, 0: none "
                 "(docs/protocol.md \"Planned horizon\")")
      ->check(cli::in_range(0.0, 10.0))
      ->capture_default_str();
  app.add_option("--ft-calibration", a.ft_calibration,
                 "F/T calibration YAML to load (default: the robot's servo.ft_calibration)");
  app.add_option("--calibrate-ft", a.calibrate_ft,
                 "drive the wrist through >= 12 static poses, fit bias, mass and centre of mass, "
                 "write FILE, and exit");
  app.add_option(
         "--flight-dump", a.flight_dump,
         "where each fault's flight recorder is dumped (PREFIX-<arm>-<UTC time>-<pid>-<n>.csv)")
      ->capture_default_str();
  app.add_option("--histograms", a.histograms,
                 "on exit, write every timing histogram (servo wake-up and execution, planner "
                 "step times, end-to-end jog latency) with its bins as JSON to FILE "
                 "(scripts/latency.sh)")
      ->check([](const std::string& v) -> std::string {
        const auto dir = std::filesystem::absolute(v).parent_path();
        if (std::filesystem::is_directory(dir)) return {};
        return "folder " + dir.string() + " of '" + v + "' does not exist; create it first";
      });
  bool host = false;
  auto* host_opt = app.add_flag(
      "--host", host,
      "serve sai-host on the default link ipc://$XDG_RUNTIME_DIR/sai/rt (else "
      "ipc:///tmp/sai-UID/rt; folder created with mode 0700); needs the robot YAML's workspace: "
      "box");
  std::string endpoint;
  app.add_option("--host-endpoint", endpoint,
                 "as --host, on ipc://PATH (PATH.cmd / PATH.state) or tcp://H:P (commands on P, "
                 "state on P+1); a non-loopback tcp:// needs --rt-keys")
      ->excludes(host_opt);
  app.add_option("--rt-keys", a.rt_keys,
                 "CURVE on the host link: DIR/rt.key (this side's secret key) and DIR/host.pub "
                 "(the one host admitted)");
  app.add_option("--state-rate", a.state_rate, "state publication rate to the host in Hz")
      ->check(cli::in_range(1.0, 2000.0))
      ->capture_default_str();
  app.add_option("--host-timeout", a.host_timeout_ms,
                 "host silent this long (ms, after first contact) -> every arm holds (default 2.5 "
                 "x the servo staleness, 250 ms)")
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            double d = 0.0;
            if (auto e = cli::detail::as_finite(v, d); !e.empty()) return e;
            return d > 0.0 && d <= 60000.0 ? std::string{} : v + " ms is outside (0, 60000]";
          },
          "(0 - 60000]"));
  app.add_option("--seed", a.seed, "seed of the sim's noise")->capture_default_str();
  std::vector<std::string> inject;
  app.add_option("--inject", inject,
                 "KIND@T[+D][:ARM], repeatable, sim and mock HALs only: read_error, "
                 "frozen_encoder, nan_sensor, write_dropped or planner_fail, T s after the arm's "
                 "first motion, for D s, on arm ARM (docs/safety.md \"Fault campaign\")")
      ->allow_extra_args(false)
      ->take_all();
  app.add_flag("--json", a.json, "print the report as one JSON object");
  if (auto rc = cli::parse(app, argc, argv)) return std::unexpected(exit_with(*rc, ""));

  if (host) a.host_endpoint = proto::default_rt_endpoint();
  if (!endpoint.empty()) a.host_endpoint = endpoint;
  if (!goal_text.empty()) {
    auto g = parse_goal(goal_text);
    if (!g) return std::unexpected(exit_with(2, g.error().message));
    a.goal = *g;
  }
  for (const auto& text : inject) {
    auto spec = hal::fault::parse_fault_spec(text);
    if (!spec) return std::unexpected(exit_with(2, spec.error().message));
    a.inject.push_back(*spec);
  }
  if (a.robot.empty()) {
    return std::unexpected(
        exit_with(2, "--robot NAME|FILE is required (see --help); configs are searched in:\n" +
                         config::describe_search_path()));
  }
  auto robot_file = config::resolve_config("robots", a.robot);
  if (!robot_file) return std::unexpected(exit_with(2, robot_file.error().message));
  a.robot = robot_file->string();
  if (a.scene) {
    auto scene_file = config::resolve_config("scenes", *a.scene);
    if (!scene_file) return std::unexpected(exit_with(2, scene_file.error().message));
    a.scene = scene_file->string();
  }
  if (!a.inject.empty() && a.hal != "sim" && a.hal != "mock") {
    return std::unexpected(
        exit_with(2, "--inject: fault injection is only for the sim and mock HALs, not '" + a.hal +
                         "' (never inject faults into a real arm)"));
  }
  if (a.hal == "canopen" && a.hal_config.empty()) {
    return std::unexpected(exit_with(
        2, "--hal canopen needs --hal-config FILE (e.g. config/hal/jaco2-emulated.yaml)"));
  }
  if (a.hal != "canopen" && !a.hal_config.empty()) {
    return std::unexpected(exit_with(
        2, "--hal-config is only read by --hal canopen (this run uses --hal " + a.hal + ")"));
  }
  if (!a.sim_options.empty() && a.hal != "sim") {
    return std::unexpected(
        exit_with(2, "--" + a.sim_options.begin()->first + " is only for --hal sim (the twin)"));
  }
  if (a.rt_keys && !a.host_endpoint) {
    return std::unexpected(exit_with(2, "--rt-keys needs --host or --host-endpoint"));
  }
  return a;
}

// Step 2: the robot model and what it needs before anything is allocated.
struct Config {
  robot::RobotModel model;
  double rate = 0.0;
  rt::RtMode mode{};
  std::optional<rt::FtCalibration> calibration;
  std::optional<rt::nmpc::Scene> scene;
};

Step<Config> load_config(const Args& args) {
  Config c;
  auto mode = rt::parse_rt_mode(args.rt_mode);
  if (!mode) return std::unexpected(exit_with(2, mode.error().message));
  c.mode = *mode;
  auto model = robot::load_robot(args.robot);
  if (!model) return std::unexpected(exit_with(2, model.error().message));
  c.model = std::move(*model);
  c.rate = args.rate.value_or(c.model.servo.rate_hz);
  for (const auto& spec : args.inject) {
    if (!spec.arm.empty() && c.model.arm_index(spec.arm) < 0) {
      return std::unexpected(
          exit_with(2, std::string("--inject ") + hal::fault::to_string(spec.kind) +
                           ": no arm named '" + spec.arm + "' in " + args.robot));
    }
  }
  if (args.host_endpoint && !args.calibrate_ft && !c.model.workspace) {
    return std::unexpected(exit_with(
        2, "robot '" + c.model.name + "' (" + args.robot +
               ") has no workspace: box; sai-rt will not take commands from a host that it cannot "
               "bound. Add `workspace: {min: [x, y, z], max: [x, y, z]}` (m, world frame) to the "
               "robot YAML (docs/robots.md)"));
  }
  // F/T calibration: explicit file, else the robot's, else none (compensation of bias only 0).
  std::optional<std::filesystem::path> cal_file;
  if (args.ft_calibration)
    cal_file = *args.ft_calibration;
  else if (c.model.servo.ft_calibration && std::filesystem::exists(*c.model.servo.ft_calibration))
    cal_file = c.model.servo.ft_calibration;
  if (cal_file && !args.calibrate_ft) {
    auto cal = rt::load_ft_calibration(*cal_file);
    if (!cal) return std::unexpected(exit_with(2, cal.error().message));
    c.calibration = *cal;
  }
  if (args.scene) {
    auto sc = rt::nmpc::load_scene(*args.scene, c.model);
    if (!sc) return std::unexpected(exit_with(2, sc.error().message));
    c.scene = std::move(*sc);
  }
  return c;
}

// One arm's hardware, servo loop, planner and (with --goal) its goal.
struct ArmRig {
  std::unique_ptr<hal::Arm> arm;
  std::unique_ptr<hal::FtSensor> ft;
  std::unique_ptr<rt::ServoLoop> loop;
  std::unique_ptr<rt::CommandScript> script;
  // NMPC-MP's global guidance: its worker thread starts just before the planner thread and is
  // joined just after it (Threads::stop); declared before the planner, which holds a pointer.
  std::unique_ptr<rt::nmpc::GlobalGuidance> guidance;
  std::unique_ptr<rt::Planner> planner;
  rt::nmpc::NmpcPlanner* nmpc = nullptr;  // the planner, if NMPC-MP (inside any fault wrapper)
  std::unique_ptr<rt::PlannerThread> planner_thread;
  std::optional<rt::GoalPose> goal;
  std::uint64_t dumped = 0;                                 // faults dumped so far
  std::unique_ptr<hal::fault::FaultTrigger> fault_trigger;  // with --inject for this arm
  std::vector<hal::fault::FaultSpec> faults;
  std::function<double()> liquid_realtime_factor;     // sim --liquid: the held liquid's
  std::function<hal::SimLiquidTruth()> liquid_truth;  // sim --liquid: its ground truth
};

// Step 4: per arm, the HAL backend (behind the fault injector with --inject), the F/T pipeline,
// the servo loop and the script.
Step<std::vector<ArmRig>> build_arms(const Args& args, const Config& c) {
  const auto& model = c.model;
  std::vector<ArmRig> rigs(model.arms.size());
  for (std::size_t i = 0; i < model.arms.size(); ++i) {
    const auto& arm = model.arms[i];
    auto& rig = rigs[i];
    hal::ArmBackendConfig bc;
    bc.robot = &model;
    bc.arm_index = static_cast<int>(i);
    bc.hal_config = args.hal_config;
    bc.rate_hz = c.rate;
    bc.seed = args.seed;
    bc.options = args.sim_options;
    auto backend = hal::make_arm(args.hal, bc);
    if (!backend)
      return std::unexpected(exit_with(2, "--hal " + args.hal + ": " + backend.error().message));
    for (const auto& n : backend->notes) std::cerr << "sai-rt: " << n << "\n";
    const double stale_window_ms = backend->stale_window_ms;
    rig.arm = std::move(backend->arm);
    rig.ft = std::move(backend->ft);
    rig.liquid_realtime_factor = std::move(backend->liquid_realtime_factor);
    rig.liquid_truth = std::move(backend->liquid_truth);
    const bool has_ft =
        rig.ft != nullptr && model.ft_sensor && model.ft_sensor->arm == static_cast<int>(i);
    for (const auto& spec : args.inject) {
      if (spec.arm.empty() || spec.arm == arm.name) rig.faults.push_back(spec);
    }
    if (!rig.faults.empty()) {
      rig.fault_trigger = std::make_unique<hal::fault::FaultTrigger>();
      rig.arm = std::make_unique<hal::fault::FaultInjectingArm>(std::move(rig.arm), rig.faults,
                                                                *rig.fault_trigger);
      for (const auto& spec : rig.faults) {
        std::cerr << "sai-rt: FAULT INJECTION on arm '" << arm.name << "': " << spec.describe()
                  << "\n";
      }
    }
    std::optional<rt::FtPipeline> pipeline;
    if (has_ft) {
      auto pl = rt::FtPipeline::create(
          *model.ft_sensor, c.calibration.value_or(rt::FtCalibration{}),
          model.servo.ft_filter_order, model.servo.ft_sample_hz, model.servo.ft_cutoff_hz);
      if (!pl) return std::unexpected(exit_with(2, "F/T filter: " + pl.error().message));
      pipeline = std::move(*pl);
    }
    auto opts = rt::ServoOptions::from_config(model.servo);
    opts.rate_hz = c.rate;
    opts.hal_stale_ms = std::max(opts.hal_stale_ms, stale_window_ms);
    rig.loop =
        std::make_unique<rt::ServoLoop>(arm, opts, *rig.arm, rig.ft.get(), std::move(pipeline));
    const std::string script =
        args.script.value_or(args.goal || args.host_endpoint ? "none" : "demo");
    if (!args.calibrate_ft && script != "none") {
      if (script == "demo") {
        rig.script = std::make_unique<rt::CommandScript>(rt::CommandScript::demo(arm));
      } else {
        auto s = rt::CommandScript::from_csv(script, arm.chain.dof());
        if (!s) return std::unexpected(exit_with(2, s.error().message));
        rig.script = std::make_unique<rt::CommandScript>(std::move(*s));
      }
    }
  }
  return rigs;
}

// Step 5: the planners (NMPC-MP: Table 4.2 <- robot YAML nmpc: <- scene nmpc:, or RMRC), the
// dual-arm peer links, planner-failure injection, and the --goal.
Step<void> build_planners(const Args& args, const Config& c, std::vector<ArmRig>& rigs) {
  const auto& model = c.model;
  std::vector<rt::nmpc::NmpcPlanner*> nmpc_planners;
  for (std::size_t i = 0; i < rigs.size(); ++i) {
    if (args.planner == "rmrc") {
      rigs[i].planner = std::make_unique<rt::RmrcPlanner>(model.arms[i]);
      continue;
    }
    std::filesystem::path scene_path;
    if (args.scene) scene_path = *args.scene;
    auto np = rt::nmpc::NmpcPlanner::create(model, static_cast<int>(i),
                                            args.scene ? &scene_path : nullptr);
    if (!np) return std::unexpected(exit_with(2, np.error().message));
    if (c.scene) {
      for (const auto& g : c.scene->geometry) (*np)->add_static_geometry(g);
    }
    nmpc_planners.push_back(np->get());
    rigs[i].nmpc = np->get();
    rigs[i].planner = std::move(*np);
  }
  // Dual arm: each arm's planner sees the other arm's capsules at their predicted poses.
  for (std::size_t a = 0; a < nmpc_planners.size(); ++a) {
    for (std::size_t b = 0; b < nmpc_planners.size(); ++b) {
      if (a != b) nmpc_planners[a]->connect_peer(*nmpc_planners[b]);
    }
  }
  // Planner-failure injection: around the planner, in the planner thread's interface.
  for (auto& rig : rigs) {
    std::vector<rt::InjectionWindow> windows;
    for (const auto& spec : rig.faults) {
      if (spec.kind != hal::fault::FaultKind::kPlannerFail) continue;
      const auto w = hal::fault::to_window(spec);
      windows.push_back({w.start_ns, w.end_ns});
    }
    if (windows.empty()) continue;
    const hal::fault::FaultTrigger* trigger = rig.fault_trigger.get();
    rig.planner = std::make_unique<rt::FaultInjectingPlanner>(
        std::move(rig.planner), std::move(windows), [trigger] { return trigger->t0(); });
  }
  if (args.goal) {
    int idx = 0;
    if (!args.goal_arm.empty()) {
      idx = model.arm_index(args.goal_arm);
      if (idx < 0)
        return std::unexpected(
            exit_with(2, "--arm: no arm named '" + args.goal_arm + "' in " + args.robot));
    }
    const auto& arm = model.arms[static_cast<std::size_t>(idx)];
    const auto& g = *args.goal;
    rt::GoalPose goal;
    goal.position = {g[0], g[1], g[2]};
    if (g.size() == 7) {
      goal.orientation = {g[3], g[4], g[5], g[6]};
    } else {
      kinematics::ChainState fk;
      arm.chain.forward(arm.home, fk);
      const Eigen::Quaterniond q(fk.ee.linear());
      goal.orientation = {q.w(), q.x(), q.y(), q.z()};
    }
    rigs[static_cast<std::size_t>(idx)].goal = goal;
  }
  return {};
}

// The running threads. stop() is the one teardown (planner threads, then the servo thread, which
// brings every arm to zero velocity, then the comms thread); it runs on every way out.
struct Threads {
  std::vector<ArmRig>* rigs = nullptr;
  std::unique_ptr<rt::ServoThread> servo;
  std::unique_ptr<rt::CommsThread> comms;
  rt::RtThreadReport servo_report;

  void stop() {
    if (rigs != nullptr) {
      for (auto& rig : *rigs) {
        if (rig.planner_thread) {
          rig.planner_thread->request_stop();
          rig.planner_thread->join();
        }
        if (rig.guidance) rig.guidance->stop();  // joins the guidance worker
      }
    }
    if (servo) {
      servo->request_stop();
      servo->join();
    }
    if (comms) {
      comms->request_stop();
      comms->join();
    }
  }
  ~Threads() { stop(); }
};

// Step 6: the servo thread, the planner threads (arms with goals, every arm with a host link),
// the enable, and the comms thread.
Step<void> start_threads(const Args& args, const Config& c, std::vector<ArmRig>& rigs, Threads& t) {
  const auto& model = c.model;
  t.rigs = &rigs;
  std::vector<rt::ServoLoop*> loops;
  for (auto& rig : rigs) loops.push_back(rig.loop.get());
  rt::ServoThreadOptions topts;
  topts.rate_hz = c.rate;
  topts.mode = c.mode;
  topts.thread = {"sai-servo", args.priority, args.cpu};
  t.servo = std::make_unique<rt::ServoThread>(loops, topts);
  auto thr = t.servo->start();
  if (!thr)
    return std::unexpected(exit_with(3, "servo thread set-up failed: " + thr.error().message));
  for (const auto& w : thr->warnings) std::cerr << "sai-rt: warning: " << w << "\n";
  t.servo_report = *thr;

  for (std::size_t i = 0; i < rigs.size(); ++i) {
    if (!rigs[i].goal && !args.host_endpoint) continue;
    if (rigs[i].nmpc != nullptr && args.guidance.value_or(rigs[i].nmpc->params().guidance)) {
      const auto go = rt::nmpc::guidance_options(rigs[i].nmpc->params(), static_cast<int>(i));
      rigs[i].guidance = std::make_unique<rt::nmpc::GlobalGuidance>(model, static_cast<int>(i), go);
      if (c.scene) {
        for (const auto& g : c.scene->geometry) rigs[i].guidance->add_static_geometry(g);
      }
      rigs[i].nmpc->set_guidance(rigs[i].guidance.get());
    }
    rt::PlannerThreadOptions po;
    po.rate_hz = args.plan_rate;
    po.horizon_rate_hz = args.horizon_rate;
    po.mode = c.mode;
    po.thread = {("sai-plan-" + model.arms[i].name).substr(0, 15), args.priority > 0 ? 80 : 0,
                 args.cpu};
    rigs[i].planner_thread =
        std::make_unique<rt::PlannerThread>(*rigs[i].loop, *rigs[i].planner, po);
    auto pr = rigs[i].planner_thread->start();
    if (!pr)
      return std::unexpected(exit_with(3, "planner thread set-up failed: " + pr.error().message));
    for (const auto& w : pr->warnings) std::cerr << "sai-rt: warning: " << w << "\n";
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  for (auto& rig : rigs) rig.loop->post_event(rt::EventType::kEnable, realtime::monotonic_ns());

  // Comms thread (normal priority): from here on it is the one writer of setpoints, goals,
  // obstacles and events, and the one reader of the comms snapshots.
  if (!args.host_endpoint || args.calibrate_ft) return {};
  for (auto& rig : rigs) {
    if (rig.goal && rig.planner_thread) {
      rt::GoalPose g = *rig.goal;  // given after the enable: it has the authority to move
      g.stamp_ns = realtime::monotonic_ns();
      rig.planner_thread->submit_goal(g);
    }
  }
  std::vector<rt::CommsArm> carms;
  for (std::size_t i = 0; i < rigs.size(); ++i) {
    carms.push_back({&model.arms[i], rigs[i].loop.get(), rigs[i].planner_thread.get()});
  }
  rt::CommsOptions co;
  co.endpoint = *args.host_endpoint;
  if (args.rt_keys) co.keys_dir = *args.rt_keys;
  proto::Box3 box;
  for (std::size_t k = 0; k < 3; ++k) {
    box.min[k] = model.workspace->min[static_cast<int>(k)];
    box.max[k] = model.workspace->max[static_cast<int>(k)];
  }
  co.workspace = box;
  co.robot_name = model.name;
  for (auto& rig : rigs) co.liquid_realtime_factor.push_back(rig.liquid_realtime_factor);
  for (auto& rig : rigs) co.liquid_truth.push_back(rig.liquid_truth);
  co.state_rate_hz = args.state_rate;
  co.host_timeout_ms = args.host_timeout_ms.value_or(2.5 * model.servo.staleness_ms);
  t.comms = std::make_unique<rt::CommsThread>(std::move(carms), t.servo.get(), co);
  auto cr = t.comms->start();
  if (!cr) return std::unexpected(exit_with(2, cr.error().message));
  std::cerr << "sai-rt: serving the host on " << *args.host_endpoint
            << (args.rt_keys ? " (CURVE, admitting " + *args.rt_keys + "/host.pub only)"
                : proto::is_loopback(*args.host_endpoint) &&
                        args.host_endpoint->rfind("tcp://", 0) == 0
                    ? " (loopback tcp without CURVE: any local process may connect; prefer "
                      "--host or --rt-keys)"
                    : "")
            << "\n";
  return {};
}

// Every fault is dumped (a reset releases the recorder, the next fault freezes it again), each
// to its own timestamped file.
void dump_faults(const Args& args, const Config& c, std::vector<ArmRig>& rigs) {
  for (std::size_t i = 0; i < rigs.size(); ++i) {
    auto& rec = rigs[i].loop->flight_recorder();
    if (!rec.frozen() || rigs[i].dumped == rec.freezes()) continue;
    rigs[i].dumped = rec.freezes();
    const auto& arm = c.model.arms[i];
    const std::string file =
        rt::flight_dump_path(args.flight_dump, arm.name, rigs[i].dumped).string();
    auto r = rec.dump_csv(file, arm.chain.dof());
    const auto code = rigs[i].loop->last_snapshot().hal_fault_code;
    std::cerr << "sai-rt: arm '" << arm.name << "' faulted"
              << (code != 0 ? " (" + rigs[i].arm->describe_fault(code) + ")" : "")
              << "; flight recorder " << (r ? "dumped to " + file : r.error().message) << "\n";
  }
}

// Step 7, one of three drivers. Returns the exit code so far.
int calibrate_ft(const Args& args, const Config& c, std::vector<ArmRig>& rigs) {
  const int idx = c.model.ft_sensor ? c.model.ft_sensor->arm : 0;
  auto cal =
      rt::run_ft_calibration(*rigs[static_cast<std::size_t>(idx)].loop, {}, g_stop,
                             [](const std::string& l) { std::cerr << "sai-rt: " << l << "\n"; });
  if (!cal) {
    std::cerr << "sai-rt: " << cal.error().message << "\n";
    return 4;
  }
  auto w = rt::save_ft_calibration(*cal, *args.calibrate_ft);
  if (!w) {
    std::cerr << "sai-rt: " << w.error().message << "\n";
    return 4;
  }
  std::printf(
      "F/T calibration (%d poses): mass %.1f g, centre of mass (%.2f, %.2f, %.2f) mm, "
      "force bias (%.3f, %.3f, %.3f) N, torque bias (%.4f, %.4f, %.4f) Nm, "
      "fit rms %.3f N / %.4f Nm -> %s\n",
      cal->poses, cal->mass_kg * 1e3, cal->com_m.x() * 1e3, cal->com_m.y() * 1e3,
      cal->com_m.z() * 1e3, cal->force_bias.x(), cal->force_bias.y(), cal->force_bias.z(),
      cal->torque_bias.x(), cal->torque_bias.y(), cal->torque_bias.z(), cal->force_rms,
      cal->torque_rms, args.calibrate_ft->c_str());
  return 0;
}

// The comms thread drives the arms; this thread only watches the clock and the faults.
int serve_host(const Args& args, const Config& c, std::vector<ArmRig>& rigs, rt::CommsThread& comms,
               std::int64_t t_start) {
  while (!g_stop.load()) {
    if (comms.failed()) {  // it has held the arms; stop under control
      std::cerr << "sai-rt: stopping: the comms thread failed\n";
      return 6;
    }
    const double t = static_cast<double>(realtime::monotonic_ns() - t_start) * 1e-9;
    if (args.duration > 0.0 && t >= args.duration) break;
    dump_faults(args, c, rigs);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return 0;
}

// Command source standing in for the host's comms thread: 100 Hz setpoints from the scripts,
// the --goal and the scene's obstacles (as seen at the start).
int play_script(const Args& args, const Config& c, std::vector<ArmRig>& rigs,
                std::int64_t t_start) {
  std::uint64_t seq = 0;
  while (!g_stop.load()) {
    const std::int64_t now = realtime::monotonic_ns();
    const double t = static_cast<double>(now - t_start) * 1e-9;
    if (args.duration > 0.0 && t >= args.duration) break;
    ++seq;
    for (auto& rig : rigs) {
      if (rig.goal && rig.planner_thread) {
        rt::GoalPose g = *rig.goal;
        g.stamp_ns = now;
        g.seq = seq;
        rig.planner_thread->submit_goal(g);
        if (c.scene && seq == 1) {
          rt::ObstacleSet obs = c.scene->obstacles;
          obs.stamp_ns = t_start;
          obs.seq = 1;
          rig.planner_thread->submit_obstacles(obs);
        }
      }
      if (!rig.script) continue;
      rt::Setpoint sp;
      rig.script->velocity_at(t, sp.velocity);
      sp.stamp_ns = now;
      sp.seq = seq;
      rig.loop->submit_setpoint(sp);
    }
    dump_faults(args, c, rigs);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return 0;
}

double goal_error(const robot::ArmModel& arm, const rt::ServoSnapshot& s, const rt::GoalPose& g) {
  kinematics::ChainState fk;
  arm.chain.forward(std::span<const double>(s.position.data(), static_cast<std::size_t>(s.dof)),
                    fk);
  return (fk.ee.translation() - Eigen::Vector3d(g.position[0], g.position[1], g.position[2]))
      .norm();
}

std::string fmt_summary(const realtime::LatencyHistogram::Summary& s) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), "p50 %7.1f  p99 %7.1f  p99.9 %7.1f  max %8.1f  mean %7.1f us",
                s.p50_us, s.p99_us, s.p999_us, s.max_us, s.mean_us);
  return buf;
}

json json_summary(const realtime::LatencyHistogram::Summary& s) {
  return {{"count", s.count},      {"p50_us", s.p50_us}, {"p99_us", s.p99_us},
          {"p999_us", s.p999_us},  {"max_us", s.max_us}, {"mean_us", s.mean_us},
          {"overflow", s.overflow}};
}

template <typename A>
json first_n(const A& values, int n) {
  json out = json::array();
  for (int j = 0; j < n; ++j) out.push_back(values[static_cast<std::size_t>(j)]);
  return out;
}

// Step 8b: --histograms FILE: every timing histogram with its bins (scripts/latency.sh).
Result<void> dump_histograms(const Args& args, const Config& c, const std::vector<ArmRig>& rigs,
                             const Threads& t, const rt::RtProcessReport& proc) {
  std::vector<rt::NamedHistogram> hs{{"servo_wakeup", &t.servo->wakeup_histogram()},
                                     {"servo_exec", &t.servo->exec_histogram()}};
  for (std::size_t i = 0; i < rigs.size(); ++i) {
    if (rigs[i].planner_thread) {
      hs.push_back({"plan_time/" + c.model.arms[i].name, &rigs[i].planner_thread->plan_time()});
    }
  }
  if (t.comms) hs.push_back({"end_to_end", &t.comms->command_latency()});
  const std::map<std::string, std::string> meta{
      {"robot", c.model.name},
      {"hal", args.hal},
      {"rate_hz", std::to_string(c.rate)},
      {"planner", args.planner},
      {"preempt_rt", proc.preempt_rt ? "true" : "false"},
      {"memory_locked", proc.memory_locked ? "true" : "false"},
      {"fifo", t.servo_report.fifo ? "true" : "false"},
      {"overruns", std::to_string(t.servo->timing().overruns)}};
  return rt::write_histograms(*args.histograms, hs, meta);
}

// Step 8: the exit report (after every thread stopped).
void report(const Args& args, const Config& c, const std::vector<ArmRig>& rigs, const Threads& t,
            const rt::RtProcessReport& proc, double elapsed) {
  const auto& model = c.model;
  const auto timing = t.servo->timing();
  if (args.json) {
    json j{{"robot", model.name},
           {"hal", args.hal},
           {"rate_hz", c.rate},
           {"elapsed_s", elapsed},
           {"cycles", timing.cycles},
           {"overruns", timing.overruns},
           {"preempt_rt", proc.preempt_rt},
           {"memory_locked", proc.memory_locked},
           {"fifo", t.servo_report.fifo},
           {"wakeup_latency", json_summary(timing.wakeup)},
           {"exec_time", json_summary(timing.exec)}};
    if (t.comms) {
      const auto cs = t.comms->stats();
      j["comms"] = {{"frames", cs.frames},
                    {"rejected", cs.rejected},
                    {"seq_gaps", cs.seq_gaps},
                    {"goals", cs.goals},
                    {"jogs", cs.jogs},
                    {"states", cs.states},
                    {"link_losses", cs.link_losses}};
    }
    json arms = json::array();
    for (std::size_t i = 0; i < rigs.size(); ++i) {
      const auto& s = rigs[i].loop->last_snapshot();
      json a{{"name", model.arms[i].name},           {"state", rt::to_string(s.state)},
             {"reason", rt::to_string(s.reason)},    {"position", first_n(s.position, s.dof)},
             {"command", first_n(s.command, s.dof)}, {"wrench", first_n(s.wrench, 6)}};
      if (rigs[i].goal) {
        a["goal_error_m"] = goal_error(model.arms[i], s, *rigs[i].goal);
        const auto ps = rigs[i].planner_thread->stats();
        a["planner"] = {{"name", rigs[i].planner->name()},
                        {"plans", ps.plans},
                        {"failures", ps.failures},
                        {"missed_deadlines", ps.missed_deadlines},
                        {"horizons", ps.horizons},
                        {"horizons_dropped", ps.horizons_dropped},
                        {"plan_time", json_summary(rigs[i].planner_thread->plan_time().summary())}};
        if (rigs[i].guidance) {
          a["planner"]["guidance"] = {{"planned", rigs[i].guidance->planned()},
                                      {"found", rigs[i].guidance->found()}};
        }
      }
      if (s.hal_fault_code != 0) {
        a["hal_fault_code"] = s.hal_fault_code;
        a["hal_fault"] = rigs[i].arm->describe_fault(s.hal_fault_code);
      }
      a["hal_read_errors"] = s.counters.hal_read_errors;
      a["non_finite_inputs"] = s.counters.non_finite_inputs;
      arms.push_back(std::move(a));
    }
    j["arms"] = std::move(arms);
    std::cout << j.dump() << std::endl;
    return;
  }
  std::printf("sai-rt: %s on %s HAL, %.0f Hz, %.2f s, %llu cycles\n", model.name.c_str(),
              args.hal.c_str(), c.rate, elapsed, static_cast<unsigned long long>(timing.cycles));
  std::printf("  kernel PREEMPT_RT: %s   mlockall: %s   SCHED_FIFO: %s\n",
              proc.preempt_rt ? "yes" : "no", proc.memory_locked ? "yes" : "no",
              t.servo_report.fifo ? "yes" : "no");
  std::printf("  wake-up latency  %s\n", fmt_summary(timing.wakeup).c_str());
  std::printf("  execution time   %s\n", fmt_summary(timing.exec).c_str());
  std::printf("  overruns (periods skipped): %llu\n",
              static_cast<unsigned long long>(timing.overruns));
  if (t.comms) {
    const auto cs = t.comms->stats();
    std::printf(
        "  host link: %llu frames (%llu rejected, %llu lost by seq), %llu goals, %llu jog "
        "samples, %llu states published, %llu link losses\n",
        static_cast<unsigned long long>(cs.frames), static_cast<unsigned long long>(cs.rejected),
        static_cast<unsigned long long>(cs.seq_gaps), static_cast<unsigned long long>(cs.goals),
        static_cast<unsigned long long>(cs.jogs), static_cast<unsigned long long>(cs.states),
        static_cast<unsigned long long>(cs.link_losses));
  }
  for (std::size_t i = 0; i < rigs.size(); ++i) {
    const auto& s = rigs[i].loop->last_snapshot();
    std::printf("  arm %-6s state %-8s reason %-14s q [", model.arms[i].name.c_str(),
                rt::to_string(s.state), rt::to_string(s.reason));
    for (int j = 0; j < s.dof; ++j)
      std::printf("%s%.4f", j ? ", " : "", s.position[static_cast<std::size_t>(j)]);
    std::printf("] rad\n");
    if (s.hal_fault_code != 0) {
      std::printf("           HAL fault: %s\n",
                  rigs[i].arm->describe_fault(s.hal_fault_code).c_str());
    }
    std::printf("           final command [");
    for (int j = 0; j < s.dof; ++j)
      std::printf("%s%.1e", j ? ", " : "", s.command[static_cast<std::size_t>(j)]);
    std::printf("] rad/s\n");
    if (rigs[i].goal) {
      const auto ps = rigs[i].planner_thread->stats();
      std::printf(
          "           goal error %.2f mm; planner %s: %llu plans, %llu failures, %llu missed "
          "deadlines, plan time %s\n",
          1e3 * goal_error(model.arms[i], s, *rigs[i].goal), rigs[i].planner->name(),
          static_cast<unsigned long long>(ps.plans), static_cast<unsigned long long>(ps.failures),
          static_cast<unsigned long long>(ps.missed_deadlines),
          fmt_summary(rigs[i].planner_thread->plan_time().summary()).c_str());
    }
    if (rigs[i].ft) {
      std::printf(
          "           F/T external wrench (filtered) F [%.2f %.2f %.2f] N  M [%.3f %.3f %.3f] Nm\n",
          s.wrench[0], s.wrench[1], s.wrench[2], s.wrench[3], s.wrench[4], s.wrench[5]);
    }
  }
}

// The composition root.
int run(const Args& args) {
  const auto fail = [](const Exit& e) {
    std::cerr << "sai-rt: " << e.message << "\n";
    return e.code;
  };
  auto config = load_config(args);
  if (!config) return fail(config.error());
  Config& c = *config;

  // Step 3: RT process set-up before any buffer of the loops is allocated.
  auto proc = rt::setup_process({c.mode, 64u << 20});
  if (!proc) {
    std::cerr << "sai-rt: RT set-up failed: " << proc.error().message << "\n";
    return 3;
  }
  for (const auto& w : proc->warnings) std::cerr << "sai-rt: warning: " << w << "\n";

  auto rigs = build_arms(args, c);
  if (!rigs) return fail(rigs.error());
  if (auto p = build_planners(args, c, *rigs); !p) return fail(p.error());
  if (!c.calibration && c.model.ft_sensor && !args.calibrate_ft) {
    std::cerr << "sai-rt: note: no F/T calibration loaded; the wrench is reported uncompensated "
                 "(run sai-rt --calibrate-ft FILE)\n";
  }

  Threads threads;
  if (auto s = start_threads(args, c, *rigs, threads); !s) {
    threads.stop();
    return fail(s.error());
  }
  const std::int64_t t_start = realtime::monotonic_ns();
  int rc = 0;
  if (args.calibrate_ft)
    rc = calibrate_ft(args, c, *rigs);
  else if (threads.comms)
    rc = serve_host(args, c, *rigs, *threads.comms, t_start);
  else
    rc = play_script(args, c, *rigs, t_start);
  threads.stop();
  dump_faults(args, c, *rigs);

  report(args, c, *rigs, threads, *proc,
         static_cast<double>(realtime::monotonic_ns() - t_start) * 1e-9);
  if (args.histograms) {
    if (auto w = dump_histograms(args, c, *rigs, threads, *proc); !w) {
      std::cerr << "sai-rt: " << w.error().message << "\n";
      if (rc == 0) rc = 2;
    }
  }
  for (const auto& rig : *rigs) {
    if (rig.loop->last_snapshot().state == rt::SafetyState::kFault && rc == 0) rc = 5;
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  auto args = parse_args(argc, argv);
  if (!args) {
    if (!args.error().message.empty()) std::cerr << "sai-rt: " << args.error().message << "\n";
    return args.error().code;
  }
  return run(*args);
}
