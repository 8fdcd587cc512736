// PourPlant: what PourEnv drives - the source held at a pivot and tilted, the receiver weighed by
// a filtered force sensor, the liquid's mass per container. Two implementations: RRS-PL (the
// particle simulation, PourScene, wrapped in pour_env.cpp) and the reduced-order model
// (sim/pour/rom.hpp), so that a policy trained on one is evaluated on the other unchanged.
#pragma once

#include <functional>
#include <memory>

#include <Eigen/Core>

#include "shared/error.hpp"
#include "sim/pour/pour_scene.hpp"

namespace sai::sim::pour {

struct PlantMasses {
  double source_g = 0.0;
  double receiver_g = 0.0;
  double spilled_g = 0.0;    // everything not in a container, liquid in flight included
  double in_flight_g = 0.0;  // of spilled_g: still falling (the ROM; 0 for RRS-PL)
};

class PourPlant {
 public:
  virtual ~PourPlant() = default;
  // Advance by `duration`, moving the source linearly to the given pivot and tilt.
  virtual void advance(double duration, const Eigen::Vector3d& pivot, double tilt_rad) = 0;
  virtual double measured_receiver_g() const = 0;  // filtered sensor, g
  virtual double tilt() const = 0;
  virtual Eigen::Vector3d pivot() const = 0;
  virtual bool containers_collide() const = 0;
  virtual PlantMasses masses() const = 0;
  virtual double initial_g() const = 0;
  virtual double time() const = 0;
  virtual const SceneConfig& config() const = 0;
};

// Builds a plant for one episode (the liquid is already domain-randomised).
using PlantFactory = std::function<Result<std::unique_ptr<PourPlant>>(
    const SceneConfig&, const liquid::LiquidProfile&)>;

// RRS-PL: the particle scene behind the PourPlant interface.
PlantFactory rrs_pl_plant();

}  // namespace sai::sim::pour
