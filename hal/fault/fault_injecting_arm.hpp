// FaultInjectingArm: a hal::Arm in front of another (the sim or mock backend) that plays a fault
// schedule (hal/fault/fault_schedule.hpp) into its reads and writes: read_error, frozen_encoder,
// nan_sensor, write_dropped. The inner arm keeps running underneath (its plant still advances
// while reads fail or are frozen), so the twin shows what the real arm would have done. It sets
// the arm's FaultTrigger on the first non-zero velocity command. RT-safe: read()/write() only
// look at a fixed vector and an atomic; no allocation, no locks.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "hal/arm.hpp"
#include "hal/fault/fault_schedule.hpp"

namespace sai::hal::fault {

class FaultInjectingArm : public hal::Arm {
 public:
  using Clock = std::function<std::int64_t()>;
  // `specs`: this arm's HAL faults (planner_fail specs are ignored here). `clock`: the time the
  // windows are played against (default CLOCK_MONOTONIC, as the servo's).
  FaultInjectingArm(std::unique_ptr<hal::Arm> inner, const std::vector<FaultSpec>& specs,
                    FaultTrigger& trigger, Clock clock = {});

  int dof() const override { return inner_->dof(); }
  hal::HalStatus read(hal::ArmState& out) noexcept override;
  hal::HalStatus write(const hal::JointVelocityCommand& cmd) noexcept override;
  hal::HalStatus enable() noexcept override { return inner_->enable(); }
  hal::HalStatus disable() noexcept override { return inner_->disable(); }
  void request_stop(hal::StopRequest request) noexcept override { inner_->request_stop(request); }
  std::string describe_fault(std::uint32_t code) const override {
    return inner_->describe_fault(code);
  }

  hal::Arm& inner() { return *inner_; }

 private:
  bool active(FaultKind k, std::int64_t now_ns) const noexcept {
    return FaultTrigger::active(windows_, k, trigger_.t0(), now_ns);
  }

  std::unique_ptr<hal::Arm> inner_;
  std::vector<FaultWindow> windows_;
  FaultTrigger& trigger_;
  Clock clock_;
  hal::ArmState last_{};     // last sample passed through (the frozen encoder repeats it)
  hal::ArmState scratch_{};  // reads during a read error
};

}  // namespace sai::hal::fault
