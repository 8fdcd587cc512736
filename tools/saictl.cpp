// saictl: the command-line operator client (issue 4 §4) and the reference for GUI writers.
#include <google/protobuf/util/json_util.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "proto/curve_keys.hpp"
#include "proto/web_token.hpp"
#include "shared/cli/cli.hpp"
#include "shared/config/search_path.hpp"
#include "shared/io/atomic_file.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/stats/percentile.hpp"
#include "tools/client/sai_client.hpp"
#include "tools/client/stream_metrics.hpp"
#include "tools/client/trajectory.hpp"
#include "tools/saictl_pour.hpp"

namespace {

using namespace sai;
using client::Client;

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

// Every option of every command (CLI11 fills them; main() defines which command takes which).
struct Opts {
  client::ClientOptions c;
  std::string command;
  std::string pos;   // the command's positional argument (pose, velocities, file, prefix)
  std::string mcap;  // record start FILE.mcap
  bool stop = false;
  std::optional<double> speed;
  bool json = false;
  bool shared = false;
  bool force = false;
  std::string arm;
  std::string plane = "yz";
  std::string center;
  std::optional<double> hold, wait, duration, rate, settle, drop_at, drop_for, scale, timeout_ms;
  int demo = 0;
  std::string data_dir;  // stream: --data-dir
};

std::vector<double> numbers(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    char* end = nullptr;
    const double d = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0' || !std::isfinite(d)) {
      std::cerr << "saictl: '" << cell << "' is not a finite number\n";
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
    case v1::SAFETY_DISABLED:
      return "disabled";
    case v1::SAFETY_READY:
      return "ready";
    case v1::SAFETY_ENABLED:
      return "enabled";
    case v1::SAFETY_HOLD:
      return "hold";
    case v1::SAFETY_FAULT:
      return "fault";
    default:
      return "?";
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
              s->lease_holder().empty()
                  ? ""
                  : (" (" + std::to_string(s->lease_expires_in_s()) + " s left)").c_str(),
              s->rt_link_ok() ? "ok" : "DOWN", v1::Mode_Name(s->mode()).c_str());
  for (const auto& a : s->state().arms()) {
    std::printf("  arm %-6s %-8s reason %-16s ee (%.4f, %.4f, %.4f) m%s%s%s\n", a.arm().c_str(),
                state_name(a.state()), a.reason().c_str(), a.ee_pose().position().x(),
                a.ee_pose().position().y(), a.ee_pose().position().z(),
                a.estop_latched() ? "  E-STOP LATCHED" : "",
                a.plan_failure().empty() ? "" : "  last plan failure: ", a.plan_failure().c_str());
  }
  for (const auto& cl : s->clients()) {
    std::printf(
        "  client %-16s %-14s requests %llu errors %llu rate-limited %llu%s\n", cl.name().c_str(),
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
  const double hold = o.hold.value_or(0.0);
  const auto end = realtime::monotonic_ns() + static_cast<std::int64_t>(hold * 1e9);
  while (!g_stop.load() && realtime::monotonic_ns() < end) {
    v1::Frame f;
    f.mutable_lease()->set_action(v1::LeaseRequest::RENEW);
    auto rr = c.request(f);
    if (!rr || rr->has_error())
      return fail(rr ? Error{ErrorCode::kPermission, client::describe(rr->error())} : rr.error());
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  auto rel = c.release_lease();
  if (!rel) return fail(rel.error());
  std::printf("lease released\n");
  return 0;
}

int cmd_goal(Client& c, const Opts& o) {
  const auto g = numbers(o.pos);
  if (g.size() != 3 && g.size() != 7) {
    std::cerr << "saictl goal: expected 3 or 7 numbers, got " << g.size() << "\n";
    return 2;
  }
  const std::string arm = (o.arm.empty() ? c.welcome().arms(0) : o.arm);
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
  const double wait = o.wait.value_or(10.0);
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
  const auto v = numbers(o.pos);
  const std::string arm = (o.arm.empty() ? c.welcome().arms(0) : o.arm);
  auto r = c.acquire_lease();
  if (!r) return fail(r.error());
  reset_if_held(c, arm);
  const double rate = o.rate.value_or(100.0), dur = o.duration.value_or(1.0);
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
    if (c.last_async_error())
      return fail({ErrorCode::kInvalidArgument, client::describe(*c.last_async_error())});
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
  const std::string arm = (o.arm.empty() ? c.welcome().arms(0) : o.arm);
  auto st = c.latest_state(1000);
  const v1::ArmState* a0 = st ? find_arm(*st, arm) : nullptr;
  if (a0 == nullptr) {
    return fail({ErrorCode::kTimeout, "no telemetry for arm '" + arm +
                                          "' from sai-host within 1 s; is sai-rt running with "
                                          "--host-endpoint?"});
  }
  const v1::Quat q0 = a0->ee_pose().orientation();
  client::PlaneMapping map;
  map.plane = o.plane;
  map.scale = o.scale.value_or(0.01);
  if (!o.center.empty()) {
    const auto cv = numbers(o.center);
    if (cv.size() != 3) {
      std::cerr << "saictl stream: --center X,Y,Z\n";
      return 2;
    }
    map.center = {cv[0], cv[1], cv[2]};
  } else {
    map.center = {a0->ee_pose().position().x(), a0->ee_pose().position().y(),
                  a0->ee_pose().position().z()};
  }
  const std::string& file = o.pos;  // a letter was resolved to its file in main, before connecting
  auto traj = client::load_trajectory(file, o.demo, map);
  if (!traj) return fail(traj.error());
  const bool shared = o.shared;
  const double drop_at = o.drop_at.value_or(-1.0);
  const double drop_for = o.drop_for.value_or(0.0);
  if (o.drop_at.has_value() != o.drop_for.has_value() ||
      (o.drop_at && !(drop_at >= 0.0 && drop_at < 1.0)) || drop_for < 0.0) {
    std::cerr << "saictl stream: --drop-at F (0 <= F < 1) and --drop-for S (S >= 0) go together\n";
    return 2;
  }
  const double rate = o.rate.value_or(100.0);
  const auto samples = client::resample(*traj, rate);
  auto r = c.acquire_lease();
  if (!r) return fail(r.error());
  reset_if_held(c, arm);

  // Move to the start first (2 s), then play at the recorded timing, then settle.
  const double settle = o.settle.value_or(1.0);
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
  // Dropout window [drop_t0, drop_t1) in trajectory time (client::StreamMetrics measures it).
  const double traj_s = samples.empty() ? 0.0 : samples.back().t;
  const double drop_t0 = drop_at >= 0.0 ? drop_at * traj_s : -1.0;
  const double drop_t1 = drop_t0 + drop_for;
  client::StreamMetrics metrics(arm, samples, drop_t0, drop_t1);
  std::int64_t t0 = 0;
  auto traj_time = [&] {
    return t0 == 0 ? -1.0 : static_cast<double>(realtime::monotonic_ns() - t0) * 1e-9;
  };
  auto collect = [&] {
    c.poll_replies(0);
    while (auto f = c.next_telemetry(0)) metrics.observe(*f, traj_time());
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
    if (auto ok = c.simple(m); !ok) return fail(ok.error());
  }
  metrics.set_streaming(true);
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
  metrics.set_streaming(false);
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
  const auto m = metrics.report();
  const double duration_s = static_cast<double>(t_end - t0) * 1e-9;
  if (o.json) {
    nlohmann::ordered_json j{{"file", file},
                             {"arm", arm},
                             {"samples", seq},
                             {"errors", c.async_errors()},
                             {"duration_s", duration_s},
                             {"path_error_rms_mm", m.path_error_rms_m * 1e3},
                             {"path_error_max_mm", m.path_error_max_m * 1e3},
                             {"lag_error_p50_mm", m.lag_m.p50 * 1e3},
                             {"final_error_mm", final_err * 1e3},
                             {"state", state},
                             {"delivery_p50_us", m.delivery_us.p50},
                             {"delivery_p99_us", m.delivery_us.p99},
                             {"telemetry", m.telemetry}};
    if (shared || drop_t0 >= 0.0) {
      j["shared"] = shared;
      j["dropped_samples"] = dropped;
      j["drop_start_s"] = drop_t0;
      j["drop_for_s"] = drop_for;
      j["drop_travel_mm"] = m.drop_travel_m * 1e3;
      j["drop_path_error_max_mm"] = m.drop_path_error_max_m * 1e3;
      j["drop_goal_path_error_max_mm"] = m.drop_goal_path_error_max_m * 1e3;
      j["goal_step_max_mm"] = m.goal_step_max_m * 1e3;
      j["modes"] = m.modes;
      j["skill"] = m.skill;
      j["dropouts"] = m.dropouts;
      j["switch_latency_max_us"] = m.switch_latency_max_us;
      j["switch_step_max"] = m.switch_step_max;
    }
    std::cout << j.dump() << std::endl;
  } else {
    std::printf(
        "stream %s -> arm %s: %zu samples in %.2f s (%llu sent, %llu error replies%s%s)\n",
        file.c_str(), arm.c_str(), samples.size(), duration_s, static_cast<unsigned long long>(seq),
        static_cast<unsigned long long>(c.async_errors()), c.last_async_error() ? ", last: " : "",
        c.last_async_error() ? client::describe(*c.last_async_error()).c_str() : "");
    std::printf(
        "  tracking error (end effector to the streamed path): rms %.2f mm, max %.2f mm; "
        "lag behind the latest sample p50 %.2f mm; final %.2f mm (%s)\n",
        m.path_error_rms_m * 1e3, m.path_error_max_m * 1e3, m.lag_m.p50 * 1e3, final_err * 1e3,
        state.c_str());
    std::printf(
        "  latency operator sample -> sai-rt planner input: p50 %.0f us, p99 %.0f us (%zu "
        "matched by sequence number)\n",
        m.delivery_us.p50, m.delivery_us.p99, m.delivery_us.n);
    if (drop_t0 >= 0.0) {
      std::string ms;
      for (const auto& x : m.modes) ms += (ms.empty() ? "" : " -> ") + x;
      std::printf(
          "  dropout %.2f s at %.2f s (%llu samples not sent): end effector moved %.1f mm, "
          "at most %.1f mm off the path (goals: %.1f mm); largest goal step %.2f mm; modes %s; "
          "skill '%s'; "
          "switch latency %.0f us; largest goal step from a dropout to direct again %.3f "
          "skill units (sai-host)\n",
          drop_for, drop_t0, static_cast<unsigned long long>(dropped), m.drop_travel_m * 1e3,
          m.drop_path_error_max_m * 1e3, m.drop_goal_path_error_max_m * 1e3,
          m.goal_step_max_m * 1e3, ms.empty() ? "(no shared mode)" : ms.c_str(), m.skill.c_str(),
          m.switch_latency_max_us, m.switch_step_max);
    }
  }
  return 0;
}

int cmd_watch(Client& c, const Opts& o, bool record) {
  // record: the lines go to a temporary file beside FILE, which becomes FILE only when every
  // conversion and write succeeded (sai::io::AtomicFile); any failure exits 1, FILE untouched.
  std::optional<io::AtomicFile> out;
  if (record) {
    auto f = io::AtomicFile::create(o.pos);
    if (!f) return fail({ErrorCode::kIo, "saictl record: " + f.error().message});
    out = std::move(*f);
  }
  const double dur = o.duration.value_or(0.0);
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
                                               " could not be converted to JSON (" + st.ToString() +
                                               "); " + o.pos + " was not written"});
      }
      js += '\n';
      if (auto w = out->write(js); !w) {
        return fail({w.error().code,
                     "saictl record: " + w.error().message + "; " + o.pos + " was not written"});
      }
      continue;
    }
    const auto now = realtime::monotonic_ns();
    if (f->has_timing()) {
      const auto& ts = f->timing();
      std::printf(
          "timing: servo %llu cycles %llu overruns; planner %llu plans %llu failures; "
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
                    a.wrench_size() > 2 ? a.wrench(1) : 0.0,
                    a.wrench_size() > 2 ? a.wrench(2) : 0.0, a.plan_status().c_str(),
                    a.plan_failure().empty() ? "" : ", last failure ", a.plan_failure().c_str());
      }
    }
    std::fflush(stdout);
  }
  if (record) {
    if (auto done = out->commit(); !done) {
      return fail({done.error().code,
                   "saictl record: " + done.error().message + "; " + o.pos + " was not written"});
    }
    std::printf("recorded %llu telemetry frames to %s\n", static_cast<unsigned long long>(n),
                o.pos.c_str());
  }
  return 0;
}

// record start|stop|status, replay: requests to sai-host's recorder (issue 19 §1).
int print_record_status(const v1::RecordStatus& s, const char* what) {
  std::printf(
      "%s: %s %s: %llu messages, %llu chunks, %llu bytes, %llu dropped%s%s\n", what,
      s.recording() ? "recording" : "not recording", s.path().c_str(),
      static_cast<unsigned long long>(s.messages()), static_cast<unsigned long long>(s.chunks()),
      static_cast<unsigned long long>(s.bytes()), static_cast<unsigned long long>(s.dropped()),
      s.last_error().empty() ? "" : "; error: ", s.last_error().c_str());
  return 0;
}

int cmd_record_control(Client& c, const Opts& o) {
  v1::Frame f;
  auto* rc = f.mutable_record_control();
  const std::string& action = o.pos;
  if (action == "start") {
    if (o.mcap.empty()) {
      std::cerr << "saictl record start FILE.mcap\n";
      return 2;
    }
    rc->set_action(v1::RecordControl::START);
    rc->set_path(std::filesystem::absolute(o.mcap).string());
  } else {
    if (!o.mcap.empty()) {
      std::cerr << "saictl record " << action << " takes no file\n";
      return 2;
    }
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
  if (o.stop) {
    if (!o.pos.empty() || o.speed) {
      std::cerr << "saictl replay --stop takes no file and no --speed\n";
      return 2;
    }
    rp->set_stop(true);
  } else {
    if (o.pos.empty()) {
      std::cerr << "saictl replay FILE.mcap [--speed X] | saictl replay --stop\n";
      return 2;
    }
    rp->set_path(std::filesystem::absolute(o.pos).string());
    rp->set_speed(o.speed.value_or(1.0));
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
  const std::string arm = (o.arm.empty() ? c.welcome().arms(0) : o.arm);
  const double rate = o.rate.value_or(1000.0), dur = o.duration.value_or(5.0);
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
      if (a == nullptr || a->applied_seq() == last_applied || a->applied_sample_stamp_ns() == 0)
        continue;
      last_applied = a->applied_seq();
      lat_us.push_back(static_cast<double>(a->applied_stamp_ns() - a->applied_sample_stamp_ns()) *
                       1e-3);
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
      j->add_velocity(k == dof - 1 ? 0.05 * std::sin(static_cast<double>(t - t0) * 1e-9 * 2.0)
                                   : 0.0);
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
  const auto p = stats::summarize(lat_us);
  const std::uint64_t rt_recv = rt_frames - rt_frames0;
  (void)rt_recv;
  // Jog samples sai-rt accepted during the run (from its 1 Hz statistics; the first statistics
  // frame may come up to 1 s after the start, so samples before it are counted as sent-before).
  const std::uint64_t rt_jog = rt_jogs - rt_jogs0;
  const std::uint64_t errors = c.async_errors();
  if (o.json) {
    const nlohmann::ordered_json j{{"arm", arm},
                                   {"rate_hz", rate},
                                   {"duration_s", elapsed},
                                   {"sent", seq},
                                   {"error_replies", errors},
                                   {"rt_jogs_in_window", rt_jog},
                                   {"rt_seq_gaps", rt_gaps - rt_gaps0},
                                   {"late_sends", late},
                                   {"latency_n", p.n},
                                   {"latency_p50_us", p.p50},
                                   {"latency_p99_us", p.p99},
                                   {"latency_max_us", p.max}};
    std::cout << j.dump() << std::endl;
  } else {
    std::printf(
        "bench: %llu jog samples at %.0f Hz for %.2f s to arm %s: %llu error replies "
        "(%s); sai-rt accepted %llu jog samples after its first statistics frame, %llu "
        "frames lost by seq (host -> rt); %llu periods skipped by the sender (late)\n",
        static_cast<unsigned long long>(seq), rate, elapsed, arm.c_str(),
        static_cast<unsigned long long>(errors),
        c.last_async_error() ? client::describe(*c.last_async_error()).c_str() : "none",
        static_cast<unsigned long long>(rt_jog),
        static_cast<unsigned long long>(rt_gaps - rt_gaps0), static_cast<unsigned long long>(late));
    std::printf(
        "  end-to-end latency operator sample -> servo command applied: p50 %.0f us, p99 "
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
  CLI::App app{"saictl: the command-line operator client of sai-host (docs/protocol.md)", "saictl"};
  app.require_subcommand(1, 1);
  app.fallthrough();  // the connection options may also follow the command
  app.add_flag("--insecure", o.c.insecure, "no authentication (against sai-host --insecure)");
  app.add_option("--server-key", o.c.server_key_file,
                 "the server's public key file (default $SAI_KEYS_DIR/server.pub)");
  app.add_option("--key", o.c.key_file, "your secret key file (default $SAI_KEYS_DIR/client.key)");
  app.add_option("--connect", o.c.endpoint, "sai-host's request address; telemetry on port + 1")
      ->capture_default_str();
  app.add_option("--name", o.c.name, "this client's session name")->capture_default_str();

  const auto arm_opt = [&](CLI::App* sub, const std::string& what) {
    sub->add_option("--arm", o.arm, what);
  };
  auto* status = app.add_subcommand("status", "robot, lease and session state");
  status->add_flag("--json", o.json, "the Status message as JSON");
  auto* lease = app.add_subcommand("lease", "take the control lease, keep it, then release it");
  lease->add_option("--hold", o.hold, "seconds to keep it (default 0)")
      ->check(sai::cli::non_negative());
  auto* goal = app.add_subcommand(
      "goal", "send an end-effector goal and keep the lease until reached (5 mm)");
  goal->add_option("pose", o.pos, "X,Y,Z[,QW,QX,QY,QZ] in the world frame (m)")->required();
  arm_opt(goal, "arm (default the first)");
  goal->add_option("--wait", o.wait, "give up after S s (default 10)")
      ->check(sai::cli::non_negative());
  auto* jog = app.add_subcommand("jog", "joint-velocity jog");
  jog->add_option("velocities", o.pos, "V1,...,Vn (rad/s)")->required();
  arm_opt(jog, "arm (default the first)");
  jog->add_option("--duration", o.duration, "seconds (default 1)")->check(sai::cli::non_negative());
  jog->add_option("--rate", o.rate, "samples per second (default 100)")
      ->check(sai::cli::positive());
  auto* estop = app.add_subcommand(
      "estop",
      "latch the e-stop and wait until sai-rt's state shows the latch on every arm; "
      "exits 1 if that is not confirmed in time");
  estop->add_option("--timeout-ms", o.timeout_ms, "confirmation timeout, (0, 60000] (default 250)")
      ->check(sai::cli::finite());
  app.add_subcommand("reset", "clear the e-stop (takes the lease); never re-drives an old goal");
  auto* tare = app.add_subcommand(
      "tare", "zero the held mass at the wrist (ArmState.held_mass_g); takes the lease");
  arm_opt(tare, "arm (default: every arm with an F/T sensor)");
  auto* cancel = app.add_subcommand("cancel", "cancel an arm's goal; the arm holds");
  arm_opt(cancel, "arm (default: every arm)");
  auto* stream = app.add_subcommand(
      "stream",
      "play a teleop trajectory at its recorded timing: a letters2d letter (A..Z or its CSV) "
      "mapped onto a workspace plane, or a CSV t,x,y,z; prints tracking error and latency");
  stream->add_option("trajectory", o.pos, "FILE.csv or a letter A..Z")->required();
  arm_opt(stream, "arm (default the first)");
  stream->add_option("--plane", o.plane, "workspace plane of the letter's x,y")
      ->capture_default_str();
  stream->add_option("--scale", o.scale, "m per letter unit (default 0.01: 1 unit = 1 cm)")
      ->check(sai::cli::positive());
  stream->add_option("--center", o.center,
                     "X,Y,Z of the letter origin (default: the current end effector)");
  stream->add_option("--demo", o.demo, "which demonstration of the letter (0-based)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  stream->add_option("--rate", o.rate, "samples per second (default 100)")
      ->check(sai::cli::positive());
  stream->add_option("--settle", o.settle, "seconds holding the last sample (default 1)")
      ->check(sai::cli::non_negative());
  stream->add_flag("--shared", o.shared,
                   "MODE_SHARED (sai-host --skills) while it plays, in the letter's frame (CSV "
                   "t,x,y,z: world frame in cm)");
  stream->add_option("--drop-at", o.drop_at, "send nothing from fraction F of the trajectory ...")
      ->check(sai::cli::finite());
  stream->add_option("--drop-for", o.drop_for, "... for S seconds (a simulated network dropout)")
      ->check(sai::cli::finite());
  stream->add_option("--data-dir", o.data_dir,
                     "folder holding letters2d/ (default $SAI_DATA_DIR, then "
                     "<prefix>/share/sai/data)");
  stream->add_flag("--json", o.json, "the report as one JSON object");
  auto* watch = app.add_subcommand("watch", "print telemetry (10 Hz)");
  watch->add_option("--duration", o.duration, "seconds (default 0: until SIGINT)")
      ->check(sai::cli::finite());
  auto* record = app.add_subcommand(
      "record",
      "record FILE: write telemetry to FILE (JSON lines; FILE appears only when every "
      "write succeeded). record start FILE.mcap | stop | status: an MCAP recording of "
      "everything sai-host relays, written by sai-host (docs/recording.md)");
  record->add_option("what", o.pos, "FILE, or start | stop | status")->required();
  record->add_option("mcap", o.mcap, "FILE.mcap (after start)");
  record->add_option("--duration", o.duration, "seconds (default 0: until SIGINT)")
      ->check(sai::cli::finite());
  auto* bench = app.add_subcommand(
      "bench",
      "stream jog samples: end-to-end latency (sample sent -> servo command applied, by "
      "sequence number) and loss");
  arm_opt(bench, "arm (default the first)");
  bench->add_option("--rate", o.rate, "samples per second (default 1000)")
      ->check(sai::cli::positive());
  bench->add_option("--duration", o.duration, "seconds (default 5)")
      ->check(sai::cli::non_negative());
  bench->add_flag("--json", o.json, "the report as one JSON object");
  auto* replay = app.add_subcommand(
      "replay",
      "re-publish an MCAP recording as live telemetry (observers see it as live; "
      "takes the lease); replay --stop ends one");
  replay->add_option("file", o.pos, "FILE.mcap");
  replay->add_option("--speed", o.speed, "playback speed (default 1)")->check(sai::cli::positive());
  replay->add_flag("--stop", o.stop, "stop the replay in progress");
  auto* keygen = app.add_subcommand(
      "keygen",
      "write a CURVE key pair PREFIX.key (mode 0600) / PREFIX.pub. Clients that may "
      "operate: KEYS/clients/operators/NAME; watch-only: KEYS/clients/observers/NAME");
  keygen->add_option("prefix", o.pos, "PREFIX")->required();
  keygen->add_flag("--force", o.force, "replace an existing pair");
  // saictl pour (issue 16 §3): tools/saictl_pour.cpp.
  sai::saictl::PourOptions pour_opts;
  sai::saictl::add_pour_subcommand(app, pour_opts);
  // web-token: an operator token for the browser console (issue 19 §3, docs/web.md).
  std::string web_keys;
  double web_ttl = 8 * 3600.0;
  int web_port = 0;
  auto* web_token = app.add_subcommand(
      "web-token",
      "make an operator token for sai-host's web console from KEYS/server.key (only who can read "
      "it can); prints the token, or with --port the console URL carrying it");
  web_token->add_option("--keys", web_keys,
                        "sai-host's key folder (default $SAI_KEYS_DIR, else "
                        "~/.config/sai/keys)");
  web_token->add_option("--ttl", web_ttl, "seconds the token stays valid, (0, 2592000]")
      ->check(sai::cli::positive())
      ->capture_default_str();
  web_token->add_option("--port", web_port, "sai-host's --web-port: print the URL to open")
      ->check(CLI::Range(1, 65535));
  web_token->add_flag("--json", o.json, "{token, expires_s, session, url}");
  if (auto rc = sai::cli::parse(app, argc, argv)) return *rc;
  o.command = app.get_subcommands().front()->get_name();
  if (o.command == "keygen") {
    auto kp = proto::generate_curve_keypair();
    if (!kp) return fail(kp.error());
    auto w = proto::write_curve_keypair(*kp, o.pos, o.force);
    if (!w) return fail(w.error());
    std::printf("wrote %s.key (secret) and %s.pub: %s\n", o.pos.c_str(), o.pos.c_str(),
                kp->public_key.c_str());
    return 0;
  }
  if (o.command == "web-token") {
    std::filesystem::path dir = web_keys;
    if (dir.empty()) {
      auto d = proto::default_keys_dir();
      if (!d) return fail(d.error());
      dir = *d;
    }
    auto sec = proto::read_curve_secret_key(dir / "server.key");
    if (!sec) return fail(sec.error());
    auto secret = proto::web_token_secret(*sec);
    if (!secret) return fail(secret.error());
    auto t = proto::make_web_token(*secret, static_cast<std::int64_t>(std::time(nullptr)), web_ttl);
    if (!t) return fail(t.error());
    const std::string url =
        web_port > 0 ? "http://127.0.0.1:" + std::to_string(web_port) + "/#token=" + t->text : "";
    if (o.json) {
      nlohmann::ordered_json j{
          {"token", t->text}, {"expires_s", t->expires_s}, {"session", "web:" + t->nonce}};
      if (!url.empty()) j["url"] = url;
      std::cout << j.dump() << std::endl;
    } else {
      std::cout << (url.empty() ? t->text : url) << std::endl;
    }
    return 0;
  }
  const bool record_control =
      o.command == "record" && (o.pos == "start" || o.pos == "stop" || o.pos == "status");
  if (o.command == "status" || o.command == "watch" ||
      (o.command == "record" && (!record_control || o.pos == "status"))) {
    o.c.role = v1::ROLE_OBSERVER;
  }
  if (o.command == "stream") {  // a missing letter or file fails before any connection
    config::set_data_dir_override(o.data_dir);
    auto f = client::trajectory_file(o.pos);
    if (!f) return fail(f.error());
    o.pos = f->string();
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
  if (o.command == "record") {
    if (!o.mcap.empty()) {
      std::cerr
          << "saictl: record takes one FILE (JSON lines), or start FILE.mcap | stop | status\n";
      return 2;
    }
    return cmd_watch(cl, o, true);
  }
  if (o.command == "replay") return cmd_replay(cl, o);
  if (o.command == "bench") return cmd_bench(cl, o);
  if (o.command == "pour") return sai::saictl::run_pour(cl, pour_opts, g_stop);
  v1::Frame f;
  if (o.command == "estop") {
    // sai-host answers only once sai-rt's state shows the latch on every arm.
    const double timeout_ms = o.timeout_ms.value_or(250.0);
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
    f.mutable_cancel_goal()->set_arm(o.arm);
    auto r = cl.simple(f);
    if (!r) return fail(r.error());
    std::printf("goal cancelled\n");
    return 0;
  }
  if (o.command == "tare") {
    f.mutable_tare()->set_arm(o.arm);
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
