#include "host/skill/skills_cli.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "host/skill/demo_io.hpp"
#include "host/skill/hsmm.hpp"
#include "host/skill/lqt.hpp"
#include "host/skill/skill_config.hpp"
#include "host/skill/skill_eval.hpp"

namespace sai::host::skill {
namespace {

constexpr const char* kUsage =
    "usage:\n"
    "  sai-skills train --demos DIR --out DIR [--states K] [--select SPEC] [--config FILE]\n"
    "  sai-skills eval --models DIR --demos DIR [--json] [--select SPEC] [--random N]\n"
    "                  [--seed S] [--config FILE] [--operator demos|reproduction]\n"
    "SPEC picks demonstrations of every CSV: all | first:N | last:N | first:-N | last:-N\n"
    "(e.g. train on first:-2, evaluate on last:2). DIR may be the letters2d folder or its csv/.\n"
    "Defaults: config/skills/skill_cpd.yaml (Table 5.2). See docs/skills.md.\n";

struct Args {
  std::map<std::string, std::string> values;
  std::vector<std::string> flags;
  std::string error;
};

Args parse(int argc, char** argv, int first, const std::vector<std::string>& with_value,
           const std::vector<std::string>& flags) {
  Args a;
  for (int i = first; i < argc; ++i) {
    const std::string s = argv[i];
    if (std::find(flags.begin(), flags.end(), s) != flags.end()) {
      a.flags.push_back(s);
    } else if (std::find(with_value.begin(), with_value.end(), s) != with_value.end()) {
      if (i + 1 >= argc) {
        a.error = "option " + s + " needs a value";
        return a;
      }
      a.values[s] = argv[++i];
    } else {
      a.error = "unknown argument '" + s + "'";
      return a;
    }
  }
  return a;
}

std::filesystem::path demo_dir(const std::filesystem::path& dir) {
  if (std::filesystem::is_directory(dir / "csv")) return dir / "csv";
  return dir;
}

int fail(const Error& e) {
  std::fprintf(stderr, "sai-skills: %s\n", e.message.c_str());
  return e.code == ErrorCode::kInvalidArgument ? 2 : 1;
}

Result<SkillConfig> config_from(const Args& a) {
  auto it = a.values.find("--config");
  return load_skill_config(it != a.values.end() ? std::filesystem::path(it->second)
                                                : default_skill_config_path());
}

Result<int> parse_int(const std::string& s, const std::string& what) {
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || v < 0 || v > 1000000) {
    return make_error(ErrorCode::kInvalidArgument,
                      what + " must be a non-negative integer, got '" + s + "'");
  }
  return static_cast<int>(v);
}

int train(int argc, char** argv) {
  Args a = parse(argc, argv, 2, {"--demos", "--out", "--states", "--select", "--config"}, {});
  if (!a.error.empty() || !a.values.contains("--demos") || !a.values.contains("--out")) {
    std::fprintf(stderr, "sai-skills train: %s\n%s",
                 a.error.empty() ? "--demos and --out are required" : a.error.c_str(), kUsage);
    return 2;
  }
  auto cfg = config_from(a);
  if (!cfg) return fail(cfg.error());
  if (a.values.contains("--states")) {
    auto k = parse_int(a.values["--states"], "--states");
    if (!k) return fail(k.error());
    cfg->hsmm.states = *k;
  }
  const std::string spec = a.values.contains("--select") ? a.values["--select"] : "all";
  auto files = list_files(demo_dir(a.values["--demos"]), ".csv");
  if (!files) return fail(files.error());
  const std::filesystem::path out = a.values["--out"];
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) {
    return fail({ErrorCode::kIo, "cannot create --out folder '" + out.string() + "': " + ec.message()});
  }
  std::printf("%-8s %5s %6s %5s %9s %14s  %s\n", "skill", "demos", "states", "iters", "converged",
              "loglik/sample", "state durations [samples]");
  for (const auto& f : *files) {
    const std::string name = f.stem().string();
    auto demos = load_demos_csv(f);
    if (!demos) return fail(demos.error());
    auto picked = select_demos(*demos, spec);
    if (!picked) return fail({picked.error().code, f.string() + ": " + picked.error().message});
    HsmmTrainReport rep;
    auto model = train_hsmm(name, *picked, cfg->sample_period_s, cfg->hsmm, &rep);
    if (!model) return fail(model.error());
    auto ok = save_hsmm(*model, out / (name + ".hsmm.yaml"));
    if (!ok) return fail(ok.error());
    double samples = 0;
    for (const auto& d : *picked) samples += static_cast<double>(d.rows());
    std::string durs;
    for (int i = 0; i < model->states(); ++i) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "%s%.1f", i ? " " : "", model->duration_means(i));
      durs += buf;
    }
    std::printf("%-8s %5zu %6d %5d %9s %14.3f  %s\n", name.c_str(), picked->size(),
                model->states(), rep.iterations, rep.converged ? "yes" : "no",
                rep.objective.back() / samples, durs.c_str());
  }
  std::printf("wrote %zu models to %s\n", files->size(), out.string().c_str());
  return 0;
}

struct PaperRow {
  const char* none_disp;
  const char* std_disp;
  const char* cpd_disp;
  const char* none_rmse;
  const char* std_rmse;
  const char* cpd_rmse;
};

const std::map<std::string, PaperRow>& paper_table() {
  static const std::map<std::string, PaperRow> t = {
      {"identity", {"9.98", "0.90", "0.82", "3.74", "0.0020", "0.0010"}},
      {"translate_10cm", {"9.95", "14.42", "0.85", "3.76", "2.96", "0.0014"}},
      {"rotate_30deg", {"9.95", "14.05", "0.85", "3.73", "1.86", "0.0012"}},
      {"scale_1.3", {"4.23-11.94", "7.15-15.63", "0.83", "1.20-5.75", "2.13-5.12", "0.0013"}},
      {"scale_1/1.3", {"4.23-11.94", "7.15-15.63", "0.83", "1.20-5.75", "2.13-5.12", "0.0013"}},
  };
  return t;
}

int eval(int argc, char** argv) {
  Args a = parse(argc, argv, 2,
                 {"--models", "--demos", "--select", "--random", "--seed", "--config", "--operator"},
                 {"--json"});
  const std::string op_source = a.values.contains("--operator") ? a.values["--operator"] : "demos";
  if (op_source != "demos" && op_source != "reproduction") {
    std::fprintf(stderr, "sai-skills eval: --operator must be 'demos' or 'reproduction', got '%s'\n",
                 op_source.c_str());
    return 2;
  }
  if (!a.error.empty() || !a.values.contains("--models") ||
      (op_source == "demos" && !a.values.contains("--demos"))) {
    std::fprintf(stderr, "sai-skills eval: %s\n%s",
                 a.error.empty() ? "--models and --demos are required" : a.error.c_str(), kUsage);
    return 2;
  }
  const bool json = !a.flags.empty();
  auto cfg = config_from(a);
  if (!cfg) return fail(cfg.error());
  EvalOptions opt;
  if (a.values.contains("--random")) {
    auto v = parse_int(a.values["--random"], "--random");
    if (!v) return fail(v.error());
    opt.random_dropouts = *v;
  }
  if (a.values.contains("--seed")) {
    auto v = parse_int(a.values["--seed"], "--seed");
    if (!v) return fail(v.error());
    opt.seed = static_cast<unsigned>(*v);
  }
  auto model_files = list_files(a.values["--models"], ".hsmm.yaml");
  if (!model_files) return fail(model_files.error());
  std::vector<HsmmModel> models;
  for (const auto& f : *model_files) {
    auto m = load_hsmm(f);
    if (!m) return fail(m.error());
    models.push_back(std::move(*m));
  }
  const std::string spec = a.values.contains("--select") ? a.values["--select"] : "all";
  std::vector<OperatorDemo> demos;
  if (op_source == "reproduction") {
    // The paper's protocol ("identical skill"): the operator draws each skill's own LQT
    // reproduction, then transformed.
    for (const auto& m : models) {
      Eigen::VectorXd x0 = Eigen::VectorXd::Zero(2 * m.position_dim);
      x0.head(m.position_dim) = m.origin;
      auto r = reproduce_skill(m, x0, 0.0, cfg->params.lqt_control_weight);
      if (!r) return fail(r.error());
      demos.push_back({m.name, *r});
    }
  }
  std::vector<std::filesystem::path> csvs;
  if (op_source == "demos") {
    auto listed = list_files(demo_dir(a.values["--demos"]), ".csv");
    if (!listed) return fail(listed.error());
    csvs = *listed;
  }
  const std::vector<std::filesystem::path>* files = &csvs;
  for (const auto& f : *files) {
    const std::string name = f.stem().string();
    bool known = false;
    for (const auto& m : models) known = known || m.name == name;
    if (!known) {
      return fail({ErrorCode::kNotFound, "demonstration file '" + f.string() +
                                             "' names skill '" + name +
                                             "' but no model of that name is in --models; train it "
                                             "or remove the file"});
    }
    auto all = load_demos_csv(f);
    if (!all) return fail(all.error());
    auto picked = select_demos(*all, spec);
    if (!picked) return fail({picked.error().code, f.string() + ": " + picked.error().message});
    for (auto& p : *picked) demos.push_back({name, std::move(p)});
  }
  // Deterministic figures: the CPD time budget (a real-time guard, measured by bench_skill) is
  // lifted here so a loaded machine does not change the table.
  SkillCpdParams params = cfg->params;
  params.rigid_cpd.time_budget_s = 0.0;
  params.nonrigid_cpd.time_budget_s = 0.0;
  auto rep = run_dropout_eval(models, demos, params, opt);
  if (!rep) return fail(rep.error());
  if (json) {
    std::printf("{\"recognition\": {\"accuracy\": %.6f, \"n\": %d, \"mean_fraction_at_recognition\": "
                "%.6f}, \"rows\": [",
                rep->accuracy, rep->n, rep->mean_fraction_at_recognition);
    for (size_t i = 0; i < rep->rows.size(); ++i) {
      const auto& r = rep->rows[i];
      std::printf("%s{\"transform\": \"%s\", \"mode\": \"%s\", \"max_displacement_cm\": %.6f, "
                  "\"rmse_cm\": %.6f, \"n\": %d}",
                  i ? ", " : "", r.transform.c_str(), r.mode.c_str(), r.max_displacement_cm,
                  r.rmse_cm, r.n);
    }
    std::printf("]}\n");
    return 0;
  }
  std::printf("recognition: %d operator trajectories, accuracy at %.0f %% of the trajectory %.1f %%, "
              "mean fraction at recognition %.3f, never recognised %d\n\n",
              rep->n, opt.disconnect_fraction * 100, rep->accuracy * 100,
              rep->mean_fraction_at_recognition, rep->never_recognised);
  std::printf("%-15s %-10s %5s | %10s %10s %12s | %8s %12s | %s\n", "transform", "mode", "n",
              "max_disp", "worst", "paper_disp", "rmse", "paper_rmse", "unrecog/wrong");
  for (const auto& r : rep->rows) {
    const PaperRow& p = paper_table().at(r.transform);
    const bool none = r.mode == "none", std_mode = r.mode == "standard";
    std::printf("%-15s %-10s %5d | %10.3f %10.3f %12s | %8.4f %12s | %d/%d\n", r.transform.c_str(),
                r.mode.c_str(), r.n, r.max_displacement_cm, r.worst_displacement_cm,
                none ? p.none_disp : std_mode ? p.std_disp : p.cpd_disp, r.rmse_cm,
                none ? p.none_rmse : std_mode ? p.std_rmse : p.cpd_rmse, r.unrecognised, r.wrong);
  }
  std::printf("\n(cm; max_disp = mean over runs of the largest step between consecutive goals from "
              "the disconnection to the end of the hand-back, worst = largest over runs; rmse over "
              "the whole run; paper = dissertation Table 5.1; unrecog/wrong = runs with no / a wrong "
              "recognised skill at the disconnection)\n");
  return 0;
}

}  // namespace

int skills_cli(int argc, char** argv) {
  if (argc < 2) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  if (cmd == "train") return train(argc, argv);
  if (cmd == "eval") return eval(argc, argv);
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  std::fprintf(stderr, "sai-skills: unknown command '%s'\n%s", cmd.c_str(), kUsage);
  return 2;
}

}  // namespace sai::host::skill
