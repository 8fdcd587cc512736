#include "sim/liquid/pbf_solver.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace sai::sim::liquid {
namespace {


inline Vec3f sub(const Vec3f& a, const Vec3f& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline float dot(const Vec3f& a, const Vec3f& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3f cross(const Vec3f& a, const Vec3f& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// local = R^T (p - t)
inline Vec3f inv_xform(const float* r, const float* t, const Vec3f& p) {
  const float dx = p.x - t[0], dy = p.y - t[1], dz = p.z - t[2];
  return {r[0] * dx + r[3] * dy + r[6] * dz, r[1] * dx + r[4] * dy + r[7] * dz,
          r[2] * dx + r[5] * dy + r[8] * dz};
}
// world = R q + t
inline Vec3f xform(const float* r, const float* t, const Vec3f& q) {
  return {r[0] * q.x + r[1] * q.y + r[2] * q.z + t[0], r[3] * q.x + r[4] * q.y + r[5] * q.z + t[1],
          r[6] * q.x + r[7] * q.y + r[8] * q.z + t[2]};
}
inline Vec3f rotate(const float* r, const Vec3f& q) {
  return {r[0] * q.x + r[1] * q.y + r[2] * q.z, r[3] * q.x + r[4] * q.y + r[5] * q.z,
          r[6] * q.x + r[7] * q.y + r[8] * q.z};
}

void store_pose(const Eigen::Isometry3d& pose, float* r, float* t) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r[i * 3 + j] = static_cast<float>(pose.linear()(i, j));
    t[i] = static_cast<float>(pose.translation()(i));
  }
}

}  // namespace

PbfSolver::PbfSolver(const SolverParams& params, const LiquidProfile& liquid)
    : params_(params), liquid_(liquid) {
  const double d = params_.rest_distance;
  const double h = params_.kernel_ratio * d;
  h_ = static_cast<float>(h);
  h2_ = h_ * h_;
  radius_ = static_cast<float>(0.5 * d);
  poly6_ = static_cast<float>(315.0 / (64.0 * std::numbers::pi * std::pow(h, 9)));
  spiky_ = static_cast<float>(-45.0 / (std::numbers::pi * std::pow(h, 6)));
  // Calibrate on a full cubic lattice of spacing d: the kernel sum gives the particle volume
  // (so that rho/rho0 = 1 exactly at rest) and the rest-state denominator of lambda.
  double wsum = 0.0, g2sum = 0.0;
  const int n = static_cast<int>(std::ceil(params_.kernel_ratio)) + 1;
  for (int i = -n; i <= n; ++i)
    for (int j = -n; j <= n; ++j)
      for (int k = -n; k <= n; ++k) {
        const double r = d * std::sqrt(double(i * i + j * j + k * k));
        if (r >= h) continue;
        wsum += 315.0 / (64.0 * std::numbers::pi * std::pow(h, 9)) * std::pow(h * h - r * r, 3);
        if (r > 0.0) {
          const double g = 45.0 / (std::numbers::pi * std::pow(h, 6)) * (h - r) * (h - r);
          g2sum += g * g;
        }
      }
  const double vol = 1.0 / wsum;
  vol_ = static_cast<float>(vol);
  const double dref = vol * vol * g2sum;
  inv_dref_ = static_cast<float>(1.0 / dref);
  eps_ = static_cast<float>(params_.cfm_relaxation * dref);
  const double dq = params_.scorr_dq * h;
  w_dq_ = static_cast<float>(315.0 / (64.0 * std::numbers::pi * std::pow(h, 9)) *
                             std::pow(h * h - dq * dq, 3));
}

void PbfSolver::set_liquid(const LiquidProfile& liquid) { liquid_ = liquid; }

double PbfSolver::particle_mass() const {
  return liquid_.density * std::pow(params_.rest_distance, 3);
}

int PbfSolver::add_container(const ContainerShape* shape, const Eigen::Isometry3d& pose) {
  Solid s;
  s.shape = shape;
  store_pose(pose, s.r_prev, s.t_prev);
  store_pose(pose, s.r_cur, s.t_cur);
  containers_.push_back(s);
  return static_cast<int>(containers_.size()) - 1;
}

void PbfSolver::set_container_pose(int id, const Eigen::Isometry3d& pose) {
  Solid& s = containers_[static_cast<size_t>(id)];
  store_pose(pose, s.r_cur, s.t_cur);
}

Eigen::Isometry3d PbfSolver::container_pose(int id) const {
  const Solid& s = containers_[static_cast<size_t>(id)];
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) p.linear()(i, j) = s.r_cur[i * 3 + j];
    p.translation()(i) = s.t_cur[i];
  }
  return p;
}

Vec3f PbfSolver::to_local(int id, const Vec3f& p) const {
  const Solid& s = containers_[static_cast<size_t>(id)];
  return inv_xform(s.r_cur, s.t_cur, p);
}

void PbfSolver::add_particles(std::span<const Vec3f> positions) {
  for (const Vec3f& p : positions) {
    id_.push_back(static_cast<std::uint32_t>(x_.size()));
    x_.push_back(p);
    v_.push_back({});
  }
  const std::size_t n = x_.size();
  xp_.resize(n);
  tmp_a_.resize(n);
  tmp_b_.resize(n);
  omega_.resize(n);
  lambda_.resize(n);
  density_.resize(n);
  nb_count_.resize(n);
  nb_.resize(n * kMaxNeighbours);
  pair_grad_.resize(n * kMaxNeighbours);
  pair_scorr_.resize(n * kMaxNeighbours);
  cell_of_.resize(n);
  perm_.resize(n);
}

namespace {
// Spatial hash of a grid cell (Teschner et al. 2003), table size a power of two.
inline std::uint32_t cell_hash(int x, int y, int z, std::uint32_t mask) {
  return (static_cast<std::uint32_t>(x) * 73856093u ^ static_cast<std::uint32_t>(y) * 19349663u ^
          static_cast<std::uint32_t>(z) * 83492791u) &
         mask;
}
inline std::uint64_t pack_cell(int x, int y, int z) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(x) & 0x1FFFFFu) << 42) |
         (static_cast<std::uint64_t>(static_cast<std::uint32_t>(y) & 0x1FFFFFu) << 21) |
         static_cast<std::uint64_t>(static_cast<std::uint32_t>(z) & 0x1FFFFFu);
}
}  // namespace

void PbfSolver::sort_and_find_neighbours() {
  const int n = static_cast<int>(x_.size());
  if (n == 0) return;
  // Hashed uniform grid (cell = h): memory O(particles) however far the liquid spreads.
  std::uint32_t table = 64;
  while (table < 2u * static_cast<std::uint32_t>(n)) table <<= 1;
  const std::uint32_t mask = table - 1;
  const float inv_h = 1.0f / h_;
  cell_start_.assign(table + 1, 0);
  auto coord = [inv_h](float v) { return static_cast<int>(std::floor(v * inv_h)); };
  for (int i = 0; i < n; ++i) {
    const Vec3f& p = xp_[static_cast<size_t>(i)];
    const std::uint32_t c = cell_hash(coord(p.x), coord(p.y), coord(p.z), mask);
    cell_of_[static_cast<size_t>(i)] = c;
    ++cell_start_[c + 1];
  }
  for (std::uint32_t c = 0; c < table; ++c) cell_start_[c + 1] += cell_start_[c];
  fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (int i = 0; i < n; ++i) perm_[fill_[cell_of_[static_cast<size_t>(i)]]++] = static_cast<std::uint32_t>(i);
  // Re-order particles by bucket (counting sort: stable, so deterministic).
  for (int k = 0; k < n; ++k) tmp_a_[static_cast<size_t>(k)] = x_[perm_[static_cast<size_t>(k)]];
  x_.swap(tmp_a_);
  for (int k = 0; k < n; ++k) tmp_a_[static_cast<size_t>(k)] = xp_[perm_[static_cast<size_t>(k)]];
  xp_.swap(tmp_a_);
  for (int k = 0; k < n; ++k) tmp_a_[static_cast<size_t>(k)] = v_[perm_[static_cast<size_t>(k)]];
  v_.swap(tmp_a_);
  id_tmp_.resize(id_.size());
  for (int k = 0; k < n; ++k) id_tmp_[static_cast<size_t>(k)] = id_[perm_[static_cast<size_t>(k)]];
  id_.swap(id_tmp_);
  cell_key_.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const Vec3f& p = xp_[static_cast<size_t>(k)];
    cell_key_[static_cast<size_t>(k)] = pack_cell(coord(p.x), coord(p.y), coord(p.z));
  }

#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    const Vec3f pi = xp_[static_cast<size_t>(i)];
    const int cx = coord(pi.x), cy = coord(pi.y), cz = coord(pi.z);
    int count = 0;
    int* out = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
    for (int z = cz - 1; z <= cz + 1; ++z) {
      for (int y = cy - 1; y <= cy + 1; ++y) {
        for (int x = cx - 1; x <= cx + 1; ++x) {
          const std::uint32_t c = cell_hash(x, y, z, mask);
          const std::uint64_t key = pack_cell(x, y, z);
          const std::uint32_t b = cell_start_[c], e = cell_start_[c + 1];
          for (std::uint32_t j = b; j < e; ++j) {
            // A bucket may hold several cells (hash collisions): visit only this cell's particles,
            // so that every neighbour is found exactly once.
            if (cell_key_[j] != key || static_cast<int>(j) == i) continue;
            const Vec3f d = sub(pi, xp_[j]);
            if (dot(d, d) < h2_ && count < kMaxNeighbours) out[count++] = static_cast<int>(j);
          }
        }
      }
    }
    nb_count_[static_cast<size_t>(i)] = count;
  }
}

void PbfSolver::collide(Vec3f& p, const Vec3f& x0) const {
  const float rp = radius_;
  const float mu_s = static_cast<float>(liquid_.static_friction);
  const float mu_k = static_cast<float>(liquid_.dynamic_friction);
  for (const Solid& s : containers_) {
    const ContainerShape& sh = *s.shape;
    Vec3f q1 = inv_xform(s.r_cur, s.t_cur, p);
    const Vec3f q0 = inv_xform(s.r_prev, s.t_prev, x0);
    const float br = sh.bound_radius() + rp;
    auto outside = [&](const Vec3f& q) {
      return q.x * q.x + q.y * q.y > br * br || q.z > sh.z_max() + rp || q.z < sh.z_min() - rp;
    };
    const float cr = sh.clear_radius() - rp;
    auto clear_inside = [&](const Vec3f& q) {
      return q.z > rp && q.x * q.x + q.y * q.y < cr * cr;
    };
    if ((outside(q1) && outside(q0)) || (clear_inside(q1) && clear_inside(q0))) continue;
    float nx, ny, nz;
    const Vec3f seg = sub(q1, q0);
    const float len = std::sqrt(dot(seg, seg));
    const int steps = std::max(1, static_cast<int>(std::ceil(len / (0.5f * rp))));
    float n0x, n0y, n0z;
    const float sd0 = steps > 1 ? sh.signed_distance(q0.x, q0.y, q0.z, n0x, n0y, n0z) : 0.0f;
    bool hit = false;
    Vec3f qc{};
    float pen = 0.0f;
    for (int k = 1; k <= steps; ++k) {
      const float t = static_cast<float>(k) / static_cast<float>(steps);
      const Vec3f qs{q0.x + t * seg.x, q0.y + t * seg.y, q0.z + t * seg.z};
      const float sd = sh.signed_distance(qs.x, qs.y, qs.z, nx, ny, nz);
      if (sd < rp && (steps == 1 || sd < sd0 || k == steps)) {
        pen = rp - sd;
        qc = {qs.x + pen * nx, qs.y + pen * ny, qs.z + pen * nz};
        hit = true;
        break;
      }
    }
    if (!hit) continue;
    // Friction on the motion relative to the wall (q0 -> qc in the container frame).
    const Vec3f dq = sub(qc, q0);
    const float dn = dq.x * nx + dq.y * ny + dq.z * nz;
    Vec3f dt{dq.x - dn * nx, dq.y - dn * ny, dq.z - dn * nz};
    const float lt = std::sqrt(dot(dt, dt));
    if (lt > 0.0f) {
      const float f = lt < mu_s * pen ? 1.0f : std::min(1.0f, mu_k * pen / lt);
      qc.x -= f * dt.x, qc.y -= f * dt.y, qc.z -= f * dt.z;
    }
    q1 = qc;
    p = xform(s.r_cur, s.t_cur, q1);
  }
  if (params_.table) {
    const float zt = static_cast<float>(params_.table_z) + rp;
    if (p.z < zt) {
      const float pen = zt - p.z;
      p.z = zt;
      const float tx = p.x - x0.x, ty = p.y - x0.y;
      const float lt = std::sqrt(tx * tx + ty * ty);
      if (lt > 0.0f) {
        const float mu = static_cast<float>(params_.table_friction);
        const float f = std::min(1.0f, mu * pen / lt);
        p.x -= f * tx, p.y -= f * ty;
      }
    }
  }
  const float w = static_cast<float>(params_.world_half_extent) - rp;
  p.x = std::clamp(p.x, -w, w);
  p.y = std::clamp(p.y, -w, w);
  p.z = std::min(p.z, static_cast<float>(params_.table_z + 1.0));
}

void PbfSolver::solve_iteration() {
  const int n = static_cast<int>(x_.size());
  const float w0 = poly6_ * h2_ * h2_ * h2_;
  const float k_corr = static_cast<float>(liquid_.surface_tension) * inv_dref_;
  const float inv_wdq = 1.0f / w_dq_;
  // lambda_i (eq. 2.76 with CFM epsilon); unilateral: only compression is corrected.
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    const Vec3f pi = xp_[static_cast<size_t>(i)];
    const int* nb = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
    const int cnt = nb_count_[static_cast<size_t>(i)];
    float* pg = &pair_grad_[static_cast<size_t>(i) * kMaxNeighbours];
    float* ps = &pair_scorr_[static_cast<size_t>(i) * kMaxNeighbours];
    float rho = w0;
    float gx = 0, gy = 0, gz = 0, g2 = 0;
    for (int k = 0; k < cnt; ++k) {
      const Vec3f d = sub(pi, xp_[static_cast<size_t>(nb[k])]);
      const float r2 = dot(d, d);
      pg[k] = 0.0f;
      ps[k] = 0.0f;
      if (r2 >= h2_) continue;
      const float q = h2_ - r2;
      const float w = poly6_ * q * q * q;
      rho += w;
      const float r = std::sqrt(r2);
      if (r > 1e-9f) {
        const float hr = h_ - r;
        const float s = vol_ * spiky_ * hr * hr / r;
        gx += s * d.x, gy += s * d.y, gz += s * d.z;
        g2 += s * s * r2;
        // Kept for the position correction of this iteration (positions do not change between).
        float wr = w * inv_wdq;
        wr = wr * wr;
        pg[k] = s;
        ps[k] = -k_corr * wr * wr;
      }
    }
    const float ratio = rho * vol_;
    density_[static_cast<size_t>(i)] = ratio;
    const float c = std::max(0.0f, ratio - 1.0f);
    lambda_[static_cast<size_t>(i)] = -c / (g2 + gx * gx + gy * gy + gz * gz + eps_);
  }
  // Delta p (eq. 2.78 with s_corr eq. 2.79), then collisions; Jacobi: write to tmp_b_.
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    const Vec3f pi = xp_[static_cast<size_t>(i)];
    const float li = lambda_[static_cast<size_t>(i)];
    const int* nb = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
    const int cnt = nb_count_[static_cast<size_t>(i)];
    float dx = 0, dy = 0, dz = 0;
    const float* pg = &pair_grad_[static_cast<size_t>(i) * kMaxNeighbours];
    const float* ps = &pair_scorr_[static_cast<size_t>(i) * kMaxNeighbours];
    for (int k = 0; k < cnt; ++k) {
      const int j = nb[k];
      const Vec3f d = sub(pi, xp_[static_cast<size_t>(j)]);
      const float s = (li + lambda_[static_cast<size_t>(j)] + ps[k]) * pg[k];
      dx += s * d.x, dy += s * d.y, dz += s * d.z;
    }
    Vec3f p{pi.x + dx, pi.y + dy, pi.z + dz};
    collide(p, x_[static_cast<size_t>(i)]);
    tmp_b_[static_cast<size_t>(i)] = p;
  }
  xp_.swap(tmp_b_);
}

void PbfSolver::post_velocity() {
  const int n = static_cast<int>(x_.size());
  const float dt = static_cast<float>(params_.substep_s);
  const float inv_dt = 1.0f / dt;
  const float g = static_cast<float>(std::abs(params_.gravity));
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    const Vec3f a = xp_[static_cast<size_t>(i)], b = x_[static_cast<size_t>(i)];
    v_[static_cast<size_t>(i)] = {(a.x - b.x) * inv_dt, (a.y - b.y) * inv_dt, (a.z - b.z) * inv_dt};
  }
  // XSPH viscosity (SPH-normalised, so the coefficient is a blend fraction), vorticity omega,
  // cohesion (an attractive shell force between rest distance and h).
  const float c_visc = static_cast<float>(liquid_.xsph_viscosity);
  const float coh = static_cast<float>(liquid_.cohesion) * g / 12.0f;
  const float d0 = static_cast<float>(params_.rest_distance);
  const float inv_shell = 1.0f / ((h_ - d0) * (h_ - d0));
  const bool vort = liquid_.vorticity > 0.0;
  for (int pass = 0; pass < std::max(1, liquid_.viscosity_passes); ++pass) {
    const bool first = pass == 0;
#pragma omp parallel for schedule(static) num_threads(params_.threads)
    for (int i = 0; i < n; ++i) {
      const Vec3f pi = xp_[static_cast<size_t>(i)];
      const Vec3f vi = v_[static_cast<size_t>(i)];
      const int* nb = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
      const int cnt = nb_count_[static_cast<size_t>(i)];
      float ax = 0, ay = 0, az = 0;
      float ox = 0, oy = 0, oz = 0, cx = 0, cy = 0, cz = 0;
      for (int k = 0; k < cnt; ++k) {
        const int j = nb[k];
        const Vec3f d = sub(pi, xp_[static_cast<size_t>(j)]);
        const float r2 = dot(d, d);
        if (r2 >= h2_) continue;
        const Vec3f vj = v_[static_cast<size_t>(j)];
        const Vec3f vij = sub(vj, vi);
        const float q = h2_ - r2;
        const float w = poly6_ * q * q * q / std::max(0.2f, density_[static_cast<size_t>(j)]);
        ax += w * vij.x, ay += w * vij.y, az += w * vij.z;
        if (!first) continue;
        const float r = std::sqrt(r2);
        if (r <= 1e-9f) continue;
        if (vort) {
          const float hr = h_ - r;
          const float s = spiky_ * hr * hr / r / std::max(0.2f, density_[static_cast<size_t>(j)]);
          const Vec3f gw{s * d.x, s * d.y, s * d.z};
          const Vec3f c = cross(vij, gw);
          ox += c.x, oy += c.y, oz += c.z;
        }
        if (coh > 0.0f && r > d0) {
          const float kshell = 4.0f * (r - d0) * (h_ - r) * inv_shell;
          const float s = kshell / r;
          cx -= s * d.x, cy -= s * d.y, cz -= s * d.z;
        }
      }
      // sum_j (m/rho_j) W_ij <= 1, so a blend fraction in [0, 1] never overshoots.
      const float blend = c_visc * vol_;
      Vec3f out{vi.x + blend * ax, vi.y + blend * ay, vi.z + blend * az};
      if (first) {
        out.x += dt * coh * cx, out.y += dt * coh * cy, out.z += dt * coh * cz;
        omega_[static_cast<size_t>(i)] = {ox * vol_, oy * vol_, oz * vol_};
      }
      tmp_a_[static_cast<size_t>(i)] = out;
    }
    v_.swap(tmp_a_);
  }
  if (vort) {
    const float eps_v = static_cast<float>(liquid_.vorticity);
#pragma omp parallel for schedule(static) num_threads(params_.threads)
    for (int i = 0; i < n; ++i) {
      const Vec3f pi = xp_[static_cast<size_t>(i)];
      const int* nb = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
      const int cnt = nb_count_[static_cast<size_t>(i)];
      float ex = 0, ey = 0, ez = 0;
      for (int k = 0; k < cnt; ++k) {
        const int j = nb[k];
        const Vec3f d = sub(pi, xp_[static_cast<size_t>(j)]);
        const float r2 = dot(d, d);
        if (r2 >= h2_) continue;
        const float r = std::sqrt(r2);
        if (r <= 1e-9f) continue;
        const Vec3f oj = omega_[static_cast<size_t>(j)];
        const float hr = h_ - r;
        const float s = std::sqrt(dot(oj, oj)) * spiky_ * hr * hr / r;
        ex += s * d.x, ey += s * d.y, ez += s * d.z;
      }
      const float en = std::sqrt(ex * ex + ey * ey + ez * ez);
      Vec3f vi = v_[static_cast<size_t>(i)];
      if (en > 1e-12f) {
        const Vec3f nn{ex / en, ey / en, ez / en};
        const Vec3f f = cross(nn, omega_[static_cast<size_t>(i)]);
        vi.x += dt * eps_v * f.x, vi.y += dt * eps_v * f.y, vi.z += dt * eps_v * f.z;
      }
      tmp_a_[static_cast<size_t>(i)] = vi;
    }
    v_.swap(tmp_a_);
  }
  // Adhesion (attraction to container surfaces within h) and wall drag (tangential velocity
  // relative to the wall is reduced), per particle.
  const float adh = static_cast<float>(liquid_.adhesion) * g;
  const float drag = static_cast<float>(liquid_.wall_drag);
  if ((adh > 0.0f || drag > 0.0f) && !containers_.empty()) {
    const float rp = radius_;
    const float range = h_;
#pragma omp parallel for schedule(static) num_threads(params_.threads)
    for (int i = 0; i < n; ++i) {
      Vec3f vi = v_[static_cast<size_t>(i)];
      const Vec3f p = xp_[static_cast<size_t>(i)];
      for (const Solid& s : containers_) {
        const ContainerShape& sh = *s.shape;
        const Vec3f q = inv_xform(s.r_cur, s.t_cur, p);
        const float br = sh.bound_radius() + rp + range;
        if (q.x * q.x + q.y * q.y > br * br || q.z > sh.z_max() + rp + range ||
            q.z < sh.z_min() - rp - range)
          continue;
        const float cr = sh.clear_radius() - rp - range;
        if (cr > 0.0f && q.z > rp + range && q.x * q.x + q.y * q.y < cr * cr) continue;
        float nx, ny, nz;
        const float sd = sh.signed_distance(q.x, q.y, q.z, nx, ny, nz);
        const float gap = sd - rp;
        if (gap > range) continue;
        const float wgt = 1.0f - std::max(0.0f, gap) / range;
        const Vec3f nw = rotate(s.r_cur, Vec3f{nx, ny, nz});
        const Vec3f wp = xform(s.r_prev, s.t_prev, q);  // the wall point's motion this substep
        const Vec3f vw{(p.x - wp.x) * inv_dt, (p.y - wp.y) * inv_dt, (p.z - wp.z) * inv_dt};
        Vec3f vr = sub(vi, vw);
        const float vn = dot(vr, nw);
        Vec3f vt{vr.x - vn * nw.x, vr.y - vn * nw.y, vr.z - vn * nw.z};
        const float keep = 1.0f - drag * wgt;
        vr = {vn * nw.x + keep * vt.x, vn * nw.y + keep * vt.y, vn * nw.z + keep * vt.z};
        vi = {vw.x + vr.x - dt * adh * wgt * nw.x, vw.y + vr.y - dt * adh * wgt * nw.y,
              vw.z + vr.z - dt * adh * wgt * nw.z};
      }
      v_[static_cast<size_t>(i)] = vi;
    }
  }
}

void PbfSolver::substep() {
  const int n = static_cast<int>(x_.size());
  const float dt = static_cast<float>(params_.substep_s);
  const float g = static_cast<float>(params_.gravity);
  const float damp = static_cast<float>(1.0 / (1.0 + liquid_.damping * params_.substep_s));
  const float vmax = static_cast<float>(params_.max_speed);
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    Vec3f v = v_[static_cast<size_t>(i)];
    v.z += dt * g;
    v.x *= damp, v.y *= damp, v.z *= damp;
    const float s2 = dot(v, v);
    if (s2 > vmax * vmax) {
      const float f = vmax / std::sqrt(s2);
      v.x *= f, v.y *= f, v.z *= f;
    }
    v_[static_cast<size_t>(i)] = v;
    const Vec3f x = x_[static_cast<size_t>(i)];
    xp_[static_cast<size_t>(i)] = {x.x + dt * v.x, x.y + dt * v.y, x.z + dt * v.z};
  }
  sort_and_find_neighbours();
  // The predicted position may already be inside a moving wall: resolve before solving.
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) collide(xp_[static_cast<size_t>(i)], x_[static_cast<size_t>(i)]);
  for (int it = 0; it < params_.iterations; ++it) solve_iteration();
  post_velocity();
  x_.swap(xp_);
  for (Solid& s : containers_) {
    std::copy(std::begin(s.r_cur), std::end(s.r_cur), std::begin(s.r_prev));
    std::copy(std::begin(s.t_cur), std::end(s.t_cur), std::begin(s.t_prev));
  }
  time_ += params_.substep_s;
}

}  // namespace sai::sim::liquid
