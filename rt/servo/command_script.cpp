#include "rt/servo/command_script.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

namespace sai::rt {

Result<CommandScript> CommandScript::from_csv(const std::filesystem::path& file, int dof) {
  std::ifstream is(file);
  if (!is) {
    return make_error(ErrorCode::kNotFound, "command script '" + file.string() +
                                                "' cannot be opened; pass an existing "
                                                "CSV with header t,v0,...,v" +
                                                std::to_string(dof - 1) + " or 'demo'");
  }
  CommandScript s;
  s.dof_ = dof;
  std::string line;
  std::getline(is, line);
  int lineno = 1;
  while (std::getline(is, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> vals;
    while (std::getline(ss, cell, ',')) {
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || !std::isfinite(v)) {
        return make_error(ErrorCode::kParse, file.string() + ":" + std::to_string(lineno) + ": '" +
                                                 cell + "' is not a finite number");
      }
      vals.push_back(v);
    }
    if (static_cast<int>(vals.size()) != dof + 1) {
      return make_error(ErrorCode::kParse, file.string() + ":" + std::to_string(lineno) +
                                               ": expected " + std::to_string(dof + 1) +
                                               " columns (t + " + std::to_string(dof) +
                                               " velocities), got " + std::to_string(vals.size()));
    }
    if (!s.times_.empty() && vals[0] <= s.times_.back()) {
      return make_error(ErrorCode::kParse,
                        file.string() + ":" + std::to_string(lineno) + ": times must increase");
    }
    hal::JointArray row{};
    for (int j = 0; j < dof; ++j)
      row[static_cast<std::size_t>(j)] = vals[static_cast<std::size_t>(j + 1)];
    s.times_.push_back(vals[0]);
    s.rows_.push_back(row);
  }
  if (s.times_.empty()) {
    return make_error(ErrorCode::kParse, file.string() + ": no keyframes");
  }
  return s;
}

CommandScript CommandScript::demo(const robot::ArmModel& arm) {
  CommandScript s;
  s.dof_ = arm.chain.dof();
  constexpr double kDuration = 60.0;
  constexpr double kStep = 0.02;
  for (double t = 0.0; t <= kDuration + 1e-9; t += kStep) {
    hal::JointArray row{};
    const double ramp = std::min(1.0, t / 1.0);
    for (int j = 0; j < s.dof_; ++j) {
      const double amp = 0.4 * arm.limits[static_cast<std::size_t>(j)].vel_max * ramp;
      const double f = 0.25 + 0.05 * j;  // Hz
      row[static_cast<std::size_t>(j)] = amp * std::sin(2.0 * std::numbers::pi * f * t);
    }
    s.times_.push_back(t);
    s.rows_.push_back(row);
  }
  return s;
}

void CommandScript::velocity_at(double t, hal::JointArray& out) const {
  out.fill(0.0);
  if (times_.empty()) return;
  if (t <= times_.front()) {
    out = rows_.front();
    return;
  }
  if (t >= times_.back()) {
    out = rows_.back();
    return;
  }
  const auto it = std::upper_bound(times_.begin(), times_.end(), t);
  const auto i = static_cast<std::size_t>(it - times_.begin());
  const double w = (t - times_[i - 1]) / (times_[i] - times_[i - 1]);
  for (int j = 0; j < dof_; ++j) {
    const auto k = static_cast<std::size_t>(j);
    out[k] = (1.0 - w) * rows_[i - 1][k] + w * rows_[i][k];
  }
}

}  // namespace sai::rt
