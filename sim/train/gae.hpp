// Generalised advantage estimation (Schulman et al. 2016), the PPO trainer's return targets.
//   delta_t = r_t + gamma V_{t+1} (1 - done_t) - V_t
//   A_t     = delta_t + gamma lambda (1 - done_t) A_{t+1}
// over a rollout of T steps x N envs stored time-major ([t * n + env]); values has T + 1 rows
// (the last is the bootstrap value of the observation after the rollout).
#pragma once

#include <cstdint>
#include <vector>

namespace sai::sim::train {

inline void compute_gae(int steps, int envs, const std::vector<float>& rewards,
                        const std::vector<float>& values, const std::vector<std::uint8_t>& dones,
                        double gamma, double lambda, std::vector<float>& advantages,
                        std::vector<float>& returns) {
  const auto n = static_cast<std::size_t>(envs);
  advantages.assign(static_cast<std::size_t>(steps) * n, 0.0f);
  returns.assign(advantages.size(), 0.0f);
  for (std::size_t e = 0; e < n; ++e) {
    double next_adv = 0.0;
    for (int t = steps - 1; t >= 0; --t) {
      const std::size_t i = static_cast<std::size_t>(t) * n + e;
      const double not_done = dones[i] != 0 ? 0.0 : 1.0;
      const double delta = rewards[i] + gamma * values[i + n] * not_done - values[i];
      next_adv = delta + gamma * lambda * not_done * next_adv;
      advantages[i] = static_cast<float>(next_adv);
      returns[i] = static_cast<float>(next_adv + values[i]);
    }
  }
}

}  // namespace sai::sim::train
