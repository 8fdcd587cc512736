// sai-host: the host server (DESIGN.md §1). `sai-host [serve] ...` runs the operator gateway
// (sessions, control lease, validation, rate limits, CURVE authentication) between operators
// and sai-rt, with MODE_SHARED (Skill-CPD shared autonomy) when given --skills; `sai-host skills
// ...` runs the Skill-CPD tools binary beside it (sai-skills: training, evaluation, feeding
// operator, record importer), so sai-host links only what serving needs.
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "host/gateway/gateway.hpp"
#include "proto/curve_keys.hpp"
#include "shared/cli/cli.hpp"
#include "shared/config/search_path.hpp"
#include "shared/realtime/clock.hpp"
#include "shared/robot/robot_model.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

int serve(int argc, const char* const* argv) {
  std::string robot_file, listen, rt, rt_keys, keys, config_file, skills_dir, skill_config;
  std::string policy = "skill_cpd";
  std::string record_dir, record_compression = "zstd";
  double record_max_mb = 0.0, record_max_s = 0.0;
  std::string foxglove_port, foxglove_address = "127.0.0.1";
  int web_port = -1;
  std::string web_address = "127.0.0.1", web_root;
  bool insecure = false;
  double duration = 0.0;
  CLI::App app{
      "sai-host: the host server (operator gateway, Skill-CPD shared autonomy).\n"
      "usage: sai-host [serve] --robot NAME|FILE [--insecure | --keys DIR] [options]\n"
      "       sai-host skills train|eval ...   (Skill-CPD tools; `sai-host skills --help`)",
      "sai-host"};
  app.add_option("--robot", robot_file,
                 "robot model: a name (robots/NAME.yaml in the config search path) or a YAML file");
  app.add_option_function<std::string>(
      "--config-path", [](const std::string& v) { sai::config::set_search_path_override(v); },
      "folders searched for configs before /etc/sai and <prefix>/share/sai, joined by ':' "
      "(default $SAI_CONFIG_PATH; docs/deployment.md)");
  auto* keys_opt = app.add_option(
      "--keys", keys,
      "CURVE keys: DIR/server.key (secret, mode 0600) and the allowed clients "
      "DIR/clients/operators/*.pub (may operate), DIR/clients/observers/*.pub (watch only) "
      "(default $SAI_KEYS_DIR, else ~/.config/sai/keys)");
  app.add_flag("--insecure", insecure,
               "no authentication, plain TCP: local development only; loopback or ipc:// --listen "
               "addresses only")
      ->excludes(keys_opt);
  app.add_option("--listen", listen,
                 "requests (ROUTER) on ADDR, telemetry (PUB) on port + 1 (default "
                 "tcp://127.0.0.1:7500; ipc://PATH -> PATH.req / PATH.pub)");
  app.add_option("--rt", rt,
                 "sai-rt's --host-endpoint (default: sai-rt --host's private "
                 "ipc://$XDG_RUNTIME_DIR/sai/rt, else ipc:///tmp/sai-UID/rt)");
  app.add_option("--rt-keys", rt_keys,
                 "CURVE on the sai-rt link: DIR/host.key and DIR/rt.pub; needed for a "
                 "non-loopback tcp:// --rt");
  app.add_option("--config", config_file,
                 "gateway settings (default host/gateway.yaml in the config search path)");
  app.add_option("--duration", duration, "serve S seconds then exit (0 = until SIGINT / SIGTERM)")
      ->check(sai::cli::non_negative())
      ->capture_default_str();
  app.add_option("--skills", skills_dir,
                 "enable MODE_SHARED with the skill models DIR/*.hsmm.yaml");
  app.add_option("--skill-config", skill_config,
                 "Skill-CPD parameters (default skills/skill_cpd.yaml in the search path)");
  app.add_option("--policy", policy,
                 "shared-autonomy policy on a dropout: skill_cpd, standard or none")
      ->capture_default_str();
  app.add_option("--record", record_dir,
                 "record every relayed stream and request into DIR/sai-*.mcap from start-up "
                 "(docs/recording.md); `saictl record start|stop FILE.mcap` works without it");
  app.add_option("--record-max-mb", record_max_mb, "start a new file after N MiB (0 = no limit)")
      ->check(sai::cli::non_negative())
      ->capture_default_str();
  app.add_option("--record-max-s", record_max_s, "start a new file after S seconds (0 = no limit)")
      ->check(sai::cli::non_negative())
      ->capture_default_str();
  app.add_option("--record-compression", record_compression, "chunk compression: zstd, lz4 or none")
      ->capture_default_str();
  app.add_option("--foxglove-port", foxglove_port,
                 "serve the Foxglove WebSocket protocol on N (0 = any free port) for a live 3-D "
                 "view in Foxglove Studio (docs/recording.md); default: off");
  app.add_option("--foxglove-address", foxglove_address, "its address (loopback by default)")
      ->capture_default_str();
  // The web operator console (issue 19 §3, docs/web.md): a separate hook, off by default.
  auto* web_port_opt =
      app.add_option("--web-port", web_port,
                     "serve the browser operator console (HTTP + WebSocket) on N (0 = any free "
                     "port); operators open it with a token from `saictl web-token`; default: off")
          ->check(CLI::Range(0, 65535));
  app.add_option("--web-address", web_address, "its address (loopback by default)")
      ->capture_default_str()
      ->needs(web_port_opt);
  app.add_option("--web-root", web_root,
                 "the console's folder (index.html; `npm ci --omit=dev` there installs its "
                 "packages); default: the source tree's web/ for a build-tree binary, else web/ "
                 "on the config search path (<prefix>/share/sai/web when installed)")
      ->needs(web_port_opt);
  if (auto rc = sai::cli::parse(app, argc, argv)) return *rc;
  if (robot_file.empty()) {
    std::cerr << "sai-host: --robot NAME|FILE is required (see --help); configs are searched in:\n"
              << sai::config::describe_search_path();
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
    if (policy == "skill_cpd")
      so.policy = sai::host::skill::SharedAutonomy::kSkillCpd;
    else if (policy == "standard")
      so.policy = sai::host::skill::SharedAutonomy::kStandard;
    else if (policy == "none")
      so.policy = sai::host::skill::SharedAutonomy::kNone;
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
  if (web_port >= 0) {
    sai::host::web::WebOptions wo;
    wo.port = static_cast<std::uint16_t>(web_port);
    wo.address = web_address;
    if (web_root.empty()) {
      if (sai::config::running_from_build_tree()) {
        web_root = SAI_WEB_SOURCE_ROOT;
      } else {
        auto root = sai::config::find_config_root("web");
        if (!root) {
          std::cerr << "sai-host: --web-port: no console folder web/ on the config search path ("
                    << root.error().message << "); give --web-root DIR\n";
          return 2;
        }
        web_root = (*root / "web").string();
      }
    }
    wo.root = web_root;
    opts.web = wo;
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

// `sai-host skills ARGS`: exec sai-skills ARGS from this binary's folder (installed: bin/) or its
// build-tree place (host/skill/). Returns only on failure.
int exec_skills(int argc, char** argv) {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  std::string tried;
  if (!ec) {
    const auto dir = self.parent_path();
    for (const auto& p : {dir / "sai-skills", dir / "skill" / "sai-skills"}) {
      if (::access(p.c_str(), X_OK) != 0) {
        tried += (tried.empty() ? "" : ", ") + p.string();
        continue;
      }
      std::vector<char*> args{const_cast<char*>(p.c_str())};
      for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
      args.push_back(nullptr);
      ::execv(p.c_str(), args.data());
      std::cerr << "sai-host skills: cannot run " << p.string() << ": " << std::strerror(errno)
                << "\n";
      return 2;
    }
  }
  std::cerr << "sai-host skills: sai-skills not found (looked for "
            << (tried.empty() ? std::string("/proc/self/exe") : tried)
            << "); install the sai-host package or build the sai-skills target\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc >= 2 && std::string(argv[1]) == "skills") {
    return exec_skills(argc, argv);
  }
  if (argc >= 2 && std::string(argv[1]) == "serve") {
    // CLI11 parses argv[1..]: drop "serve" and keep the program name.
    std::vector<const char*> args(argv, argv + argc);
    args.erase(args.begin() + 1);
    return serve(static_cast<int>(args.size()), args.data());
  }
  if (argc >= 2 && argv[1][0] != '-') {
    std::cerr << "sai-host: unknown subcommand '" << argv[1] << "'; use serve or skills\n";
    return 2;
  }
  return serve(argc, argv);
}
