// Single shooting of NMPC-MP (eq. 4.44): q_{i+1} = q_i + u_k t_s with k = min(i, ch - 1), the
// last input held from ch to ph. The horizon steps depend on the inputs through S_U (eq. 4.48):
// dq_i/du_k = t_s * shooting_coef(i, k, ch) * I. Header-only, allocation-free.
#pragma once

#include <algorithm>
#include <span>

#include "hal/types.hpp"

namespace sai::rt::nmpc {

// Number of model steps of step i's rollout that input k is applied for.
inline double shooting_coef(int i, int k, int ch) noexcept {
  double c = (k < std::min(i, ch)) ? 1.0 : 0.0;
  if (k == ch - 1 && i > ch) c += static_cast<double>(i - ch);
  return c;
}

// q[0] = q0, q[i] for i = 1..ph from the inputs u (ch x n, row k = u_k); q has ph + 1 entries.
inline void shooting_rollout(const hal::JointArray& q0, const double* u, int n, int ph, int ch,
                             double ts, std::span<hal::JointArray> q) noexcept {
  q[0] = q0;
  for (int i = 1; i <= ph; ++i) {
    const int k = std::min(i - 1, ch - 1);
    for (int j = 0; j < n; ++j) {
      q[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] =
          q[static_cast<std::size_t>(i - 1)][static_cast<std::size_t>(j)] + ts * u[k * n + j];
    }
  }
}

}  // namespace sai::rt::nmpc
