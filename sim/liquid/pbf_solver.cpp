#include "sim/liquid/pbf_solver.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace sai::sim::liquid {
namespace {

// Sum of v[0..n) (n a multiple of kLanes) in kLanes partial sums added in a fixed order: the same
// result for any thread count and vector width, and a loop the compiler vectorises (no
// reassociation needed).
constexpr int kLanes = 8;
inline float lane_sum(const float* v, int n) {
  float acc[kLanes] = {};
  for (int k = 0; k < n; k += kLanes) {
    for (int l = 0; l < kLanes; ++l) acc[l] += v[k + l];
  }
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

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
  inv_rho_.resize(n);
  omega_norm_.resize(n);
  nb_count_.resize(n);
  nb_.resize(n * kMaxNeighbours);
  pair_gx_.resize(n * kMaxNeighbours);
  pair_gy_.resize(n * kMaxNeighbours);
  pair_gz_.resize(n * kMaxNeighbours);
  pair_scorr_.resize(n * kMaxNeighbours);
  cell_of_.resize(n);
  perm_.resize(n);
}

namespace {
// Stable LSD radix sort of (key, index) pairs by key, 8 bits a pass, only over the bytes that
// differ between keys: deterministic (ties keep their order) and O(n) per pass.
void radix_sort(std::vector<std::uint64_t>& key, std::vector<std::uint32_t>& idx,
                std::vector<std::uint64_t>& key_tmp, std::vector<std::uint32_t>& idx_tmp) {
  const std::size_t n = key.size();
  std::uint64_t max_key = 0;
  for (std::size_t i = 0; i < n; ++i) max_key = std::max(max_key, key[i]);
  key_tmp.resize(n);
  idx_tmp.resize(n);
  for (int shift = 0; shift < 64 && (max_key >> shift) != 0; shift += 8) {
    std::array<std::uint32_t, 257> count{};
    for (std::size_t i = 0; i < n; ++i) ++count[((key[i] >> shift) & 0xFFu) + 1];
    bool one_bucket = false;
    for (int b = 1; b <= 256; ++b) one_bucket = one_bucket || count[static_cast<size_t>(b)] == n;
    if (one_bucket) continue;  // this byte is the same in every key
    for (int b = 0; b < 256; ++b)
      count[static_cast<size_t>(b) + 1] += count[static_cast<size_t>(b)];
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t at = count[(key[i] >> shift) & 0xFFu]++;
      key_tmp[at] = key[i];
      idx_tmp[at] = idx[i];
    }
    key.swap(key_tmp);
    idx.swap(idx_tmp);
  }
}
}  // namespace

void PbfSolver::sort_and_find_neighbours() {
  const int n = static_cast<int>(x_.size());
  if (n == 0) return;
  // Uniform grid of cell size h over the predicted positions' bounding box. A cell's key is its
  // row-major index (x fastest), so the particles, sorted by key, lie cell by cell and the three
  // cells x-1..x+1 of a grid row are one contiguous index range: a particle's candidates are 9
  // ranges, not 27 hashed buckets. Memory O(particles) however far the liquid spreads.
  float mn[3] = {xp_[0].x, xp_[0].y, xp_[0].z};
  float mx[3] = {mn[0], mn[1], mn[2]};
  for (int i = 1; i < n; ++i) {
    const Vec3f& p = xp_[static_cast<size_t>(i)];
    mn[0] = std::min(mn[0], p.x), mn[1] = std::min(mn[1], p.y), mn[2] = std::min(mn[2], p.z);
    mx[0] = std::max(mx[0], p.x), mx[1] = std::max(mx[1], p.y), mx[2] = std::max(mx[2], p.z);
  }
  const float inv_h = 1.0f / h_;
  // Coordinates are clamped to 2^20 cells a side (20 km at cup scale); clamping only merges
  // far cells, so no neighbour within h is ever lost.
  constexpr std::int64_t kMaxCells = 1 << 20;
  std::int64_t dim[3];
  for (int k = 0; k < 3; ++k) {
    dim[k] =
        std::min<std::int64_t>(kMaxCells, static_cast<std::int64_t>((mx[k] - mn[k]) * inv_h) + 1);
  }
  const std::int64_t nx = dim[0], ny = dim[1], nz = dim[2];
  auto coord = [&](float v, int k) {
    const auto c = static_cast<std::int64_t>((v - mn[k]) * inv_h);
    return std::clamp<std::int64_t>(c, 0, dim[k] - 1);
  };
  sort_key_.resize(static_cast<size_t>(n));
  perm_.resize(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const Vec3f& p = xp_[static_cast<size_t>(i)];
    sort_key_[static_cast<size_t>(i)] =
        static_cast<std::uint64_t>((coord(p.z, 2) * ny + coord(p.y, 1)) * nx + coord(p.x, 0));
    perm_[static_cast<size_t>(i)] = static_cast<std::uint32_t>(i);
  }
  radix_sort(sort_key_, perm_, key_tmp_, perm_tmp_);
  // Re-order particles into cell order.
  for (int k = 0; k < n; ++k) tmp_a_[static_cast<size_t>(k)] = x_[perm_[static_cast<size_t>(k)]];
  x_.swap(tmp_a_);
  for (int k = 0; k < n; ++k) tmp_a_[static_cast<size_t>(k)] = xp_[perm_[static_cast<size_t>(k)]];
  xp_.swap(tmp_a_);
  for (int k = 0; k < n; ++k) tmp_a_[static_cast<size_t>(k)] = v_[perm_[static_cast<size_t>(k)]];
  v_.swap(tmp_a_);
  id_tmp_.resize(id_.size());
  for (int k = 0; k < n; ++k) id_tmp_[static_cast<size_t>(k)] = id_[perm_[static_cast<size_t>(k)]];
  id_.swap(id_tmp_);
  // Occupied cells: key and first particle; each particle's cell.
  cell_key_.clear();
  cell_start_.clear();
  for (int k = 0; k < n; ++k) {
    if (k == 0 || sort_key_[static_cast<size_t>(k)] != sort_key_[static_cast<size_t>(k) - 1]) {
      cell_key_.push_back(sort_key_[static_cast<size_t>(k)]);
      cell_start_.push_back(static_cast<std::uint32_t>(k));
    }
    cell_of_[static_cast<size_t>(k)] = static_cast<std::uint32_t>(cell_start_.size() - 1);
  }
  const std::size_t cells = cell_key_.size();
  cell_start_.push_back(static_cast<std::uint32_t>(n));
  // Per occupied cell, the particle ranges of its 9 neighbour rows (x-1..x+1 in each).
  row_range_.resize(cells * 18);
  for (std::size_t c = 0; c < cells; ++c) {
    const auto key = static_cast<std::int64_t>(cell_key_[c]);
    const std::int64_t cx = key % nx, cy = (key / nx) % ny, cz = key / (nx * ny);
    std::uint32_t* rr = &row_range_[c * 18];
    int r = 0;
    for (std::int64_t z = cz - 1; z <= cz + 1; ++z) {
      for (std::int64_t y = cy - 1; y <= cy + 1; ++y, ++r) {
        rr[2 * r] = rr[2 * r + 1] = 0;
        if (z < 0 || z >= nz || y < 0 || y >= ny) continue;
        const std::int64_t row = (z * ny + y) * nx;
        const auto lo = static_cast<std::uint64_t>(row + std::max<std::int64_t>(cx - 1, 0));
        const auto hi = static_cast<std::uint64_t>(row + std::min<std::int64_t>(cx + 1, nx - 1));
        const auto a = std::lower_bound(cell_key_.begin(), cell_key_.end(), lo);
        const auto b = std::upper_bound(a, cell_key_.end(), hi);
        rr[2 * r] = cell_start_[static_cast<size_t>(a - cell_key_.begin())];
        rr[2 * r + 1] = cell_start_[static_cast<size_t>(b - cell_key_.begin())];
      }
    }
  }

  // SoA copy of the sorted predicted positions: the candidate test below is a straight loop.
  px_.resize(static_cast<size_t>(n));
  py_.resize(static_cast<size_t>(n));
  pz_.resize(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const Vec3f& p = xp_[static_cast<size_t>(k)];
    px_[static_cast<size_t>(k)] = p.x, py_[static_cast<size_t>(k)] = p.y,
    pz_[static_cast<size_t>(k)] = p.z;
  }
  const float* px = px_.data();
  const float* py = py_.data();
  const float* pz = pz_.data();
  const float h2 = h2_;

#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    const float xi = px[i], yi = py[i], zi = pz[i];
    const std::uint32_t* rr =
        &row_range_[static_cast<size_t>(cell_of_[static_cast<size_t>(i)]) * 18];
    int count = 0;
    int* out = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
    constexpr int kChunk = 64;
    alignas(32) float d2[kChunk];
    for (int r = 0; r < 9; ++r) {
      const int e = static_cast<int>(rr[2 * r + 1]);
      for (int b = static_cast<int>(rr[2 * r]); b < e; b += kChunk) {
        const int m = std::min(kChunk, e - b);
        for (int k = 0; k < m; ++k) {  // vectorised: contiguous SoA loads
          const float dx = xi - px[b + k], dy = yi - py[b + k], dz = zi - pz[b + k];
          d2[k] = dx * dx + dy * dy + dz * dz;
        }
        // Branch-free append: the slot at `count` is written either way and kept if taken.
        for (int k = 0; k < m && count < kMaxNeighbours; ++k) {
          out[count] = b + k;
          count += (d2[k] < h2 && b + k != i) ? 1 : 0;
        }
      }
    }
    nb_count_[static_cast<size_t>(i)] = count;
  }
}

void PbfSolver::collide(Vec3f& p, const Vec3f& x0, const Vec3f* q0s) const {
  const float rp = radius_;
  const float mu_s = static_cast<float>(liquid_.static_friction);
  const float mu_k = static_cast<float>(liquid_.dynamic_friction);
  for (std::size_t c = 0; c < containers_.size(); ++c) {
    const Solid& s = containers_[c];
    const ContainerShape& sh = *s.shape;
    Vec3f q1 = inv_xform(s.r_cur, s.t_cur, p);
    const Vec3f q0 = q0s[c];
    const float br = sh.bound_radius() + rp;
    auto outside = [&](const Vec3f& q) {
      return q.x * q.x + q.y * q.y > br * br || q.z > sh.z_max() + rp || q.z < sh.z_min() - rp;
    };
    const float cr = sh.clear_radius() - rp;
    auto clear_inside = [&](const Vec3f& q) { return q.z > rp && q.x * q.x + q.y * q.y < cr * cr; };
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
  const float vs = vol_ * spiky_;
  const float h = h_, h2 = h2_, poly6 = poly6_;
  // lambda_i (eq. 2.76 with CFM epsilon); unilateral: only compression is corrected. Per
  // particle: gather the neighbour offsets into SoA lanes, evaluate the kernels in straight
  // loops (vectorised: sqrt, division, selects), then sum in kLanes partial sums of fixed order.
  // The pair gradients and s_corr are kept for this iteration's position correction (positions
  // do not change in between).
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    const Vec3f pi = xp_[static_cast<size_t>(i)];
    const int* nb = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
    const int cnt = nb_count_[static_cast<size_t>(i)];
    const int padded = (cnt + kLanes - 1) / kLanes * kLanes;
    float* gx = &pair_gx_[static_cast<size_t>(i) * kMaxNeighbours];
    float* gy = &pair_gy_[static_cast<size_t>(i) * kMaxNeighbours];
    float* gz = &pair_gz_[static_cast<size_t>(i) * kMaxNeighbours];
    float* ps = &pair_scorr_[static_cast<size_t>(i) * kMaxNeighbours];
    alignas(32) float dx[kMaxNeighbours], dy[kMaxNeighbours], dz[kMaxNeighbours];
    alignas(32) float w[kMaxNeighbours], g2[kMaxNeighbours];
    for (int k = 0; k < cnt; ++k) {
      const Vec3f q = xp_[static_cast<size_t>(nb[k])];
      dx[k] = pi.x - q.x, dy[k] = pi.y - q.y, dz[k] = pi.z - q.z;
    }
    for (int k = cnt; k < padded; ++k) dx[k] = h, dy[k] = 0.0f, dz[k] = 0.0f;  // r = h: no term
    // Every value is computed unconditionally and only selected (no branch, no conditional FP
    // operation): the loop vectorises under the default -ftrapping-math.
    for (int k = 0; k < padded; ++k) {
      const float r2 = dx[k] * dx[k] + dy[k] * dy[k] + dz[k] * dz[k];
      const bool in = r2 < h2;
      const float qv = h2 - r2;
      const float q = in ? qv : 0.0f;
      const float wk = poly6 * q * q * q;
      const float r = std::sqrt(r2);
      const bool grad = in & (r > 1e-9f);
      const float hr = h - r;
      const float rs = grad ? r : 1.0f;
      const float sraw = vs * hr * hr / rs;
      const float sk = grad ? sraw : 0.0f;
      float wr = wk * inv_wdq;
      wr = wr * wr;
      const float corr = -k_corr * wr * wr;
      w[k] = wk;
      g2[k] = sk * sk * r2;
      gx[k] = sk * dx[k], gy[k] = sk * dy[k], gz[k] = sk * dz[k];
      ps[k] = grad ? corr : 0.0f;
    }
    const float rho = w0 + lane_sum(w, padded);
    const float sx = lane_sum(gx, padded), sy = lane_sum(gy, padded), sz = lane_sum(gz, padded);
    const float ratio = rho * vol_;
    density_[static_cast<size_t>(i)] = ratio;
    const float c = std::max(0.0f, ratio - 1.0f);
    lambda_[static_cast<size_t>(i)] =
        -c / (lane_sum(g2, padded) + sx * sx + sy * sy + sz * sz + eps_);
  }
  // Delta p (eq. 2.78 with s_corr eq. 2.79), then collisions; Jacobi: write to tmp_b_.
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    const Vec3f pi = xp_[static_cast<size_t>(i)];
    const float li = lambda_[static_cast<size_t>(i)];
    const int* nb = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
    const int cnt = nb_count_[static_cast<size_t>(i)];
    const int padded = (cnt + kLanes - 1) / kLanes * kLanes;
    const float* gx = &pair_gx_[static_cast<size_t>(i) * kMaxNeighbours];
    const float* gy = &pair_gy_[static_cast<size_t>(i) * kMaxNeighbours];
    const float* gz = &pair_gz_[static_cast<size_t>(i) * kMaxNeighbours];
    const float* ps = &pair_scorr_[static_cast<size_t>(i) * kMaxNeighbours];
    alignas(32) float f[kMaxNeighbours], ex[kMaxNeighbours], ey[kMaxNeighbours], ez[kMaxNeighbours];
    for (int k = 0; k < cnt; ++k) f[k] = li + lambda_[static_cast<size_t>(nb[k])] + ps[k];
    for (int k = cnt; k < padded; ++k) f[k] = 0.0f;
    for (int k = 0; k < padded; ++k)
      ex[k] = f[k] * gx[k], ey[k] = f[k] * gy[k], ez[k] = f[k] * gz[k];
    Vec3f p{pi.x + lane_sum(ex, padded), pi.y + lane_sum(ey, padded), pi.z + lane_sum(ez, padded)};
    collide(p, x_[static_cast<size_t>(i)],
            start_local_.data() + static_cast<size_t>(i) * containers_.size());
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
    // 1 / rho_j per particle once, not one division per pair.
    inv_rho_[static_cast<size_t>(i)] = 1.0f / std::max(0.2f, density_[static_cast<size_t>(i)]);
  }
  // XSPH viscosity (SPH-normalised, so the coefficient is a blend fraction), vorticity omega,
  // cohesion (an attractive shell force between rest distance and h).
  const float c_visc = static_cast<float>(liquid_.xsph_viscosity);
  const float coh = static_cast<float>(liquid_.cohesion) * g / 12.0f;
  const float d0 = static_cast<float>(params_.rest_distance);
  const float inv_shell = 1.0f / ((h_ - d0) * (h_ - d0));
  const bool vort = liquid_.vorticity > 0.0;
  const float h = h_, h2 = h2_, poly6 = poly6_, spiky = spiky_;
  // Per particle, as in solve_iteration: gather the neighbours into SoA lanes, evaluate in a
  // branch-free loop, sum in fixed-order lanes.
  for (int pass = 0; pass < std::max(1, liquid_.viscosity_passes); ++pass) {
    const bool first = pass == 0;
#pragma omp parallel for schedule(static) num_threads(params_.threads)
    for (int i = 0; i < n; ++i) {
      const Vec3f pi = xp_[static_cast<size_t>(i)];
      const Vec3f vi = v_[static_cast<size_t>(i)];
      const int* nb = &nb_[static_cast<size_t>(i) * kMaxNeighbours];
      const int cnt = nb_count_[static_cast<size_t>(i)];
      const int padded = (cnt + kLanes - 1) / kLanes * kLanes;
      alignas(32) float dx[kMaxNeighbours], dy[kMaxNeighbours], dz[kMaxNeighbours];
      alignas(32) float ux[kMaxNeighbours], uy[kMaxNeighbours], uz[kMaxNeighbours];
      alignas(32) float ir[kMaxNeighbours];
      alignas(32) float ax[kMaxNeighbours], ay[kMaxNeighbours], az[kMaxNeighbours];
      for (int k = 0; k < cnt; ++k) {
        const auto j = static_cast<size_t>(nb[k]);
        const Vec3f q = xp_[j], vj = v_[j];
        dx[k] = pi.x - q.x, dy[k] = pi.y - q.y, dz[k] = pi.z - q.z;
        ux[k] = vj.x - vi.x, uy[k] = vj.y - vi.y, uz[k] = vj.z - vi.z;
        ir[k] = inv_rho_[j];
      }
      for (int k = cnt; k < padded; ++k) {  // r = h: no term
        dx[k] = h, dy[k] = dz[k] = ux[k] = uy[k] = uz[k] = ir[k] = 0.0f;
      }
      for (int k = 0; k < padded; ++k) {
        const float r2 = dx[k] * dx[k] + dy[k] * dy[k] + dz[k] * dz[k];
        const float qv = h2 - r2;
        const float q = r2 < h2 ? qv : 0.0f;
        const float w = poly6 * q * q * q * ir[k];
        ax[k] = w * ux[k], ay[k] = w * uy[k], az[k] = w * uz[k];
      }
      // sum_j (m/rho_j) W_ij <= 1, so a blend fraction in [0, 1] never overshoots.
      const float blend = c_visc * vol_;
      Vec3f out{vi.x + blend * lane_sum(ax, padded), vi.y + blend * lane_sum(ay, padded),
                vi.z + blend * lane_sum(az, padded)};
      if (first) {
        // Vorticity omega_i = sum_j (v_j - v_i) x grad W_ij / rho_j, and cohesion.
        alignas(32) float ox[kMaxNeighbours], oy[kMaxNeighbours], oz[kMaxNeighbours];
        alignas(32) float cx[kMaxNeighbours], cy[kMaxNeighbours], cz[kMaxNeighbours];
        for (int k = 0; k < padded; ++k) {
          const float r2 = dx[k] * dx[k] + dy[k] * dy[k] + dz[k] * dz[k];
          const float r = std::sqrt(r2);
          const bool ok = (r2 < h2) & (r > 1e-9f);
          const float rs = ok ? r : 1.0f;
          const float hr = h - r;
          const float sv_raw = spiky * hr * hr / rs * ir[k];
          const float sv = ok && vort ? sv_raw : 0.0f;
          const float gx = sv * dx[k], gy = sv * dy[k], gz = sv * dz[k];
          ox[k] = uy[k] * gz - uz[k] * gy;
          oy[k] = uz[k] * gx - ux[k] * gz;
          oz[k] = ux[k] * gy - uy[k] * gx;
          const float ks_raw = 4.0f * (r - d0) * (h - r) * inv_shell / rs;
          const float ks = (ok & (r > d0)) ? ks_raw : 0.0f;
          cx[k] = -ks * dx[k], cy[k] = -ks * dy[k], cz[k] = -ks * dz[k];
        }
        if (coh > 0.0f) {
          out.x += dt * coh * lane_sum(cx, padded);
          out.y += dt * coh * lane_sum(cy, padded);
          out.z += dt * coh * lane_sum(cz, padded);
        }
        const Vec3f om{lane_sum(ox, padded) * vol_, lane_sum(oy, padded) * vol_,
                       lane_sum(oz, padded) * vol_};
        omega_[static_cast<size_t>(i)] = om;
        omega_norm_[static_cast<size_t>(i)] = std::sqrt(dot(om, om));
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
      const int padded = (cnt + kLanes - 1) / kLanes * kLanes;
      alignas(32) float dx[kMaxNeighbours], dy[kMaxNeighbours], dz[kMaxNeighbours];
      alignas(32) float on[kMaxNeighbours];
      for (int k = 0; k < cnt; ++k) {
        const auto j = static_cast<size_t>(nb[k]);
        const Vec3f q = xp_[j];
        dx[k] = pi.x - q.x, dy[k] = pi.y - q.y, dz[k] = pi.z - q.z;
        on[k] = omega_norm_[j];
      }
      for (int k = cnt; k < padded; ++k) dx[k] = h, dy[k] = dz[k] = on[k] = 0.0f;
      for (int k = 0; k < padded; ++k) {
        const float r2 = dx[k] * dx[k] + dy[k] * dy[k] + dz[k] * dz[k];
        const float r = std::sqrt(r2);
        const bool ok = (r2 < h2) & (r > 1e-9f);
        const float rs = ok ? r : 1.0f;
        const float hr = h - r;
        const float s_raw = on[k] * spiky * hr * hr / rs;
        const float sk = ok ? s_raw : 0.0f;
        dx[k] *= sk, dy[k] *= sk, dz[k] *= sk;  // eta_i terms
      }
      const float ex = lane_sum(dx, padded), ey = lane_sum(dy, padded), ez = lane_sum(dz, padded);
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
  start_local_.resize(static_cast<size_t>(n) * containers_.size());
  // The predicted position may already be inside a moving wall: resolve before solving.
#pragma omp parallel for schedule(static) num_threads(params_.threads)
  for (int i = 0; i < n; ++i) {
    // Each particle's start position in every container's previous pose, once per substep.
    const std::size_t nc = containers_.size();
    Vec3f* q0 = start_local_.data() + static_cast<size_t>(i) * nc;
    for (std::size_t c = 0; c < nc; ++c) {
      q0[c] = inv_xform(containers_[c].r_prev, containers_[c].t_prev, x_[static_cast<size_t>(i)]);
    }
    collide(xp_[static_cast<size_t>(i)], x_[static_cast<size_t>(i)], q0);
  }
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
