#include "sim/train/ppo.hpp"

#include <cmath>
#include <numbers>
#include <random>
#include <sstream>

#include <ATen/Parallel.h>
#include <torch/nn.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>
#include <torch/serialize.h>

#include "sim/train/gae.hpp"

namespace sai::sim::train {
namespace {

torch::nn::Sequential mlp(int in, const std::vector<int>& hidden, int out, bool relu,
                          double last_gain) {
  torch::nn::Sequential s;
  int prev = in;
  for (int h : hidden) {
    s->push_back(torch::nn::Linear(prev, h));
    if (relu) {
      s->push_back(torch::nn::ReLU());
    } else {
      s->push_back(torch::nn::Tanh());
    }
    prev = h;
  }
  torch::nn::Linear last(prev, out);
  {
    torch::NoGradGuard g;
    last->weight.mul_(last_gain);
    last->bias.zero_();
  }
  s->push_back(last);
  return s;
}

// Running mean / variance (Chan et al. parallel merge), double precision.
struct RunningNorm {
  std::vector<double> mean, var;
  double count = 1e-4;
  explicit RunningNorm(int n)
      : mean(static_cast<std::size_t>(n), 0.0), var(static_cast<std::size_t>(n), 1.0) {}
  void merge(const std::vector<double>& bsum, const std::vector<double>& bsq, double bcount) {
    if (bcount <= 0.0) return;
    const double tot = count + bcount;
    for (std::size_t k = 0; k < mean.size(); ++k) {
      const double bm = bsum[k] / bcount;
      const double bv = std::max(0.0, bsq[k] / bcount - bm * bm);
      const double d = bm - mean[k];
      const double m2 = var[k] * count + bv * bcount + d * d * count * bcount / tot;
      mean[k] += d * bcount / tot;
      var[k] = m2 / tot;
    }
    count = tot;
  }
  double std_of(std::size_t k) const { return std::sqrt(var[k] + 1e-8); }
};

constexpr double kObsClip = 10.0;

}  // namespace

struct PpoTrainer::Impl {
  TrainConfig c;
  int obs_dim, act_dim;
  Reducer* reducer;
  Reducer local;
  torch::nn::Sequential actor{nullptr}, critic{nullptr};
  torch::Tensor log_std;
  torch::nn::Sequential enc{nullptr}, inv{nullptr}, fwd{nullptr};
  std::unique_ptr<torch::optim::Adam> opt, icm_opt;
  RunningNorm norm;
  // rng: minibatch order over the global batch (the same stream on every rank); env_rng: the
  // action noise of each environment, keyed by its global index (rank * n + i), so that one
  // process with 2N environments and two with N draw the same samples.
  std::mt19937_64 rng;
  std::vector<std::mt19937_64> env_rng;
  long long updates = 0;

  Impl(const TrainConfig& cfg, int od, int ad, Reducer* r)
      : c(cfg), obs_dim(od), act_dim(ad), reducer(r != nullptr ? r : &local), norm(od) {
    torch::manual_seed(c.seed);
    const bool relu = c.activation == "relu";
    actor = mlp(od, c.hidden, ad, relu, 0.01);
    critic = mlp(od, c.hidden, 1, relu, 1.0);
    log_std = torch::full({ad}, c.init_log_std, torch::kFloat32).requires_grad_(true);
    const int f = c.icm.feature_dim, h = c.icm.hidden;
    enc = mlp(od, {h}, f, false, 1.0);
    inv = mlp(2 * f, {h}, ad, false, 1.0);
    fwd = mlp(f + ad, {h}, f, false, 1.0);
    std::vector<torch::Tensor> params = actor->parameters();
    for (auto& p : critic->parameters()) params.push_back(p);
    params.push_back(log_std);
    opt = std::make_unique<torch::optim::Adam>(
        params, torch::optim::AdamOptions(c.learning_rate).eps(1e-5));
    std::vector<torch::Tensor> ip = enc->parameters();
    for (auto& p : inv->parameters()) ip.push_back(p);
    for (auto& p : fwd->parameters()) ip.push_back(p);
    icm_opt =
        std::make_unique<torch::optim::Adam>(ip, torch::optim::AdamOptions(c.icm.learning_rate));
    // Every rank starts from rank 0's parameters.
    for (auto* o : {opt.get(), icm_opt.get()}) {
      for (auto& g : o->param_groups()) {
        for (auto& p : g.params()) {
          torch::NoGradGuard ng;
          auto t = p.contiguous();
          reducer->broadcast(t.data_ptr<float>(), static_cast<int>(t.numel()));
          p.copy_(t);
        }
      }
    }
    rng.seed(c.seed * 0xD1B54A32D192ED03ull + 3);
  }

  void ensure_env_rngs(int n) {
    if (static_cast<int>(env_rng.size()) == n) return;
    env_rng.clear();
    const auto first = static_cast<std::uint64_t>(reducer->rank()) * static_cast<std::uint64_t>(n);
    for (int i = 0; i < n; ++i) {
      std::seed_seq sq{c.seed, first + static_cast<std::uint64_t>(i), std::uint64_t{0x5A1}};
      env_rng.emplace_back(sq);
    }
  }

  static double uniform(std::mt19937_64& g) {
    return (static_cast<double>(g() >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }
  // Box-Muller without a cached second value: the generator alone is the state.
  static float gauss(std::mt19937_64& g) {
    const double u1 = uniform(g), u2 = uniform(g);
    return static_cast<float>(std::sqrt(-2.0 * std::log(u1)) *
                              std::cos(2.0 * std::numbers::pi * u2));
  }

  torch::Tensor normalize(const std::vector<float>& raw, int n) const {
    auto t = torch::empty({n, obs_dim}, torch::kFloat32);
    float* p = t.data_ptr<float>();
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < obs_dim; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        const double z =
            (raw[static_cast<std::size_t>(i * obs_dim + k)] - norm.mean[kk]) / norm.std_of(kk);
        p[i * obs_dim + k] = static_cast<float>(std::clamp(z, -kObsClip, kObsClip));
      }
    }
    return t;
  }

  // Sums the gradients over ranks: each rank's loss is its share of the global minibatch's.
  void reduce_grads(torch::optim::Optimizer& o) {
    if (reducer->size() <= 1) return;
    std::vector<torch::Tensor> gs;
    for (auto& g : o.param_groups()) {
      for (auto& p : g.params()) {
        if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
        gs.push_back(p.grad());
      }
    }
    auto flat = torch::cat([&] {
                  std::vector<torch::Tensor> v;
                  for (auto& g : gs) v.push_back(g.reshape({-1}));
                  return v;
                }())
                    .contiguous();
    reducer->sum(flat.data_ptr<float>(), static_cast<int>(flat.numel()));
    std::int64_t off = 0;
    for (auto& g : gs) {
      const auto n = g.numel();
      g.copy_(flat.slice(0, off, off + n).reshape(g.sizes()));
      off += n;
    }
  }

  torch::Tensor log_prob(const torch::Tensor& mean, const torch::Tensor& a) const {
    const auto std = log_std.exp();
    return (-0.5 * ((a - mean) / std).pow(2) - log_std - 0.5 * std::log(2.0 * std::numbers::pi))
        .sum(-1);
  }

  std::pair<torch::Tensor, torch::Tensor> icm_terms(const torch::Tensor& s, const torch::Tensor& a,
                                                    const torch::Tensor& s2) {
    const auto f1 = enc->forward(s), f2 = enc->forward(s2);
    const auto a_hat = inv->forward(torch::cat({f1, f2}, 1));
    const auto f2_hat = fwd->forward(torch::cat({f1, a.clamp(-1.0, 1.0)}, 1));
    const auto inv_loss = (a_hat - a.clamp(-1.0, 1.0)).pow(2).sum(1);  // per sample
    const auto fwd_err = 0.5 * (f2_hat - f2.detach()).pow(2).sum(1);   // per sample
    return {inv_loss, fwd_err};
  }
};

PpoTrainer::PpoTrainer(const TrainConfig& config, int obs_dim, int act_dim, Reducer* reducer)
    : impl_(std::make_unique<Impl>(config, obs_dim, act_dim, reducer)) {
  at::set_num_threads(1);
}

PpoTrainer::~PpoTrainer() = default;

long long PpoTrainer::updates() const { return impl_->updates; }

UpdateStats PpoTrainer::iterate(VectorEnv& env, double lr, std::vector<EpisodeEnd>& ended) {
  Impl& m = *impl_;
  const int n = env.size(), T = m.c.rollout_steps, od = m.obs_dim, ad = m.act_dim;
  const auto N = static_cast<std::size_t>(n);
  std::vector<float> raw, obs_all(static_cast<std::size_t>(T) * N * static_cast<std::size_t>(od));
  std::vector<float> next_raw(obs_all.size());
  std::vector<float> acts(static_cast<std::size_t>(T) * N * static_cast<std::size_t>(ad));
  std::vector<float> logps(static_cast<std::size_t>(T) * N),
      values((static_cast<std::size_t>(T) + 1) * N);
  std::vector<float> rewards(static_cast<std::size_t>(T) * N);
  std::vector<std::uint8_t> dones(static_cast<std::size_t>(T) * N);
  std::vector<double> bsum(static_cast<std::size_t>(od), 0.0),
      bsq(static_cast<std::size_t>(od), 0.0);
  StepBatch sb;
  std::vector<float> a(N * static_cast<std::size_t>(ad));
  const auto stdv = m.log_std.detach().exp();
  const float* sd = stdv.data_ptr<float>();
  m.ensure_env_rngs(n);
  for (int t = 0; t < T; ++t) {
    env.observe(raw);
    std::copy(raw.begin(), raw.end(),
              obs_all.begin() + static_cast<long>(static_cast<std::size_t>(t) * N *
                                                  static_cast<std::size_t>(od)));
    for (std::size_t i = 0; i < raw.size(); ++i) {
      bsum[i % static_cast<std::size_t>(od)] += raw[i];
      bsq[i % static_cast<std::size_t>(od)] += static_cast<double>(raw[i]) * raw[i];
    }
    torch::NoGradGuard ng;
    const auto x = m.normalize(raw, n);
    const auto mean = m.actor->forward(x).contiguous();
    const auto v = m.critic->forward(x).reshape({-1}).contiguous();
    const float* mp = mean.data_ptr<float>();
    for (std::size_t i = 0; i < N; ++i) {
      double lp = 0.0;
      for (int k = 0; k < ad; ++k) {
        const std::size_t j = i * static_cast<std::size_t>(ad) + static_cast<std::size_t>(k);
        const float e = Impl::gauss(m.env_rng[i]);
        a[j] = mp[j] + sd[k] * e;
        lp += -0.5 * static_cast<double>(e) * e - std::log(static_cast<double>(sd[k])) -
              0.5 * std::log(2.0 * std::numbers::pi);
      }
      logps[static_cast<std::size_t>(t) * N + i] = static_cast<float>(lp);
      values[static_cast<std::size_t>(t) * N + i] = v.data_ptr<float>()[i];
    }
    std::copy(a.begin(), a.end(),
              acts.begin() + static_cast<long>(static_cast<std::size_t>(t) * N *
                                               static_cast<std::size_t>(ad)));
    env.step(a, sb);
    for (std::size_t i = 0; i < N; ++i) {
      rewards[static_cast<std::size_t>(t) * N + i] = sb.rewards[i];
      dones[static_cast<std::size_t>(t) * N + i] = sb.dones[i];
    }
    std::copy(sb.terminal_obs.begin(), sb.terminal_obs.end(),
              next_raw.begin() + static_cast<long>(static_cast<std::size_t>(t) * N *
                                                   static_cast<std::size_t>(od)));
    ended.insert(ended.end(), sb.ended.begin(), sb.ended.end());
  }
  const int B = T * n;
  torch::Tensor x_all, x_next, a_all;
  {
    torch::NoGradGuard ng;
    env.observe(raw);
    const auto v = m.critic->forward(m.normalize(raw, n)).reshape({-1}).contiguous();
    for (std::size_t i = 0; i < N; ++i)
      values[static_cast<std::size_t>(T) * N + i] = v.data_ptr<float>()[i];
    x_all = m.normalize(obs_all, B);
    x_next = m.normalize(next_raw, B);
    a_all = torch::from_blob(acts.data(), {B, ad}, torch::kFloat32).clone();
  }
  UpdateStats st;
  double ext = 0.0;
  for (float r : rewards) ext += r;
  st.extrinsic_reward = ext / B;
  if (m.c.icm.enabled) {
    torch::NoGradGuard ng;
    const auto [inv_l, fwd_e] = m.icm_terms(x_all, a_all, x_next);
    const auto ri = (fwd_e * m.c.icm.eta).contiguous();
    const float* p = ri.data_ptr<float>();
    double s = 0.0;
    for (int i = 0; i < B; ++i) {
      rewards[static_cast<std::size_t>(i)] += p[i];
      s += p[i];
    }
    st.intrinsic_reward = s / B;
  }
  std::vector<float> adv, ret;
  compute_gae(T, n, rewards, values, dones, m.c.gamma, m.c.lambda, adv, ret);
  const auto adv_t = torch::from_blob(adv.data(), {B}, torch::kFloat32).clone();
  const auto ret_t = torch::from_blob(ret.data(), {B}, torch::kFloat32).clone();
  const auto logp_t = torch::from_blob(logps.data(), {B}, torch::kFloat32).clone();
  const auto val_t = torch::from_blob(values.data(), {B}, torch::kFloat32).clone();
  for (auto& g : m.opt->param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
  const double icm_lr = m.c.icm.learning_rate * lr / m.c.learning_rate;
  for (auto& g : m.icm_opt->param_groups())
    static_cast<torch::optim::AdamOptions&>(g.options()).lr(icm_lr);
  // Minibatches over the global batch: sample (t, global env g) is t * G + g, G = n * world;
  // this rank holds g in [rank * n, rank * n + n). Every rank draws the same permutation, takes
  // its samples of each minibatch, normalises the advantages with the minibatch's global mean /
  // std, and scales its losses by the global minibatch size: the summed gradient is then the
  // one a single process with all G environments computes (up to floating-point reordering).
  const int world = m.reducer->size();
  const long long G = static_cast<long long>(n) * world,
                  lo = static_cast<long long>(n) * m.reducer->rank();
  const long long Bg = static_cast<long long>(T) * G;
  const long long mb = std::max(1LL, Bg / m.c.minibatches);
  std::vector<std::int64_t> perm(static_cast<std::size_t>(Bg)), local;
  local.reserve(static_cast<std::size_t>(mb));
  double kl_sum = 0.0, clip_sum = 0.0, samples = 0.0;
  int count = 0;
  for (int ep = 0; ep < m.c.epochs; ++ep) {
    for (long long i = 0; i < Bg; ++i) perm[static_cast<std::size_t>(i)] = i;
    for (long long i = Bg - 1; i > 0; --i) {
      const auto j = static_cast<std::size_t>(m.rng() % static_cast<std::uint64_t>(i + 1));
      std::swap(perm[static_cast<std::size_t>(i)], perm[j]);
    }
    for (long long s0 = 0; s0 + mb <= Bg; s0 += mb) {
      local.clear();
      for (long long k = s0; k < s0 + mb; ++k) {
        const std::int64_t g = perm[static_cast<std::size_t>(k)];
        const std::int64_t e = g % G, t = g / G;
        if (e >= lo && e < lo + n) local.push_back(t * n + (e - lo));
      }
      const auto idx =
          torch::from_blob(local.data(), {static_cast<std::int64_t>(local.size())}, torch::kInt64)
              .clone();
      const auto x = x_all.index_select(0, idx), act = a_all.index_select(0, idx);
      auto adv_b = adv_t.index_select(0, idx);
      {
        double mom[3] = {0.0, 0.0, static_cast<double>(local.size())};
        const float* ap = adv_b.data_ptr<float>();
        for (std::size_t k = 0; k < local.size(); ++k) {
          mom[0] += ap[k];
          mom[1] += static_cast<double>(ap[k]) * ap[k];
        }
        m.reducer->sum(mom, 3);
        const double mean = mom[0] / mom[2];
        const double var =
            mom[2] > 1.0 ? std::max(0.0, (mom[1] - mom[2] * mean * mean) / (mom[2] - 1.0)) : 0.0;
        adv_b = (adv_b - static_cast<float>(mean)) / static_cast<float>(std::sqrt(var) + 1e-8);
      }
      const double inv_mb = 1.0 / static_cast<double>(mb);
      const auto mean = m.actor->forward(x);
      const auto logp = m.log_prob(mean, act);
      const auto ratio = (logp - logp_t.index_select(0, idx)).exp();
      const auto s1 = ratio * adv_b, s2 = ratio.clamp(1.0 - m.c.clip, 1.0 + m.c.clip) * adv_b;
      const auto pol = -torch::min(s1, s2).sum() * inv_mb;
      const auto v = m.critic->forward(x).reshape({-1});
      const auto v_old = val_t.index_select(0, idx), r_b = ret_t.index_select(0, idx);
      const auto v_clip = v_old + (v - v_old).clamp(-m.c.value_clip, m.c.value_clip);
      const auto vl = 0.5 * torch::max((v - r_b).pow(2), (v_clip - r_b).pow(2)).sum() * inv_mb;
      const auto ent = (m.log_std + 0.5 * std::log(2.0 * std::numbers::pi * std::numbers::e)).sum();
      const auto loss = pol + m.c.value_coef * vl - m.c.entropy_coef / world * ent;
      m.opt->zero_grad();
      loss.backward();
      m.reduce_grads(*m.opt);
      std::vector<torch::Tensor> ps;
      for (auto& g : m.opt->param_groups())
        for (auto& p : g.params()) ps.push_back(p);
      st.grad_norm += torch::nn::utils::clip_grad_norm_(ps, m.c.max_grad_norm);
      m.opt->step();
      {
        torch::NoGradGuard ng;
        const auto lr_ = ratio.log();
        kl_sum += ((ratio - 1.0) - lr_).sum().item<double>();
        clip_sum += ((ratio - 1.0).abs() > m.c.clip).to(torch::kFloat32).sum().item<double>();
        samples += static_cast<double>(local.size());
        st.policy_loss += pol.item<double>();
        st.value_loss += vl.item<double>();
        st.entropy += ent.item<double>();
      }
      if (m.c.icm.enabled) {
        const auto [inv_l, fwd_e] = m.icm_terms(x, act, x_next.index_select(0, idx));
        const auto li = inv_l.sum() * inv_mb, lf = fwd_e.sum() * inv_mb;
        const auto icm_loss = (1.0 - m.c.icm.beta) * li + m.c.icm.beta * lf;
        m.icm_opt->zero_grad();
        icm_loss.backward();
        m.reduce_grads(*m.icm_opt);
        m.icm_opt->step();
        st.icm_inverse_loss += li.item<double>();
        st.icm_forward_loss += lf.item<double>();
      }
      ++count;
    }
  }
  {
    // Losses are this rank's shares of the global ones; KL and clip fraction are per sample.
    double sums[7] = {kl_sum,
                      clip_sum,
                      samples,
                      st.policy_loss,
                      st.value_loss,
                      st.icm_inverse_loss,
                      st.icm_forward_loss};
    m.reducer->sum(sums, 7);
    st.approx_kl = sums[2] > 0 ? sums[0] / sums[2] * count : 0.0;
    st.clip_fraction = sums[2] > 0 ? sums[1] / sums[2] * count : 0.0;
    st.policy_loss = sums[3];
    st.value_loss = sums[4];
    st.icm_inverse_loss = sums[5];
    st.icm_forward_loss = sums[6];
  }
  if (count > 0) {
    for (double* p :
         {&st.policy_loss, &st.value_loss, &st.entropy, &st.approx_kl, &st.clip_fraction,
          &st.icm_inverse_loss, &st.icm_forward_loss, &st.grad_norm}) {
      *p /= count;
    }
  }
  // Observation statistics of this rollout, merged over ranks.
  std::vector<double> red(bsum);
  red.insert(red.end(), bsq.begin(), bsq.end());
  red.push_back(static_cast<double>(B));
  m.reducer->sum(red.data(), static_cast<int>(red.size()));
  m.norm.merge(std::vector<double>(red.begin(), red.begin() + od),
               std::vector<double>(red.begin() + od, red.begin() + 2 * od), red.back());
  ++m.updates;
  return st;
}

std::string PpoTrainer::save() const {
  const Impl& m = *impl_;
  torch::serialize::OutputArchive ar;
  torch::serialize::OutputArchive a1, a2, a3, a4, a5, o1, o2;
  m.actor->save(a1);
  m.critic->save(a2);
  m.enc->save(a3);
  m.inv->save(a4);
  m.fwd->save(a5);
  m.opt->save(o1);
  m.icm_opt->save(o2);
  ar.write("actor", a1);
  ar.write("critic", a2);
  ar.write("enc", a3);
  ar.write("inv", a4);
  ar.write("fwd", a5);
  ar.write("opt", o1);
  ar.write("icm_opt", o2);
  ar.write("log_std", m.log_std.detach());
  std::ostringstream s;
  s.precision(17);
  s << m.updates << ' ' << m.norm.count;
  for (std::size_t k = 0; k < m.norm.mean.size(); ++k)
    s << ' ' << m.norm.mean[k] << ' ' << m.norm.var[k];
  s << ' ' << m.rng << ' ' << m.env_rng.size();
  for (const auto& g : m.env_rng) s << ' ' << g;
  const std::string blob = s.str();
  ar.write("state", torch::from_blob(const_cast<char*>(blob.data()),
                                     {static_cast<long>(blob.size())}, torch::kUInt8)
                        .clone());
  std::ostringstream out;
  ar.save_to(out);
  return out.str();
}

Result<void> PpoTrainer::load(const std::string& bytes) {
  Impl& m = *impl_;
  try {
    torch::serialize::InputArchive ar;
    std::istringstream in(bytes);
    ar.load_from(in);
    torch::serialize::InputArchive a1, a2, a3, a4, a5, o1, o2;
    ar.read("actor", a1);
    ar.read("critic", a2);
    ar.read("enc", a3);
    ar.read("inv", a4);
    ar.read("fwd", a5);
    ar.read("opt", o1);
    ar.read("icm_opt", o2);
    m.actor->load(a1);
    m.critic->load(a2);
    m.enc->load(a3);
    m.inv->load(a4);
    m.fwd->load(a5);
    torch::Tensor ls;
    ar.read("log_std", ls);
    {
      torch::NoGradGuard ng;
      if (ls.sizes() != m.log_std.sizes()) throw std::runtime_error("log_std has another size");
      m.log_std.copy_(ls);
    }
    m.opt->load(o1);
    m.icm_opt->load(o2);
    torch::Tensor blob;
    ar.read("state", blob);
    blob = blob.contiguous();
    std::istringstream s(std::string(reinterpret_cast<const char*>(blob.data_ptr<std::uint8_t>()),
                                     static_cast<std::size_t>(blob.numel())));
    s >> m.updates >> m.norm.count;
    for (std::size_t k = 0; k < m.norm.mean.size(); ++k) s >> m.norm.mean[k] >> m.norm.var[k];
    s >> m.rng;
    std::size_t ne = 0;
    s >> ne;
    if (!s || ne > 65536) throw std::runtime_error("trainer state truncated");
    m.env_rng.resize(ne);
    for (auto& g : m.env_rng) s >> g;
    if (!s) throw std::runtime_error("trainer state truncated");
  } catch (const std::exception& e) {
    return make_error(ErrorCode::kParse, std::string("checkpoint: cannot restore the trainer (") +
                                             e.what() + "): is it from another config?");
  }
  return {};
}

host::pour::PolicyFile PpoTrainer::export_policy(const std::vector<double>& action_scale) const {
  const Impl& m = *impl_;
  host::pour::PolicyFile f;
  const auto acti =
      m.c.activation == "relu" ? host::pour::Activation::kRelu : host::pour::Activation::kTanh;
  for (const auto& mod : m.actor->children()) {
    if (auto* lin = mod->as<torch::nn::Linear>()) {
      host::pour::PolicyLayer l;
      const auto w = lin->weight.detach().to(torch::kFloat64).contiguous();
      const auto b = lin->bias.detach().to(torch::kFloat64).contiguous();
      l.weight =
          Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
              w.data_ptr<double>(), w.size(0), w.size(1));
      l.bias = Eigen::Map<const Eigen::VectorXd>(b.data_ptr<double>(), b.size(0));
      l.activation = acti;
      f.layers.push_back(std::move(l));
    }
  }
  f.layers.back().activation = host::pour::Activation::kIdentity;
  f.obs_mean.resize(m.obs_dim);
  f.obs_std.resize(m.obs_dim);
  for (int k = 0; k < m.obs_dim; ++k) {
    f.obs_mean(k) = m.norm.mean[static_cast<std::size_t>(k)];
    f.obs_std(k) = m.norm.std_of(static_cast<std::size_t>(k));
  }
  f.obs_clip = kObsClip;
  f.action_scale = Eigen::Map<const Eigen::VectorXd>(action_scale.data(),
                                                     static_cast<long>(action_scale.size()));
  f.train_config = m.c.text;
  return f;
}

std::vector<float> PpoTrainer::actor_mean(const std::vector<float>& obs) const {
  torch::NoGradGuard ng;
  const int n = static_cast<int>(obs.size()) / impl_->obs_dim;
  const auto y = impl_->actor->forward(impl_->normalize(obs, n)).contiguous();
  return {y.data_ptr<float>(), y.data_ptr<float>() + y.numel()};
}

std::vector<float> PpoTrainer::value(const std::vector<float>& obs) const {
  torch::NoGradGuard ng;
  const int n = static_cast<int>(obs.size()) / impl_->obs_dim;
  const auto y = impl_->critic->forward(impl_->normalize(obs, n)).contiguous();
  return {y.data_ptr<float>(), y.data_ptr<float>() + y.numel()};
}

std::pair<double, double> PpoTrainer::icm_losses(const std::vector<float>& obs,
                                                 const std::vector<float>& actions,
                                                 const std::vector<float>& next_obs) const {
  torch::NoGradGuard ng;
  Impl& m = *impl_;
  const int n = static_cast<int>(obs.size()) / m.obs_dim;
  auto a =
      torch::from_blob(const_cast<float*>(actions.data()), {n, m.act_dim}, torch::kFloat32).clone();
  const auto [i, f] = m.icm_terms(m.normalize(obs, n), a, m.normalize(next_obs, n));
  return {i.mean().item<double>(), f.mean().item<double>()};
}

void PpoTrainer::train_icm(const std::vector<float>& obs, const std::vector<float>& actions,
                           const std::vector<float>& next_obs) {
  Impl& m = *impl_;
  const int n = static_cast<int>(obs.size()) / m.obs_dim;
  auto a =
      torch::from_blob(const_cast<float*>(actions.data()), {n, m.act_dim}, torch::kFloat32).clone();
  const auto [i, f] = m.icm_terms(m.normalize(obs, n), a, m.normalize(next_obs, n));
  const auto loss = (1.0 - m.c.icm.beta) * i.mean() + m.c.icm.beta * f.mean();
  m.icm_opt->zero_grad();
  loss.backward();
  m.icm_opt->step();
}

}  // namespace sai::sim::train
