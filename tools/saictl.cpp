// saictl: the command-line operator client (issue 4 §4) and the reference for GUI writers.
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "proto/curve_keys.hpp"
#include "shared/io/atomic_file.hpp"
#include "shared/realtime/clock.hpp"
#include "tools/client/sai_client.hpp"
#include "tools/client/trajectory.hpp"

namespace {

using namespace sai;
using client::Client;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

constexpr const char* kUsage = R"(usage: saictl [--insecure] [--server-key F --key F] [--connect ADDR] [--name N] COMMAND ...

  status [--json]              robot, lease and session state
  lease [--hold S]             take the control lease (keep it S s, default 0), then release
  goal X,Y,Z[,QW,QX,QY,QZ] [--arm A] [--wait S]
                               send an end-effector goal and keep the lease until reached
  jog V1,...,Vn [--arm A] [--duration S] [--rate HZ]
                               joint-velocity jog (rad/s) for S seconds (default 1)
  estop [--timeout-ms MS]      latch the e-stop and wait until sai-rt's state shows the latch on
                               every arm; exits 1 if that is not confirmed within MS (default 250)
  reset                        clear the e-stop (takes the lease); never re-drives an old goal
  cancel [--arm A]             cancel the goal of arm A (default: every arm); the arm holds
  tare [--arm A]               zero the held mass at the wrist (ArmState.held_mass_g) of arm A
                               (default: every arm with an F/T sensor); takes the lease
  stream FILE.csv|LETTER [--arm A] [--plane yz] [--scale M] [--center X,Y,Z] [--demo N]
                         [--rate HZ] [--settle S] [--shared] [--drop-at F --drop-for S] [--json]
                               play a teleop trajectory at its recorded timing: a letters2d
                               letter (A..Z or its CSV) mapped onto a workspace plane (default
                               centred on the current end effector, 1 unit = 1 cm x --scale/0.01),
                               or CSV t,x,y,z; prints tracking error and latency.
                               --shared: MODE_SHARED (sai-host --skills) while the trajectory
                               plays, in the letter's frame (CSV t,x,y,z: world frame in cm);
                               --drop-at F --drop-for S: send nothing for S seconds from
                               fraction F of the trajectory (a simulated network dropout)
  watch [--duration S]         print telemetry (10 Hz)
  record FILE [--duration S]   write telemetry to FILE (JSON lines, on this machine)
  record start FILE.mcap | stop | status
                               sai-host records every stream it relays and every request into
                               FILE.mcap on ITS machine (docs/recording.md; `sai-record info`)
  replay FILE.mcap [--speed X] | replay --stop
                               sai-host re-publishes a recording on its machine as telemetry
                               (observers see it as live; needs the lease)
  bench [--arm A] [--rate HZ] [--duration S] [--json]
                               stream jog samples at HZ: end-to-end latency (sample sent ->
                               servo command applied, by sequence number) and loss
  keygen PREFIX [--force]      write a CURVE key pair PREFIX.key (mode 0600) / PREFIX.pub;
                               an existing pair is kept unless --force. Clients that may
                               operate: KEYS/clients/operators/NAME; watch-only clients:
                               KEYS/clients/observers/NAME

  --connect ADDR   sai-host (default tcp://127.0.0.1:7500; telemetry on port + 1)
  --insecure       no authentication (against sai-host --insecure)
  --server-key F   the server's public key file; --key F: your secret key file
                   (defaults: $SAI_KEYS_DIR/server.pub and $SAI_KEYS_DIR/client.key)
)";

struct Opts {
  client::ClientOptions c;
  std::string command;
  std::vector<std::string> pos;
  std::map<std::string, std::string> kv;
  bool json = false;
};

double num(const Opts& o, const std::string& k, double def) {
  auto it = o.kv.find(k);
  if (it == o.kv.end()) return def;
  char* end = nullptr;
  const double d = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || *end != '\0' || !std::isfinite(d)) {
    std::cerr << "saictl: --" << k << ": '" << it->second << "' is not a number\n";
    std::exit(2);
  }
  return d;
}
std::string str(const Opts& o, const std::string& k, const std::string& def) {
  auto it = o.kv.find(k);
  return it == o.kv.end() ? def : it->second;
}
std::vector<double> numbers(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    char* end = nullptr;
    const double d = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0') {
      std::cerr << "saictl: '" << cell << "' is not a number\n";
      std::exit(2);
    }
    v.push_back(d);
  }
  return v;
}

int fail(const Error& e) {
  std::cerr << "saictl: " << e.message << "\n";
  return 1;
}

const char* state_name(v1::SafetyState s) {
  switch (s) {
    case v1::SAFETY_DISABLED: return "disabled";
    case v1::SAFETY_READY: return "ready";
    case v1::SAFETY_ENABLED: return "enabled";
    case v1::SAFETY_HOLD: return "hold";
    case v1::SAFETY_FAULT: return "fault";
    default: return "?";
  }
}

const v1::ArmState* find_arm(const v1::RobotState& rs, const std::string& arm) {
  for (const auto& a : rs.arms()) {
    if (a.arm() == arm) return &a;
  }
  return nullptr;
}

// Clears a Hold left by a lease expiry or link loss (never an e-stop or a fault).
void reset_if_held(Client& c, const std::string& arm) {
  auto rs = c.latest_state(300);
  if (!rs) return;
  const auto* a = find_arm(*rs, arm);
  if (a != nullptr && a->state() == v1::SAFETY_HOLD && !a->estop_latched() &&
      (a->reason() == "user-hold" || a->reason() == "stale-command")) {
    v1::Frame f;
    f.mutable_reset();
    (void)c.simple(f);
  }
}

struct Percentiles {
  double p50 = 0, p99 = 0, max = 0;
  std::size_t n = 0;
};
Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.n = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  p.p50 = v[v.size() / 2];
  p.p99 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(v.size())))];
  p.max = v.back();
  return p;
}

int cmd_status(Client& c, const Opts& o) {
  (void)c.latest_state(300);  // let telemetry arrive so the host has state
  auto s = c.status();
  if (!s) return fail(s.error());
  if (o.json) {
    std::string out;
    google::protobuf::util::JsonPrintOptions jo;
    jo.always_print_primitive_fields = true;
    (void)google::protobuf::util::MessageToJsonString(*s, &out, jo);
    std::cout << out << std::endl;
    return 0;
  }
  std::printf("robot %s, arms:", s->robot().c_str());
  for (const auto& a : s->arms()) std::printf(" %s", a.c_str());
  std::printf("\nlease: %s%s\nrt link: %s, mode %s\n",
              s->lease_holder().empty() ? "free" : s->lease_holder().c_str(),
              s->lease_holder().empty() ? "" : (" (" + std::to_string(s->lease_expires_in_s()) + " s left)").c_str(),
              s->rt_link_ok() ? "ok" : "DOWN", v1::Mode_Name(s->mode()).c_str());
  for (const auto& a : s->state().arms()) {
    std::printf("  arm %-6s %-8s reason %-16s ee (%.4f, %.4f, %.4f) m%s%s%s\n", a.arm().c_str(),
                state_name(a.state()), a.reason().c_str(), a.ee_pose().position().x(),
                a.ee_pose().position().y(), a.ee_pose().position().z(),
                a.estop_latched() ? "  E-STOP LATCHED" : "",
                a.plan_failure().empty() ? "" : "  last plan failure: ", a.plan_failure().c_str());
  }
  for (const auto& cl : s->clients()) {
    std::printf("  client %-16s %-14s requests %llu errors %llu rate-limited %llu%s\n", cl.name().c_str(),
                v1::Role_Name(cl.role()).c_str(), static_cast<unsigned long long>(cl.requests()),
                static_cast<unsigned long long>(cl.errors()),
                static_cast<unsigned long long>(cl.rate_limited()), cl.lease_holder() ? " (lease)" : "");
  }
  return 0;
}

int cmd_lease(Client& c, const Opts& o) {
  auto r = c.acquire_lease();
  if (!r) return fail(r.error());
  std::printf("lease acquired by %s\n", c.name().c_str());
  const double hold = num(o, "hold", 0.0);
  const auto end = realtime::monotonic_ns() + static_cast<std::int64_t>(hold * 1e9);
  while (!g_stop.load() && realtime::monotonic_ns() < end) {
    v1::Frame f;
    f.mutable_lease()->set_action(v1::LeaseRequest::RENEW);
    auto rr = c.request(f);
    if (!rr || rr->has_error()) return fail(rr ? Error{ErrorCode::kPermission, client::describe(rr->error())} : rr.error());
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  auto rel = c.release_lease();
  if (!rel) return fail(rel.error());
  std::printf("lease released\n");
  return 0;
}

int cmd_goal(Client& c, const Opts& o) {
  if (o.pos.empty()) {
    std::cerr << "saictl goal: give X,Y,Z[,QW,QX,QY,QZ]\n";
    return 2;
  }
  const auto g = numbers(o.pos[0]);
  if (g.size() != 3 && g.size() != 7) {
    std::cerr << "saictl goal: expected 3 or 7 numbers, got " << g.size() << "\n";
    return 2;
  }
  const std::string arm = str(o, "arm", c.welcome().arms(0));
  auto st = c.latest_state(500);
  v1::Pose pose;
  if (g.size() == 7) {
    pose = client::make_pose(g[0], g[1], g[2], g[3], g[4], g[5], g[6]);
  } else {
    const auto* a = st ? find_arm(*st, arm) : nullptr;
    pose = client::make_pose(g[0], g[1], g[2]);
    if (a != nullptr) *pose.mutable_orientation() = a->ee_pose().orientation();
  }
  auto r = c.acquire_lease();
  if (!r) return fail(r.error());
  reset_if_held(c, arm);
  const double wait = num(o, "wait", 10.0);
  const auto end = realtime::monotonic_ns() + static_cast<std::int64_t>(wait * 1e9);
  double err = -1;
  while (!g_stop.load() && realtime::monotonic_ns() < end) {
    v1::Frame f;
    f.mutable_goal()->set_arm(arm);
    *f.mutable_goal()->mutable_pose() = pose;
    auto s = c.simple(f);
    if (!s) return fail(s.error());
    auto rs = c.latest_state(100);
    if (rs) {
      const auto* a = find_arm(*rs, arm);
      if (a != nullptr) {
        const auto& p = a->ee_pose().position();
        err = std::hypot(p.x() - g[0], p.y() - g[1], p.z() - g[2]);
        if (err < 0.005) break;
      }
    }
  }
  std::printf("goal error %.2f mm\n", err * 1e3);
  (void)c.release_lease();
  return err >= 0 && err < 0.005 ? 0 : 1;
}

int cmd_jog(Client& c, const Opts& o) {
  if (o.pos.empty()) {
    std::cerr << "saictl jog: give V1,...,Vn (rad/s)\n";
    return 2;
  }
  const auto v = numbers(o.pos[0]);
  const std::string arm = str(o, "arm", c.welcome().arms(0));
  auto r = c.acquire_lease();
  if (!r) return fail(r.error());
  reset_if_held(c, arm);
  const double rate = num(o, "rate", 100.0), dur = num(o, "duration", 1.0);
  const auto period = static_cast<std::int64_t>(1e9 / rate);
  std::int64_t t = realtime::monotonic_ns();
  const auto end = t + static_cast<std::int64_t>(dur * 1e9);
  std::uint64_t seq = 0;
  while (!g_stop.load() && t < end) {
    v1::Frame f;
    auto* j = f.mutable_jog();
    j->set_arm(arm);
    for (double x : v) j->add_velocity(x);
    j->set_sample_seq(++seq);
    j->set_sample_stamp_ns(static_cast<std::uint64_t>(realtime::monotonic_ns()));
    (void)c.send_async(f);
    c.poll_replies(0);
    if (c.last_async_error()) return fail({ErrorCode::kInvalidArgument, client::describe(*c.last_async_error())});
    t += period;
    realtime::sleep_until_ns(t);
  }
  c.poll_replies(1000);
  std::printf("jog: %llu samples, %llu errors\n", static_cast<unsigned long long>(seq),
              static_cast<unsigned long long>(c.async_errors()));
  (void)c.release_lease();
  return 0;
}

int cmd_stream(Client& c, const Opts& o) {
  if (o.pos.empty()) {
    std::cerr << "saictl stream: give FILE.csv or a letter A..Z\n";
    return 2;
  }
  const std::string arm = str(o, "arm", c.welcome().arms(0));
  auto st = c.latest_state(1000);
  const v1::ArmState* a0 = st ? find_arm(*st, arm) : nullptr;
  if (a0 == nullptr) {
    return fail({ErrorCode::kTimeout, "no telemetry for arm '" + arm +
                                          "' from sai-host within 1 s; is sai-rt running with "
                                          "--host-endpoint?"});
  }
  const v1::Quat q0 = a0->ee_pose().orientation();
  client::PlaneMapping map;
  map.plane = str(o, "plane", "yz");
  map.scale = num(o, "scale", 0.01);
  if (o.kv.count("center")) {
    const auto cv = numbers(o.kv.at("center"));
    if (cv.size() != 3) {
      std::cerr << "saictl stream: --center X,Y,Z\n";
      return 2;
    }
    map.center = {cv[0], cv[1], cv[2]};
  } else {
    map.center = {a0->ee_pose().position().x(), a0->ee_pose().position().y(), a0->ee_pose().position().z()};
  }
  std::string file = o.pos[0];
  if (file.size() == 1 && std::isalpha(static_cast<unsigned char>(file[0]))) {
    file = client::letter_file(static_cast<char>(std::toupper(static_cast<unsigned char>(file[0])))).string();
  }
  auto traj = client::load_trajectory(file, static_cast<int>(num(o, "demo", 0)), map);
  if (!traj) return fail(traj.error());
  const bool shared = o.kv.count("shared") != 0;
  const double drop_at = num(o, "drop-at", -1.0);
  const double drop_for = num(o, "drop-for", 0.0);
  if (o.kv.count("drop-at") != o.kv.count("drop-for") || (o.kv.count("drop-at") && !(drop_at >= 0.0 && drop_at < 1.0)) ||
      drop_for < 0.0) {
    std::cerr << "saictl stream: --drop-at F (0 <= F < 1) and --drop-for S (S >= 0) go together\n";
    return 2;
  }
  const double rate = num(o, "rate", 100.0);
  const auto samples = client::resample(*traj, rate);
  auto r = c.acquire_lease();
  if (!r) return fail(r.error());
  reset_if_held(c, arm);

  // Move to the start first (2 s), then play at the recorded timing, then settle.
  const double settle = num(o, "settle", 1.0);
  std::vector<double> path_err, lag_err, deliver_us;
  std::uint64_t seq = 0;
  auto send = [&](const client::TrajectorySample& s) {
    v1::Frame f;
    auto* t = f.mutable_teleop();
    t->set_arm(arm);
    *t->mutable_pose() = client::make_pose(s.position[0], s.position[1], s.position[2], q0.w(),
                                           q0.x(), q0.y(), q0.z());
    t->set_sample_seq(++seq);
    t->set_sample_stamp_ns(static_cast<std::uint64_t>(realtime::monotonic_ns()));
    (void)c.send_async(f);
  };
  bool streaming = false;
  std::uint64_t last_goal_seq = 0;
  // Dropout window [drop_t0, drop_t1) in trajectory time; "around" = the window plus 2 s after
  // (the hand-back), where the goal's largest step and the end effector's travel are measured.
  const double traj_s = samples.empty() ? 0.0 : samples.back().t;
  const double drop_t0 = drop_at >= 0.0 ? drop_at * traj_s : -1.0;
  const double drop_t1 = drop_t0 + drop_for;
  std::int64_t t0 = 0;
  double drop_travel = 0.0, drop_err_max = 0.0, drop_goal_err_max = 0.0, goal_step_max = 0.0;
  double latency_max_us = 0.0, switch_step_max = 0.0;
  std::optional<std::array<double, 3>> last_ee, last_goal;
  std::vector<std::string> modes;
  std::string skill_seen;
  bool skill_in_drop = false;
  std::uint64_t dropouts_seen = 0;
  auto traj_time = [&] { return t0 == 0 ? -1.0 : static_cast<double>(realtime::monotonic_ns() - t0) * 1e-9; };
  auto collect = [&] {
    c.poll_replies(0);
    while (auto f = c.next_telemetry(0)) {
      if (f->has_skill_status()) {
        const auto& ss = f->skill_status();
        if (modes.empty() || modes.back() != ss.mode()) modes.push_back(ss.mode());
        // The skill that drove the robot: the first one in the --drop-at window (other, spurious
        // dropouts, e.g. the sender stalling, may switch to other skills later), else the last.
        const double tt = traj_time();
        const bool in_drop = drop_t0 >= 0.0 && tt >= drop_t0 && tt < drop_t1;
        if (!ss.skill().empty() && ss.mode() != "direct" && !skill_in_drop) {
          skill_seen = ss.skill();
          skill_in_drop = in_drop;
        }
        latency_max_us = std::max(latency_max_us, ss.switch_latency_us());
        switch_step_max = std::max(switch_step_max, ss.switch_step_max());
        dropouts_seen = std::max<std::uint64_t>(dropouts_seen, ss.dropouts());
        continue;
      }
      if (!f->has_robot_state()) continue;
      const auto* a = find_arm(f->robot_state(), arm);
      if (a == nullptr) continue;
      const auto& p = a->ee_pose().position();
      const double tt = traj_time();
      const bool around = streaming && drop_t0 >= 0.0 && tt >= drop_t0 && tt < drop_t1 + 2.0;
      const std::array<double, 3> ee{p.x(), p.y(), p.z()};
      if (around && tt < drop_t1) {
        if (last_ee) drop_travel += std::hypot(ee[0] - (*last_ee)[0], ee[1] - (*last_ee)[1], ee[2] - (*last_ee)[2]);
        drop_err_max = std::max(drop_err_max, client::distance_to_path(samples, ee));
      }
      last_ee = ee;
      if (a->goal_active()) {
        const auto& g = a->goal().position();
        const std::array<double, 3> gp{g.x(), g.y(), g.z()};
        if (around && tt < drop_t1) drop_goal_err_max = std::max(drop_goal_err_max, client::distance_to_path(samples, gp));
        if (around && last_goal) {
          goal_step_max = std::max(goal_step_max, std::hypot(gp[0] - (*last_goal)[0], gp[1] - (*last_goal)[1],
                                                             gp[2] - (*last_goal)[2]));
        }
        last_goal = gp;
      }
      if (streaming) {
        path_err.push_back(client::distance_to_path(samples, {p.x(), p.y(), p.z()}));
        if (a->goal_active()) {
          const auto& g = a->goal().position();
          lag_err.push_back(std::hypot(p.x() - g.x(), p.y() - g.y(), p.z() - g.z()));
        }
      }
      if (a->goal_seq() != last_goal_seq && a->goal_sample_stamp_ns() != 0) {
        last_goal_seq = a->goal_seq();
        deliver_us.push_back(static_cast<double>(a->goal_received_stamp_ns() - a->goal_sample_stamp_ns()) * 1e-3);
      }
    }
  };
  const auto period = static_cast<std::int64_t>(1e9 / rate);
  std::int64_t t = realtime::monotonic_ns();
  for (int i = 0; i < static_cast<int>(2.0 * rate) && !g_stop.load(); ++i) {
    send(samples.front());
    collect();
    t += period;
    realtime::sleep_until_ns(t);
  }
  if (shared) {
    // The skill frame: the letter's own frame (1 unit = 1 cm x scale / 0.01) or, for CSV
    // t,x,y,z, the world frame in cm.
    v1::Frame m;
    auto* sm = m.mutable_set_mode();
    sm->set_mode(v1::MODE_SHARED);
    sm->set_arm(arm);
    const bool letter = client::is_letter_file(file);
    sm->mutable_skill_origin()->set_x(letter ? map.center[0] : 0.0);
    sm->mutable_skill_origin()->set_y(letter ? map.center[1] : 0.0);
    sm->mutable_skill_origin()->set_z(letter ? map.center[2] : 0.0);
    sm->set_plane(letter ? map.plane : "xyz");
    sm->set_scale(letter ? map.scale : 0.01);
    if (auto r = c.simple(m); !r) return fail(r.error());
  }
  streaming = true;
  t0 = realtime::monotonic_ns();
  t = t0;
  std::uint64_t dropped = 0;
  for (const auto& s : samples) {
    if (g_stop.load()) break;
    realtime::sleep_until_ns(t0 + static_cast<std::int64_t>(s.t * 1e9));
    if (drop_t0 >= 0.0 && s.t >= drop_t0 && s.t < drop_t1) {
      ++dropped;  // the operator moves on, nothing reaches sai-host
    } else {
      send(s);
    }
    collect();
  }
  const std::int64_t t_end = realtime::monotonic_ns();
  t = t_end;
  for (int i = 0; i < static_cast<int>(settle * rate) && !g_stop.load(); ++i) {
    send(samples.back());
    collect();
    t += period;
    realtime::sleep_until_ns(t);
  }
  streaming = false;
  c.poll_replies(1000);
  collect();
  if (shared) {
    v1::Frame m;
    m.mutable_set_mode()->set_mode(v1::MODE_DIRECT);
    (void)c.simple(m);
  }
  auto rs = c.latest_state(200);
  double final_err = -1;
  std::string state = "?";
  if (rs) {
    if (const auto* a = find_arm(*rs, arm)) {
      const auto& p = a->ee_pose().position();
      const auto& e = samples.back().position;
      final_err = std::hypot(p.x() - e[0], p.y() - e[1], p.z() - e[2]);
      state = state_name(a->state());
    }
  }
  (void)c.release_lease();
  double rms = 0, mx = 0;
  for (double e : path_err) {
    rms += e * e;
    mx = std::max(mx, e);
  }
  rms = path_err.empty() ? 0 : std::sqrt(rms / static_cast<double>(path_err.size()));
  const auto lag = percentiles(lag_err);
  const auto del = percentiles(deliver_us);
  if (o.json) {
    std::printf("{\"file\": \"%s\", \"arm\": \"%s\", \"samples\": %llu, \"errors\": %llu, "
                "\"duration_s\": %.3f, \"path_error_rms_mm\": %.3f, \"path_error_max_mm\": %.3f, "
                "\"lag_error_p50_mm\": %.3f, \"final_error_mm\": %.3f, \"state\": \"%s\", "
                "\"delivery_p50_us\": %.1f, \"delivery_p99_us\": %.1f, \"telemetry\": %zu",
                file.c_str(), arm.c_str(), static_cast<unsigned long long>(seq),
                static_cast<unsigned long long>(c.async_errors()),
                static_cast<double>(t_end - t0) * 1e-9, rms * 1e3, mx * 1e3, lag.p50 * 1e3,
                final_err * 1e3, state.c_str(), del.p50, del.p99, path_err.size());
    if (shared || drop_t0 >= 0.0) {
      std::string ms;
      for (const auto& m : modes) ms += (ms.empty() ? "\"" : ", \"") + m + "\"";
      std::printf(", \"shared\": %s, \"dropped_samples\": %llu, \"drop_start_s\": %.3f, "
                  "\"drop_for_s\": %.3f, \"drop_travel_mm\": %.3f, \"drop_path_error_max_mm\": %.3f, "
                  "\"drop_goal_path_error_max_mm\": %.3f, "
                  "\"goal_step_max_mm\": %.3f, \"modes\": [%s], \"skill\": \"%s\", \"dropouts\": %llu, "
                  "\"switch_latency_max_us\": %.1f, \"switch_step_max\": %.4f",
                  shared ? "true" : "false", static_cast<unsigned long long>(dropped), drop_t0,
                  drop_for, drop_travel * 1e3, drop_err_max * 1e3, drop_goal_err_max * 1e3,
                  goal_step_max * 1e3, ms.c_str(),
                  skill_seen.c_str(), static_cast<unsigned long long>(dropouts_seen), latency_max_us,
                  switch_step_max);
    }
    std::printf("}\n");
  } else {
    std::printf("stream %s -> arm %s: %zu samples in %.2f s (%llu sent, %llu error replies%s%s)\n",
                file.c_str(), arm.c_str(), samples.size(), static_cast<double>(t_end - t0) * 1e-9,
                static_cast<unsigned long long>(seq), static_cast<unsigned long long>(c.async_errors()),
                c.last_async_error() ? ", last: " : "",
                c.last_async_error() ? client::describe(*c.last_async_error()).c_str() : "");
    std::printf("  tracking error (end effector to the streamed path): rms %.2f mm, max %.2f mm; "
                "lag behind the latest sample p50 %.2f mm; final %.2f mm (%s)\n",
                rms * 1e3, mx * 1e3, lag.p50 * 1e3, final_err * 1e3, state.c_str());
    std::printf("  latency operator sample -> sai-rt planner input: p50 %.0f us, p99 %.0f us (%zu "
                "matched by sequence number)\n",
                del.p50, del.p99, del.n);
    if (drop_t0 >= 0.0) {
      std::string ms;
      for (const auto& m : modes) ms += (ms.empty() ? "" : " -> ") + m;
      std::printf("  dropout %.2f s at %.2f s (%llu samples not sent): end effector moved %.1f mm, "
                  "at most %.1f mm off the path (goals: %.1f mm); largest goal step %.2f mm; modes %s; "
                  "skill '%s'; "
                  "switch latency %.0f us; largest goal step from a dropout to direct again %.3f "
                  "skill units (sai-host)\n",
                  drop_for, drop_t0, static_cast<unsigned long long>(dropped), drop_travel * 1e3,
                  drop_err_max * 1e3, drop_goal_err_max * 1e3, goal_step_max * 1e3,
                  ms.empty() ? "(no shared mode)" : ms.c_str(),
                  skill_seen.c_str(), latency_max_us, switch_step_max);
    }
  }
  return 0;
}

int cmd_watch(Client& c, const Opts& o, bool record) {
  // record: the lines go to a temporary file beside FILE, which becomes FILE only when every
  // conversion and write succeeded (sai::io::AtomicFile); any failure exits 1, FILE untouched.
  std::optional<io::AtomicFile> out;
  if (record) {
    if (o.pos.empty()) {
      std::cerr << "saictl record: give FILE\n";
      return 2;
    }
    auto f = io::AtomicFile::create(o.pos[0]);
    if (!f) return fail({ErrorCode::kIo, "saictl record: " + f.error().message});
    out = std::move(*f);
  }
  const double dur = num(o, "duration", 0.0);
  const auto end = realtime::monotonic_ns() + static_cast<std::int64_t>(dur * 1e9);
  std::int64_t next_print = 0;
  std::uint64_t n = 0;
  while (!g_stop.load() && (dur <= 0 || realtime::monotonic_ns() < end)) {
    auto f = c.next_telemetry(100);
    if (!f) continue;
    ++n;
    if (record) {
      std::string js;
      const auto st = google::protobuf::util::MessageToJsonString(*f, &js);
      if (!st.ok()) {
        return fail({ErrorCode::kInternal, "saictl record: telemetry frame " + std::to_string(n) +
                                               " could not be converted to JSON (" +
                                               st.ToString() + "); " + o.pos[0] +
                                               " was not written"});
      }
      js += '\n';
      if (auto w = out->write(js); !w) {
        return fail({w.error().code, "saictl record: " + w.error().message + "; " + o.pos[0] +
                                         " was not written"});
      }
      continue;
    }
    const auto now = realtime::monotonic_ns();
    if (f->has_timing()) {
      const auto& ts = f->timing();
      std::printf("timing: servo %llu cycles %llu overruns; planner %llu plans %llu failures; "
                  "rt frames %llu (%llu rejected, %llu lost); latency p50 %.0f p99 %.0f us\n",
                  static_cast<unsigned long long>(ts.servo_cycles()),
                  static_cast<unsigned long long>(ts.servo_overruns()),
                  static_cast<unsigned long long>(ts.planner_plans()),
                  static_cast<unsigned long long>(ts.planner_failures()),
                  static_cast<unsigned long long>(ts.frames_received()),
                  static_cast<unsigned long long>(ts.frames_rejected()),
                  static_cast<unsigned long long>(ts.seq_gaps()), ts.command_latency().p50_us(),
                  ts.command_latency().p99_us());
    } else if (f->has_robot_state() && now >= next_print) {
      next_print = now + 100000000;
      for (const auto& a : f->robot_state().arms()) {
        std::printf("%-6s %-8s %-16s ee (%.4f, %.4f, %.4f) F (%.2f, %.2f, %.2f) plan %s%s%s\n",
                    a.arm().c_str(), state_name(a.state()), a.reason().c_str(),
                    a.ee_pose().position().x(), a.ee_pose().position().y(),
                    a.ee_pose().position().z(), a.wrench_size() > 2 ? a.wrench(0) : 0.0,
                    a.wrench_size() > 2 ? a.wrench(1) : 0.0, a.wrench_size() > 2 ? a.wrench(2) : 0.0,
                    a.plan_status().c_str(), a.plan_failure().empty() ? "" : ", last failure ",
                    a.plan_failure().c_str());
      }
    }
    std::fflush(stdout);
  }
  if (record) {
    if (auto c = out->commit(); !c) {
      return fail({c.error().code, "saictl record: " + c.error().message + "; " + o.pos[0] +
                                       " was not written"});
    }
    std::printf("recorded %llu telemetry frames to %s\n", static_cast<unsigned long long>(n),
                o.pos[0].c_str());
  }
  return 0;
}

// record start|stop|status, replay: requests to sai-host's recorder (issue 19 §1).
int print_record_status(const v1::RecordStatus& s, const char* what) {
  std::printf("%s: %s %s: %llu messages, %llu chunks, %llu bytes, %llu dropped%s%s\n", what,
              s.recording() ? "recording" : "not recording", s.path().c_str(),
              static_cast<unsigned long long>(s.messages()),
              static_cast<unsigned long long>(s.chunks()), static_cast<unsigned long long>(s.bytes()),
              static_cast<unsigned long long>(s.dropped()), s.last_error().empty() ? "" : "; error: ",
              s.last_error().c_str());
  return 0;
}

int cmd_record_control(Client& c, const Opts& o) {
  v1::Frame f;
  auto* rc = f.mutable_record_control();
  const std::string& action = o.pos[0];
  if (action == "start") {
    if (o.pos.size() != 2) {
      std::cerr << "saictl record start FILE.mcap\n";
      return 2;
    }
    rc->set_action(v1::RecordControl::START);
    rc->set_path(std::filesystem::absolute(o.pos[1]).string());
  } else if (action == "stop" || action == "status") {
    rc->set_action(action == "stop" ? v1::RecordControl::STOP : v1::RecordControl::STATUS);
  }
  auto r = c.request(f);
  if (!r) return fail(r.error());
  if (r->has_error()) return fail({ErrorCode::kInvalidArgument, client::describe(r->error())});
  if (!r->has_record_status()) return fail({ErrorCode::kInternal, "sai-host sent no RecordStatus"});
  return print_record_status(r->record_status(), ("record " + action).c_str());
}

int cmd_replay(Client& c, const Opts& o) {
  v1::Frame f;
  auto* rp = f.mutable_replay();
  if (o.kv.contains("stop")) {
    rp->set_stop(true);
  } else {
    if (o.pos.size() != 1) {
      std::cerr << "saictl replay FILE.mcap [--speed X] | saictl replay --stop\n";
      return 2;
    }
    rp->set_path(std::filesystem::absolute(o.pos[0]).string());
    rp->set_speed(num(o, "speed", 1.0));
  }
  auto l = c.acquire_lease();
  if (!l) return fail(l.error());
  auto r = c.simple(f);
  (void)c.release_lease();
  if (!r) return fail(r.error());
  std::printf("%s\n", rp->stop() ? "replay stopped" : ("replaying " + rp->path()).c_str());
  return 0;
}

int cmd_bench(Client& c, const Opts& o) {
  const std::string arm = str(o, "arm", c.welcome().arms(0));
  const double rate = num(o, "rate", 1000.0), dur = num(o, "duration", 5.0);
  auto st = c.latest_state(1000);
  const v1::ArmState* a0 = st ? find_arm(*st, arm) : nullptr;
  if (a0 == nullptr) return fail({ErrorCode::kTimeout, "no telemetry for arm '" + arm + "'"});
  const int dof = a0->position_size();
  std::uint64_t rt_frames0 = 0, rt_gaps0 = 0, rt_jogs0 = 0, rt_jogs = 0;
  bool have_timing0 = false;
  auto r = c.acquire_lease();
  if (!r) return fail(r.error());
  reset_if_held(c, arm);
  std::vector<double> lat_us;
  std::uint64_t last_applied = 0;
  std::uint64_t rt_frames = 0, rt_gaps = 0;
  auto collect = [&] {
    c.poll_replies(0);
    while (auto f = c.next_telemetry(0)) {
      if (f->has_timing()) {
        if (!have_timing0) {
          rt_frames0 = f->timing().frames_received();
          rt_gaps0 = f->timing().seq_gaps();
          rt_jogs0 = f->timing().jogs_received();
          have_timing0 = true;
        }
        rt_frames = f->timing().frames_received();
        rt_gaps = f->timing().seq_gaps();
        rt_jogs = f->timing().jogs_received();
      }
      if (!f->has_robot_state()) continue;
      const auto* a = find_arm(f->robot_state(), arm);
      if (a == nullptr || a->applied_seq() == last_applied || a->applied_sample_stamp_ns() == 0) continue;
      last_applied = a->applied_seq();
      lat_us.push_back(static_cast<double>(a->applied_stamp_ns() - a->applied_sample_stamp_ns()) * 1e-3);
    }
  };
  const auto period = static_cast<std::int64_t>(1e9 / rate);
  const std::int64_t t0 = realtime::monotonic_ns();
  std::int64_t t = t0;
  const auto end = t0 + static_cast<std::int64_t>(dur * 1e9);
  std::uint64_t seq = 0, late = 0;
  while (!g_stop.load() && t < end) {
    v1::Frame f;
    auto* j = f.mutable_jog();
    j->set_arm(arm);
    // A slow sine on the last joint, well inside its limits.
    for (int k = 0; k < dof; ++k) {
      j->add_velocity(k == dof - 1 ? 0.05 * std::sin(static_cast<double>(t - t0) * 1e-9 * 2.0) : 0.0);
    }
    j->set_sample_seq(++seq);
    j->set_sample_stamp_ns(static_cast<std::uint64_t>(realtime::monotonic_ns()));
    (void)c.send_async(f);
    collect();
    t += period;
    // Late (the VM stalled): skip the missed periods, as a teleop device sends only its latest
    // sample; skipped periods are counted, not sent in a burst.
    const std::int64_t now = realtime::monotonic_ns();
    if (now > t + period) {
      late += static_cast<std::uint64_t>((now - t) / period);
      t += ((now - t) / period) * period;
    }
    realtime::sleep_until_ns(t);
  }
  const double elapsed = static_cast<double>(realtime::monotonic_ns() - t0) * 1e-9;
  c.poll_replies(2000);
  // Wait for one more timing frame (1 Hz) so rt's receive count covers the whole run.
  const auto wait_end = realtime::monotonic_ns() + 1500000000;
  const std::uint64_t frames_before = rt_frames;
  while (realtime::monotonic_ns() < wait_end && rt_frames == frames_before) collect();
  (void)c.release_lease();
  const auto p = percentiles(lat_us);
  const std::uint64_t rt_recv = rt_frames - rt_frames0;
  (void)rt_recv;
  // Jog samples sai-rt accepted during the run (from its 1 Hz statistics; the first statistics
  // frame may come up to 1 s after the start, so samples before it are counted as sent-before).
  const std::uint64_t rt_jog = rt_jogs - rt_jogs0;
  const std::uint64_t errors = c.async_errors();
  if (o.json) {
    std::printf("{\"arm\": \"%s\", \"rate_hz\": %.1f, \"duration_s\": %.2f, \"sent\": %llu, "
                "\"error_replies\": %llu, \"rt_jogs_in_window\": %llu, \"rt_seq_gaps\": %llu, "
                "\"late_sends\": %llu, \"latency_n\": %zu, \"latency_p50_us\": %.1f, "
                "\"latency_p99_us\": %.1f, \"latency_max_us\": %.1f}\n",
                arm.c_str(), rate, elapsed, static_cast<unsigned long long>(seq),
                static_cast<unsigned long long>(errors), static_cast<unsigned long long>(rt_jog),
                static_cast<unsigned long long>(rt_gaps - rt_gaps0),
                static_cast<unsigned long long>(late), p.n, p.p50, p.p99, p.max);
  } else {
    std::printf("bench: %llu jog samples at %.0f Hz for %.2f s to arm %s: %llu error replies "
                "(%s); sai-rt accepted %llu jog samples after its first statistics frame, %llu "
                "frames lost by seq (host -> rt); %llu periods skipped by the sender (late)\n",
                static_cast<unsigned long long>(seq), rate, elapsed, arm.c_str(),
                static_cast<unsigned long long>(errors),
                c.last_async_error() ? client::describe(*c.last_async_error()).c_str() : "none",
                static_cast<unsigned long long>(rt_jog),
                static_cast<unsigned long long>(rt_gaps - rt_gaps0),
                static_cast<unsigned long long>(late));
    std::printf("  end-to-end latency operator sample -> servo command applied: p50 %.0f us, p99 "
                "%.0f us, max %.0f us (%zu samples matched by sequence number)\n",
                p.p50, p.p99, p.max, p.n);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Opts o;
  if (const char* k = std::getenv("SAI_KEYS_DIR")) {
    o.c.server_key_file = std::string(k) + "/server.pub";
    o.c.key_file = std::string(k) + "/client.key";
  }
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << kUsage;
      return 0;
    }
    if (a == "--insecure") { o.c.insecure = true; continue; }
    if (a == "--json") { o.json = true; continue; }
    if (a == "--shared") { o.kv["shared"] = "1"; continue; }
    if (a == "--force") { o.kv["force"] = "1"; continue; }
    if (a == "--stop") { o.kv["stop"] = "1"; continue; }
    if (a.rfind("--", 0) == 0) {
      if (i + 1 >= argc) {
        std::cerr << "saictl: " << a << " needs a value (see --help)\n";
        return 2;
      }
      const std::string v = argv[++i];
      if (a == "--server-key") o.c.server_key_file = v;
      else if (a == "--key") o.c.key_file = v;
      else if (a == "--connect") o.c.endpoint = v;
      else if (a == "--name") o.c.name = v;
      else o.kv[a.substr(2)] = v;
      continue;
    }
    if (o.command.empty()) o.command = a;
    else o.pos.push_back(a);
  }
  if (o.command.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  if (o.command == "keygen") {
    if (o.pos.empty()) {
      std::cerr << "saictl keygen PREFIX (writes PREFIX.key and PREFIX.pub)\n";
      return 2;
    }
    auto kp = proto::generate_curve_keypair();
    if (!kp) return fail(kp.error());
    auto w = proto::write_curve_keypair(*kp, o.pos[0], o.kv.contains("force"));
    if (!w) return fail(w.error());
    std::printf("wrote %s.key (secret) and %s.pub: %s\n", o.pos[0].c_str(), o.pos[0].c_str(),
                kp->public_key.c_str());
    return 0;
  }
  static const std::vector<std::string> kCommands{"status", "lease", "goal", "jog",
                                                  "estop", "reset", "cancel", "tare", "stream",
                                                  "watch", "record", "bench", "replay"};
  if (std::find(kCommands.begin(), kCommands.end(), o.command) == kCommands.end()) {
    std::cerr << "saictl: unknown command '" << o.command << "' (see --help)\n";
    return 2;
  }
  const bool record_control = o.command == "record" && !o.pos.empty() &&
                              (o.pos[0] == "start" || o.pos[0] == "stop" || o.pos[0] == "status");
  if (o.command == "status" || o.command == "watch" ||
      (o.command == "record" && (!record_control || o.pos[0] == "status"))) {
    o.c.role = v1::ROLE_OBSERVER;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  auto c = Client::connect(o.c);
  if (!c) return fail(c.error());
  Client& cl = **c;
  if (o.command == "status") return cmd_status(cl, o);
  if (o.command == "lease") return cmd_lease(cl, o);
  if (o.command == "goal") return cmd_goal(cl, o);
  if (o.command == "jog") return cmd_jog(cl, o);
  if (o.command == "stream") return cmd_stream(cl, o);
  if (o.command == "watch") return cmd_watch(cl, o, false);
  if (record_control) return cmd_record_control(cl, o);
  if (o.command == "record") return cmd_watch(cl, o, true);
  if (o.command == "replay") return cmd_replay(cl, o);
  if (o.command == "bench") return cmd_bench(cl, o);
  v1::Frame f;
  if (o.command == "estop") {
    // sai-host answers only once sai-rt's state shows the latch on every arm.
    const double timeout_ms = num(o, "timeout-ms", 250.0);
    if (!(timeout_ms > 0.0 && timeout_ms <= 60000.0)) {
      std::cerr << "saictl estop: --timeout-ms " << timeout_ms << " is outside (0, 60000]\n";
      return 2;
    }
    f.mutable_estop();
    const std::int64_t t0 = realtime::monotonic_ns();
    auto r = cl.request(f, static_cast<int>(timeout_ms));
    if (!r) {
      std::cerr << "saictl: e-stop NOT confirmed within " << timeout_ms << " ms ("
                << r.error().message
                << "); the robot may still be moving: use the hardware e-stop\n";
      return 1;
    }
    if (r->has_error()) {
      std::cerr << "saictl: e-stop NOT confirmed: " << client::describe(r->error())
                << "; use the hardware e-stop\n";
      return 1;
    }
    std::printf("e-stop latched (confirmed by sai-rt in %.1f ms)\n",
                static_cast<double>(realtime::monotonic_ns() - t0) * 1e-6);
    return 0;
  }
  auto l = cl.acquire_lease();
  if (!l) return fail(l.error());
  if (o.command == "cancel") {
    f.mutable_cancel_goal()->set_arm(str(o, "arm", ""));
    auto r = cl.simple(f);
    if (!r) return fail(r.error());
    std::printf("goal cancelled\n");
    return 0;
  }
  if (o.command == "tare") {
    f.mutable_tare()->set_arm(str(o, "arm", ""));
    auto r = cl.simple(f);
    if (!r) return fail(r.error());
    std::printf("tare sent\n");
    return 0;
  }
  f.mutable_reset();
  auto r = cl.simple(f);
  if (!r) return fail(r.error());
  std::printf("reset sent\n");
  return 0;
}
