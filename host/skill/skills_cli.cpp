#include "host/skill/skills_cli.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <type_traits>
#include <vector>

#include "host/skill/demo_io.hpp"
#include "host/skill/feeding_operator.hpp"
#include "host/skill/hsmm.hpp"
#include "host/skill/hsmm_io.hpp"
#include "host/skill/lqt.hpp"
#include "host/skill/record_import.hpp"
#include "host/skill/skill_config.hpp"
#include "host/skill/skill_eval.hpp"
#include "shared/cli/cli.hpp"

#include <nlohmann/json.hpp>
#include "shared/io/atomic_file.hpp"

namespace sai::host::skill {
namespace {

constexpr const char* kUsage =
    "usage:\n"
    "  sai-skills train --demos DIR --out DIR [--states K] [--select SPEC] [--config FILE]\n"
    "  sai-skills eval --models DIR --demos DIR [--json] [--select SPEC] [--random N]\n"
    "                  [--seed S] [--config FILE] [--operator demos|reproduction]\n"
    "                  [--dropout S] [--max-dropout S]   (fixed dropout 1 s, random up to 5 s)\n"
    "                  [--translate CM]                   (the +-translation, default 10 cm)\n"
    "                  [--trajectories FILE.json]         (Fig. 5.5's trajectories, to plot)\n"
    "  sai-skills cv --demos DIR [--folds F] [--states K] [--at FRACTION] [--select SPEC]\n"
    "                  [--config FILE] [--nested] [--json]\n"
    "                  K-fold cross-validation of recognition: demo i of every skill is in fold\n"
    "                  i mod F (default 4); accuracy at FRACTION (default 0.4) and confusions;\n"
    "                  --nested: the template knobs picked by an inner 3-fold CV per fold\n"
    "  sai-skills feeding-operator --out DIR [--per-destination N] [--seed S]\n"
    "                  [--destinations A,B] [--rate HZ] [--duration S] [--noise M]\n"
    "                  scripted operator of the 3-D feeding task: DIR/DEST_I.csv (t,x,y,z in m,\n"
    "                  for saictl stream) and DIR/commanded/DEST.csv (demo,t,x,y,z in cm)\n"
    "  sai-skills import-record --out FILE.csv [--arm A] [--dt S] [--no-trim] REC.mcap...\n"
    "                  sai-host MCAP recordings -> one demonstration per recording (cm, dt)\n"
    "SPEC picks demonstrations of every CSV: all | first:N | last:N | first:-N | last:-N\n"
    "(e.g. train on first:-2, evaluate on last:2). DIR may be the letters2d folder or its csv/.\n"
    "Defaults: config/skills/skill_cpd.yaml (Table 5.2). See docs/skills.md.\n";

struct Args {
  std::map<std::string, std::string> values;
  std::vector<std::string> flags;
  std::string error;
};

// One subcommand's options on CLI11 (unknown options are errors; --help prints this
// subcommand's options and the overview, then exits 0).
Args parse(int argc, char** argv, int first, const std::vector<std::string>& with_value,
           const std::vector<std::string>& flags) {
  Args a;
  const std::string name = std::string("sai-skills ") + (first - 1 < argc ? argv[first - 1] : "");
  CLI::App app{kUsage, name};
  for (const auto& opt : with_value) {
    app.add_option_function<std::string>(opt,
                                         [&a, opt](const std::string& v) { a.values[opt] = v; });
  }
  for (const auto& flag : flags) {
    app.add_flag_function(flag, [&a, flag](std::int64_t) { a.flags.push_back(flag); });
  }
  std::vector<const char*> args{name.c_str()};
  for (int i = first; i < argc; ++i) args.push_back(argv[i]);
  if (auto r = cli::try_parse(app, static_cast<int>(args.size()), args.data())) {
    if (r->second.empty()) std::exit(r->first);  // --help
    a.error = r->second;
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

Result<double> parse_double(const std::string& s, const std::string& what) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v)) {
    return make_error(ErrorCode::kInvalidArgument, what + " must be a number, got '" + s + "'");
  }
  return v;
}

// Option `key`, when given, parsed into `out` (int: a non-negative integer; double: a finite
// number); absent leaves `out` as it is.
template <typename T>
Result<void> read_option(const Args& a, const std::string& key, T& out) {
  const auto it = a.values.find(key);
  if (it == a.values.end()) return {};
  if constexpr (std::is_same_v<T, double>) {
    auto v = parse_double(it->second, key);
    if (!v) return std::unexpected(v.error());
    out = *v;
  } else {
    auto v = parse_int(it->second, key);
    if (!v) return std::unexpected(v.error());
    out = static_cast<T>(*v);
  }
  return {};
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
  if (auto ok = read_option(a, "--states", cfg->hsmm.states); !ok) return fail(ok.error());
  const std::string spec = a.values.contains("--select") ? a.values["--select"] : "all";
  auto files = list_files(demo_dir(a.values["--demos"]), ".csv");
  if (!files) return fail(files.error());
  // The model set is written whole or not at all: into a staging folder beside --out, swapped
  // in for --out only when every model is trained and saved (sai::io::commit_directory). An
  // existing --out must be a model set (only *.hsmm.yaml), since it is replaced as a whole.
  std::filesystem::path out = std::filesystem::path(a.values["--out"]).lexically_normal();
  if (!out.has_filename()) out = out.parent_path();
  std::error_code ec;
  if (std::filesystem::exists(out, ec)) {
    if (!std::filesystem::is_directory(out, ec)) {
      return fail({ErrorCode::kInvalidArgument, "--out '" + out.string() + "' is not a folder"});
    }
    for (const auto& e : std::filesystem::directory_iterator(out, ec)) {
      const std::string n = e.path().filename().string();
      if (!e.is_regular_file(ec) || n.size() < 10 || n.substr(n.size() - 10) != ".hsmm.yaml") {
        return fail({ErrorCode::kInvalidArgument,
                     "--out '" + out.string() + "' holds '" + n +
                         "', which is not a model; the folder is replaced by the new model set "
                         "as a whole: give a new folder or one that holds only *.hsmm.yaml"});
      }
    }
  } else if (out.has_parent_path()) {
    std::filesystem::create_directories(out.parent_path(), ec);
    if (ec) {
      return fail({ErrorCode::kIo,
                   "cannot create the folder of --out '" + out.string() + "': " + ec.message()});
    }
  }
  auto staging = io::stage_directory(out);
  if (!staging) return fail(staging.error());
  struct StagingGuard {
    std::filesystem::path dir;
    ~StagingGuard() {
      std::error_code e;
      if (!dir.empty()) std::filesystem::remove_all(dir, e);
    }
  } guard{*staging};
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
    auto ok = save_hsmm(*model, *staging / (name + ".hsmm.yaml"));
    if (!ok) return fail(ok.error());
    double samples = 0;
    for (const auto& d : *picked) samples += static_cast<double>(d.rows());
    std::string durs;
    for (int i = 0; i < model->states(); ++i) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "%s%.1f", i ? " " : "", model->duration_means(i));
      durs += buf;
    }
    std::printf("%-8s %5zu %6d %5d %9s %14.3f  %s\n", name.c_str(), picked->size(), model->states(),
                rep.iterations, rep.converged ? "yes" : "no", rep.objective.back() / samples,
                durs.c_str());
  }
  guard.dir.clear();  // commit_directory removes it on failure
  if (auto c = io::commit_directory(*staging, out); !c) {
    return fail({c.error().code, c.error().message + "; the previous models in '" + out.string() +
                                     "' (if any) are unchanged"});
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

// Table 5.1's only 3-D rows (task iii, real Movo, +-15 cm translated: eval --translate 15); the
// other transforms have no 3-D figure in the paper.
const std::map<std::string, PaperRow>& paper_table_3d() {
  static const std::map<std::string, PaperRow> t = {
      {"translate_15cm", {"20.93", "14.58", "1.12", "12.34", "9.76", "0.56"}},
  };
  return t;
}

// Fig. 5.5's trajectories (scripts/plot/sai_plot.py skill): one object per run; points as
// [x, y(, z)] in skill units (cm), a step without a goal as null.
Result<void> write_traces(const EvalReport& rep, const std::filesystem::path& file) {
  auto rows = [](const Trajectory& t) {
    nlohmann::json a = nlohmann::json::array();
    for (Eigen::Index i = 0; i < t.rows(); ++i) {
      if (!t.row(i).allFinite()) {
        a.push_back(nullptr);
        continue;
      }
      nlohmann::json p = nlohmann::json::array();
      for (Eigen::Index k = 0; k < t.cols(); ++k) p.push_back(t(i, k));
      a.push_back(std::move(p));
    }
    return a;
  };
  nlohmann::ordered_json traces = nlohmann::ordered_json::array();
  for (const auto& t : rep.traces) {
    traces.push_back({{"skill", t.truth},
                      {"mode", t.mode},
                      {"recognised", t.recognised},
                      {"dropout_start", t.dropout_start},
                      {"dropout_end", t.dropout_end},
                      {"operator", rows(t.operator_path)},
                      {"output", rows(t.output)},
                      {"skill_reproduction", rows(t.skill)},
                      {"registered", rows(t.registered)}});
  }
  const nlohmann::ordered_json j{
      {"what", "sai-skills eval trajectories (Fig. 5.5)"}, {"units", "cm"}, {"traces", traces}};
  return io::write_file_atomic(file, j.dump() + "\n");
}

int eval(int argc, char** argv) {
  Args a = parse(argc, argv, 2,
                 {"--models", "--demos", "--select", "--random", "--seed", "--config", "--operator",
                  "--dropout", "--max-dropout", "--translate", "--trajectories"},
                 {"--json"});
  const std::string op_source = a.values.contains("--operator") ? a.values["--operator"] : "demos";
  if (op_source != "demos" && op_source != "reproduction") {
    std::fprintf(stderr,
                 "sai-skills eval: --operator must be 'demos' or 'reproduction', got '%s'\n",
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
  for (auto ok :
       {read_option(a, "--random", opt.random_dropouts), read_option(a, "--seed", opt.seed)}) {
    if (!ok) return fail(ok.error());
  }
  for (const char* key : {"--dropout", "--max-dropout"}) {
    if (!a.values.contains(key)) continue;
    auto v = parse_double(a.values[key], key);
    if (!v) return fail(v.error());
    const double lo = std::string(key) == "--dropout" ? 0.0 : 0.1;  // random: 0.1 s .. max
    if (!(*v > lo) || *v > 60.0) {
      return fail({ErrorCode::kInvalidArgument, std::string(key) + " must be in (" +
                                                    (lo > 0 ? "0.1" : "0") + ", 60] s, got " +
                                                    a.values[key]});
    }
    (std::string(key) == "--dropout" ? opt.fixed_dropout_s : opt.max_dropout_s) = *v;
  }
  if (a.values.contains("--translate")) {
    auto v = parse_double(a.values["--translate"], "--translate");
    if (!v) return fail(v.error());
    if (!(*v > 0.0 && *v <= 100.0)) {
      return fail({ErrorCode::kInvalidArgument,
                   "--translate must be in (0, 100] cm, got " + a.values["--translate"]});
    }
    opt.translate_cm = *v;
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
      return fail({ErrorCode::kNotFound, "demonstration file '" + f.string() + "' names skill '" +
                                             name +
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
  opt.traces = a.values.contains("--trajectories");
  auto rep = run_dropout_eval(models, demos, params, opt);
  if (!rep) return fail(rep.error());
  if (opt.traces) {
    auto w = write_traces(*rep, a.values["--trajectories"]);
    if (!w) return fail(w.error());
    std::fprintf(stderr, "sai-skills eval: wrote %zu trajectories (Fig. 5.5) to %s\n",
                 rep->traces.size(), a.values["--trajectories"].c_str());
  }
  if (json) {
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (const auto& r : rep->rows) {
      rows.push_back({{"transform", r.transform},
                      {"mode", r.mode},
                      {"max_displacement_cm", r.max_displacement_cm},
                      {"worst_displacement_cm", r.worst_displacement_cm},
                      {"rmse_cm", r.rmse_cm},
                      {"rmse_recognised_cm", r.rmse_recognised_cm},
                      {"n", r.n},
                      {"n_recognised", r.n_recognised},
                      {"unrecognised", r.unrecognised},
                      {"wrong", r.wrong}});
    }
    const nlohmann::ordered_json j{
        {"recognition",
         {{"accuracy", rep->accuracy},
          {"n", rep->n},
          {"mean_fraction_at_recognition", rep->mean_fraction_at_recognition}}},
        {"rows", rows}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf(
      "recognition: %d operator trajectories, accuracy at %.0f %% of the trajectory %.1f %%, "
      "mean fraction at recognition %.3f, never recognised %d\n\n",
      rep->n, opt.disconnect_fraction * 100, rep->accuracy * 100, rep->mean_fraction_at_recognition,
      rep->never_recognised);
  std::printf("%-15s %-10s %5s | %10s %10s %12s | %8s %10s %12s | %s\n", "transform", "mode", "n",
              "max_disp", "worst", "paper_disp", "rmse", "rmse_recog", "paper_rmse",
              "unrecog/wrong");
  const bool three_d = !models.empty() && models.front().position_dim == 3;
  static const PaperRow kNoFigure{"-", "-", "-", "-", "-", "-"};
  for (const auto& r : rep->rows) {
    const auto& table = three_d ? paper_table_3d() : paper_table();
    const PaperRow& p = table.contains(r.transform) ? table.at(r.transform) : kNoFigure;
    const bool none = r.mode == "none", std_mode = r.mode == "standard";
    std::printf("%-15s %-10s %5d | %10.3f %10.3f %12s | %8.4f %10.4f %12s | %d/%d\n",
                r.transform.c_str(), r.mode.c_str(), r.n, r.max_displacement_cm,
                r.worst_displacement_cm,
                none       ? p.none_disp
                : std_mode ? p.std_disp
                           : p.cpd_disp,
                r.rmse_cm, r.rmse_recognised_cm,
                none       ? p.none_rmse
                : std_mode ? p.std_rmse
                           : p.cpd_rmse,
                r.unrecognised, r.wrong);
  }
  std::printf(
      "\n(cm; max_disp = mean over runs of the largest step between consecutive goals from "
      "the disconnection to the end of the hand-back, worst = largest over runs; rmse over "
      "the whole run, rmse_recog = over the runs that recognised the right skill at the "
      "disconnection "
      "(the premise of Table 5.1); paper = dissertation Table 5.1; unrecog/wrong = runs with "
      "no / a wrong recognised skill at the disconnection)\n");
  if (three_d) {
    std::printf(
        "(3-D: the transforms act on x, y; the paper's 3-D figures are Table 5.1 task iii, "
        "real Movo, translated +-15 cm: --translate 15)\n");
  }
  return 0;
}

int cv(int argc, char** argv) {
  Args a = parse(argc, argv, 2, {"--demos", "--folds", "--states", "--at", "--select", "--config"},
                 {"--json", "--nested"});
  if (!a.error.empty() || !a.values.contains("--demos")) {
    std::fprintf(stderr, "sai-skills cv: %s\n%s",
                 a.error.empty() ? "--demos is required" : a.error.c_str(), kUsage);
    return 2;
  }
  auto cfg = config_from(a);
  if (!cfg) return fail(cfg.error());
  CrossValOptions opt;
  opt.recognition = cfg->params.recognition;
  for (auto ok : {read_option(a, "--states", cfg->hsmm.states),
                  read_option(a, "--folds", opt.folds), read_option(a, "--at", opt.at_fraction)}) {
    if (!ok) return fail(ok.error());
  }
  auto files = list_files(demo_dir(a.values["--demos"]), ".csv");
  if (!files) return fail(files.error());
  const std::string spec = a.values.contains("--select") ? a.values["--select"] : "all";
  std::vector<std::string> names;
  std::vector<std::vector<Trajectory>> demos;
  for (const auto& f : *files) {
    auto d = load_demos_csv(f);
    if (!d) return fail(d.error());
    auto picked = select_demos(*d, spec);
    if (!picked) return fail({picked.error().code, f.string() + ": " + picked.error().message});
    names.push_back(f.stem().string());
    demos.push_back(std::move(*picked));
  }
  const bool json = std::find(a.flags.begin(), a.flags.end(), "--json") != a.flags.end();
  if (std::find(a.flags.begin(), a.flags.end(), "--nested") != a.flags.end()) {
    auto rep = nested_cross_validate_recognition(names, demos, cfg->sample_period_s, cfg->hsmm, opt,
                                                 template_search_grid(opt.recognition));
    if (!rep) return fail(rep.error());
    if (json) {
      nlohmann::ordered_json folds = nlohmann::ordered_json::array();
      for (size_t i = 0; i < rep->chosen.size(); ++i) {
        const auto& c = rep->chosen[i];
        folds.push_back({{"accuracy", rep->fold_accuracy[i]},
                         {"n", rep->fold_n[i]},
                         {"template_sigma_cm", c.template_sigma},
                         {"template_memory_s", c.template_memory_s},
                         {"template_band", c.template_band},
                         {"template_velocity_s", c.template_velocity_s}});
      }
      const nlohmann::ordered_json j{{"nested", true},
                                     {"accuracy", rep->accuracy},
                                     {"hsmm_only_accuracy", rep->hsmm_only_accuracy},
                                     {"n", rep->n},
                                     {"candidates", rep->candidates},
                                     {"folds", folds}};
      std::printf("%s\n", j.dump().c_str());
      return 0;
    }
    std::printf(
        "nested %d-fold cross-validation (inner 3-fold over %d template settings), %zu "
        "skills, K = %d: %d demonstrations, accuracy at %.0f %% of the trajectory %.1f %% "
        "(HSMM alone %.1f %%)\n",
        opt.folds, rep->candidates, names.size(), cfg->hsmm.states, rep->n, opt.at_fraction * 100,
        rep->accuracy * 100, rep->hsmm_only_accuracy * 100);
    for (size_t i = 0; i < rep->chosen.size(); ++i) {
      const auto& c = rep->chosen[i];
      std::printf(
          "  fold %zu: %5.1f %% of %d with template_sigma_cm %g, template_memory_s %g, "
          "template_band %d, template_velocity_s %g\n",
          i, rep->fold_accuracy[i] * 100, rep->fold_n[i], c.template_sigma, c.template_memory_s,
          c.template_band, c.template_velocity_s);
    }
    return 0;
  }
  auto rep = cross_validate_recognition(names, demos, cfg->sample_period_s, cfg->hsmm, opt);
  if (!rep) return fail(rep.error());
  if (json) {
    nlohmann::ordered_json folds = nlohmann::ordered_json::array();
    for (size_t i = 0; i < rep->fold_accuracy.size(); ++i) {
      folds.push_back({{"accuracy", rep->fold_accuracy[i]}, {"n", rep->fold_n[i]}});
    }
    nlohmann::ordered_json confusions = nlohmann::ordered_json::array();
    for (const auto& [k, count] : rep->confusions) {
      confusions.push_back({{"truth", k.first}, {"recognised", k.second}, {"n", count}});
    }
    const nlohmann::ordered_json j{
        {"accuracy", rep->accuracy},
        {"n", rep->n},
        {"mean_fraction_at_recognition", rep->mean_fraction_at_recognition},
        {"never_recognised", rep->never_recognised},
        {"folds", folds},
        {"confusions", confusions}};
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf(
      "%d-fold cross-validation, %zu skills, K = %d: %d demonstrations, accuracy at %.0f %% "
      "of the trajectory %.1f %%, mean fraction at recognition %.3f, never recognised %d\n",
      opt.folds, names.size(), cfg->hsmm.states, rep->n, opt.at_fraction * 100, rep->accuracy * 100,
      rep->mean_fraction_at_recognition, rep->never_recognised);
  for (size_t i = 0; i < rep->fold_accuracy.size(); ++i) {
    std::printf("  fold %zu: %5.1f %% of %d\n", i, rep->fold_accuracy[i] * 100, rep->fold_n[i]);
  }
  std::printf("errors (truth -> recognised at %.0f %%, '-' = none above lambda_minconf):",
              opt.at_fraction * 100);
  for (const auto& [k, count] : rep->confusions) {
    std::printf(" %s->%s x%d", k.first.c_str(), k.second.c_str(), count);
  }
  std::printf("\n");
  return 0;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  size_t b = 0;
  while (b <= s.size()) {
    const size_t e = s.find(',', b);
    const std::string item = s.substr(b, e == std::string::npos ? std::string::npos : e - b);
    if (!item.empty()) out.push_back(item);
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return out;
}

int feeding_operator(int argc, char** argv) {
  Args a = parse(
      argc, argv, 2,
      {"--out", "--per-destination", "--seed", "--destinations", "--rate", "--duration", "--noise"},
      {});
  if (!a.error.empty() || !a.values.contains("--out")) {
    std::fprintf(stderr, "sai-skills feeding-operator: %s\n%s",
                 a.error.empty() ? "--out is required" : a.error.c_str(), kUsage);
    return 2;
  }
  OperatorOptions opt;
  for (auto ok :
       {read_option(a, "--per-destination", opt.per_destination),
        read_option(a, "--seed", opt.seed), read_option(a, "--rate", opt.rate_hz),
        read_option(a, "--duration", opt.duration_s), read_option(a, "--noise", opt.noise_m)}) {
    if (!ok) return fail(ok.error());
  }
  if (a.values.contains("--destinations")) opt.only = split_list(a.values["--destinations"]);
  const FeedingScene scene = default_feeding_scene();
  auto reaches = generate_feeding_reaches(scene, opt);
  if (!reaches) return fail(reaches.error());
  const std::filesystem::path out = a.values["--out"];
  std::error_code ec;
  std::filesystem::create_directories(out / "commanded", ec);
  if (ec) {
    return fail(
        {ErrorCode::kIo, "cannot create --out folder '" + out.string() + "': " + ec.message()});
  }
  std::map<std::string, std::vector<Trajectory>> commanded;
  std::printf("%-12s %-5s %8s %8s  %-26s %-26s\n", "destination", "demo", "T [s]", "tv [s]",
              "via [m]", "end [m]");
  for (const auto& r : *reaches) {
    const std::string name = r.destination + "_" + std::to_string(r.index) + ".csv";
    auto w = write_reach_csv(r, out / name);
    if (!w) return fail(w.error());
    // The commanded reach as a demonstration (cm, resampled to 0.01 s like an import).
    const int n = static_cast<int>(std::floor(r.duration_s / 0.01 + 1e-9)) + 1;
    std::vector<double> t(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) t[static_cast<size_t>(i)] = i * 0.01;
    Trajectory cm(n, 3);
    size_t k = 0;
    for (int i = 0; i < n; ++i) {
      while (k + 2 < r.t.size() && r.t[k + 1] < t[static_cast<size_t>(i)]) ++k;
      const double dt = r.t[k + 1] - r.t[k];
      const double u =
          dt > 0 ? std::clamp((t[static_cast<size_t>(i)] - r.t[k]) / dt, 0.0, 1.0) : 0.0;
      cm.row(i) = 100.0 * ((1 - u) * r.positions.row(static_cast<Eigen::Index>(k)) +
                           u * r.positions.row(static_cast<Eigen::Index>(k + 1)));
    }
    commanded[r.destination].push_back(std::move(cm));
    std::printf("%-12s %-5d %8.3f %8.3f  (%.3f, %.3f, %.3f)    (%.3f, %.3f, %.3f)\n",
                r.destination.c_str(), r.index, r.duration_s, r.via_time_s, r.via.x(), r.via.y(),
                r.via.z(), r.end.x(), r.end.y(), r.end.z());
  }
  for (const auto& [dest, demos] : commanded) {
    auto w = write_demos_csv(demos, out / "commanded" / (dest + ".csv"));
    if (!w) return fail(w.error());
  }
  std::printf("wrote %zu reaches (arm %s, start (%.3f, %.3f, %.3f) m) to %s\n", reaches->size(),
              scene.arm.c_str(), scene.start.x(), scene.start.y(), scene.start.z(),
              out.string().c_str());
  return 0;
}

int import_record_cmd(int argc, char** argv) {
  ImportOptions opt;
  std::filesystem::path out;
  std::vector<std::filesystem::path> inputs;
  {
    const std::string name = "sai-skills import-record";
    CLI::App app{"sai-host MCAP recordings -> one demonstration per recording (cm, dt)", name};
    app.add_option("recordings", inputs,
                   "REC.mcap files recorded by sai-host (saictl record start FILE.mcap)");
    app.add_option("--out", out, "the demonstrations CSV (demo,t,x,y,z in cm)");
    app.add_option("--arm", opt.arm, "the arm whose end effector is the demonstration");
    std::string dt;
    app.add_option("--dt", dt, "resampling step in s");
    bool no_trim = false;
    app.add_flag("--no-trim", no_trim, "keep the still start and end of each recording");
    std::vector<const char*> args{name.c_str()};
    for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
    if (auto r = cli::try_parse(app, static_cast<int>(args.size()), args.data())) {
      if (r->second.empty()) return r->first;
      std::fprintf(stderr, "sai-skills import-record: %s\n%s", r->second.c_str(), kUsage);
      return 2;
    }
    if (no_trim) opt.trim = false;
    if (!dt.empty()) {
      auto d = parse_double(dt, "--dt");
      if (!d) return fail(d.error());
      opt.dt_s = *d;
    }
  }
  if (out.empty() || inputs.empty()) {
    std::fprintf(stderr,
                 "sai-skills import-record: --out and at least one recording are required\n%s",
                 kUsage);
    return 2;
  }
  std::vector<Trajectory> demos;
  for (const auto& f : inputs) {
    ReadInfo info;
    auto d = import_record(f, opt, &info);
    if (!d) return fail(d.error());
    if (!info.complete) {
      std::fprintf(stderr,
                   "sai-skills import-record: warning: %s is damaged (%s); read %llu robot "
                   "states up to its last complete chunk (`sai-record recover` repairs it)\n",
                   f.string().c_str(), info.stop_reason.c_str(),
                   static_cast<unsigned long long>(info.states));
    }
    std::printf(
        "%s: %ld samples (%.2f s), start (%.1f, %.1f, %.1f) cm, end (%.1f, %.1f, %.1f) cm\n",
        f.string().c_str(), static_cast<long>(d->rows()), (d->rows() - 1) * opt.dt_s, (*d)(0, 0),
        (*d)(0, 1), (*d)(0, 2), (*d)(d->rows() - 1, 0), (*d)(d->rows() - 1, 1),
        (*d)(d->rows() - 1, 2));
    demos.push_back(std::move(*d));
  }
  auto w = write_demos_csv(demos, out);
  if (!w) return fail(w.error());
  std::printf("wrote %zu demonstrations to %s\n", demos.size(), out.string().c_str());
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
  if (cmd == "cv") return cv(argc, argv);
  if (cmd == "feeding-operator") return feeding_operator(argc, argv);
  if (cmd == "import-record") return import_record_cmd(argc, argv);
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }
  std::fprintf(stderr, "sai-skills: unknown command '%s'\n%s", cmd.c_str(), kUsage);
  return 2;
}

}  // namespace sai::host::skill
