#include "sim/train/train_loop.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "shared/io/atomic_file.hpp"
#include "sim/train/pour_vector_env.hpp"

namespace sai::sim::train {
namespace {

constexpr char kCkptMagic[9] = "SAICKPT1";

void put(std::string& s, const std::string& part) {
  const std::uint64_t n = part.size();
  s.append(reinterpret_cast<const char*>(&n), 8);
  s += part;
}

bool get(const std::string& s, std::size_t& pos, std::string& part) {
  if (pos + 8 > s.size()) return false;
  std::uint64_t n = 0;
  std::memcpy(&n, s.data() + pos, 8);
  pos += 8;
  if (n > s.size() - pos) return false;
  part = s.substr(pos, n);
  pos += n;
  return true;
}

std::string fmt(double v) {
  if (!std::isfinite(v)) return "";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string hms(double s) {
  char b[32];
  const long t = std::lround(std::max(0.0, s));
  std::snprintf(b, sizeof b, "%ldh%02ldm%02lds", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

const char* kCsvHeader =
    "update,steps,lesson,learning_rate,extrinsic_reward,intrinsic_reward,episodes,episode_length,"
    "episode_return,error_g,error_lesson1_g,error_lesson2_g,error_lesson3_g,success_rate,spill_g,"
    "policy_loss,value_loss,entropy,approx_kl,clip_fraction,icm_inverse_loss,icm_forward_loss,"
    "grad_norm,steps_per_s,wall_s\n";

}  // namespace

std::filesystem::path resolve_rom(const TrainConfig& c, const std::filesystem::path& config_dir) {
  std::filesystem::path p(c.rom);
  if (p.is_absolute() || std::filesystem::exists(p)) return p;
  const auto alt = config_dir.parent_path() / p;
  return std::filesystem::exists(alt) ? alt : p;
}

Result<TrainSummary> run_training(const TrainOptions& o, Reducer& reducer) {
  auto cfg = TrainConfig::load(o.config_file);
  if (!cfg) return std::unexpected(cfg.error());
  TrainConfig c = *cfg;
  if (o.steps > 0) c.steps = o.steps;
  if (o.envs > 0) c.envs = o.envs;
  if (o.seed >= 0) c.seed = static_cast<std::uint64_t>(o.seed);
  if (o.icm_off) c.icm.enabled = false;
  auto v = c.validate(o.config_file.string());
  if (!v) return std::unexpected(v.error());
  auto rom = pour::RomTable::load(resolve_rom(c, o.config_dir));
  if (!rom) return std::unexpected(rom.error());
  auto env = PourVectorEnv::create(c, o.config_dir, *rom, reducer.rank());
  if (!env) return std::unexpected(env.error());
  PpoTrainer ppo(c, (*env)->obs_dim(), 2, &reducer);
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) {
    return make_error(ErrorCode::kIo, o.out_dir.string() + ": cannot create: " + ec.message());
  }
  const auto ckpt = o.out_dir / ("checkpoint-rank" + std::to_string(reducer.rank()) + ".bin");
  const auto csv_path = o.out_dir / "log.csv";
  const bool lead = reducer.rank() == 0;
  long long steps = 0;
  std::string csv = kCsvHeader;
  if (o.resume) {
    std::ifstream in(ckpt, std::ios::binary);
    if (!in) return make_error(ErrorCode::kNotFound, ckpt.string() + ": no checkpoint to resume");
    std::ostringstream ss;
    ss << in.rdbuf();
    const std::string s = ss.str();
    std::size_t pos = 8;
    std::string t, e, meta, log;
    if (s.compare(0, 8, kCkptMagic) != 0 || !get(s, pos, t) || !get(s, pos, e) ||
        !get(s, pos, meta) || !get(s, pos, log)) {
      return make_error(ErrorCode::kParse,
                        ckpt.string() + ": not a sai-train checkpoint or truncated");
    }
    auto lt = ppo.load(t);
    if (!lt) return make_error(ErrorCode::kParse, ckpt.string() + ": " + lt.error().message);
    auto le = (*env)->load_state(e);
    if (!le) return make_error(ErrorCode::kParse, ckpt.string() + ": " + le.error().message);
    steps = std::stoll(meta);
    csv = log;
  }
  const int world = reducer.size();
  const long long per_update = static_cast<long long>(c.rollout_steps) * c.envs * world;
  const auto t0 = std::chrono::steady_clock::now();
  const long long steps0 = steps;
  auto save_ckpt = [&]() -> Result<void> {
    std::string s(kCkptMagic, 8);
    put(s, ppo.save());
    put(s, (*env)->save_state());
    put(s, std::to_string(steps));
    put(s, csv);
    auto w = io::write_file_atomic(ckpt, s);
    if (!w) return w;
    if (lead) return io::write_file_atomic(csv_path, csv);
    return {};
  };
  std::vector<EpisodeEnd> ended;
  while (steps < c.steps) {
    const double progress = static_cast<double>(steps) / static_cast<double>(c.steps);
    (*env)->set_progress(progress);
    const double lr = c.learning_rate * (1.0 - progress);
    ended.clear();
    const UpdateStats st = ppo.iterate(**env, lr, ended);
    steps += per_update;
    // Episode statistics over every rank: count, length, return, error (+ per lesson), success,
    // spill.
    std::vector<double> ep(12, 0.0);
    for (const EpisodeEnd& e : ended) {
      ep[0] += 1;
      ep[1] += e.length;
      ep[2] += e.return_;
      ep[3] += e.error_g;
      const auto l = static_cast<std::size_t>(std::min(e.lesson, 2));
      ep[4 + 2 * l] += e.error_g;
      ep[5 + 2 * l] += 1;
      ep[10] += e.error_g <= 10.0 ? 1.0 : 0.0;
      ep[11] += e.spill_g;
    }
    reducer.sum(ep.data(), static_cast<int>(ep.size()));
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double sps = wall > 0 ? static_cast<double>(steps - steps0) / wall : 0.0;
    const double nan = std::nan("");
    const double n_ep = ep[0];
    auto mean = [&](double s, double n) { return n > 0 ? s / n : nan; };
    std::ostringstream row;
    row << ppo.updates() << ',' << steps << ',' << (*env)->lesson() + 1 << ',' << fmt(lr) << ','
        << fmt(st.extrinsic_reward) << ',' << fmt(st.intrinsic_reward) << ',' << n_ep << ','
        << fmt(mean(ep[1], n_ep)) << ',' << fmt(mean(ep[2], n_ep)) << ',' << fmt(mean(ep[3], n_ep))
        << ',' << fmt(mean(ep[4], ep[5])) << ',' << fmt(mean(ep[6], ep[7])) << ','
        << fmt(mean(ep[8], ep[9])) << ',' << fmt(mean(ep[10], n_ep)) << ','
        << fmt(mean(ep[11], n_ep)) << ',' << fmt(st.policy_loss) << ',' << fmt(st.value_loss) << ','
        << fmt(st.entropy) << ',' << fmt(st.approx_kl) << ',' << fmt(st.clip_fraction) << ','
        << fmt(st.icm_inverse_loss) << ',' << fmt(st.icm_forward_loss) << ',' << fmt(st.grad_norm)
        << ',' << fmt(sps) << ',' << fmt(wall) << '\n';
    csv += row.str();
    if (lead && o.progress) {
      const double frac = std::min(1.0, static_cast<double>(steps) / static_cast<double>(c.steps));
      const int bar = static_cast<int>(frac * 30);
      std::fprintf(
          stderr, "\r[%-30s] %5.1f%% %lld/%lld steps  %.0f steps/s  ETA %s  lesson %d  err %.1f g ",
          std::string(static_cast<std::size_t>(bar), '#').c_str(), 100 * frac, steps, c.steps, sps,
          hms(sps > 0 ? static_cast<double>(c.steps - steps) / sps : 0.0).c_str(),
          (*env)->lesson() + 1, n_ep > 0 ? ep[3] / n_ep : nan);
    }
    const bool pause = o.stop_after_updates > 0 && ppo.updates() >= o.stop_after_updates;
    if (ppo.updates() % c.checkpoint_every == 0 || steps >= c.steps || pause) {
      auto w = save_ckpt();
      if (!w) return std::unexpected(w.error());
    }
    if (pause) break;
  }
  if (lead && o.progress) std::fprintf(stderr, "\n");
  TrainSummary sum;
  sum.steps = steps;
  sum.updates = ppo.updates();
  sum.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  sum.steps_per_min =
      sum.wall_s > 0 ? 60.0 * static_cast<double>(steps - steps0) / sum.wall_s : 0.0;
  if (lead) {
    auto f = ppo.export_policy({c.env.max_rotation_speed, c.env.max_translation_speed});
    f.steps = steps;
    f.command = o.command;
    f.features = c.features;
    sum.policy = o.out_dir / "pournet.policy";
    auto w = f.save(sum.policy);
    if (!w) return std::unexpected(w.error());
    auto wc = io::write_file_atomic(csv_path, csv);
    if (!wc) return std::unexpected(wc.error());
  }
  return sum;
}

}  // namespace sai::sim::train
