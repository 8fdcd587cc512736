#include "tools/saictl_pour.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <vector>

#include <Eigen/Geometry>

#include "shared/cli/cli.hpp"
#include "shared/io/atomic_file.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/stats/percentile.hpp"

namespace sai::saictl {

namespace {

int refuse(const std::string& what) {
  std::cerr << "saictl pour: " << what << "\n";
  return 1;
}

std::optional<std::vector<double>> parse_xyz(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    char* end = nullptr;
    const double d = std::strtod(cell.c_str(), &end);
    if (end == cell.c_str() || *end != '\0' || !std::isfinite(d)) return std::nullopt;
    v.push_back(d);
  }
  if (v.size() != 3) return std::nullopt;
  return v;
}

Eigen::Quaterniond orientation(const v1::Pose& p) {
  return Eigen::Quaterniond(p.orientation().w(), p.orientation().x(), p.orientation().y(),
                            p.orientation().z())
      .normalized();
}

// The state stream of one arm during a pour, as CSV rows.
class Trace {
 public:
  void add(double t_s, const std::string& phase, const v1::ArmState& a) {
    if (a.cycle() == last_cycle_ && rows_ > 0) return;
    last_cycle_ = a.cycle();
    const Eigen::Quaterniond ee = orientation(a.ee_pose());
    if (rows_ == 0) {
      start_ = ee;
      out_ << "t_s,phase,goal_active,goal_tilt_rad,tilt_rad,held_mass_g,flow_gps,twin_poured_g,"
              "twin_spilled_g,liquid_realtime_factor,ee_x,ee_y,ee_z,ee_qw,ee_qx,ee_qy,ee_qz";
      for (int j = 0; j < a.velocity_size(); ++j) out_ << ",v" << j;
      for (int j = 0; j < a.command_size(); ++j) out_ << ",cmd" << j;
      out_ << "\n";
    }
    const double goal_tilt =
        a.goal_active() ? start_.angularDistance(orientation(a.goal())) : std::nan("");
    char buf[256];
    std::snprintf(buf, sizeof buf, "%.4f,%s,%d,%.5f,%.5f,%.3f,%.3f,%.3f,%.3f,%.3f", t_s,
                  phase.c_str(), a.goal_active() ? 1 : 0, goal_tilt, start_.angularDistance(ee),
                  a.held_mass_g(), a.flow_gps(), a.has_twin_poured_g() ? a.twin_poured_g() : NAN,
                  a.has_twin_spilled_g() ? a.twin_spilled_g() : NAN, a.liquid_realtime_factor());
    out_ << buf;
    std::snprintf(buf, sizeof buf, ",%.5f,%.5f,%.5f,%.6f,%.6f,%.6f,%.6f",
                  a.ee_pose().position().x(), a.ee_pose().position().y(),
                  a.ee_pose().position().z(), ee.w(), ee.x(), ee.y(), ee.z());
    out_ << buf;
    for (double v : a.velocity()) out_ << "," << v;
    for (double v : a.command()) out_ << "," << v;
    out_ << "\n";
    ++rows_;
  }
  std::string text() const { return out_.str(); }

 private:
  std::ostringstream out_;
  Eigen::Quaterniond start_ = Eigen::Quaterniond::Identity();
  std::uint64_t last_cycle_ = 0;
  std::size_t rows_ = 0;
};

}  // namespace

CLI::App* add_pour_subcommand(CLI::App& app, PourOptions& o) {
  auto* p = app.add_subcommand(
      "pour",
      "pour TARGET g of a liquid with sai-host's pour task and wait for the end (Ctrl-C cancels: "
      "the cup tilts back and the arm holds); prints measured, error, spilled, duration");
  p->add_option("--liquid", o.liquid, "liquid profile (config/liquids/NAME.yaml)")->required();
  p->add_option("--target", o.target_g, "grams to pour, (0, 1000]")
      ->required()
      ->check(sai::cli::positive());
  p->add_option("--controller", o.controller, "policy, pd, open_loop, regulator or flow")
      ->capture_default_str();
  p->add_option("--policy", o.policy,
                "--controller policy: policy file on sai-host's machine (default: the shipped "
                "config/policies/pournet.policy)");
  p->add_option("--container", o.container, "the held container (default cup)");
  p->add_option("--arm", o.arm, "arm (default: the one with the wrist F/T sensor)");
  p->add_option("--receiver", o.receiver,
                "X,Y,Z of the receiving container's base centre (default: sai-host's pour.yaml "
                "placement ahead of the cup)");
  p->add_option("--timeout", o.timeout_s, "give up (and cancel) after S s")
      ->check(sai::cli::positive())
      ->capture_default_str();
  p->add_flag("--cancel", o.cancel, "only cancel the running pour");
  p->add_flag("--json", o.json, "print the result as one JSON object");
  p->add_option("--trace", o.trace,
                "write the arm's state stream during the pour to this CSV file (goal and measured "
                "tilt, joint velocities and commands, weight, twin truth)");
  return p;
}

int run_pour(client::Client& c, const PourOptions& o, const std::atomic<bool>& stop) {
  if (auto l = c.acquire_lease(); !l) return refuse(l.error().message);
  if (o.cancel) {
    v1::Frame f;
    f.mutable_pour_cancel()->set_arm(o.arm);
    auto r = c.simple(f);
    if (!r) return refuse(r.error().message);
    std::printf("pour cancel sent\n");
    return 0;
  }
  // As `saictl goal`: an arm holding after an earlier lease ended (user-hold, stale-command) is
  // reset first; an e-stop or a fault is never cleared here (the request is then refused).
  if (auto rs = c.latest_state(300)) {
    for (const auto& a : rs->arms()) {
      if ((o.arm.empty() || a.arm() == o.arm) && a.state() == v1::SAFETY_HOLD &&
          !a.estop_latched() && (a.reason() == "user-hold" || a.reason() == "stale-command")) {
        v1::Frame rf;
        rf.mutable_reset();
        (void)c.simple(rf);
        // Wait (bounded) until sai-rt's state shows it left the hold.
        const std::int64_t end = realtime::monotonic_ns() + 3'000'000'000;
        while (realtime::monotonic_ns() < end) {
          auto s2 = c.latest_state(100);
          if (!s2) continue;
          bool holding = false;
          for (const auto& b : s2->arms()) {
            holding = holding || (b.arm() == a.arm() && b.state() == v1::SAFETY_HOLD);
          }
          if (!holding) break;
        }
        break;
      }
    }
  }
  v1::Frame f;
  auto* pr = f.mutable_pour_request();
  pr->set_arm(o.arm);
  pr->set_liquid(o.liquid);
  pr->set_target_g(o.target_g);
  pr->set_controller(o.controller);
  pr->set_policy(o.policy);
  pr->set_container(o.container);
  if (!o.receiver.empty()) {
    auto v = parse_xyz(o.receiver);
    if (!v) {
      std::cerr << "saictl pour: --receiver '" << o.receiver << "' is not X,Y,Z (finite, m)\n";
      return 2;
    }
    auto* pos = pr->mutable_receiver()->mutable_position();
    pos->set_x((*v)[0]);
    pos->set_y((*v)[1]);
    pos->set_z((*v)[2]);
    pr->mutable_receiver()->mutable_orientation()->set_w(1.0);
  }
  auto r = c.request(f);
  if (!r) return refuse(r.error().message);
  if (r->has_error()) return refuse("refused: " + client::describe(r->error()));
  // "pour N: ...": the id of our task.
  unsigned long long id = 0;
  if (std::sscanf(r->ok().detail().c_str(), "pour %llu:", &id) != 1) {
    return refuse("unexpected reply '" + r->ok().detail() + "'");
  }
  if (!o.json) std::printf("%s\n", r->ok().detail().c_str());
  const std::int64_t t0 = realtime::monotonic_ns();
  // Renew well inside the lease timeout (any accepted request renews it).
  constexpr std::int64_t kRenewNs = 250'000'000;
  std::int64_t next_renew = t0 + kRenewNs;
  bool cancelled = false, timed_out = false;
  std::optional<v1::PourStatus> last;
  std::string shown_phase;
  std::vector<double> rtf;  // ArmState.liquid_realtime_factor while the task is active
  Trace trace;
  while (true) {
    const std::int64_t now = realtime::monotonic_ns();
    if (!cancelled && (stop.load() || now - t0 > static_cast<std::int64_t>(o.timeout_s * 1e9))) {
      timed_out = !stop.load();
      v1::Frame cf;
      cf.mutable_pour_cancel()->set_arm(o.arm);
      auto cr = c.request(cf);
      if (!cr || cr->has_error()) {
        std::cerr << "saictl pour: cancel refused: "
                  << (cr ? client::describe(cr->error()) : cr.error().message) << "\n";
      }
      cancelled = true;
    }
    if (cancelled && now - t0 > static_cast<std::int64_t>((o.timeout_s + 30.0) * 1e9)) {
      return refuse("no final PourStatus within 30 s after the cancel");
    }
    if (now >= next_renew) {
      v1::Frame lf;
      lf.mutable_lease()->set_action(v1::LeaseRequest::RENEW);
      (void)c.request(lf);  // a failure shows in the task's phase (lease-lost)
      next_renew = now + kRenewNs;
    }
    auto t = c.next_telemetry(100);
    if (t && t->has_robot_state() && last && last->active()) {
      for (const auto& a : t->robot_state().arms()) {
        if (a.arm() != last->arm()) continue;
        if (a.liquid_realtime_factor() > 0.0) rtf.push_back(a.liquid_realtime_factor());
        if (!o.trace.empty()) {
          trace.add(static_cast<double>(now - t0) * 1e-9, last->phase(), a);
        }
      }
    }
    if (!t || !t->has_pour_status() || t->pour_status().pour_id() != id) continue;
    last = t->pour_status();
    if (!o.json && last->phase() != shown_phase) {
      std::printf("  %6.2f s  %-9s  measured %6.1f g  tilt %5.2f rad\n", last->elapsed_s(),
                  last->phase().c_str(), last->measured_g(), last->tilt_rad());
      std::fflush(stdout);
      shown_phase = last->phase();
    }
    if (!last->active()) break;
  }
  const v1::PourStatus& s = *last;
  if (!o.trace.empty()) {
    if (auto w = io::write_file_atomic(o.trace, trace.text()); !w) {
      std::cerr << "saictl pour: --trace " << o.trace << ": " << w.error().message << "\n";
    }
  }
  std::sort(rtf.begin(), rtf.end());
  if (o.json) {
    nlohmann::json j;
    j["measured_g"] = s.measured_g();
    j["target_g"] = s.target_g();
    j["error_g"] = s.error_g();
    j["spilled_g"] = s.has_spilled_g() ? nlohmann::json(s.spilled_g()) : nlohmann::json(nullptr);
    j["poured_truth_g"] =
        s.has_poured_truth_g() ? nlohmann::json(s.poured_truth_g()) : nlohmann::json(nullptr);
    j["duration_s"] = s.elapsed_s();
    j["pour_s"] = s.pour_s();
    j["controller"] = s.controller();
    j["policy_id"] = s.policy_id();
    j["liquid"] = s.liquid();
    j["final_phase"] = s.phase();
    j["reason"] = s.reason();
    j["liquid_realtime_factor"] =
        rtf.empty() ? nlohmann::json(nullptr) : nlohmann::json(stats::percentile(rtf, 50.0));
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf(
        "pour %s%s: measured %.1f g (target %.1f g, error %+.1f g), spilled %s, "
        "pour %.1f s, total %.1f s, controller %s%s\n",
        s.phase().c_str(), s.reason().empty() ? "" : (" (" + s.reason() + ")").c_str(),
        s.measured_g(), s.target_g(), s.error_g(),
        s.has_spilled_g() ? (std::to_string(s.spilled_g()).substr(0, 6) + " g (twin)").c_str()
                          : "unknown",
        s.pour_s(), s.elapsed_s(), s.controller().c_str(),
        s.policy_id().empty() ? "" : (" " + s.policy_id()).c_str());
  }
  if (!rtf.empty() && stats::percentile(rtf, 50.0) < 0.9) {
    std::cerr << "saictl pour: warning: the twin's liquid ran at " << stats::percentile(rtf, 50.0)
              << "x real time (median): the arm moved faster than the liquid was simulated, so the "
                 "weight and the spill are not physical (docs/pouring.md \"Results\")\n";
  }
  if (timed_out) std::cerr << "saictl pour: timed out after " << o.timeout_s << " s\n";
  return s.phase() == "done" ? 0 : 1;
}

}  // namespace sai::saictl
