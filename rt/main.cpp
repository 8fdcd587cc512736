// sai-rt: the real-time process. Owns the robot: runs the servo loop of every arm on the chosen
// HAL backend (sim | mock | canopen, from the hal/registry.hpp registry), with RT set-up per DESIGN.md §3. Without a host connection it plays
// a scripted joint-velocity sequence (--script), or runs the F/T calibration (--calibrate-ft).
// On exit (end of --duration, SIGINT, SIGTERM) every arm is brought to zero velocity first;
// then the timing report is printed.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "hal/registry.hpp"
#include "proto/endpoint.hpp"
#include "rt/comms/comms_thread.hpp"
#include "rt/ft/ft_calibration_run.hpp"
#include "rt/plan/fault_injecting_planner.hpp"
#include "rt/plan/planner_thread.hpp"
#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/nmpc/scene.hpp"
#include "rt/plan/rmrc_planner.hpp"
#include "rt/runtime/rt_setup.hpp"
#include "rt/servo/command_script.hpp"
#include "rt/servo/servo_thread.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/config/search_path.hpp"
#include "shared/robot/robot_model.hpp"
#include "sim/arm/fault_injecting_arm.hpp"

namespace {

using namespace sai;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

constexpr const char* kUsage = R"(usage: sai-rt --robot NAME|FILE [options]

  --robot NAME|FILE       robot model: a name (jaco2, panda, movo: robots/NAME.yaml in the
                          config search path) or a YAML file
  --config-path DIRS      folders searched for configs before /etc/sai and <prefix>/share/sai,
                          joined by ':' (default $SAI_CONFIG_PATH; docs/deployment.md)
  --hal sim|mock|canopen  hardware backend (default sim: the digital twin; mock: ideal plant;
                          canopen: CiA 402 drives over SocketCAN, needs --hal-config)
  --hal-config FILE       backend configuration (canopen: config/hal/*.yaml, docs/canopen.md)
  --liquid NAME           sim only: the arm with the wrist F/T sensor holds a container of this
                          liquid (liquids/NAME.yaml), simulated by RRS-PL in its own thread
                          (docs/liquids.md "The twin pours"); a receiving bowl on the table
  --container NAME        the held container (containers/NAME.yaml; default cup)
  --fill-g G              liquid in it at start (default 250 g)
  --rate HZ               servo rate (default: the robot's servo.rate_hz, 1000)
  --duration S            run for S seconds, then stop the arm and exit (default 5; 0 = until
                          SIGINT/SIGTERM)
  --rt best-effort|enforce
                          RT set-up failures are warnings (default) or errors
  --cpu N                 pin the servo thread to CPU N (default: no pinning)
  --priority P            SCHED_FIFO priority of the servo thread (default 90; 0 = none)
  --script demo|none|FILE joint-velocity sequence to play (CSV t,v0..vn-1; default demo, or
                          none when --goal is given)
  --goal X,Y,Z[,QW,QX,QY,QZ]
                          end-effector goal (world frame, m; orientation default: the home
                          orientation) for the arm named by --arm, reached by the planner
  --arm NAME              arm the goal is for (default: the first arm)
  --planner nmpc|rmrc     planner of the planner threads (sai-plan-<arm>, SCHED_FIFO 80):
                          nmpc = NMPC-MP with hard collision constraints (default), rmrc =
                          resolved-rate pseudo-inverse without obstacles (baseline)
  --scene NAME|FILE       scene (scenes/NAME.yaml in the config search path, or a YAML file;
                          docs/scenes.md): its nmpc: parameters, static meshes /
                          OctoMaps and, without a host link, its obstacle set
  --plan-rate HZ          planning rate (default 100)
  --ft-calibration FILE   F/T calibration YAML to load (default: the robot's servo.ft_calibration)
  --calibrate-ft FILE     drive the wrist through >= 12 static poses, fit bias, mass and centre
                          of mass, write FILE, and exit
  --flight-dump PREFIX    where each fault's flight recorder is dumped
                          (PREFIX-<arm>-<UTC time>-<pid>-<n>.csv; default sai-rt-fault)
  --host                  serve sai-host on the default link, ipc://$XDG_RUNTIME_DIR/sai/rt
                          (else ipc:///tmp/sai-UID/rt; the folder is created with mode 0700):
                          the comms thread takes goals, teleop samples, jog, obstacles and
                          e-stop from the host; planner threads run for every arm; --script
                          defaults to none. Needs the robot YAML's workspace: box
  --host-endpoint EP      as --host, on EP: ipc://PATH (PATH.cmd / PATH.state, in a folder only
                          this user may enter) or tcp://H:P (commands on P, state on P+1); a
                          tcp:// address other than loopback needs --rt-keys
  --rt-keys DIR           CURVE on the host link: DIR/rt.key (this side's secret key) and
                          DIR/host.pub (the one host admitted); make them with `saictl keygen
                          DIR/rt` and `saictl keygen DIR/host`
  --state-rate HZ         state publication rate to the host (default 250; stats at 1 Hz)
  --host-timeout MS       host silent this long (after first contact) -> every arm holds
                          (default: 2.5 x the servo staleness, 250 ms; the host heartbeats
                          at 50 Hz)
  --seed N                seed of the sim's noise (default 1)
  --inject KIND@T[+D][:ARM]
                          inject a fault (sim and mock HALs only; repeatable): read_error,
                          frozen_encoder, nan_sensor, write_dropped (in the HAL) or planner_fail
                          (around the planner), T s after the arm's first motion, for D s
                          (default: until the end), on arm ARM (default: every arm); see
                          docs/safety.md "Fault campaign"
  --json                  print the report as one JSON object
  -h, --help              this text
)";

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
  std::optional<std::string> scene;
  double plan_rate = 100.0;
  std::optional<std::string> ft_calibration;
  std::optional<std::string> calibrate_ft;
  std::string flight_dump = "sai-rt-fault";
  std::uint64_t seed = 1;
  bool json = false;
  std::optional<std::string> host_endpoint;
  std::optional<std::string> rt_keys;
  double state_rate = 250.0;
  std::optional<double> host_timeout_ms;
  std::vector<sim::FaultSpec> inject;
  std::map<std::string, std::string> sim_options;  // --liquid, --container, --fill-g
};

Result<Args> parse_args(int argc, char** argv) {
  Args a;
  auto need = [&](int& i, const std::string& flag) -> Result<std::string> {
    if (i + 1 >= argc) return make_error(ErrorCode::kInvalidArgument, flag + " needs a value");
    return std::string(argv[++i]);
  };
  auto number = [](const std::string& flag, const std::string& v) -> Result<double> {
    char* end = nullptr;
    const double d = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !std::isfinite(d)) {
      return make_error(ErrorCode::kInvalidArgument, flag + ": '" + v + "' is not a number");
    }
    return d;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string f = argv[i];
    if (f == "-h" || f == "--help") {
      std::cout << kUsage;
      std::exit(0);
    }
    if (f == "--json") {
      a.json = true;
      continue;
    }
    if (f == "--host") {
      a.host_endpoint = proto::default_rt_endpoint();
      continue;
    }
    auto v = need(i, f);
    if (!v) return std::unexpected(v.error());
    if (f == "--robot") {
      a.robot = *v;
    } else if (f == "--config-path") {
      config::set_search_path_override(*v);
    } else if (f == "--hal") {
      if (!hal::has_arm_backend(*v)) {
        std::string known;
        for (const auto& n : hal::arm_backend_names()) known += (known.empty() ? "" : ", ") + n;
        return make_error(ErrorCode::kInvalidArgument,
                          "--hal: unknown backend '" + *v + "'; available: " + known);
      }
      a.hal = *v;
    } else if (f == "--inject") {
      auto spec = sim::parse_fault_spec(*v);
      if (!spec) return std::unexpected(spec.error());
      a.inject.push_back(*spec);
    } else if (f == "--hal-config") {
      a.hal_config = *v;
    } else if (f == "--liquid" || f == "--container" || f == "--fill-g") {
      a.sim_options[f.substr(2)] = *v;
    } else if (f == "--script") {
      a.script = *v;
    } else if (f == "--arm") {
      a.goal_arm = *v;
    } else if (f == "--planner") {
      if (*v != "rmrc" && *v != "nmpc") {
        return make_error(ErrorCode::kInvalidArgument,
                          "--planner: unknown planner '" + *v + "'; available: nmpc, rmrc");
      }
      a.planner = *v;
    } else if (f == "--scene") {
      a.scene = *v;
    } else if (f == "--goal") {
      std::vector<double> g;
      std::stringstream ss(*v);
      std::string cell;
      while (std::getline(ss, cell, ',')) {
        auto d = number(f, cell);
        if (!d) return std::unexpected(d.error());
        g.push_back(*d);
      }
      if (g.size() != 3 && g.size() != 7) {
        return make_error(ErrorCode::kInvalidArgument,
                          "--goal: expected X,Y,Z or X,Y,Z,QW,QX,QY,QZ, got " +
                              std::to_string(g.size()) + " numbers");
      }
      if (g.size() == 7) {
        const double n = std::sqrt(g[3] * g[3] + g[4] * g[4] + g[5] * g[5] + g[6] * g[6]);
        if (n < 1e-6) return make_error(ErrorCode::kInvalidArgument, "--goal: zero quaternion");
        for (int k = 3; k < 7; ++k) g[static_cast<std::size_t>(k)] /= n;
      }
      a.goal = g;
    } else if (f == "--rt") {
      a.rt_mode = *v;
    } else if (f == "--ft-calibration") {
      a.ft_calibration = *v;
    } else if (f == "--calibrate-ft") {
      a.calibrate_ft = *v;
    } else if (f == "--flight-dump") {
      a.flight_dump = *v;
    } else if (f == "--host-endpoint") {
      a.host_endpoint = *v;
    } else if (f == "--rt-keys") {
      a.rt_keys = *v;
    } else if (f == "--state-rate" || f == "--host-timeout") {
      auto d = number(f, *v);
      if (!d) return std::unexpected(d.error());
      if (f == "--state-rate") {
        if (*d < 1.0 || *d > 2000.0) {
          return make_error(ErrorCode::kInvalidArgument,
                            "--state-rate: " + *v + " Hz is outside 1..2000");
        }
        a.state_rate = *d;
      } else {
        if (*d <= 0.0 || *d > 60000.0) {
          return make_error(ErrorCode::kInvalidArgument,
                            "--host-timeout: " + *v + " ms is outside (0, 60000]");
        }
        a.host_timeout_ms = *d;
      }
    } else if (f == "--rate" || f == "--duration" || f == "--cpu" || f == "--priority" ||
               f == "--seed" || f == "--plan-rate") {
      auto d = number(f, *v);
      if (!d) return std::unexpected(d.error());
      if (f == "--rate") {
        if (*d < 1.0 || *d > 20000.0) {
          return make_error(ErrorCode::kInvalidArgument,
                            "--rate: " + *v + " Hz is outside 1..20000");
        }
        a.rate = *d;
      } else if (f == "--duration") {
        if (*d < 0.0) return make_error(ErrorCode::kInvalidArgument, "--duration must be >= 0");
        a.duration = *d;
      } else if (f == "--plan-rate") {
        if (*d < 1.0 || *d > 1000.0) {
          return make_error(ErrorCode::kInvalidArgument, "--plan-rate: " + *v + " Hz is outside 1..1000");
        }
        a.plan_rate = *d;
      } else if (f == "--cpu") {
        a.cpu = static_cast<int>(*d);
      } else if (f == "--priority") {
        if (*d < 0 || *d > 99) {
          return make_error(ErrorCode::kInvalidArgument, "--priority: " + *v + " is outside 0..99");
        }
        a.priority = static_cast<int>(*d);
      } else {
        a.seed = static_cast<std::uint64_t>(*d);
      }
    } else {
      return make_error(ErrorCode::kInvalidArgument, "unknown option '" + f + "' (see --help)");
    }
  }
  if (a.robot.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--robot NAME|FILE is required (see --help); configs are searched in:\n" +
                          config::describe_search_path());
  }
  auto robot_file = config::resolve_config("robots", a.robot);
  if (!robot_file) return std::unexpected(robot_file.error());
  a.robot = robot_file->string();
  if (a.scene) {
    auto scene_file = config::resolve_config("scenes", *a.scene);
    if (!scene_file) return std::unexpected(scene_file.error());
    a.scene = scene_file->string();
  }
  if (!a.inject.empty() && a.hal != "sim" && a.hal != "mock") {
    return make_error(ErrorCode::kInvalidArgument,
                      "--inject: fault injection is only for the sim and mock HALs, not '" + a.hal +
                          "' (never inject faults into a real arm)");
  }
  if (a.hal == "canopen" && a.hal_config.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--hal canopen needs --hal-config FILE (e.g. config/hal/jaco2-emulated.yaml)");
  }
  if (a.hal != "canopen" && !a.hal_config.empty()) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--hal-config is only read by --hal canopen (this run uses --hal " + a.hal + ")");
  }
  if (!a.sim_options.empty() && a.hal != "sim") {
    return make_error(ErrorCode::kInvalidArgument,
                      "--" + a.sim_options.begin()->first + " is only for --hal sim (the twin)");
  }
  if (a.rt_keys && !a.host_endpoint) {
    return make_error(ErrorCode::kInvalidArgument, "--rt-keys needs --host or --host-endpoint");
  }
  return a;
}

// One arm's hardware and servo loop.
struct ArmRig {
  std::unique_ptr<hal::Arm> arm;
  std::unique_ptr<hal::FtSensor> ft;
  std::unique_ptr<rt::ServoLoop> loop;
  std::unique_ptr<rt::CommandScript> script;
  std::unique_ptr<rt::Planner> planner;
  std::unique_ptr<rt::PlannerThread> planner_thread;
  std::optional<rt::GoalPose> goal;
  std::uint64_t dumped = 0;  // faults dumped so far
  std::unique_ptr<sim::FaultTrigger> fault_trigger;  // with --inject for this arm
  std::vector<sim::FaultSpec> faults;
  std::function<double()> liquid_realtime_factor;  // sim --liquid: the held liquid's
};

std::string fmt_summary(const realtime::LatencyHistogram::Summary& s) {
  char buf[200];
  std::snprintf(buf, sizeof(buf), "p50 %7.1f  p99 %7.1f  p99.9 %7.1f  max %8.1f  mean %7.1f us",
                s.p50_us, s.p99_us, s.p999_us, s.max_us, s.mean_us);
  return buf;
}

std::string json_summary(const realtime::LatencyHistogram::Summary& s) {
  char buf[240];
  std::snprintf(buf, sizeof(buf),
                "{\"count\": %llu, \"p50_us\": %.1f, \"p99_us\": %.1f, \"p999_us\": %.1f, "
                "\"max_us\": %.1f, \"mean_us\": %.2f, \"overflow\": %llu}",
                static_cast<unsigned long long>(s.count), s.p50_us, s.p99_us, s.p999_us, s.max_us,
                s.mean_us, static_cast<unsigned long long>(s.overflow));
  return buf;
}

double goal_error(const robot::ArmModel& arm, const rt::ServoSnapshot& s, const rt::GoalPose& g) {
  kinematics::ChainState fk;
  arm.chain.forward(std::span<const double>(s.position.data(), static_cast<std::size_t>(s.dof)), fk);
  return (fk.ee.translation() - Eigen::Vector3d(g.position[0], g.position[1], g.position[2])).norm();
}

int run(const Args& args) {
  auto mode = rt::parse_rt_mode(args.rt_mode);
  if (!mode) {
    std::cerr << "sai-rt: " << mode.error().message << "\n";
    return 2;
  }
  auto model = robot::load_robot(args.robot);
  if (!model) {
    std::cerr << "sai-rt: " << model.error().message << "\n";
    return 2;
  }
  const double rate = args.rate.value_or(model->servo.rate_hz);
  for (const auto& spec : args.inject) {
    if (!spec.arm.empty() && model->arm_index(spec.arm) < 0) {
      std::cerr << "sai-rt: --inject " << sim::to_string(spec.kind) << ": no arm named '"
                << spec.arm << "' in " << args.robot << "\n";
      return 2;
    }
  }
  if (args.host_endpoint && !args.calibrate_ft && !model->workspace) {
    std::cerr << "sai-rt: robot '" << model->name << "' (" << args.robot
              << ") has no workspace: box; sai-rt will not take commands from a host that it "
                 "cannot bound. Add `workspace: {min: [x, y, z], max: [x, y, z]}` (m, world "
                 "frame) to the robot YAML (docs/robots.md)\n";
    return 2;
  }

  // F/T calibration: explicit file, else the robot's, else none (compensation of bias only 0).
  std::optional<rt::FtCalibration> calibration;
  std::optional<std::filesystem::path> cal_file;
  if (args.ft_calibration) cal_file = *args.ft_calibration;
  else if (model->servo.ft_calibration && std::filesystem::exists(*model->servo.ft_calibration))
    cal_file = model->servo.ft_calibration;
  if (cal_file && !args.calibrate_ft) {
    auto cal = rt::load_ft_calibration(*cal_file);
    if (!cal) {
      std::cerr << "sai-rt: " << cal.error().message << "\n";
      return 2;
    }
    calibration = *cal;
  }

  // RT process set-up before any buffer of the loops is allocated.
  auto proc = rt::setup_process({*mode, 64u << 20});
  if (!proc) {
    std::cerr << "sai-rt: RT set-up failed: " << proc.error().message << "\n";
    return 3;
  }
  for (const auto& w : proc->warnings) std::cerr << "sai-rt: warning: " << w << "\n";

  std::vector<ArmRig> rigs(model->arms.size());
  std::vector<rt::ServoLoop*> loops;
  for (std::size_t i = 0; i < model->arms.size(); ++i) {
    const auto& arm = model->arms[i];
    auto& rig = rigs[i];
    hal::ArmBackendConfig bc;
    bc.robot = &*model;
    bc.arm_index = static_cast<int>(i);
    bc.hal_config = args.hal_config;
    bc.rate_hz = rate;
    bc.seed = args.seed;
    bc.options = args.sim_options;
    auto backend = hal::make_arm(args.hal, bc);
    if (!backend) {
      std::cerr << "sai-rt: --hal " << args.hal << ": " << backend.error().message << "\n";
      return 2;
    }
    for (const auto& n : backend->notes) std::cerr << "sai-rt: " << n << "\n";
    const double stale_window_ms = backend->stale_window_ms;
    rig.arm = std::move(backend->arm);
    rig.ft = std::move(backend->ft);
    rig.liquid_realtime_factor = std::move(backend->liquid_realtime_factor);
    const bool has_ft = rig.ft != nullptr && model->ft_sensor &&
                        model->ft_sensor->arm == static_cast<int>(i);
    for (const auto& spec : args.inject) {
      if (spec.arm.empty() || spec.arm == arm.name) rig.faults.push_back(spec);
    }
    if (!rig.faults.empty()) {
      rig.fault_trigger = std::make_unique<sim::FaultTrigger>();
      rig.arm = std::make_unique<sim::FaultInjectingArm>(std::move(rig.arm), rig.faults,
                                                         *rig.fault_trigger);
      for (const auto& spec : rig.faults) {
        std::cerr << "sai-rt: FAULT INJECTION on arm '" << arm.name << "': " << spec.describe()
                  << "\n";
      }
    }
    std::optional<rt::FtPipeline> pipeline;
    if (has_ft) {
      auto pl = rt::FtPipeline::create(*model->ft_sensor, calibration.value_or(rt::FtCalibration{}),
                                       model->servo.ft_filter_order, model->servo.ft_sample_hz,
                                       model->servo.ft_cutoff_hz);
      if (!pl) {
        std::cerr << "sai-rt: F/T filter: " << pl.error().message << "\n";
        return 2;
      }
      pipeline = std::move(*pl);
    }
    auto opts = rt::ServoOptions::from_config(model->servo);
    opts.rate_hz = rate;
    opts.hal_stale_ms = std::max(opts.hal_stale_ms, stale_window_ms);
    rig.loop = std::make_unique<rt::ServoLoop>(arm, opts, *rig.arm, rig.ft.get(), std::move(pipeline));
    const std::string script =
        args.script.value_or(args.goal || args.host_endpoint ? "none" : "demo");
    if (!args.calibrate_ft && script != "none") {
      if (script == "demo") {
        rig.script = std::make_unique<rt::CommandScript>(rt::CommandScript::demo(arm));
      } else {
        auto s = rt::CommandScript::from_csv(script, arm.chain.dof());
        if (!s) {
          std::cerr << "sai-rt: " << s.error().message << "\n";
          return 2;
        }
        rig.script = std::make_unique<rt::CommandScript>(std::move(*s));
      }
    }
    loops.push_back(rig.loop.get());
  }

  // Planners: NMPC-MP (parameters: Table 4.2 <- robot YAML nmpc: <- scene nmpc:) or RMRC.
  std::optional<rt::nmpc::Scene> scene;
  if (args.scene) {
    auto sc = rt::nmpc::load_scene(*args.scene, *model);
    if (!sc) {
      std::cerr << "sai-rt: " << sc.error().message << "\n";
      return 2;
    }
    scene = std::move(*sc);
  }
  std::vector<rt::nmpc::NmpcPlanner*> nmpc_planners;
  for (std::size_t i = 0; i < rigs.size(); ++i) {
    if (args.planner == "rmrc") {
      rigs[i].planner = std::make_unique<rt::RmrcPlanner>(model->arms[i]);
      continue;
    }
    std::filesystem::path scene_path;
    if (args.scene) scene_path = *args.scene;
    auto np = rt::nmpc::NmpcPlanner::create(*model, static_cast<int>(i),
                                            args.scene ? &scene_path : nullptr);
    if (!np) {
      std::cerr << "sai-rt: " << np.error().message << "\n";
      return 2;
    }
    if (scene) {
      for (const auto& g : scene->geometry) (*np)->add_static_geometry(g);
    }
    nmpc_planners.push_back(np->get());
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
      if (spec.kind != sim::FaultKind::kPlannerFail) continue;
      const auto w = sim::to_window(spec);
      windows.push_back({w.start_ns, w.end_ns});
    }
    if (windows.empty()) continue;
    const sim::FaultTrigger* trigger = rig.fault_trigger.get();
    rig.planner = std::make_unique<rt::FaultInjectingPlanner>(
        std::move(rig.planner), std::move(windows), [trigger] { return trigger->t0(); });
  }
  if (args.goal) {
    int idx = 0;
    if (!args.goal_arm.empty()) {
      idx = model->arm_index(args.goal_arm);
      if (idx < 0) {
        std::cerr << "sai-rt: --arm: no arm named '" << args.goal_arm << "' in " << args.robot << "\n";
        return 2;
      }
    }
    const auto& arm = model->arms[static_cast<std::size_t>(idx)];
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
  if (!calibration && model->ft_sensor && !args.calibrate_ft) {
    std::cerr << "sai-rt: note: no F/T calibration loaded; the wrench is reported uncompensated "
                 "(run sai-rt --calibrate-ft FILE)\n";
  }

  rt::ServoThreadOptions topts;
  topts.rate_hz = rate;
  topts.mode = *mode;
  topts.thread = {"sai-servo", args.priority, args.cpu};
  rt::ServoThread servo(loops, topts);
  auto thr = servo.start();
  if (!thr) {
    std::cerr << "sai-rt: servo thread set-up failed: " << thr.error().message << "\n";
    return 3;
  }
  for (const auto& w : thr->warnings) std::cerr << "sai-rt: warning: " << w << "\n";

  for (std::size_t i = 0; i < rigs.size(); ++i) {
    // Planner threads run for arms that have goals (and for every arm with a host link).
    if (!rigs[i].goal && !args.host_endpoint) continue;
    rt::PlannerThreadOptions po;
    po.rate_hz = args.plan_rate;
    po.mode = *mode;
    po.thread = {("sai-plan-" + model->arms[i].name).substr(0, 15), args.priority > 0 ? 80 : 0,
                 args.cpu};
    rigs[i].planner_thread =
        std::make_unique<rt::PlannerThread>(*rigs[i].loop, *rigs[i].planner, po);
    auto pr = rigs[i].planner_thread->start();
    if (!pr) {
      std::cerr << "sai-rt: planner thread set-up failed: " << pr.error().message << "\n";
      servo.request_stop();
      servo.join();
      return 3;
    }
    for (const auto& w : pr->warnings) std::cerr << "sai-rt: warning: " << w << "\n";
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  for (auto& rig : rigs) rig.loop->post_event(rt::EventType::kEnable, realtime::monotonic_ns());

  // Comms thread (normal priority): from here on it is the one writer of setpoints, goals,
  // obstacles and events, and the one reader of the comms snapshots.
  std::unique_ptr<rt::CommsThread> comms;
  if (args.host_endpoint && !args.calibrate_ft) {
    for (auto& rig : rigs) {
      if (rig.goal && rig.planner_thread) {
        rt::GoalPose g = *rig.goal;  // given after the enable: it has the authority to move
        g.stamp_ns = realtime::monotonic_ns();
        rig.planner_thread->submit_goal(g);
      }
    }
    std::vector<rt::CommsArm> carms;
    for (std::size_t i = 0; i < rigs.size(); ++i) {
      carms.push_back({&model->arms[i], rigs[i].loop.get(), rigs[i].planner_thread.get()});
    }
    rt::CommsOptions co;
    co.endpoint = *args.host_endpoint;
    if (args.rt_keys) co.keys_dir = *args.rt_keys;
    proto::Box3 box;
    for (int k = 0; k < 3; ++k) {
      box.min[static_cast<std::size_t>(k)] = model->workspace->min[k];
      box.max[static_cast<std::size_t>(k)] = model->workspace->max[k];
    }
    co.workspace = box;
    co.robot_name = model->name;
    for (auto& rig : rigs) co.liquid_realtime_factor.push_back(rig.liquid_realtime_factor);
    co.state_rate_hz = args.state_rate;
    co.host_timeout_ms = args.host_timeout_ms.value_or(2.5 * model->servo.staleness_ms);
    comms = std::make_unique<rt::CommsThread>(std::move(carms), &servo, co);
    auto cr = comms->start();
    if (!cr) {
      std::cerr << "sai-rt: " << cr.error().message << "\n";
      for (auto& rig : rigs) {
        if (rig.planner_thread) {
          rig.planner_thread->request_stop();
          rig.planner_thread->join();
        }
      }
      servo.request_stop();
      servo.join();
      return 2;
    }
    std::cerr << "sai-rt: serving the host on " << *args.host_endpoint
              << (args.rt_keys ? " (CURVE, admitting " + *args.rt_keys + "/host.pub only)"
                  : proto::is_loopback(*args.host_endpoint) && args.host_endpoint->rfind("tcp://", 0) == 0
                      ? " (loopback tcp without CURVE: any local process may connect; prefer "
                        "--host or --rt-keys)"
                      : "")
              << "\n";
  }

  int rc = 0;
  const std::int64_t t_start = realtime::monotonic_ns();
  auto dump_faults = [&] {
    for (std::size_t i = 0; i < rigs.size(); ++i) {
      auto& rec = rigs[i].loop->flight_recorder();
      // Every fault is dumped (a reset releases the recorder, the next fault freezes it again),
      // each to its own timestamped file.
      if (rec.frozen() && rigs[i].dumped != rec.freezes()) {
        rigs[i].dumped = rec.freezes();
        const std::string file =
            rt::flight_dump_path(args.flight_dump, model->arms[i].name, rigs[i].dumped).string();
        auto r = rec.dump_csv(file, model->arms[i].chain.dof());
        const auto code = rigs[i].loop->last_snapshot().hal_fault_code;
        std::cerr << "sai-rt: arm '" << model->arms[i].name << "' faulted"
                  << (code != 0 ? " (" + rigs[i].arm->describe_fault(code) + ")" : "")
                  << "; flight recorder " << (r ? "dumped to " + file : r.error().message) << "\n";
      }
    }
  };

  if (args.calibrate_ft) {
    int idx = model->ft_sensor ? model->ft_sensor->arm : 0;
    auto cal = rt::run_ft_calibration(*rigs[static_cast<std::size_t>(idx)].loop, {}, g_stop,
                                      [](const std::string& l) { std::cerr << "sai-rt: " << l << "\n"; });
    if (!cal) {
      std::cerr << "sai-rt: " << cal.error().message << "\n";
      rc = 4;
    } else {
      auto w = rt::save_ft_calibration(*cal, *args.calibrate_ft);
      if (!w) {
        std::cerr << "sai-rt: " << w.error().message << "\n";
        rc = 4;
      } else {
        std::printf("F/T calibration (%d poses): mass %.1f g, centre of mass (%.2f, %.2f, %.2f) mm, "
                    "force bias (%.3f, %.3f, %.3f) N, torque bias (%.4f, %.4f, %.4f) Nm, "
                    "fit rms %.3f N / %.4f Nm -> %s\n",
                    cal->poses, cal->mass_kg * 1e3, cal->com_m.x() * 1e3, cal->com_m.y() * 1e3,
                    cal->com_m.z() * 1e3, cal->force_bias.x(), cal->force_bias.y(),
                    cal->force_bias.z(), cal->torque_bias.x(), cal->torque_bias.y(),
                    cal->torque_bias.z(), cal->force_rms, cal->torque_rms,
                    args.calibrate_ft->c_str());
      }
    }
  } else if (comms) {
    // The comms thread drives the arms; this thread only watches the clock and the faults.
    while (!g_stop.load()) {
      if (comms->failed()) {  // it has held the arms; stop under control
        std::cerr << "sai-rt: stopping: the comms thread failed\n";
        rc = 6;
        break;
      }
      const double t = static_cast<double>(realtime::monotonic_ns() - t_start) * 1e-9;
      if (args.duration > 0.0 && t >= args.duration) break;
      dump_faults();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  } else {
    // Command source (stands in for the host's comms thread): 100 Hz setpoints.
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
          if (scene && seq == 1) {  // the scene's obstacles, as seen at the start
            rt::ObstacleSet obs = scene->obstacles;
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
      dump_faults();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  for (auto& rig : rigs) {
    if (rig.planner_thread) {
      rig.planner_thread->request_stop();
      rig.planner_thread->join();
    }
  }
  servo.request_stop();
  servo.join();
  if (comms) {
    comms->request_stop();
    comms->join();
  }
  dump_faults();

  // Report.
  const auto timing = servo.timing();
  const double elapsed = static_cast<double>(realtime::monotonic_ns() - t_start) * 1e-9;
  if (args.json) {
    std::ostringstream os;
    os.precision(9);
    os << "{\"robot\": \"" << model->name << "\", \"hal\": \"" << args.hal << "\", \"rate_hz\": "
       << rate << ", \"elapsed_s\": " << elapsed << ", \"cycles\": " << timing.cycles
       << ", \"overruns\": " << timing.overruns << ", \"preempt_rt\": "
       << (proc->preempt_rt ? "true" : "false") << ", \"memory_locked\": "
       << (proc->memory_locked ? "true" : "false") << ", \"fifo\": " << (thr->fifo ? "true" : "false")
       << ", \"wakeup_latency\": " << json_summary(timing.wakeup)
       << ", \"exec_time\": " << json_summary(timing.exec);
    if (comms) {
      const auto cs = comms->stats();
      os << ", \"comms\": {\"frames\": " << cs.frames << ", \"rejected\": " << cs.rejected
         << ", \"seq_gaps\": " << cs.seq_gaps << ", \"goals\": " << cs.goals << ", \"jogs\": "
         << cs.jogs << ", \"states\": " << cs.states << ", \"link_losses\": " << cs.link_losses
         << "}";
    }
    os << ", \"arms\": [";
    for (std::size_t i = 0; i < rigs.size(); ++i) {
      const auto& s = rigs[i].loop->last_snapshot();
      os << (i ? ", " : "") << "{\"name\": \"" << model->arms[i].name << "\", \"state\": \""
         << rt::to_string(s.state) << "\", \"reason\": \"" << rt::to_string(s.reason)
         << "\", \"position\": [";
      for (int j = 0; j < s.dof; ++j) os << (j ? ", " : "") << s.position[static_cast<std::size_t>(j)];
      os << "], \"command\": [";
      for (int j = 0; j < s.dof; ++j) os << (j ? ", " : "") << s.command[static_cast<std::size_t>(j)];
      os << "], \"wrench\": [";
      for (int j = 0; j < 6; ++j) os << (j ? ", " : "") << s.wrench[static_cast<std::size_t>(j)];
      os << "]";
      if (rigs[i].goal) {
        os << ", \"goal_error_m\": " << goal_error(model->arms[i], s, *rigs[i].goal);
        const auto ps = rigs[i].planner_thread->stats();
        os << ", \"planner\": {\"name\": \"" << rigs[i].planner->name() << "\", \"plans\": " << ps.plans
           << ", \"failures\": " << ps.failures << ", \"missed_deadlines\": " << ps.missed_deadlines
           << ", \"plan_time\": " << json_summary(rigs[i].planner_thread->plan_time().summary()) << "}";
      }
      if (s.hal_fault_code != 0) {
        std::string text = rigs[i].arm->describe_fault(s.hal_fault_code);
        for (auto& ch : text) {
          if (ch == '"' || ch == '\\') ch = '\'';
        }
        os << ", \"hal_fault_code\": " << s.hal_fault_code << ", \"hal_fault\": \"" << text << "\"";
      }
      os << ", \"hal_read_errors\": " << s.counters.hal_read_errors
         << ", \"non_finite_inputs\": " << s.counters.non_finite_inputs << "}";
    }
    os << "]}";
    std::cout << os.str() << std::endl;
  } else {
    std::printf("sai-rt: %s on %s HAL, %.0f Hz, %.2f s, %llu cycles\n", model->name.c_str(),
                args.hal.c_str(), rate, elapsed, static_cast<unsigned long long>(timing.cycles));
    std::printf("  kernel PREEMPT_RT: %s   mlockall: %s   SCHED_FIFO: %s\n",
                proc->preempt_rt ? "yes" : "no", proc->memory_locked ? "yes" : "no",
                thr->fifo ? "yes" : "no");
    std::printf("  wake-up latency  %s\n", fmt_summary(timing.wakeup).c_str());
    std::printf("  execution time   %s\n", fmt_summary(timing.exec).c_str());
    std::printf("  overruns (periods skipped): %llu\n",
                static_cast<unsigned long long>(timing.overruns));
    if (comms) {
      const auto cs = comms->stats();
      std::printf("  host link: %llu frames (%llu rejected, %llu lost by seq), %llu goals, %llu jog "
                  "samples, %llu states published, %llu link losses\n",
                  static_cast<unsigned long long>(cs.frames),
                  static_cast<unsigned long long>(cs.rejected),
                  static_cast<unsigned long long>(cs.seq_gaps),
                  static_cast<unsigned long long>(cs.goals), static_cast<unsigned long long>(cs.jogs),
                  static_cast<unsigned long long>(cs.states),
                  static_cast<unsigned long long>(cs.link_losses));
    }
    for (std::size_t i = 0; i < rigs.size(); ++i) {
      const auto& s = rigs[i].loop->last_snapshot();
      std::printf("  arm %-6s state %-8s reason %-14s q [", model->arms[i].name.c_str(),
                  rt::to_string(s.state), rt::to_string(s.reason));
      for (int j = 0; j < s.dof; ++j) std::printf("%s%.4f", j ? ", " : "", s.position[static_cast<std::size_t>(j)]);
      std::printf("] rad\n");
      if (s.hal_fault_code != 0) {
        std::printf("           HAL fault: %s\n", rigs[i].arm->describe_fault(s.hal_fault_code).c_str());
      }
      std::printf("           final command [");
      for (int j = 0; j < s.dof; ++j) std::printf("%s%.1e", j ? ", " : "", s.command[static_cast<std::size_t>(j)]);
      std::printf("] rad/s\n");
      if (rigs[i].goal) {
        const auto ps = rigs[i].planner_thread->stats();
        std::printf("           goal error %.2f mm; planner %s: %llu plans, %llu failures, %llu missed "
                    "deadlines, plan time %s\n",
                    1e3 * goal_error(model->arms[i], s, *rigs[i].goal), rigs[i].planner->name(),
                    static_cast<unsigned long long>(ps.plans),
                    static_cast<unsigned long long>(ps.failures),
                    static_cast<unsigned long long>(ps.missed_deadlines),
                    fmt_summary(rigs[i].planner_thread->plan_time().summary()).c_str());
      }
      if (rigs[i].ft) {
        std::printf("           F/T external wrench (filtered) F [%.2f %.2f %.2f] N  M [%.3f %.3f %.3f] Nm\n",
                    s.wrench[0], s.wrench[1], s.wrench[2], s.wrench[3], s.wrench[4], s.wrench[5]);
      }
    }
  }
  for (const auto& rig : rigs) {
    if (rig.loop->last_snapshot().state == rt::SafetyState::kFault && rc == 0) rc = 5;
  }
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  auto args = parse_args(argc, argv);
  if (!args) {
    std::cerr << "sai-rt: " << args.error().message << "\n";
    return 2;
  }
  return run(*args);
}
