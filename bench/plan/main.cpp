// sai-bench: scenario benchmarks.
//   sai-bench plan --robot NAME|FILE --scene NAME|FILE [--json] [--baseline rrtconnect|rmrc]
//                  [--compare rrtconnect] [--threads N] [--repeats N] [--iterations N]
// Runs the closed loop (planner + ServoLoop + SimArm) in-process on a virtual clock and prints
// the Tables 4.3-4.5 metrics, the paper's figures beside ours (from the scene's `paper:`), and
// with --compare rrtconnect the ratios ours / RRT-Connect. Exit code 0 on a completed run (the
// figures say how well it went), 2 on usage or configuration errors.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench/plan/rrt_baseline.hpp"
#include "tests/support/closed_loop.hpp"
#include "rt/nmpc/nmpc_planner.hpp"
#include "rt/nmpc/scene.hpp"
#include "shared/config/search_path.hpp"
#include "rt/plan/rmrc_planner.hpp"
#include "sim/arm/sim_arm.hpp"

namespace {

using namespace sai;

struct Summary {
  std::string method;
  double success_rate = 0;
  double min_clearance = 0;
  double plan_mean = 0, plan_p50 = 0, plan_p99 = 0, plan_max = 0;
  double cpu_mean = 0, cpu_p50 = 0, cpu_p99 = 0, cpu_max = 0;
  double path = 0;
  double pos_sq = 0, quat_sq = 0;
  double joint_vel = 0;
  double iterations = 0;
  int plan_steps = 0;
  int failures = 0;
  int missed = 0;  // planning steps longer than the planning period (wall clock)
  bool limit_violation = false;
  bool faulted = false;
  std::string final_state;
};

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::clamp(p * static_cast<double>(v.size() - 1), 0.0,
                                                     static_cast<double>(v.size() - 1)));
  return v[i];
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

void fill_times(Summary& s, const std::vector<double>& ms) {
  s.plan_mean = mean(ms);
  s.plan_p50 = pct(ms, 0.5);
  s.plan_p99 = pct(ms, 0.99);
  s.plan_max = ms.empty() ? 0.0 : *std::max_element(ms.begin(), ms.end());
}

Result<Summary> run_loop(const robot::RobotModel& robot, const rt::nmpc::Scene& scene,
                         const std::string& method, int threads, int iterations) {
  std::int64_t now = 1'000'000'000;
  const int na = static_cast<int>(robot.arms.size());
  std::vector<std::unique_ptr<sim::SimArm>> sims;
  std::vector<std::unique_ptr<rt::Planner>> planners;
  std::vector<rt::nmpc::NmpcPlanner*> nmpc;
  auto params = rt::nmpc::NmpcPlanner::params_for(robot, &scene.source);
  if (!params) return std::unexpected(params.error());
  if (threads > 0) params->threads = threads;
  if (iterations > 0) params->max_iterations = iterations;
  for (int a = 0; a < na; ++a) {
    const auto& arm = robot.arms[static_cast<std::size_t>(a)];
    sim::SimArmParams sp;
    sp.seed = static_cast<std::uint64_t>(a + 1);
    sims.push_back(std::make_unique<sim::SimArm>(arm, sp, [&now] { return now; }));
    sims.back()->set_position(scene.start[static_cast<std::size_t>(a)]);
    if (method == "rmrc") {
      planners.push_back(std::make_unique<rt::RmrcPlanner>(arm));
    } else {
      auto p = std::make_unique<rt::nmpc::NmpcPlanner>(robot, a, *params);
      for (const auto& g : scene.geometry) p->add_static_geometry(g);
      nmpc.push_back(p.get());
      planners.push_back(std::move(p));
    }
  }
  if (nmpc.size() == 2) {
    nmpc[0]->connect_peer(*nmpc[1]);
    nmpc[1]->connect_peer(*nmpc[0]);
  }
  std::vector<rt::nmpc::ClosedLoopArm> arms;
  for (int a = 0; a < na; ++a) {
    arms.push_back({sims[static_cast<std::size_t>(a)].get(), planners[static_cast<std::size_t>(a)].get()});
  }
  rt::nmpc::ClearanceMonitor monitor(robot);
  for (const auto& g : scene.geometry) monitor.add_geometry(g);
  rt::nmpc::ClosedLoopOptions opt;
  opt.th = params->th;
  if (std::getenv("SAI_BENCH_TRACE") != nullptr) opt.trace = stderr;
  if (std::getenv("SAI_BENCH_TRACE") != nullptr) {
    opt.iterations = [](int, rt::Planner& p) {
      auto* n = dynamic_cast<rt::nmpc::NmpcPlanner*>(&p);
      if (n == nullptr) return 0;
      const auto& st = n->last_stats();
      std::fprintf(stderr, "  plan: evals %d cons %d coll %d minsd %.4f fail %s guessfeas %d restored %d\n",
                   st.evaluations, st.constraints, st.collision_constraints, st.min_sd,
                   rt::nmpc::to_string(st.failure), st.guess_feasible ? 1 : 0, st.restored ? 1 : 0);
      return st.evaluations;
    };
  } else

  opt.iterations = [](int, rt::Planner& p) {
    auto* n = dynamic_cast<rt::nmpc::NmpcPlanner*>(&p);
    return n != nullptr ? n->last_stats().evaluations : 0;
  };
  const auto res = rt::nmpc::run_closed_loop(robot, scene, arms, now, monitor, opt);
  if (std::getenv("SAI_BENCH_VERBOSE") != nullptr) {
    for (int a = 0; a < na; ++a) {
      kinematics::ChainState fk;
      robot.arms[static_cast<std::size_t>(a)].chain.forward(scene.start[static_cast<std::size_t>(a)], fk);
      const Eigen::Vector3d e = fk.ee.translation();
      std::fprintf(stderr, "arm %d start ee %.3f %.3f %.3f\n", a, e.x(), e.y(), e.z());
    }
    for (const auto& g : res.goals) {
      std::fprintf(stderr, "goal arm %d: success %d straight %.3f length %.3f pos_sq %.3g quat_sq %.3g\n",
                   g.arm, g.success ? 1 : 0, g.straight_m, g.length_m, g.pos_sq_err, g.quat_sq_err);
    }
  }
  Summary s;
  s.method = method;
  s.success_rate = res.success_rate();
  for (const auto& g : res.goals) {
    s.pos_sq += g.pos_sq_err / static_cast<double>(res.goals.size());
    s.quat_sq += g.quat_sq_err / static_cast<double>(res.goals.size());
  }
  s.min_clearance = res.min_clearance_m;
  fill_times(s, res.plan_ms);
  {
    Summary c;
    fill_times(c, res.plan_cpu_ms);
    s.cpu_mean = c.plan_mean;
    s.cpu_p50 = c.plan_p50;
    s.cpu_p99 = c.plan_p99;
    s.cpu_max = c.plan_max;
  }
  s.path = res.mean_path_normalized();
  s.joint_vel = res.mean_joint_velocity;
  double it = 0;
  for (int v : res.iterations) it += v;
  s.iterations = res.iterations.empty() ? 0.0 : it / static_cast<double>(res.iterations.size());
  s.plan_steps = res.plan_steps;
  s.failures = res.plan_failures;
  for (double ms : res.plan_ms) s.missed += ms > 1e3 / scene.planner_rate_hz ? 1 : 0;
  s.limit_violation = res.limit_violation;
  s.faulted = res.faulted;
  for (std::size_t a = 0; a < res.final_state.size(); ++a) {
    if (a) s.final_state += ",";
    s.final_state += std::string(rt::to_string(res.final_state[a])) + "/" +
                     rt::to_string(res.final_reason[a]);
  }
  return s;
}

Summary run_rrt(const robot::RobotModel& robot, const rt::nmpc::Scene& scene, int repeats,
                double th) {
  bench::RrtOptions o;
  o.repeats = repeats;
  o.th = th;
  const auto r = bench::run_rrtconnect(robot, scene, o);
  Summary s;
  s.method = "rrtconnect";
  std::vector<double> ms;
  int ok = 0;
  double minc = 1e9;
  std::vector<double> path;
  for (const auto& g : r) {
    ms.push_back(g.plan_ms);
    if (!g.success) continue;
    ++ok;
    path.push_back(g.path_normalized);
    s.pos_sq += g.pos_sq_err;
    s.quat_sq += g.quat_sq_err;
    minc = std::min(minc, g.min_clearance_m);
  }
  s.success_rate = r.empty() ? 0.0 : static_cast<double>(ok) / static_cast<double>(r.size());
  if (ok > 0) {
    s.pos_sq /= ok;
    s.quat_sq /= ok;
  }
  s.path = mean(path);
  s.min_clearance = minc;
  fill_times(s, ms);
  s.plan_steps = static_cast<int>(r.size());
  s.failures = static_cast<int>(r.size()) - ok;
  s.final_state = "offline";
  return s;
}

void print_json(const rt::nmpc::Scene& scene, const Summary& s, const Summary* rrt) {
  auto obj = [](const Summary& x) {
    char buf[2048];
    std::snprintf(buf, sizeof buf,
                  "{\"method\": \"%s\", \"success_rate\": %.6g, \"min_clearance_m\": %.6g, "
                  "\"plan_ms\": {\"mean\": %.6g, \"p50\": %.6g, \"p99\": %.6g, \"max\": %.6g}, "
                  "\"plan_cpu_ms\": {\"mean\": %.6g, \"p50\": %.6g, \"p99\": %.6g, \"max\": %.6g}, "
                  "\"path_length_normalized\": %.6g, \"pos_sq_err\": %.6g, \"quat_sq_err\": %.6g, "
                  "\"mean_joint_velocity\": %.6g, \"iterations\": {\"mean\": %.6g}, "
                  "\"plan_steps\": %d, \"plan_failures\": %d, \"missed_deadlines\": %d, "
                  "\"limit_violation\": %s, "
                  "\"faulted\": %s, \"final_state\": \"%s\"}",
                  x.method.c_str(), x.success_rate, x.min_clearance, x.plan_mean, x.plan_p50,
                  x.plan_p99, x.plan_max, x.cpu_mean, x.cpu_p50, x.cpu_p99, x.cpu_max, x.path, x.pos_sq, x.quat_sq, x.joint_vel, x.iterations,
                  x.plan_steps, x.failures, x.missed, x.limit_violation ? "true" : "false",
                  x.faulted ? "true" : "false", x.final_state.c_str());
    return std::string(buf);
  };
  std::string j = obj(s);
  j.pop_back();
  j += ", \"scene\": \"" + scene.name + "\", \"paper\": {";
  bool first = true;
  for (const auto& [k, v] : scene.paper) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s\"%s\": %.6g", first ? "" : ", ", k.c_str(), v);
    j += buf;
    first = false;
  }
  j += "}";
  if (rrt != nullptr) {
    j += ", \"rrtconnect\": " + obj(*rrt);
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  ", \"ratio_vs_rrtconnect\": {\"plan_ms_mean\": %.6g, \"path_length_normalized\": "
                  "%.6g, \"success_rate\": %.6g}",
                  rrt->plan_mean > 0 ? s.plan_mean / rrt->plan_mean : 0.0,
                  rrt->path > 0 ? s.path / rrt->path : 0.0,
                  rrt->success_rate > 0 ? s.success_rate / rrt->success_rate : 0.0);
    j += buf;
  }
  j += "}";
  std::printf("%s\n", j.c_str());
}

void print_table(const rt::nmpc::Scene& scene, const Summary& s, const Summary* rrt) {
  auto paper = [&](const char* k) -> std::string {
    auto it = scene.paper.find(k);
    if (it == scene.paper.end()) return "-";
    char b[32];
    std::snprintf(b, sizeof b, "%.4g", it->second);
    return b;
  };
  std::printf("scene %s (task %s), method %s\n", scene.name.c_str(), scene.task.c_str(),
              s.method.c_str());
  std::printf("%-28s %14s %14s%s\n", "metric", "ours", "paper", rrt ? "     rrtconnect  ours/rrt" : "");
  auto row = [&](const char* name, double v, const char* pk, double rv) {
    std::printf("%-28s %14.5g %14s", name, v, paper(pk).c_str());
    if (rrt) std::printf(" %14.5g %9.3g", rv, rv != 0 ? v / rv : 0.0);
    std::printf("\n");
  };
  row("normalized path length", s.path, "path_length_normalized", rrt ? rrt->path : 0);
  row("plan time mean (ms)", s.plan_mean, "plan_ms_mean", rrt ? rrt->plan_mean : 0);
  row("plan time p50 (ms)", s.plan_p50, "-", rrt ? rrt->plan_p50 : 0);
  row("plan time p99 (ms)", s.plan_p99, "-", rrt ? rrt->plan_p99 : 0);
  row("plan time max (ms)", s.plan_max, "-", rrt ? rrt->plan_max : 0);
  row("plan CPU time p50 (ms)", s.cpu_p50, "-", 0);
  row("plan CPU time p99 (ms)", s.cpu_p99, "-", 0);
  row("mean joint velocity (rad/s)", s.joint_vel, "mean_joint_velocity", rrt ? rrt->joint_vel : 0);
  row("final pos sq err (m^2)", s.pos_sq, "pos_sq_err", rrt ? rrt->pos_sq : 0);
  row("final quat sq err", s.quat_sq, "quat_sq_err", rrt ? rrt->quat_sq : 0);
  row("success rate", s.success_rate, "success_rate", rrt ? rrt->success_rate : 0);
  row("min clearance (sd - TH, m)", s.min_clearance, "-", rrt ? rrt->min_clearance : 0);
  row("SQP evaluations / step", s.iterations, "-", 0);
  std::printf("plan steps %d, failures %d, missed deadlines %d, limit violation %s, fault %s, final %s\n",
              s.plan_steps, s.failures, s.missed, s.limit_violation ? "yes" : "no", s.faulted ? "yes" : "no",
              s.final_state.c_str());
}

int usage() {
  std::fprintf(stderr,
               "usage: sai-bench plan --robot FILE --scene FILE [--json] "
               "[--baseline rrtconnect|rmrc] [--compare rrtconnect] [--threads N] "
               "[--iterations N] [--repeats N]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::strcmp(argv[1], "plan") != 0) return usage();
  std::string robot_file, scene_file, baseline, compare;
  bool json = false;
  int threads = 0, repeats = 5, iterations = 0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    const char* v = nullptr;
    if (a == "--json") {
      json = true;
    } else if ((a == "--robot" || a == "--scene" || a == "--baseline" || a == "--compare" ||
                a == "--threads" || a == "--repeats" || a == "--iterations") &&
               (v = next()) != nullptr) {
      if (a == "--robot") robot_file = v;
      if (a == "--scene") scene_file = v;
      if (a == "--baseline") baseline = v;
      if (a == "--compare") compare = v;
      if (a == "--threads") threads = std::atoi(v);
      if (a == "--repeats") repeats = std::max(1, std::atoi(v));
      if (a == "--iterations") iterations = std::atoi(v);
    } else {
      std::fprintf(stderr, "sai-bench: unknown or incomplete argument '%s'\n", a.c_str());
      return usage();
    }
  }
  if (scene_file.empty()) return usage();
  // Names as well as files: scenes/NAME.yaml, robots/NAME.yaml in the config search path.
  {
    auto sf = config::resolve_config("scenes", scene_file);
    if (!sf) {
      std::fprintf(stderr, "sai-bench: --scene: %s\n", sf.error().message.c_str());
      return 2;
    }
    scene_file = sf->string();
    if (!robot_file.empty()) {
      auto rf = config::resolve_config("robots", robot_file);
      if (!rf) {
        std::fprintf(stderr, "sai-bench: --robot: %s\n", rf.error().message.c_str());
        return 2;
      }
      robot_file = rf->string();
    }
  }
  if (!baseline.empty() && baseline != "rrtconnect" && baseline != "rmrc") {
    std::fprintf(stderr, "sai-bench: --baseline: unknown '%s' (use rrtconnect or rmrc)\n",
                 baseline.c_str());
    return 2;
  }
  if (!compare.empty() && compare != "rrtconnect") {
    std::fprintf(stderr, "sai-bench: --compare: unknown '%s' (use rrtconnect)\n", compare.c_str());
    return 2;
  }
  if (robot_file.empty()) {
    auto r = rt::nmpc::peek_scene_robot(scene_file);
    if (!r) {
      std::fprintf(stderr, "sai-bench: %s\n", r.error().message.c_str());
      return 2;
    }
    if (!r->has_value()) {
      std::fprintf(stderr, "sai-bench: %s: no robot: field; pass --robot FILE\n", scene_file.c_str());
      return 2;
    }
    robot_file = r->value().string();
  }
  auto robot = robot::load_robot(robot_file);
  if (!robot) {
    std::fprintf(stderr, "sai-bench: %s\n", robot.error().message.c_str());
    return 2;
  }
  auto scene = rt::nmpc::load_scene(scene_file, *robot);
  if (!scene) {
    std::fprintf(stderr, "sai-bench: %s\n", scene.error().message.c_str());
    return 2;
  }
  auto params = rt::nmpc::NmpcPlanner::params_for(*robot, &scene->source);
  if (!params) {
    std::fprintf(stderr, "sai-bench: %s\n", params.error().message.c_str());
    return 2;
  }
  Summary s;
  if (baseline == "rrtconnect") {
    s = run_rrt(*robot, *scene, repeats, params->th);
  } else {
    auto r = run_loop(*robot, *scene, baseline.empty() ? "nmpc" : baseline, threads, iterations);
    if (!r) {
      std::fprintf(stderr, "sai-bench: %s\n", r.error().message.c_str());
      return 2;
    }
    s = *r;
  }
  std::optional<Summary> rrt;
  if (compare == "rrtconnect") rrt = run_rrt(*robot, *scene, repeats, params->th);
  if (json) {
    print_json(*scene, s, rrt ? &*rrt : nullptr);
  } else {
    print_table(*scene, s, rrt ? &*rrt : nullptr);
  }
  return 0;
}
