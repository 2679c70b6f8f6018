// System: construction, validation, the velocity-Verlet step and the neighbour rebuild.
// The force loop is in system_forces.cpp, the packing measures in measure/.
#include "dem_core/system.hpp"

#include <omp.h>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

#include "dem_core/contact/tsuji_damping.hpp"
#include "dem_core/integrate/timestep.hpp"
#include "dem_core/system_impl.hpp"
#include "lib/laws/contact_geometry.hpp"

namespace graincal::dem {

void Particles::resize(std::size_t n) {
  for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &wx, &wy, &wz, &fx, &fy, &fz, &tx, &ty, &tz,
                  &radius, &mass, &inertia})
    a->resize(n, 0.0);
  material.resize(n, 0);
  const std::size_t old = id.size();
  id.resize(n);
  for (std::size_t i = old; i < n; ++i) id[i] = std::uint32_t(i);
}

namespace {

std::string where(const char* field, std::size_t i) {
  return std::string("particle ") + std::to_string(i) + ": " + field;
}

void validate_material(const Material& m, std::size_t k) {
  const std::string w = "material " + std::to_string(k) + ": ";
  if (!(m.E_Pa > 0)) throw std::invalid_argument(w + "E_Pa must be positive, got " + std::to_string(m.E_Pa));
  if (!(m.poisson > -1.0 && m.poisson < 0.5))
    throw std::invalid_argument(w + "poisson must lie in (-1, 0.5), got " + std::to_string(m.poisson));
  if (!(m.friction >= 0)) throw std::invalid_argument(w + "friction must be >= 0, got " + std::to_string(m.friction));
  if (!(m.density_kg_m3 > 0))
    throw std::invalid_argument(w + "density_kg_m3 must be positive, got " + std::to_string(m.density_kg_m3));
}

double damping_alpha(const EngineSettings& s) {
  if (!s.contact_damping) return 0.0;
  return s.lammps_tsuji_polynomial ? tsuji_alpha(s.restitution) : restitution_alpha(s.restitution);
}

}  // namespace

void System::Impl::setup() {
  cell.validate();
  if (materials.empty()) throw std::invalid_argument("System: at least one Material is needed");
  for (std::size_t k = 0; k < materials.size(); ++k) validate_material(materials[k], k);
  if (!(settings.density_scale > 0))
    throw std::invalid_argument("EngineSettings: density_scale must be positive");
  if (!(settings.local_damping >= 0 && settings.local_damping < 1))
    throw std::invalid_argument("EngineSettings: local_damping must lie in [0, 1)");
  if (!(settings.tangential_damping_ratio >= 0))
    throw std::invalid_argument("EngineSettings: tangential_damping_ratio must be >= 0");
  if (!(settings.dt_safety > 0 && settings.dt_safety <= 1))
    throw std::invalid_argument("EngineSettings: dt_safety must lie in (0, 1]");
  alpha_n = damping_alpha(settings);
  if (!cpu_supports(settings.force_loop_isa))
    throw std::invalid_argument(std::string("EngineSettings: force_loop_isa ") + name(settings.force_loop_isa) +
                                " is not supported by this CPU");
  isa = settings.force_loop_isa;
  if (isa == ForceLoopIsa::automatic)
    isa = cpu_supports(ForceLoopIsa::avx512) ? ForceLoopIsa::avx512
          : cpu_supports(ForceLoopIsa::avx2) ? ForceLoopIsa::avx2 : ForceLoopIsa::baseline;
  validate(settings.normal_law);

  const std::size_t n = p.radius.size();
  if (n < 2) throw std::invalid_argument("System: at least two particles are needed");
  if (p.x.size() != n || p.y.size() != n || p.z.size() != n)
    throw std::invalid_argument("Particles: x, y, z and radius must have the same length");
  const bool have_mass = p.mass.size() == n && p.inertia.size() == n;
  const bool have_id = p.id.size() == n;
  std::vector<std::uint32_t> ids = p.id;
  std::vector<std::uint16_t> mats = p.material;
  std::vector<double> mass = p.mass, inertia = p.inertia;
  p.resize(n);
  if (!have_id) std::iota(p.id.begin(), p.id.end(), 0u); else p.id = ids;
  if (mats.size() == n) p.material = mats; else std::fill(p.material.begin(), p.material.end(), 0);
  std::vector<char> seen(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!(p.radius[i] > 0)) throw std::invalid_argument(where("radius must be positive", i));
    if (p.material[i] >= materials.size())
      throw std::invalid_argument(where("material index out of range", i));
    if (p.id[i] >= n || seen[p.id[i]]++)
      throw std::invalid_argument(where("ids must be a permutation of 0..n-1", i));
    if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i]) || !std::isfinite(p.z[i]))
      throw std::invalid_argument(where("position must be finite", i));
  }
  uniform_material = std::all_of(p.material.begin(), p.material.end(),
                                 [&](std::uint16_t m) { return m == p.material[0]; });
  for (std::size_t i = 0; i < n; ++i) {
    const double r = p.radius[i];
    const double m = have_mass && mass[i] > 0
                         ? mass[i]
                         : materials[p.material[i]].density_kg_m3 * settings.density_scale *
                               4.0 / 3.0 * std::numbers::pi * r * r * r;
    p.mass[i] = m;
    p.inertia[i] = have_mass && inertia[i] > 0 ? inertia[i] : 0.4 * m * r * r;
  }
  inv_mass.resize(n);
  inv_inertia.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    inv_mass[i] = 1.0 / p.mass[i];
    inv_inertia[i] = 1.0 / p.inertia[i];
  }

  // Rayleigh step of the smallest sphere of each material, at the (scaled) density
  dt_rayleigh = INFINITY;
  double r_min = INFINITY;
  r_max = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Material& m = materials[p.material[i]];
    dt_rayleigh = std::min(dt_rayleigh, graincal::dem::rayleigh_time_step(
                                            p.radius[i], m.density_kg_m3 * settings.density_scale,
                                            m.E_Pa, m.poisson));
    r_min = std::min(r_min, p.radius[i]);
    r_max = std::max(r_max, p.radius[i]);
  }
  dt = settings.time_step_s > 0 ? settings.time_step_s : settings.dt_safety * dt_rayleigh;
  skin = settings.skin_m > 0 ? settings.skin_m : 0.2 * r_min;

  const int T = settings.threads > 0 ? settings.threads : omp_get_max_threads();
  threads.assign(std::max(1, T), ThreadBuffer{});
  // several threads: every thread (0 too) accumulates into its own zeroed buffer
  for (std::size_t t = 0; t < threads.size() && threads.size() > 1; ++t)
    for (auto* a : {&threads[t].fx, &threads[t].fy, &threads[t].fz, &threads[t].tx,
                    &threads[t].ty, &threads[t].tz})
      a->assign(n, 0.0);
  dsx.assign(n, 0.0);
  dsy.assign(n, 0.0);
  dsz.assign(n, 0.0);
  affine = !cell.velocity_gradient.isZero(0.0);
  list_valid = false;
}

PairMaterial System::Impl::pair_material_of(std::size_t i, std::size_t j) const {
  const Material& a = materials[p.material[i]];
  const Material& b = materials[p.material[j]];
  PairMaterial m;
  if (p.material[i] == p.material[j]) {
    m.E_star = effective_modulus(a.E_Pa, a.poisson);
    m.G_star = effective_shear_modulus(a.E_Pa, a.poisson);
  } else {
    m.E_star = effective_modulus(a.E_Pa, a.poisson, b.E_Pa, b.poisson);
    m.G_star = effective_shear_modulus(a.E_Pa, a.poisson, b.E_Pa, b.poisson);
  }
  m.mu = std::min(a.friction, b.friction);
  m.damping_E = alpha_n * alpha_n * (4.0 / 3.0) * m.E_star;
  return m;
}

void System::Impl::fill_pair_materials() {
  if (uniform_material) {
    uniform_pair = pair_material_of(0, 0);
    pair_material.clear();
    return;
  }
  pair_material.resize(list.size());
  for (std::size_t i = 0; i + 1 < list.begin.size(); ++i)
    for (std::uint32_t q = list.begin[i]; q < list.begin[i + 1]; ++q) pair_material[q] = pair_material_of(i, list.j[q]);
}

void System::Impl::fill_list_owner() {
  list_owner.resize(list.size());
  for (std::size_t i = 0; i + 1 < list.begin.size(); ++i)
    std::fill(list_owner.begin() + list.begin[i], list_owner.begin() + list.begin[i + 1], std::uint32_t(i));
}

// Contiguous rows with about equal pair counts; a thread's foreign partners are the rows
// outside [lo, hi) its pairs reach (the next thread's first bins; for the last thread,
// across the periodic boundary, the first thread's first bins): a few percent of the rows,
// all that needs a reduction.
void System::Impl::partition_threads() {
  const std::size_t n = p.size(), T = threads.size(), P = list.size();
  std::vector<char> mark(T > 1 ? n : 0, 0);
  std::size_t row = 0;
  for (std::size_t t = 0; t < T; ++t) {
    ThreadBuffer& b = threads[t];
    b.lo = row;
    const std::size_t target = (t + 1 == T) ? P : P * (t + 1) / T;
    while (row < n && list.begin[row] < target) ++row;
    if (t + 1 == T) row = n;
    b.hi = row;
    b.foreign.clear();
    if (T == 1) continue;
    for (std::size_t q = list.begin[b.lo]; q < list.begin[b.hi]; ++q) {
      const std::uint32_t j = list.j[q];
      if ((j < b.lo || j >= b.hi) && !mark[j]) {
        mark[j] = 1;
        b.foreign.push_back(j);
      }
    }
    std::sort(b.foreign.begin(), b.foreign.end());
    for (std::uint32_t j : b.foreign) mark[j] = 0;
  }
}

PairConstants System::Impl::pair_constants(std::size_t i, std::size_t j, std::size_t q) const {
  const PairMaterial& m = uniform_material ? uniform_pair : pair_material[q];
  const double m_star = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
  return PairConstants{effective_radius(p.radius[i], p.radius[j]), m.E_star, m.G_star, m.mu, m.damping_E * m_star};
}

void System::Impl::permute(const std::vector<std::uint32_t>& order) {
  const std::size_t n = order.size();
  std::vector<double> tmp(n);
  auto apply = [&](std::vector<double>& a) {
    for (std::size_t k = 0; k < n; ++k) tmp[k] = a[order[k]];
    a.swap(tmp);
  };
  for (auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy,
                  &p.fz, &p.tx, &p.ty, &p.tz, &p.radius, &p.mass, &p.inertia, &inv_mass,
                  &inv_inertia})
    apply(*a);
  std::vector<std::uint16_t> m(n);
  std::vector<std::uint32_t> id(n);
  for (std::size_t k = 0; k < n; ++k) {
    m[k] = p.material[order[k]];
    id[k] = p.id[order[k]];
  }
  p.material.swap(m);
  p.id.swap(id);
}

namespace {
struct HistoryKey {
  std::uint64_t key;
  double xi[3];
  bool operator<(const HistoryKey& o) const { return key < o.key; }
};
std::uint64_t pair_key(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}
}  // namespace

void System::Impl::rebuild() {
  const std::size_t n = p.size();
  // 1. the live tangential history, keyed by stable ids, ξ oriented from lower id
  std::vector<HistoryKey> old;
  if (pending_history_set) {
    for (const auto& r : pending_history) {
      if (r.id_a >= n || r.id_b >= n || r.id_a == r.id_b)
        throw std::invalid_argument("set_contacts: ids out of range or equal");
      const double sg = r.id_a < r.id_b ? 1.0 : -1.0;
      old.push_back({pair_key(r.id_a, r.id_b), {sg * r.xi_x, sg * r.xi_y, sg * r.xi_z}});
    }
    pending_history.clear();
    pending_history_set = false;
  } else if (list_valid || !list.j.empty()) {
    for (std::size_t i = 0; i + 1 < list.begin.size(); ++i)
      for (std::uint32_t q = list.begin[i]; q < list.begin[i + 1]; ++q) {
        if (!(list.image[q] & NeighbourList::kLive)) continue;
        const std::uint32_t j = list.j[q];
        const double sg = p.id[i] < p.id[j] ? 1.0 : -1.0;
        const double* xi = list.state[q].xi;
        old.push_back({pair_key(p.id[i], p.id[j]), {sg * xi[0], sg * xi[1], sg * xi[2]}});
      }
  }
  std::sort(old.begin(), old.end());

  // 2. wrap into the cell, sort spatially by bin, list
  const Eigen::Matrix3d hinv = cell.h.inverse();
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d s = hinv * Eigen::Vector3d(p.x[i], p.y[i], p.z[i]);
    for (int k = 0; k < 3; ++k) {
      s[k] -= std::floor(s[k]);
      if (s[k] >= 1.0) s[k] = 0.0;
    }
    const Eigen::Vector3d x = cell.h * s;
    p.x[i] = x[0];
    p.y[i] = x[1];
    p.z[i] = x[2];
  }
  const double r_cut = 2 * r_max + skin;
  BinGrid grid = bin_particles(cell, p.x.data(), p.y.data(), p.z.data(), n, r_cut);
  const std::vector<std::uint32_t> order = spatial_order(grid);
  permute(order);
  {
    std::vector<std::uint32_t> b(n);
    for (std::size_t k = 0; k < n; ++k) b[k] = grid.bin_of[order[k]];
    grid.bin_of.swap(b);
  }
  build_half_list(cell, grid, p.x.data(), p.y.data(), p.z.data(), p.radius.data(), n, skin, list);

  // 3. pair constants and history transfer
  fill_pair_materials();
  fill_list_owner();
  if (!old.empty())
    for (std::size_t i = 0; i < n; ++i)
      for (std::uint32_t q = list.begin[i]; q < list.begin[i + 1]; ++q) {
        const std::uint32_t j = list.j[q];
        const HistoryKey probe{pair_key(p.id[i], p.id[j]), {}};
        auto it = std::lower_bound(old.begin(), old.end(), probe);
        if (it == old.end() || it->key != probe.key) continue;
        const double sg = p.id[i] < p.id[j] ? 1.0 : -1.0;
        for (int k = 0; k < 3; ++k) list.state[q].xi[k] = sg * it->xi[k];
        list.image[q] |= NeighbourList::kLive;
      }

  // 4. thread partition
  partition_threads();

  std::fill(dsx.begin(), dsx.end(), 0.0);
  std::fill(dsy.begin(), dsy.end(), 0.0);
  std::fill(dsz.begin(), dsz.end(), 0.0);
  max_disp2 = 0;
  h_at_rebuild = cell.h;
  list_valid = true;
  ++rebuilds;
}

double System::Impl::affine_growth() const {
  // pair distances change by the non-affine motion (≤ 2 max|Δx|) plus the affine
  // deformation since the rebuild (≤ ‖F − I‖ r_cut): rebuild before the skin is used up
  const Eigen::Matrix3d F = cell.h * h_at_rebuild.inverse() - Eigen::Matrix3d::Identity();
  return F.norm() * (2 * r_max + skin);
}

bool System::Impl::needs_rebuild(double disp2, double growth) const {
  return !list_valid || 2.0 * std::sqrt(disp2) + growth > skin;
}

namespace {

// The velocity-Verlet half kick of particles [lo, hi), with the drift fused in when Drift
// (kick of step n+½ and drift use the same velocities, so one pass does both), and with the
// closing half kick of the step before fused in front when Close (both kicks use the same
// forces; one pass over the rows instead of two). Every particle is independent, so the
// loop vectorises; the operations and their order per particle are those of the separate
// kick and drift loops (same bits).
//   Damped: PFC local damping F −= α|F| sign(v) per component; Sllod: du/dt = F/m − L u
//   (the streaming part is carried by the cell); Affine: x ← (I + L dt) x + u dt.
template <bool Damped, bool Sllod, bool Drift, bool Affine, bool Close = false>
double kick_rows(System::Impl& s, std::size_t lo, std::size_t hi) {
  Particles& p = s.p;
  const double h = 0.5 * s.dt, dt = s.dt, alpha = s.settings.local_damping;
  const Eigen::Matrix3d& L = s.cell.velocity_gradient;
  const double L00 = L(0, 0), L01 = L(0, 1), L02 = L(0, 2), L10 = L(1, 0), L11 = L(1, 1),
               L12 = L(1, 2), L20 = L(2, 0), L21 = L(2, 1), L22 = L(2, 2);
  const Eigen::Matrix3d F = Eigen::Matrix3d::Identity() + L * dt;
  const double F00 = F(0, 0), F01 = F(0, 1), F02 = F(0, 2), F10 = F(1, 0), F11 = F(1, 1),
               F12 = F(1, 2), F20 = F(2, 0), F21 = F(2, 1), F22 = F(2, 2);
  double* __restrict vx = p.vx.data(); double* __restrict vy = p.vy.data();
  double* __restrict vz = p.vz.data(); double* __restrict wx = p.wx.data();
  double* __restrict wy = p.wy.data(); double* __restrict wz = p.wz.data();
  double* __restrict x = p.x.data(); double* __restrict y = p.y.data();
  double* __restrict z = p.z.data();
  double* __restrict dsx = s.dsx.data(); double* __restrict dsy = s.dsy.data();
  double* __restrict dsz = s.dsz.data();
  const double* __restrict im = s.inv_mass.data();
  const double* __restrict ii = s.inv_inertia.data();
  const double* __restrict fxa = p.fx.data(); const double* __restrict fya = p.fy.data();
  const double* __restrict fza = p.fz.data(); const double* __restrict txa = p.tx.data();
  const double* __restrict tya = p.ty.data(); const double* __restrict tza = p.tz.data();
  // sign(v) ∈ {−1, 0, 1} without a branch (control flow stops the vectoriser)
  auto sgn = [](double v) { return double(v > 0) - double(v < 0); };
  // one half kick of (u, ω) by the row's force and torque, in place
  auto kick = [&](std::size_t i, double u[3], double w[3]) __attribute__((always_inline)) {
    double f0 = fxa[i], f1 = fya[i], f2 = fza[i], t0 = txa[i], t1 = tya[i], t2 = tza[i];
    const double a0 = u[0], a1 = u[1], a2 = u[2];
    if constexpr (Damped) {
      f0 -= alpha * std::abs(f0) * sgn(a0); f1 -= alpha * std::abs(f1) * sgn(a1);
      f2 -= alpha * std::abs(f2) * sgn(a2); t0 -= alpha * std::abs(t0) * sgn(w[0]);
      t1 -= alpha * std::abs(t1) * sgn(w[1]); t2 -= alpha * std::abs(t2) * sgn(w[2]);
    }
    double u0 = a0 + h * f0 * im[i], u1 = a1 + h * f1 * im[i], u2 = a2 + h * f2 * im[i];
    if constexpr (Sllod) {
      u0 -= h * (L00 * a0 + L01 * a1 + L02 * a2);
      u1 -= h * (L10 * a0 + L11 * a1 + L12 * a2);
      u2 -= h * (L20 * a0 + L21 * a1 + L22 * a2);
    }
    u[0] = u0; u[1] = u1; u[2] = u2;
    w[0] = w[0] + h * t0 * ii[i]; w[1] = w[1] + h * t1 * ii[i]; w[2] = w[2] + h * t2 * ii[i];
  };
#pragma omp simd
  for (std::size_t i = lo; i < hi; ++i) {
    double u[3] = {vx[i], vy[i], vz[i]}, w[3] = {wx[i], wy[i], wz[i]};
    if constexpr (Close) kick(i, u, w);
    kick(i, u, w);
    vx[i] = u[0]; vy[i] = u[1]; vz[i] = u[2];
    wx[i] = w[0]; wy[i] = w[1]; wz[i] = w[2];
    if constexpr (Drift) {
      const double ux = u[0] * dt, uy = u[1] * dt, uz = u[2] * dt;
      if constexpr (Affine) {
        const double x0 = x[i], y0 = y[i], z0 = z[i];
        x[i] = F00 * x0 + F01 * y0 + F02 * z0 + ux;
        y[i] = F10 * x0 + F11 * y0 + F12 * z0 + uy;
        z[i] = F20 * x0 + F21 * y0 + F22 * z0 + uz;
      } else {
        x[i] += ux; y[i] += uy; z[i] += uz;
      }
      dsx[i] += ux; dsy[i] += uy; dsz[i] += uz;
    }
  }
  if constexpr (!Drift) return 0.0;
  // largest non-affine displacement since the rebuild (a max: exact in any order, so two
  // independent chains)
  double m2a = 0, m2b = 0;
  std::size_t i = lo;
  for (; i + 1 < hi; i += 2) {
    const double a = dsx[i] * dsx[i] + dsy[i] * dsy[i] + dsz[i] * dsz[i];
    const double b = dsx[i + 1] * dsx[i + 1] + dsy[i + 1] * dsy[i + 1] + dsz[i + 1] * dsz[i + 1];
    m2a = std::max(m2a, a);
    m2b = std::max(m2b, b);
  }
  if (i < hi) m2a = std::max(m2a, dsx[i] * dsx[i] + dsy[i] * dsy[i] + dsz[i] * dsz[i]);
  return std::max(m2a, m2b);
}

template <bool Drift, bool Close>
double kick_variants(System::Impl& s, std::size_t lo, std::size_t hi) {
  const bool damped = s.settings.local_damping > 0, sllod = s.affine;
  if (damped) return sllod ? kick_rows<true, true, Drift, true, Close>(s, lo, hi)
                           : kick_rows<true, false, Drift, false, Close>(s, lo, hi);
  return sllod ? kick_rows<false, true, Drift, true, Close>(s, lo, hi)
               : kick_rows<false, false, Drift, false, Close>(s, lo, hi);
}
// the same loops compiled for AVX-512 (8 lanes; this file is built with -ffp-contract=off,
// so the same bits as the baseline build)
template <bool Drift, bool Close>
[[gnu::target("avx512f,avx512dq,avx512vl,prefer-vector-width=512"), gnu::flatten]] double kick_variants_avx512(
    System::Impl& s, std::size_t lo, std::size_t hi) {
  return kick_variants<Drift, Close>(s, lo, hi);
}

template <bool Drift, bool Close = false>
double kick_dispatch(System::Impl& s, std::size_t lo, std::size_t hi) {
  return s.isa == ForceLoopIsa::avx512 ? kick_variants_avx512<Drift, Close>(s, lo, hi)
                                       : kick_variants<Drift, Close>(s, lo, hi);
}

// Fluctuation kinetic energy of [lo, hi), summed in index order (deterministic).
double kinetic_energy_rows(const Particles& p, std::size_t lo, std::size_t hi) {
  double e = 0;
  for (std::size_t i = lo; i < hi; ++i) {
    const double u0 = p.vx[i], u1 = p.vy[i], u2 = p.vz[i], w0 = p.wx[i], w1 = p.wy[i], w2 = p.wz[i];
    e += p.mass[i] * (u0 * u0 + u1 * u1 + u2 * u2) + p.inertia[i] * (w0 * w0 + w1 * w1 + w2 * w2);
  }
  return 0.5 * e;
}

}  // namespace

double System::Impl::kick_drift_rows(int t, bool close_previous) {
  ThreadBuffer& b = threads[t];
  PhaseClock clock(phase_timing ? &b : nullptr);
  b.disp2_partial = close_previous ? kick_dispatch<true, true>(*this, b.lo, b.hi)
                                   : kick_dispatch<true>(*this, b.lo, b.hi);
  clock.lap(PhaseTimes::kKickDrift);
  return b.disp2_partial;
}

double System::Impl::half_kick_rows(int t, bool measure_energy) {
  ThreadBuffer& b = threads[t];
  PhaseClock clock(phase_timing ? &b : nullptr);
  kick_dispatch<false>(*this, b.lo, b.hi);
  b.energy_partial = measure_energy ? kinetic_energy_rows(p, b.lo, b.hi) : 0.0;
  clock.lap(PhaseTimes::kHalfKick);
  return b.energy_partial;
}

void System::Impl::advance_cell() {
  if (!affine) return;
  const Eigen::Matrix3d F = Eigen::Matrix3d::Identity() + cell.velocity_gradient * dt;
  cell.h = F * cell.h;
}

void System::Impl::half_kick(bool measure_energy) {
  const int T = thread_count();
  if (T == 1) {
    half_kick_rows(0, measure_energy);
  } else {
#pragma omp parallel num_threads(T)
    half_kick_rows(omp_get_thread_num(), measure_energy);
  }
  if (!measure_energy) return;
  double e = 0;
  for (const auto& b : threads) e += b.energy_partial;  // fixed order: deterministic
  measures.kinetic_energy_J = e;
}

void System::Impl::measure_kinetic_energy() {
  double e = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    e += 0.5 * (p.mass[i] * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]) +
                p.inertia[i] * (p.wx[i] * p.wx[i] + p.wy[i] * p.wy[i] + p.wz[i] * p.wz[i]));
  measures.kinetic_energy_J = e;
}

void System::Impl::kick_drift() {
  const int T = thread_count();
  if (T == 1) {
    kick_drift_rows(0);
  } else {
#pragma omp parallel num_threads(T)
    kick_drift_rows(omp_get_thread_num());
  }
  PhaseClock clock(phase_timing ? &threads[0] : nullptr);
  double m2 = 0;
  for (const auto& b : threads) m2 = std::max(m2, b.disp2_partial);
  max_disp2 = m2;
  advance_cell();
  clock.lap(PhaseTimes::kSerial);
}

void System::Impl::step() {
  kick_drift();
  if (needs_rebuild(max_disp2, affine_growth())) {
    PhaseClock clock(phase_timing ? &threads[0] : nullptr);
    rebuild();
    clock.lap(PhaseTimes::kRebuild);
  }
  compute_forces();
  half_kick(true);
  time += dt;
  ++steps;
}

// The steps of step(), in one parallel region: fork/join once per run() instead of three
// times a step, and two barriers a step. Thread t kicks, drifts, reduces and closes the
// kick of its own rows [lo, hi) (those of its pairs), so between the force reduction and
// the next step's kick-drift a thread touches only rows no other thread reads or writes —
// one pass does both (kick_drift_rows with close_previous), and the kinetic energy is summed on the last
// step only (measures() is read after run());
// the barriers are only where a thread reads another's rows: before the force loop
// (positions and velocities of all partners) and before the reduction (all buffers).
// Same arithmetic in the same order as step(): the same bits for a given thread count.
void System::Impl::run_team(long n_steps) {
  if (n_steps <= 0) return;
  const int T = thread_count();
  SpinBarrier barrier(T);
  for (auto& b : threads) b.spin_budget_s = 100e-6;
  std::exception_ptr error;
  bool stop = false, team_short = false;
  double growth = 0;  // affine part of the rebuild test, from thread 0 before the barrier
#pragma omp parallel num_threads(T)
  {
    const int t = omp_get_thread_num();
    double& spin = threads[t].spin_budget_s;
    if (omp_get_num_threads() != T) {
      if (t == 0) team_short = true;
    } else {
      kick_drift_rows(t);            // later steps open in the previous step's last pass
      for (long s = 0; s < n_steps; ++s) {
        if (t == 0) {                // nobody reads h before the barrier
          advance_cell();
          growth = affine_growth();
        }
        barrier.wait(spin);          // positions, velocities and cell of the new step
        double m2 = 0;               // the same values, hence the same decision, on all
        for (const auto& b : threads) m2 = std::max(m2, b.disp2_partial);  // threads, taken
        // (the list is valid inside run(); nothing read here is written by the rebuild)
        const bool rebuild_now = 2.0 * std::sqrt(m2) + growth > skin;
        if (t == 0) max_disp2 = m2;  // (read by no other thread)
        if (rebuild_now) {
          if (t == 0) {
            PhaseClock clock(phase_timing ? &threads[0] : nullptr);
            try {
              rebuild();
            } catch (...) {
              error = std::current_exception();
              stop = true;
            }
            clock.lap(PhaseTimes::kRebuild);
          }
          barrier.wait(spin);
          if (stop) break;
        }
        force_rows(t, true);
        barrier.wait(spin);          // every thread's force buffer complete
        reduce_forces(t);
        if (s + 1 < n_steps)
          kick_drift_rows(t, true);  // this step's closing kick, the next one's kick + drift
        else
          half_kick_rows(t, true);
        if (t == 0) {
          time += dt;
          ++steps;
        }
      }
    }
  }
  if (team_short) throw std::runtime_error("System::run: OpenMP gave fewer threads than the " +
                                           std::to_string(T) + " the System was built for");
  if (error) std::rethrow_exception(error);
  // the measures of the last step (step() computes them every step; nothing in the loop
  // reads them)
  PhaseClock clock(phase_timing ? &threads[0] : nullptr);
  finish_force_measures();
  double e = 0;
  for (const auto& b : threads) e += b.energy_partial;
  measures.kinetic_energy_J = e;
  clock.lap(PhaseTimes::kSerial);
}

void SpinBarrier::wait(double& spin_budget_s) {
  const unsigned gen = generation_.load(std::memory_order_acquire);
  if (arrived_.fetch_add(1, std::memory_order_acq_rel) + 1 == n_) {
    arrived_.store(0, std::memory_order_relaxed);
    generation_.store(gen + 1, std::memory_order_release);
    generation_.notify_all();  // a no-op unless a waiter went to sleep
    return;
  }
  // Spin up to the budget, then sleep on the futex. The budget adapts like an adaptive
  // mutex: halved after a wait that outlasted it (a descheduled partner on a busy machine:
  // spinning only burns the core it needs), grown back after waits that ended in the spin.
  constexpr double kMin = 2e-6, kMax = 100e-6;
  const double t0 = PhaseClock::wall_now();
  for (unsigned spin = 1; generation_.load(std::memory_order_acquire) == gen; ++spin) {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();
#endif
    if (spin % 32 == 0 && PhaseClock::wall_now() - t0 > spin_budget_s) {
      spin_budget_s = std::max(kMin, 0.5 * spin_budget_s);
      while (generation_.load(std::memory_order_acquire) == gen) generation_.wait(gen, std::memory_order_acquire);
      return;
    }
  }
  spin_budget_s = std::min(kMax, 1.25 * spin_budget_s);
}

const char* PhaseTimes::name(int phase) {
  static const char* const names[kPhases] = {"kick_drift", "serial", "rebuild", "touch",
                                             "pairs",      "reduce", "half_kick", "wait"};
  return phase >= 0 && phase < kPhases ? names[phase] : "?";
}

// ---- public API ----

System::System(PeriodicCell cell, Particles particles, std::vector<Material> materials,
               EngineSettings settings)
    : impl_(std::make_unique<Impl>()) {
  impl_->cell = std::move(cell);
  impl_->p = std::move(particles);
  impl_->materials = std::move(materials);
  impl_->settings = settings;
  impl_->setup();
  impl_->rebuild();
  impl_->compute_forces(false);
  impl_->measure_kinetic_energy();
}
System::~System() = default;
System::System(System&&) noexcept = default;
System& System::operator=(System&&) noexcept = default;

void System::run(long steps) {
  Impl& s = *impl_;
  const double w0 = s.phase_timing ? PhaseClock::wall_now() : 0.0;
  const double c0 = s.phase_timing ? PhaseClock::process_cpu_now() : 0.0;
  if (!s.list_valid) {
    PhaseClock clock(s.phase_timing ? &s.threads[0] : nullptr);
    s.rebuild();
    clock.lap(PhaseTimes::kRebuild);
    s.compute_forces(false);
  }
  if (s.settings.persistent_team)  // one thread too: the fused kicks
    s.run_team(steps);
  else
    for (long k = 0; k < steps; ++k) s.step();
  if (s.phase_timing) {
    s.timed_run_wall += PhaseClock::wall_now() - w0;
    s.timed_process_cpu += PhaseClock::process_cpu_now() - c0;
    s.timed_steps += std::max(0L, steps);
  }
}

void System::set_phase_timing(bool on) {
  Impl& s = *impl_;
  s.phase_timing = on;
  s.timed_run_wall = s.timed_process_cpu = 0;
  s.timed_steps = 0;
  for (auto& b : s.threads) {
    std::fill(std::begin(b.phase_wall), std::end(b.phase_wall), 0.0);
    std::fill(std::begin(b.phase_cpu), std::end(b.phase_cpu), 0.0);
  }
}

PhaseTimes System::phase_times() const {
  const Impl& s = *impl_;
  PhaseTimes r;
  r.run_wall_s = s.timed_run_wall;
  r.process_cpu_s = s.timed_process_cpu;
  r.steps = s.timed_steps;
  for (const auto& b : s.threads) {
    std::vector<double> w(b.phase_wall, b.phase_wall + PhaseTimes::kPhases);
    std::vector<double> c(b.phase_cpu, b.phase_cpu + PhaseTimes::kPhases);
    double busy = 0;
    for (int k = 0; k < PhaseTimes::kWait; ++k) busy += w[k];
    w[PhaseTimes::kWait] = std::max(0.0, r.run_wall_s - busy);  // the rest of the run
    c[PhaseTimes::kWait] = 0.0;  // not per thread: process_cpu_s − Σ cpu_s is the waits' CPU
    r.wall_s.push_back(std::move(w));
    r.cpu_s.push_back(std::move(c));
  }
  return r;
}

void System::set_velocity_gradient(const Eigen::Matrix3d& L) {
  if (!L.allFinite()) throw std::invalid_argument("set_velocity_gradient: L must be finite");
  impl_->cell.velocity_gradient = L;
  impl_->affine = !L.isZero(0.0);
}
void System::set_time_step(double dt) {
  if (!(dt > 0)) throw std::invalid_argument("set_time_step: dt must be positive");
  impl_->dt = dt;
}
void System::set_local_damping(double alpha) {
  if (!(alpha >= 0 && alpha < 1)) throw std::invalid_argument("set_local_damping: alpha must lie in [0, 1)");
  impl_->settings.local_damping = alpha;
}
void System::set_contact_damping(bool on) {
  impl_->settings.contact_damping = on;
  impl_->alpha_n = damping_alpha(impl_->settings);
  impl_->list_valid = false;  // the pair damping factors are refreshed at the rebuild
}
double System::time_step() const { return impl_->dt; }
double System::rayleigh_time_step() const { return impl_->dt_rayleigh; }
double System::time() const { return impl_->time; }
long System::steps_done() const { return impl_->steps; }
const PeriodicCell& System::cell() const { return impl_->cell; }
const Particles& System::particles() const { return impl_->p; }
const std::vector<Material>& System::materials() const { return impl_->materials; }
const EngineSettings& System::settings() const { return impl_->settings; }
ForceLoopIsa System::force_loop_isa() const { return impl_->isa; }
const StepMeasures& System::measures() const { return impl_->measures; }
long System::neighbour_rebuilds() const { return impl_->rebuilds; }

void System::set_cell(const PeriodicCell& cell) {
  cell.validate();
  impl_->cell = cell;
  impl_->affine = !cell.velocity_gradient.isZero(0.0);
  impl_->list_valid = false;
}
Particles& System::mutable_particles() { return impl_->p; }
void System::invalidate() {
  // keep the live history across the edit, then re-derive masses and the list
  impl_->pending_history = contacts();
  impl_->pending_history_set = true;
  impl_->setup();
  impl_->rebuild();
  impl_->compute_forces(false);
  impl_->measure_kinetic_energy();
}

void System::set_contacts(const std::vector<ContactRecord>& records) {
  impl_->pending_history = records;
  impl_->pending_history_set = true;
  impl_->rebuild();
  impl_->compute_forces(false);
}

System::RestartList System::restart_list() const {
  const Impl& s = *impl_;
  RestartList r;
  if (!s.list_valid) throw std::logic_error("System::restart_list: the neighbour list is not built");
  r.begin = s.list.begin;
  r.j = s.list.j;
  r.image = s.list.image;
  r.dsx = s.dsx;
  r.dsy = s.dsy;
  r.dsz = s.dsz;
  r.h_at_rebuild = s.h_at_rebuild;
  return r;
}

void System::restore(const PeriodicCell& cell, const Particles& particles,
                     const std::vector<ContactRecord>& contacts, const RestartList& rl) {
  Impl& s = *impl_;
  const std::size_t n = particles.size();
  const auto bad = [](const std::string& what) { throw std::invalid_argument("System::restore: " + what); };
  if (rl.begin.size() != n + 1 || rl.begin.front() != 0 || rl.begin.back() != rl.j.size())
    bad("list begin must have n+1 entries from 0 to the pair count");
  if (rl.image.size() != rl.j.size()) bad("list image and j must have the same length");
  if (rl.dsx.size() != n || rl.dsy.size() != n || rl.dsz.size() != n)
    bad("displacement since the rebuild must have one entry per particle");
  for (const auto* f : {&particles.fx, &particles.fy, &particles.fz, &particles.tx, &particles.ty, &particles.tz})
    if (f->size() != n) bad("the forces and torques of the last step are needed (one per particle)");
  for (std::size_t i = 0; i < n; ++i)
    if (rl.begin[i] > rl.begin[i + 1]) bad("list begin must not decrease");
  for (std::uint32_t j : rl.j)
    if (j >= n) bad("list partner out of range");
  const std::vector<double> f[6] = {particles.fx, particles.fy, particles.fz,
                                    particles.tx, particles.ty, particles.tz};
  s.cell = cell;
  s.p = particles;
  s.setup();  // validation, masses, dt, thread buffers (the list is set below)

  // the list exactly as the writer had it, pair constants re-derived, history by id
  s.list.begin = rl.begin;
  s.list.j = rl.j;
  s.list.image = rl.image;
  s.list.state.assign(rl.j.size(), PairHistory{});
  s.fill_pair_materials();
  s.fill_list_owner();
  std::vector<HistoryKey> old;
  old.reserve(contacts.size());
  for (const ContactRecord& r : contacts) {
    if (r.id_a >= n || r.id_b >= n || r.id_a == r.id_b) bad("contact ids out of range or equal");
    const double sg = r.id_a < r.id_b ? 1.0 : -1.0;
    old.push_back({pair_key(r.id_a, r.id_b), {sg * r.xi_x, sg * r.xi_y, sg * r.xi_z}});
  }
  std::sort(old.begin(), old.end());
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t q = s.list.begin[i]; q < s.list.begin[i + 1]; ++q) {
      const std::uint32_t j = s.list.j[q];
      PairHistory& st = s.list.state[q];
      st.xi[0] = st.xi[1] = st.xi[2] = 0.0;
      const HistoryKey probe{pair_key(s.p.id[i], s.p.id[j]), {}};
      auto it = std::lower_bound(old.begin(), old.end(), probe);
      if (it == old.end() || it->key != probe.key) {
        if (s.list.image[q] & NeighbourList::kLive) bad("a live pair of the list has no contact record");
        continue;
      }
      const double sg = s.p.id[i] < s.p.id[j] ? 1.0 : -1.0;
      for (int k = 0; k < 3; ++k) st.xi[k] = sg * it->xi[k];
    }
  s.partition_threads();  // the same rule as Impl::rebuild
  s.dsx = rl.dsx;
  s.dsy = rl.dsy;
  s.dsz = rl.dsz;
  s.max_disp2 = 0;
  for (std::size_t i = 0; i < n; ++i)
    s.max_disp2 = std::max(s.max_disp2, s.dsx[i] * s.dsx[i] + s.dsy[i] * s.dsy[i] + s.dsz[i] * s.dsz[i]);
  s.h_at_rebuild = rl.h_at_rebuild;
  s.list_valid = true;
  s.pending_history.clear();
  s.pending_history_set = false;
  // measures() from a side evaluation (no history advance); the dynamics keep the
  // writer's forces, bit for bit
  s.compute_forces(false);
  std::vector<double>* dst[6] = {&s.p.fx, &s.p.fy, &s.p.fz, &s.p.tx, &s.p.ty, &s.p.tz};
  for (int k = 0; k < 6; ++k) *dst[k] = f[k];
  s.measure_kinetic_energy();
}

double shear_rate(const Eigen::Matrix3d& L) {
  const Eigen::Matrix3d D = 0.5 * (L + L.transpose());
  const Eigen::Matrix3d Dd = D - D.trace() / 3.0 * Eigen::Matrix3d::Identity();
  return std::sqrt(2.0 * (Dd.array() * Dd.array()).sum());
}

double inertial_number(double shear_rate_per_s, double diameter_m, double density_kg_m3,
                       double pressure_Pa) {
  if (!(pressure_Pa > 0)) throw std::invalid_argument("inertial_number: pressure must be positive");
  return std::abs(shear_rate_per_s) * diameter_m * std::sqrt(density_kg_m3 / pressure_Pa);
}

}  // namespace graincal::dem
