// Registers the `sim` HAL backend (the digital twin's arm and wrist F/T sensor) with the HAL
// registry. Built into the object library sai_sim_backend, so that a binary linking it (sai-rt)
// gets the backend without including sim/ headers.
//
// Options (hal::ArmBackendConfig::options, from sai-rt's --liquid / --container / --fill-g):
//   liquid      profile name (config/liquids/<name>.yaml): the arm with the wrist F/T sensor holds
//               a container with that liquid in it (liquid_twin.hpp)
//   container   held container (config/containers/<name>.yaml), default "cup"
//   fill-g      liquid in it at start, g (default 250)
//   liquid-model  pbf (RRS-PL particles, default) or rom (reduced-order model, coefficients of
//               the liquid from train/rom.yaml in the config dir)
//   config-dir  where liquids/ and containers/ are (default: the config search path)
#include <cmath>
#include <cstdlib>

#include "hal/registry.hpp"
#include "shared/config/search_path.hpp"
#include "sim/arm/sim_arm.hpp"
#include "sim/arm/sim_ft_sensor.hpp"
#include "sim/backend/liquid_twin.hpp"

namespace sai::sim {
namespace {

// The wrist sensor with the held container: owns the twin, which stops before the sensor goes.
class LiquidFtSensor : public hal::FtSensor {
 public:
  explicit LiquidFtSensor(std::unique_ptr<SimFtSensor> sensor) : sensor_(std::move(sensor)) {}
  ~LiquidFtSensor() override { twin_.reset(); }
  hal::HalStatus read(hal::WrenchSample& out) noexcept override { return sensor_->read(out); }
  SimFtSensor& sensor() { return *sensor_; }
  void set_twin(std::unique_ptr<LiquidTwin> twin) { twin_ = std::move(twin); }
  LiquidTwin* twin() { return twin_.get(); }

 private:
  std::unique_ptr<SimFtSensor> sensor_;
  std::unique_ptr<LiquidTwin> twin_;
};

Result<double> parse_grams(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end == nullptr || *end != '\0' || !std::isfinite(v)) {
    return make_error(ErrorCode::kInvalidArgument, "--fill-g '" + s + "' is not a number");
  }
  return v;
}

Result<hal::ArmBackend> make_sim(const hal::ArmBackendConfig& c) {
  for (const auto& [key, value] : c.options) {
    if (key != "liquid" && key != "container" && key != "fill-g" && key != "config-dir" &&
        key != "liquid-model") {
      return make_error(ErrorCode::kInvalidArgument,
                        "sim backend: unknown option '" + key +
                            "' (known: liquid, container, fill-g, liquid-model, config-dir)");
    }
  }
  const bool liquid = c.options.contains("liquid");
  if (!liquid && (c.options.contains("container") || c.options.contains("fill-g") ||
                  c.options.contains("liquid-model"))) {
    return make_error(ErrorCode::kInvalidArgument,
                      "--container, --fill-g and --liquid-model need --liquid NAME (the liquid in "
                      "the container)");
  }
  LiquidModel model = LiquidModel::kPbf;
  if (auto m = c.options.find("liquid-model"); m != c.options.end()) {
    if (m->second == "rom") {
      model = LiquidModel::kRom;
    } else if (m->second != "pbf") {
      return make_error(ErrorCode::kInvalidArgument,
                        "--liquid-model '" + m->second + "': expected pbf or rom");
    }
  }
  const auto& arm = c.robot->arms[static_cast<std::size_t>(c.arm_index)];
  const auto i = static_cast<std::uint64_t>(c.arm_index);
  hal::ArmBackend b;
  SimArmParams p;
  p.seed = c.seed + i;
  auto s = std::make_unique<SimArm>(arm, p);
  const bool has_ft = c.robot->ft_sensor && c.robot->ft_sensor->arm == c.arm_index;
  if (liquid && !c.robot->ft_sensor) {
    return make_error(
        ErrorCode::kInvalidArgument,
        "--liquid: robot '" + c.robot->name +
            "' has no wrist F/T sensor (ft_sensor: in its YAML) to hold the container");
  }
  if (has_ft) {
    SimFtParams fp;
    fp.seed = c.seed + 100 + i;
    auto sensor = std::make_unique<SimFtSensor>(*s, arm, *c.robot->ft_sensor, fp);
    if (!liquid) {
      b.ft = std::move(sensor);
    } else {
      std::filesystem::path dir;
      if (auto it = c.options.find("config-dir"); it != c.options.end()) {
        dir = it->second;
      } else {
        auto root = config::find_config_root("liquids");
        if (!root) {
          return make_error(ErrorCode::kNotFound,
                            "--liquid: no liquids/ folder on the config search path:\n" +
                                config::describe_search_path());
        }
        dir = *root;
      }
      LiquidTwinConfig tc;
      auto lp = liquid::load_liquid_named(dir, c.options.at("liquid"));
      if (!lp) return std::unexpected(lp.error());
      tc.liquid = *lp;
      auto it = c.options.find("container");
      auto cs = liquid::load_container_named(dir, it != c.options.end() ? it->second : "cup");
      if (!cs) return std::unexpected(cs.error());
      tc.container = *cs;
      if (auto f = c.options.find("fill-g"); f != c.options.end()) {
        auto g = parse_grams(f->second);
        if (!g) return std::unexpected(g.error());
        tc.fill_g = *g;
      }
      tc.model = model;
      if (model == LiquidModel::kRom) {
        const auto table_file = dir / "train" / "rom.yaml";
        auto table = pour::RomTable::load(table_file);
        if (!table) {
          return make_error(table.error().code, "--liquid-model rom: " + table.error().message);
        }
        auto co = table->liquids.find(tc.liquid.name);
        if (co == table->liquids.end()) {
          return make_error(ErrorCode::kNotFound,
                            "--liquid-model rom: " + table_file.string() +
                                ": liquids: no coefficients for '" + tc.liquid.name +
                                "' (run `sai-train calibrate --liquid " + tc.liquid.name + "`)");
        }
        tc.rom = co->second;
      }
      tc.solver.threads = 2;
      tc.solver.world_half_extent = 1.5;  // the arm's reach around its base
      tc.seed = c.seed + 200 + i;
      auto holder = std::make_unique<LiquidFtSensor>(std::move(sensor));
      auto twin = LiquidTwin::create(tc, arm, *s, *c.robot->ft_sensor, holder->sensor());
      if (!twin) return std::unexpected(twin.error());
      auto st = (*twin)->start();
      if (!st) return std::unexpected(st.error());
      LiquidTwin* tw = twin->get();
      if (model == LiquidModel::kRom) {
        b.notes.push_back("sim: arm '" + arm.name + "' holds a " + tc.container.name + " with " +
                          std::to_string(static_cast<int>(std::lround(tw->truth().source_g))) +
                          " g of " + tc.liquid.name +
                          " (reduced-order model); the liquid runs in thread sai-liquid");
      } else {
        b.notes.push_back("sim: arm '" + arm.name + "' holds a " + tc.container.name + " with " +
                          std::to_string(tw->particles()) + " particles of " + tc.liquid.name +
                          " (" +
                          std::to_string(static_cast<int>(std::lround(
                              static_cast<double>(tw->particles()) * tw->particle_g()))) +
                          " g); the liquid runs in thread sai-liquid");
      }
      holder->set_twin(std::move(*twin));
      b.liquid_realtime_factor = [tw] { return tw->realtime_factor(); };
      b.liquid_truth = [tw] {
        const LiquidTruth t = tw->truth();
        return hal::SimLiquidTruth{t.receiver_g, t.spilled_g, t.sim_time_s};
      };
      b.ft = std::move(holder);
    }
  }
  b.arm = std::move(s);
  return b;
}

const hal::ArmBackendRegistrar kRegistrar(
    "sim", "digital twin: actuator lag, limits, encoder noise, wrist F/T sensor, held liquid",
    make_sim);

}  // namespace
}  // namespace sai::sim
