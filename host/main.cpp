// sai-host: the host server (DESIGN.md §1). `sai-host [serve] ...` runs the operator gateway
// (sessions, control lease, validation, rate limits, CURVE authentication) between operators
// and sai-rt, with MODE_SHARED (Skill-CPD shared autonomy) when given --skills; `sai-host skills
// ...` trains and evaluates Skill-CPD skills.
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

#include "host/gateway/gateway.hpp"
#include "proto/curve_keys.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/config/search_path.hpp"
#include "shared/robot/robot_model.hpp"
#include "host/skill/skills_cli.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

constexpr const char* kUsage = R"(usage: sai-host [serve] --robot NAME|FILE [--insecure | --keys DIR] [options]
       sai-host skills train|eval ...   (Skill-CPD tools; `sai-host skills --help`)

  --robot NAME|FILE  robot model: a name (robots/NAME.yaml in the config search path) or a
                     YAML file: arm names, joint limits
  --config-path DIRS folders searched for configs before /etc/sai and <prefix>/share/sai,
                     joined by ':' (default $SAI_CONFIG_PATH; docs/deployment.md)
  --keys DIR         CURVE keys: DIR/server.key (secret, mode 0600), and the allowed clients:
                     DIR/clients/operators/*.pub (may operate), DIR/clients/observers/*.pub
                     (watch only; the old flat DIR/clients/*.pub counts as observers)
                     (default $SAI_KEYS_DIR, else ~/.config/sai/keys); make them with
                     `saictl keygen DIR/server` and `saictl keygen DIR/clients/operators/NAME`
  --insecure         no authentication, plain TCP: local development only; loopback or
                     ipc:// --listen addresses only
  --listen ADDR      requests (ROUTER) on ADDR, telemetry (PUB) on port + 1
                     (default tcp://127.0.0.1:7500; ipc://PATH -> PATH.req / PATH.pub)
  --rt ENDPOINT      sai-rt's --host-endpoint (default: sai-rt --host's private
                     ipc://$XDG_RUNTIME_DIR/sai/rt, else ipc:///tmp/sai-UID/rt)
  --rt-keys DIR      CURVE on the sai-rt link: DIR/host.key (this side's secret key) and
                     DIR/rt.pub (sai-rt's public key); needed for a non-loopback tcp:// --rt
  --config FILE      gateway settings (default host/gateway.yaml in the config search path)
  --duration S       serve S seconds then exit (default 0 = until SIGINT / SIGTERM)
  --skills DIR       enable MODE_SHARED with the skill models DIR/*.hsmm.yaml
  --skill-config F   Skill-CPD parameters (default skills/skill_cpd.yaml in the search path)
  --policy P         shared-autonomy policy on a dropout: skill_cpd (default), standard, none
  --record DIR       record every relayed stream and request into DIR/sai-*.mcap from start-up
                     (docs/recording.md); `saictl record start|stop FILE.mcap` works without it
  --record-max-mb N  start a new file after N MiB (default 0 = no limit)
  --record-max-s S   start a new file after S seconds (default 0 = no limit)
  --record-compression zstd|lz4|none   chunk compression (default zstd)
  --foxglove-port N  serve the Foxglove WebSocket protocol on N (0 = any free port) for a live
                     3-D view in Foxglove Studio (docs/recording.md); default: off
  --foxglove-address A  its address (default 127.0.0.1, loopback)
  -h, --help         this text
)";

int serve(int argc, char** argv, int first) {
  std::string robot_file, listen, rt, rt_keys, keys, config_file, skills_dir, skill_config;
  std::string policy = "skill_cpd";
  std::string record_dir, record_compression = "zstd";
  double record_max_mb = 0.0, record_max_s = 0.0;
  std::string foxglove_port, foxglove_address = "127.0.0.1";
  bool insecure = false;
  double duration = 0.0;
  for (int i = first; i < argc; ++i) {
    const std::string f = argv[i];
    if (f == "-h" || f == "--help") {
      std::cout << kUsage;
      return 0;
    }
    if (f == "--insecure") {
      insecure = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::cerr << "sai-host: " << f << " needs a value (see --help)\n";
      return 2;
    }
    const std::string v = argv[++i];
    if (f == "--robot") robot_file = v;
    else if (f == "--config-path") sai::config::set_search_path_override(v);
    else if (f == "--listen") listen = v;
    else if (f == "--rt") rt = v;
    else if (f == "--rt-keys") rt_keys = v;
    else if (f == "--keys") keys = v;
    else if (f == "--config") config_file = v;
    else if (f == "--skills") skills_dir = v;
    else if (f == "--skill-config") skill_config = v;
    else if (f == "--policy") policy = v;
    else if (f == "--record") record_dir = v;
    else if (f == "--foxglove-port") foxglove_port = v;
    else if (f == "--foxglove-address") foxglove_address = v;
    else if (f == "--record-compression") record_compression = v;
    else if (f == "--record-max-mb" || f == "--record-max-s") {
      char* end = nullptr;
      const double d = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(d >= 0.0) || !std::isfinite(d)) {
        std::cerr << "sai-host: " << f << ": '" << v << "' is not a number >= 0\n";
        return 2;
      }
      (f == "--record-max-mb" ? record_max_mb : record_max_s) = d;
    }
    else if (f == "--duration") {
      char* end = nullptr;
      duration = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end != '\0' || !(duration >= 0.0)) {
        std::cerr << "sai-host: --duration: '" << v << "' is not a number of seconds >= 0\n";
        return 2;
      }
    } else {
      std::cerr << "sai-host: unknown option '" << f << "' (see --help)\n";
      return 2;
    }
  }
  if (robot_file.empty()) {
    std::cerr << "sai-host: --robot NAME|FILE is required (see --help); configs are searched in:\n"
              << sai::config::describe_search_path();
    return 2;
  }
  if (insecure && !keys.empty()) {
    std::cerr << "sai-host: --insecure and --keys exclude each other; pick one\n";
    return 2;
  }
  auto robot_path = sai::config::resolve_config("robots", robot_file);
  if (!robot_path) {
    std::cerr << "sai-host: --robot: " << robot_path.error().message << "\n";
    return 2;
  }
  if (config_file.empty()) {
    auto found = sai::config::find_config_file("host/gateway.yaml");
    if (!found) {
      std::cerr << "sai-host: " << found.error().message << "\n";
      return 2;
    }
    config_file = found->string();
  }
  auto model = sai::robot::load_robot(*robot_path);
  if (!model) {
    std::cerr << "sai-host: " << model.error().message << "\n";
    return 2;
  }
  auto cfg = sai::host::load_gateway_config(config_file);
  if (!cfg) {
    std::cerr << "sai-host: " << cfg.error().message << "\n";
    return 2;
  }
  if (!listen.empty()) cfg->listen = listen;
  if (!rt.empty()) cfg->rt = rt;
  if (auto ws = sai::host::workspace_for(*cfg, model->name); !ws) {
    std::cerr << "sai-host: " << ws.error().message << "\n";
    return 2;
  }
  sai::host::GatewayOptions opts;
  opts.config = *cfg;
  if (!skills_dir.empty()) {
    sai::host::SharedModeOptions so;
    so.models_dir = skills_dir;
    so.skill_config = skill_config;
    if (policy == "skill_cpd") so.policy = sai::host::skill::SharedAutonomy::kSkillCpd;
    else if (policy == "standard") so.policy = sai::host::skill::SharedAutonomy::kStandard;
    else if (policy == "none") so.policy = sai::host::skill::SharedAutonomy::kNone;
    else {
      std::cerr << "sai-host: --policy: '" << policy << "' is not skill_cpd, standard or none\n";
      return 2;
    }
    opts.shared = so;
  } else if (!skill_config.empty() || policy != "skill_cpd") {
    std::cerr << "sai-host: --skill-config and --policy need --skills DIR\n";
    return 2;
  }
  opts.insecure = insecure;
  opts.rt_keys_dir = rt_keys;
  auto compression = sai::mcap::parse_compression(record_compression);
  if (!compression) {
    std::cerr << "sai-host: --record-compression: " << compression.error().message << "\n";
    return 2;
  }
  opts.recording.compression = *compression;
  opts.recording.robot_file = *robot_path;
  opts.recording.rotate_bytes = static_cast<std::uint64_t>(record_max_mb * 1024 * 1024);
  opts.recording.rotate_ns = static_cast<std::int64_t>(record_max_s * 1e9);
  opts.record_dir = record_dir;
  if (!foxglove_port.empty()) {
    char* end = nullptr;
    const long port = std::strtol(foxglove_port.c_str(), &end, 10);
    if (end == foxglove_port.c_str() || *end != '\0' || port < 0 || port > 65535) {
      std::cerr << "sai-host: --foxglove-port: '" << foxglove_port << "' is not a port 0..65535\n";
      return 2;
    }
    sai::host::foxglove::FoxgloveOptions fo;
    fo.port = static_cast<std::uint16_t>(port);
    fo.address = foxglove_address;
    opts.foxglove = fo;
  } else if (foxglove_address != "127.0.0.1") {
    std::cerr << "sai-host: --foxglove-address needs --foxglove-port\n";
    return 2;
  }
  if (!insecure) {
    if (!keys.empty()) {
      opts.keys_dir = keys;
    } else {
      auto dir = sai::proto::default_keys_dir();  // never the current folder
      if (!dir) {
        std::cerr << "sai-host: " << dir.error().message << "\n";
        return 2;
      }
      opts.keys_dir = *dir;
    }
  } else {
    std::cerr << "\n"
                 "  ****************************************************************\n"
                 "  *  sai-host: --insecure: NO AUTHENTICATION, NO ENCRYPTION.      *\n"
                 "  *  Anyone who can reach the listen address can drive the robot. *\n"
                 "  *  Local development only; use --keys DIR otherwise.           *\n"
                 "  ****************************************************************\n\n";
  }
  auto gw = sai::host::Gateway::create(opts, *model);
  if (!gw) {
    std::cerr << "sai-host: " << gw.error().message << "\n";
    return 2;
  }
  for (const auto& w : (*gw)->warnings()) std::cerr << "sai-host: warning: " << w << "\n";
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::cerr << "sai-host: serving " << model->name << ": " << (*gw)->describe() << std::endl;
  std::thread timer;
  if (duration > 0.0) {
    timer = std::thread([duration] {
      const auto end = sai::realtime::monotonic_ns() + static_cast<std::int64_t>(duration * 1e9);
      while (!g_stop.load() && sai::realtime::monotonic_ns() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      g_stop.store(true);
    });
  }
  (*gw)->run(g_stop);
  if (timer.joinable()) timer.join();
  const auto s = (*gw)->stats();
  std::cerr << "sai-host: stopped; " << s.requests << " requests (" << s.errors << " errors, "
            << s.malformed << " malformed), " << s.to_rt << " frames to sai-rt, " << s.from_rt
            << " from sai-rt, " << s.zap_allowed << " keys admitted, " << s.zap_denied
            << " refused, " << s.lease_expiries << " lease expiries\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "skills") {
    return sai::host::skill::skills_cli(argc - 1, argv + 1);
  }
  if (argc >= 2 && std::string(argv[1]) == "serve") return serve(argc, argv, 2);
  if (argc >= 2 && argv[1][0] != '-') {
    std::cerr << "sai-host: unknown subcommand '" << argv[1] << "'; use serve or skills\n";
    return 2;
  }
  return serve(argc, argv, 1);
}
