// Evaluation of a pouring controller (issue 15 §6): `sai-train eval`. Each pour: a liquid of the
// list (as profiled, no randomisation), a target, a source container drawn from the list with
// diameter and depth scaled by U[1 - s, 1 + s], a seed; the controller (host/pour) drives
// PourEnv's action handler on RRS-PL (default) or on the ROM. Per (liquid, target): mean |error|
// and its std, spill, pour time (episode length); over the run: mean |error| of every pour.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "host/pour/controllers.hpp"
#include "sim/pour/pour_env.hpp"
#include "sim/pour/rom.hpp"

namespace sai::sim::train {

struct EvalOptions {
  std::string controller = "policy";
  const host::pour::PolicyFile* policy = nullptr;
  std::vector<std::string> liquids{"water"};
  std::vector<double> targets{100.0};
  int pours = 10;
  std::uint64_t seed = 1;
  std::vector<std::string> containers{"cup", "mug"};
  double container_scale = 0.1;
  std::string receiver = "bowl";
  const pour::RomTable* rom = nullptr;  // set: evaluate on the ROM instead of RRS-PL
  pour::EnvConfig env;                  // handler limits, episode length, scene (solver threads)
  host::pour::BaselineParams baseline;
  std::filesystem::path config_dir = "config";
  std::function<void(const std::string&)> progress;  // one line per pour
  // Set: a CSV of every control step of every pour (diagnosis: weight, true mass, in flight,
  // tilt, command), written atomically at the end.
  std::filesystem::path trace_csv;
};

struct EvalPour {
  std::string liquid, container;
  double target_g = 0.0, measured_g = 0.0, error_g = 0.0, spill_g = 0.0, pour_s = 0.0;
  bool collision = false;
};

struct EvalRow {
  std::string liquid, controller;
  double target_g = 0.0, mean_abs_error_g = 0.0, std_g = 0.0, spill_g = 0.0, pour_s = 0.0;
  int pours = 0;
};

struct EvalResult {
  std::vector<EvalRow> rows;
  std::vector<EvalPour> pours;
  double mean_abs_error_g = 0.0, spill_g = 0.0;
  double wall_s = 0.0;
};

Result<EvalResult> evaluate(const EvalOptions& options);

}  // namespace sai::sim::train
