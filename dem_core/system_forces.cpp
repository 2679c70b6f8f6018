// The force loop: every listed pair once (half list), forces on both partners.
// Threads own contiguous row ranges; thread 0 writes into the particles' arrays, the others
// into private buffers that are added in thread order afterwards — so a given thread count
// always gives the same bits.
// sqrt is pure here (no errno), so the compiler may share and schedule it freely.
#pragma GCC optimize("no-math-errno")
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "dem_core/system_impl.hpp"
#include "lib/laws/contact_geometry.hpp"

namespace graincal::dem {

namespace {

// Pass 1 of the force loop: every listed pair, branch-free compaction of the touching
// ones into the thread's candidate buffer (touching or not is a coin toss in a dense
// packing, so a branch there is mispredicted about half the time). Releases the spring
// of pairs that stopped touching (rare, so that branch predicts well).
template <bool Commit>
std::size_t find_touching(System::Impl& s, ThreadBuffer& b, const Eigen::Vector3d* shift) {
  const Particles& p = s.p;
  NeighbourList& list = s.list;
  const double *__restrict x = p.x.data(), *__restrict y = p.y.data(),
               *__restrict z = p.z.data(), *__restrict r = p.radius.data();
  const std::uint32_t* __restrict lj = list.j.data();
  std::uint32_t* __restrict img = list.image.data();
  PairHistory* __restrict st = list.state.data();
  Candidate* __restrict out = b.candidates.data();
  std::size_t k = 0;
  for (std::size_t i = b.lo; i < b.hi; ++i) {
    const double xi = x[i], yi = y[i], zi = z[i], ri = r[i];
    const std::uint32_t end = list.begin[i + 1];
    for (std::uint32_t q = list.begin[i]; q < end; ++q) {
      const std::uint32_t j = lj[q];
      const std::uint32_t code = img[q] & 31u;
      const Eigen::Vector3d& sh = shift[code];
      const double dx = x[j] + sh[0] - xi, dy = y[j] + sh[1] - yi, dz = z[j] + sh[2] - zi;
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double rs = ri + r[j];
      const bool touching = d2 < rs * rs;
      out[k] = Candidate{std::uint32_t(i), q};
      k += touching;
      if (Commit && !touching && (img[q] & NeighbourList::kLive)) {  // contact lost
        st[q].xi[0] = st[q].xi[1] = st[q].xi[2] = 0.0;
        img[q] = code;
      }
    }
  }
  return k;
}

// Pass 2: the touching pairs, in blocks of kBlock, in two stages.
//   stage A (pair_forces): every pair of the block independently — geometry, relative
//     velocity, pair constants from per-particle data (R*, m*) and the materials, the
//     contact law — into contiguous per-pair outputs. No pair writes anything another pair
//     reads, so with a vectorisable normal law (smooth Hertz) the loop runs SIMD (AVX2 when
//     the CPU has it, chosen once at run time; SSE2 otherwise). No FMA contraction is
//     enabled (ISO C++ mode), so the SIMD and scalar paths give the same bits per pair.
//   stage B (scatter_block): the forces and torques added to both partners and the spring
//     written back, in candidate order — the same sequence of additions per particle as
//     the plain pair loop (deterministic for a thread count).
// Commit = false evaluates the forces of the present state without advancing or writing
// the tangential history (construction, restart).
constexpr std::size_t kBlock = 256;

struct BlockOut {
  alignas(64) double f[3][kBlock];   // force on i
  alignas(64) double ti[3][kBlock];  // torque on i: arm_i n × F_t
  alignas(64) double tj[3][kBlock];  // torque on j: arm_j n × F_t
  alignas(64) double xi[3][kBlock];  // the advanced spring
};

struct LoopInput {
  const double *x, *y, *z, *r, *m, *vx, *vy, *vz, *wx, *wy, *wz;
  const std::uint32_t *lj, *img;
  const PairHistory* hist;
  const PairMaterial* pm;           // per pair (non-uniform materials)
  PairMaterial uniform;
  const Candidate* cand;
  double sh[3][32];                 // image shifts h n, by image code
  double L[9];
  ContactModel model;
};

struct PairOut {
  double f[3], ti[3], tj[3], xi[3], dr[3];
  bool sliding;
};

template <class Law, bool Affine, bool Uniform>
[[gnu::always_inline]] inline PairOut pair_one(const LoopInput& in, const Law& law, std::size_t k) {
  const std::uint32_t i = in.cand[k].i, q = in.cand[k].q, j = in.lj[q], code = in.img[q] & 31u;
  PairOut o;
  const double dx = in.x[j] + in.sh[0][code] - in.x[i], dy = in.y[j] + in.sh[1][code] - in.y[i],
               dz = in.z[j] + in.sh[2][code] - in.z[i];
  const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double inv_d = 1.0 / d;
  const double n[3] = {dx * inv_d, dy * inv_d, dz * inv_d};
  const double ri = in.r[i], rj = in.r[j];
  const double delta = ri + rj - d;
  const double arm_i = ri - 0.5 * delta, arm_j = rj - 0.5 * delta;
  // velocity of j's contact point relative to i's: u_j − u_i + L dr − (a_i ω_i + a_j ω_j) × n
  double vr[3] = {in.vx[j] - in.vx[i], in.vy[j] - in.vy[i], in.vz[j] - in.vz[i]};
  if constexpr (Affine) {
    const double* L = in.L;
    vr[0] += L[0] * dx + L[1] * dy + L[2] * dz;
    vr[1] += L[3] * dx + L[4] * dy + L[5] * dz;
    vr[2] += L[6] * dx + L[7] * dy + L[8] * dz;
  }
  const double ox = arm_i * in.wx[i] + arm_j * in.wx[j], oy = arm_i * in.wy[i] + arm_j * in.wy[j],
               oz = arm_i * in.wz[i] + arm_j * in.wz[j];
  vr[0] -= oy * n[2] - oz * n[1];
  vr[1] -= oz * n[0] - ox * n[2];
  vr[2] -= ox * n[1] - oy * n[0];

  const PairMaterial& pm = Uniform ? in.uniform : in.pm[q];
  const double mi = in.m[i], mj = in.m[j];
  const PairConstants pc{effective_radius(ri, rj), pm.E_star, pm.G_star, pm.mu, pm.damping_E * (mi * mj / (mi + mj))};
  double xi[3] = {in.hist[q].xi[0], in.hist[q].xi[1], in.hist[q].xi[2]};
  const ContactResult c = contact_force(law, n, delta, vr, pc, xi, in.model);
  // torques of the tangential part about each centre: a_i n × F_t and a_j n × F_t
  const double cx = n[1] * c.ft[2] - n[2] * c.ft[1], cy = n[2] * c.ft[0] - n[0] * c.ft[2],
               cz = n[0] * c.ft[1] - n[1] * c.ft[0];
  o.f[0] = c.f[0]; o.f[1] = c.f[1]; o.f[2] = c.f[2];
  o.ti[0] = arm_i * cx; o.ti[1] = arm_i * cy; o.ti[2] = arm_i * cz;
  o.tj[0] = arm_j * cx; o.tj[1] = arm_j * cy; o.tj[2] = arm_j * cz;
  o.xi[0] = xi[0]; o.xi[1] = xi[1]; o.xi[2] = xi[2];
  o.dr[0] = dx; o.dr[1] = dy; o.dr[2] = dz;
  o.sliding = c.sliding;
  return o;
}

// Love–Weber sums of the block in registers: force of i on j (= −f_i) ⊗ branch x_j − x_i.
struct BlockSums {
  double s[9];
  std::size_t sliding;
};

template <class Law, bool Affine, bool Uniform>
[[gnu::always_inline]] inline BlockSums pair_forces(const LoopInput& in, const Law& law, std::size_t k0,
                                                    std::size_t cnt, BlockOut& out) {
  double s00 = 0, s01 = 0, s02 = 0, s10 = 0, s11 = 0, s12 = 0, s20 = 0, s21 = 0, s22 = 0;
  std::size_t sliding = 0;
  auto body = [&](std::size_t t) __attribute__((always_inline)) {
    const PairOut o = pair_one<Law, Affine, Uniform>(in, law, k0 + t);
    for (int a = 0; a < 3; ++a) {
      out.f[a][t] = o.f[a];
      out.ti[a][t] = o.ti[a];
      out.tj[a][t] = o.tj[a];
      out.xi[a][t] = o.xi[a];
    }
    s00 -= o.f[0] * o.dr[0]; s01 -= o.f[0] * o.dr[1]; s02 -= o.f[0] * o.dr[2];
    s10 -= o.f[1] * o.dr[0]; s11 -= o.f[1] * o.dr[1]; s12 -= o.f[1] * o.dr[2];
    s20 -= o.f[2] * o.dr[0]; s21 -= o.f[2] * o.dr[1]; s22 -= o.f[2] * o.dr[2];
    sliding += o.sliding;
  };
  if constexpr (Law::vectorizable) {
#pragma omp simd reduction(+ : s00, s01, s02, s10, s11, s12, s20, s21, s22, sliding)
    for (std::size_t t = 0; t < cnt; ++t) body(t);
  } else {
    for (std::size_t t = 0; t < cnt; ++t) body(t);
  }
  return BlockSums{{s00, s01, s02, s10, s11, s12, s20, s21, s22}, sliding};
}

template <class Law, bool Affine, bool Uniform>
[[gnu::target("avx2")]] BlockSums pair_forces_avx2(const LoopInput& in, const Law& law, std::size_t k0,
                                                   std::size_t cnt, BlockOut& out) {
  return pair_forces<Law, Affine, Uniform>(in, law, k0, cnt, out);
}
template <class Law, bool Affine, bool Uniform>
BlockSums pair_forces_base(const LoopInput& in, const Law& law, std::size_t k0, std::size_t cnt, BlockOut& out) {
  return pair_forces<Law, Affine, Uniform>(in, law, k0, cnt, out);
}

bool cpu_has_avx2() {
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
}

template <bool Commit>
void scatter_block(const LoopInput& in, std::size_t k0, std::size_t cnt, const BlockOut& o,
                   double* __restrict fx, double* __restrict fy, double* __restrict fz, double* __restrict tx,
                   double* __restrict ty, double* __restrict tz, PairHistory* __restrict hist,
                   std::uint32_t* __restrict img) {
  for (std::size_t t = 0; t < cnt; ++t) {
    const std::uint32_t i = in.cand[k0 + t].i, q = in.cand[k0 + t].q, j = in.lj[q];
    fx[i] += o.f[0][t]; fy[i] += o.f[1][t]; fz[i] += o.f[2][t];
    fx[j] -= o.f[0][t]; fy[j] -= o.f[1][t]; fz[j] -= o.f[2][t];
    tx[i] += o.ti[0][t]; ty[i] += o.ti[1][t]; tz[i] += o.ti[2][t];
    tx[j] += o.tj[0][t]; ty[j] += o.tj[1][t]; tz[j] += o.tj[2][t];
    if constexpr (Commit) {
      hist[q].xi[0] = o.xi[0][t]; hist[q].xi[1] = o.xi[1][t]; hist[q].xi[2] = o.xi[2][t];
      img[q] |= NeighbourList::kLive;
    }
  }
}

template <class Law, bool Affine, bool Uniform, bool Commit>
void contact_loop(System::Impl& s, ThreadBuffer& b, std::size_t count, double* fx, double* fy, double* fz,
                  double* tx, double* ty, double* tz, const LoopInput& in, const Law& law) {
  BlockOut out;
  double sig[9] = {};
  std::size_t sliding = 0;
  const bool avx2 = cpu_has_avx2();
  for (std::size_t k0 = 0; k0 < count; k0 += kBlock) {
    const std::size_t cnt = std::min(kBlock, count - k0);
    const BlockSums bs = avx2 ? pair_forces_avx2<Law, Affine, Uniform>(in, law, k0, cnt, out)
                              : pair_forces_base<Law, Affine, Uniform>(in, law, k0, cnt, out);
    for (int a = 0; a < 9; ++a) sig[a] += bs.s[a];
    sliding += bs.sliding;
    scatter_block<Commit>(in, k0, cnt, out, fx, fy, fz, tx, ty, tz, s.list.state.data(), s.list.image.data());
  }
  std::copy(sig, sig + 9, b.stress);
  b.contacts = count;
  b.sliding = sliding;
}

template <class Law, bool Affine, bool Uniform>
void contact_loop_commit(bool commit, System::Impl& s, ThreadBuffer& b, std::size_t count, double* fx, double* fy,
                         double* fz, double* tx, double* ty, double* tz, const LoopInput& in, const Law& law) {
  if (commit) contact_loop<Law, Affine, Uniform, true>(s, b, count, fx, fy, fz, tx, ty, tz, in, law);
  else contact_loop<Law, Affine, Uniform, false>(s, b, count, fx, fy, fz, tx, ty, tz, in, law);
}

}  // namespace

void System::Impl::compute_forces(bool commit) {
  const std::size_t n = p.size();
  Eigen::Vector3d shift[27];
  for (std::uint32_t c = 0; c < 27; ++c) shift[c] = cell.h * image_shift_multiplier(c);
  const ContactModel model{settings.tangential_damping_ratio, commit ? dt : 0.0};
  const int T = thread_count();
  const bool aff = affine, uni = uniform_material;

  LoopInput in{};
  in.x = p.x.data(); in.y = p.y.data(); in.z = p.z.data(); in.r = p.radius.data(); in.m = p.mass.data();
  in.vx = p.vx.data(); in.vy = p.vy.data(); in.vz = p.vz.data();
  in.wx = p.wx.data(); in.wy = p.wy.data(); in.wz = p.wz.data();
  in.lj = list.j.data(); in.img = list.image.data(); in.hist = list.state.data();
  in.pm = pair_material.data(); in.uniform = uniform_pair;
  for (std::uint32_t c = 0; c < 27; ++c)
    for (int a = 0; a < 3; ++a) in.sh[a][c] = shift[c][a];
  for (int a = 0; a < 9; ++a) in.L[a] = cell.velocity_gradient(a / 3, a % 3);
  in.model = model;

  auto evaluate = [&](int t) {
    ThreadBuffer& b = threads[t];
    double *fx, *fy, *fz, *tx, *ty, *tz;
    std::size_t zlo = b.lo, zhi = b.touch_hi;
    if (t == 0) {
      fx = p.fx.data(); fy = p.fy.data(); fz = p.fz.data();
      tx = p.tx.data(); ty = p.ty.data(); tz = p.tz.data();
      zlo = 0;
      zhi = n;
    } else {
      fx = b.fx.data(); fy = b.fy.data(); fz = b.fz.data();
      tx = b.tx.data(); ty = b.ty.data(); tz = b.tz.data();
    }
    for (double* a : {fx, fy, fz, tx, ty, tz}) std::fill(a + zlo, a + zhi, 0.0);
    if (b.candidates.size() < list.begin[b.hi] - list.begin[b.lo] + 1)
      b.candidates.resize(list.begin[b.hi] - list.begin[b.lo] + 1);
    const std::size_t k = commit ? find_touching<true>(*this, b, shift)
                                 : find_touching<false>(*this, b, shift);
    LoopInput mine = in;
    mine.cand = b.candidates.data();
    with_normal_law(settings.normal_law, [&](const auto& law) {
      using Law = std::decay_t<decltype(law)>;
      if (aff) {
        if (uni) contact_loop_commit<Law, true, true>(commit, *this, b, k, fx, fy, fz, tx, ty, tz, mine, law);
        else contact_loop_commit<Law, true, false>(commit, *this, b, k, fx, fy, fz, tx, ty, tz, mine, law);
      } else {
        if (uni) contact_loop_commit<Law, false, true>(commit, *this, b, k, fx, fy, fz, tx, ty, tz, mine, law);
        else contact_loop_commit<Law, false, false>(commit, *this, b, k, fx, fy, fz, tx, ty, tz, mine, law);
      }
    });
  };
  // ordered reduction of the private buffers into the particles' arrays
  auto reduce = [&](int t) {
    const std::size_t lo = n * t / T, hi = n * (t + 1) / T;
    for (int u = 1; u < T; ++u) {
      const ThreadBuffer& o = threads[u];
      const std::size_t a0 = std::max(lo, o.lo), a1 = std::min(hi, o.touch_hi);
      for (std::size_t i = a0; i < a1; ++i) {
        p.fx[i] += o.fx[i]; p.fy[i] += o.fy[i]; p.fz[i] += o.fz[i];
        p.tx[i] += o.tx[i]; p.ty[i] += o.ty[i]; p.tz[i] += o.tz[i];
      }
    }
  };
  if (T == 1) {
    evaluate(0);
  } else {
#pragma omp parallel num_threads(T)
    {
      const int t = omp_get_thread_num();
      evaluate(t);
#pragma omp barrier
      reduce(t);
    }
  }

  Eigen::Matrix3d sig = Eigen::Matrix3d::Zero();
  std::size_t contacts = 0, sliding = 0;
  for (const auto& b : threads) {
    for (int a = 0; a < 9; ++a) sig(a / 3, a % 3) += b.stress[a];
    contacts += b.contacts;
    sliding += b.sliding;
  }
  const double V = cell.volume();
  measures.stress_Pa = sig / V;
  measures.mean_stress_Pa = measures.stress_Pa.trace() / 3.0;
  const Eigen::Matrix3d S = 0.5 * (measures.stress_Pa + measures.stress_Pa.transpose()) -
                            measures.mean_stress_Pa * Eigen::Matrix3d::Identity();
  measures.deviator_stress_Pa = std::sqrt(1.5 * (S.array() * S.array()).sum());
  measures.contacts = contacts;
  measures.sliding_contacts = sliding;
  measures.coordination = 2.0 * double(contacts) / double(n);
}

}  // namespace graincal::dem
