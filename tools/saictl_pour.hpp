// `saictl pour` (issue 16 §3): asks sai-host's pour task for target_g of a liquid, follows its
// PourStatus telemetry to the end (renewing the lease; Ctrl-C cancels the pour: the cup tilts back
// and the arm holds), then prints measured weight, error, spill (the twin's ground truth, when on
// the twin) and duration; --json prints them as one object (nlohmann-json) with the keys
// measured_g, target_g, error_g, spilled_g (null when unknown), duration_s, controller,
// final_phase (and pour_s, reason, liquid, policy_id, poured_truth_g, liquid_realtime_factor:
// the median of the arm's ArmState.liquid_realtime_factor while the task was active, null when no
// twin liquid; below 0.9 a warning on stderr says the figures are not physical). --trace FILE
// writes the arm's state stream during the pour as CSV (written atomically at the end): time,
// phase, goal and measured tilt (from the goal and end-effector orientations, against the first
// state's), joint velocities and commands, wrist weight, the twin's ground truth: the data behind
// the commanded-vs-achieved tilt speed of docs/pouring.md. Exit codes: 0 the pour ended `done`; 1
// refused, cancelled, aborted or timed out; 2 bad arguments.
#pragma once

#include <atomic>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "tools/client/sai_client.hpp"

namespace sai::saictl {

struct PourOptions {
  std::string liquid;
  double target_g = 0.0;
  std::string controller = "pd";
  std::string policy;
  std::string container;
  std::string arm;
  std::string receiver;  // X,Y,Z
  double timeout_s = 180.0;
  bool cancel = false;
  bool json = false;
  std::string trace;  // CSV of the state stream during the pour ("" = none)
};

CLI::App* add_pour_subcommand(CLI::App& app, PourOptions& o);
// `stop`: set by SIGINT/SIGTERM (cancels the pour).
int run_pour(client::Client& c, const PourOptions& o, const std::atomic<bool>& stop);

}  // namespace sai::saictl
