// The planned horizon on the wire (issue 19 §2): PlannedHorizon (rt/plan/plan_horizon.hpp, what
// a planner thread queues) -> sai.v1.PlanHorizon (what the comms thread publishes). Clearances
// are written only when the horizon has them (finite), so the frame always passes the host's
// finite-number check.
#pragma once

#include <string>

#include "rt/plan/plan_horizon.hpp"
#include "sai/v1/sai.pb.h"

namespace sai::rt {

void horizon_to_wire(const PlannedHorizon& h, const std::string& arm, const char* planner,
                     v1::PlanHorizon& out);

}  // namespace sai::rt
