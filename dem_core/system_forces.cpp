// The force loop: every listed pair once (half list), forces on both partners.
// Threads own contiguous row ranges and write forces on their own rows into the particles'
// arrays, those on other threads' rows (a few percent) into private buffers that the
// owners add in thread order afterwards — so a given thread count always gives the same bits.
// Compiled with -fno-math-errno -fno-trapping-math (dem_core/CMakeLists.txt): sqrt is pure
// and selects may evaluate both sides, so the pair loop if-converts and vectorises; and with
// -ffp-contract=off, so that no path fuses a multiply-add the others do not.
#include <immintrin.h>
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
// Scalar form, for the entries [q0, q1) (rows from list_owner).
template <bool Commit>
std::size_t find_touching_rows(System::Impl& s, const double (*sh)[32], std::size_t q0, std::size_t q1,
                               Candidate* __restrict out, std::size_t k) {
  const Particles& p = s.p;
  NeighbourList& list = s.list;
  const double *__restrict x = p.x.data(), *__restrict y = p.y.data(),
               *__restrict z = p.z.data(), *__restrict r = p.radius.data();
  const std::uint32_t* __restrict lj = list.j.data();
  const std::uint32_t* __restrict li = s.list_owner.data();
  std::uint32_t* __restrict img = list.image.data();
  PairHistory* __restrict st = list.state.data();
  for (std::size_t q = q0; q < q1; ++q) {
    const std::uint32_t i = li[q], j = lj[q];
    const std::uint32_t code = img[q] & 31u;
    const double dx = x[j] + sh[0][code] - x[i], dy = y[j] + sh[1][code] - y[i],
                 dz = z[j] + sh[2][code] - z[i];
    const double d2 = dx * dx + dy * dy + dz * dz;
    const double rs = r[i] + r[j];
    const bool touching = d2 < rs * rs;
    out[k] = Candidate{i, std::uint32_t(q)};
    k += touching;
    if (Commit && !touching && (img[q] & NeighbourList::kLive)) {  // contact lost
      st[q].xi[0] = st[q].xi[1] = st[q].xi[2] = 0.0;
      img[q] = code;
    }
  }
  return k;
}

// The same test, four entries at a time with AVX2 gathers (same arithmetic, same bits, same
// candidate order); the rare lost contacts of a quad go through the scalar form.
[[gnu::target("avx2")]] inline __m256d gather4(const double* base, __m128i index) {
  // the masked form with an explicit zero source (the plain one leaves GCC 12 warning about
  // an uninitialised source operand); all four lanes are loaded
  return _mm256_mask_i32gather_pd(_mm256_setzero_pd(), base, index, _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), 8);
}

template <bool Commit>
[[gnu::target("avx2")]] std::size_t find_touching_avx2(System::Impl& s, const double (*sh)[32], std::size_t q0,
                                                       std::size_t q1, Candidate* __restrict out) {
  const Particles& p = s.p;
  const double *x = p.x.data(), *y = p.y.data(), *z = p.z.data(), *r = p.radius.data();
  const std::uint32_t* lj = s.list.j.data();
  const std::uint32_t* li = s.list_owner.data();
  const std::uint32_t* img = s.list.image.data();
  const __m128i code_mask = _mm_set1_epi32(31), live_bit = _mm_set1_epi32(int(NeighbourList::kLive));
  std::size_t k = 0, q = q0;
  for (; q + 4 <= q1; q += 4) {
    const __m128i jj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lj + q));
    const __m128i ii = _mm_loadu_si128(reinterpret_cast<const __m128i*>(li + q));
    const __m128i im = _mm_loadu_si128(reinterpret_cast<const __m128i*>(img + q));
    const __m128i code = _mm_and_si128(im, code_mask);
    const __m256d dx = _mm256_sub_pd(_mm256_add_pd(gather4(x, jj), gather4(sh[0], code)),
                                     gather4(x, ii));
    const __m256d dy = _mm256_sub_pd(_mm256_add_pd(gather4(y, jj), gather4(sh[1], code)),
                                     gather4(y, ii));
    const __m256d dz = _mm256_sub_pd(_mm256_add_pd(gather4(z, jj), gather4(sh[2], code)),
                                     gather4(z, ii));
    const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
    const __m256d rs = _mm256_add_pd(gather4(r, ii), gather4(r, jj));
    const int touch = _mm256_movemask_pd(_mm256_cmp_pd(d2, _mm256_mul_pd(rs, rs), _CMP_LT_OQ));
    if (Commit) {
      const int live = _mm_movemask_ps(_mm_castsi128_ps(_mm_and_si128(im, live_bit)));
      if (live & ~touch) {  // a contact of this quad was lost: the scalar form releases it
        k = find_touching_rows<Commit>(s, sh, q, q + 4, out, k);
        continue;
      }
    }
    alignas(16) std::uint32_t iv[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(iv), ii);
    for (int l = 0; l < 4; ++l) {
      out[k] = Candidate{iv[l], std::uint32_t(q + l)};
      k += (touch >> l) & 1;
    }
  }
  return find_touching_rows<Commit>(s, sh, q, q1, out, k);
}

[[gnu::target("avx512f,avx512vl")]] inline __m512d gather8(const double* base, __m256i index) {
  return _mm512_mask_i32gather_pd(_mm512_setzero_pd(), __mmask8(0xff), index, base, 8);  // (as gather4)
}

// The same test, eight entries at a time (AVX-512F gathers and a compare into a mask).
template <bool Commit>
[[gnu::target("avx512f,avx512vl")]] std::size_t find_touching_avx512(System::Impl& s, const double (*sh)[32],
                                                                     std::size_t q0, std::size_t q1,
                                                                     Candidate* __restrict out) {
  const Particles& p = s.p;
  const double *x = p.x.data(), *y = p.y.data(), *z = p.z.data(), *r = p.radius.data();
  const std::uint32_t* lj = s.list.j.data();
  const std::uint32_t* li = s.list_owner.data();
  const std::uint32_t* img = s.list.image.data();
  const __m256i code_mask = _mm256_set1_epi32(31), live_bit = _mm256_set1_epi32(int(NeighbourList::kLive));
  std::size_t k = 0, q = q0;
  for (; q + 8 <= q1; q += 8) {
    const __m256i jj = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(lj + q));
    const __m256i ii = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(li + q));
    const __m256i im = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(img + q));
    const __m256i code = _mm256_and_si256(im, code_mask);
    const __m512d dx = _mm512_sub_pd(_mm512_add_pd(gather8(x, jj), gather8(sh[0], code)),
                                     gather8(x, ii));
    const __m512d dy = _mm512_sub_pd(_mm512_add_pd(gather8(y, jj), gather8(sh[1], code)),
                                     gather8(y, ii));
    const __m512d dz = _mm512_sub_pd(_mm512_add_pd(gather8(z, jj), gather8(sh[2], code)),
                                     gather8(z, ii));
    const __m512d d2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)), _mm512_mul_pd(dz, dz));
    const __m512d rs = _mm512_add_pd(gather8(r, ii), gather8(r, jj));
    const unsigned touch = _mm512_cmp_pd_mask(d2, _mm512_mul_pd(rs, rs), _CMP_LT_OQ);
    if (Commit) {
      const unsigned live = _mm256_test_epi32_mask(im, live_bit);
      if (live & ~touch & 0xffu) {  // a contact of these eight was lost: the scalar form releases it
        k = find_touching_rows<Commit>(s, sh, q, q + 8, out, k);
        continue;
      }
    }
    alignas(32) std::uint32_t iv[8];
    _mm256_store_si256(reinterpret_cast<__m256i*>(iv), ii);
    for (int l = 0; l < 8; ++l) {
      out[k] = Candidate{iv[l], std::uint32_t(q + l)};
      k += (touch >> l) & 1;
    }
  }
  return find_touching_rows<Commit>(s, sh, q, q1, out, k);
}

template <bool Commit>
std::size_t find_touching(System::Impl& s, ThreadBuffer& b, const double (*sh)[32]) {
  const std::size_t q0 = s.list.begin[b.lo], q1 = s.list.begin[b.hi];
  switch (s.isa) {
    case ForceLoopIsa::avx512: return find_touching_avx512<Commit>(s, sh, q0, q1, b.candidates.data());
    case ForceLoopIsa::avx2: return find_touching_avx2<Commit>(s, sh, q0, q1, b.candidates.data());
    default: return find_touching_rows<Commit>(s, sh, q0, q1, b.candidates.data(), 0);
  }
}

// Pass 2: the touching pairs, in blocks of kBlock, in three stages.
//   stage A1 (gather_block): the per-pair inputs — branch vector with its image shift,
//     radii, masses, relative velocity, both spins, the spring (and the pair's materials
//     when they differ) — copied from the particles and the list into contiguous arrays of
//     the block. Only loads and stores: the indirection lives here.
//   stage A2 (pair_forces): every pair of the block independently on those arrays —
//     geometry, pair constants (R*, m*), the contact law — into contiguous outputs. No
//     gathers and no pair reads what another writes, so with a vectorisable normal law
//     (smooth Hertz) GCC vectorises it: AVX-512 (8 lanes) or AVX2 when the CPU has it,
//     SSE2 otherwise, chosen once at construction (EngineSettings::force_loop_isa); the
//     file is compiled with -fno-math-errno -fno-trapping-math so that sqrt and the selects
//     if-convert. No FMA contraction (-ffp-contract=off for this file): a pair's force has
//     the same bits on every path and as the scalar kernel.
//   stage B (scatter_block): the forces and torques added to both partners and the spring
//     written back, in candidate order — the same sequence of additions per particle as
//     the plain pair loop (deterministic for a thread count).
// Commit = false evaluates the forces of the present state without advancing or writing
// the tangential history (construction, restart).
constexpr std::size_t kBlock = 64;  // the block's inputs and outputs (~16 kB) stay in L1

struct BlockIn {
  alignas(64) double d[3][kBlock];   // branch x_j + h n − x_i
  alignas(64) double ri[kBlock], rj[kBlock], mi[kBlock], mj[kBlock];
  alignas(64) double dv[3][kBlock];  // u_j − u_i (fluctuation)
  alignas(64) double wi[3][kBlock], wj[3][kBlock];
  alignas(64) double xi[3][kBlock];  // the spring before the step
  alignas(64) double E[kBlock], G[kBlock], mu[kBlock], dE[kBlock];  // !Uniform only
};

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

template <bool Uniform>
void gather_block(const LoopInput& in, std::size_t k0, std::size_t cnt, BlockIn& b) {
  for (std::size_t t = 0; t < cnt; ++t) {
    const std::uint32_t i = in.cand[k0 + t].i, q = in.cand[k0 + t].q, j = in.lj[q], code = in.img[q] & 31u;
    b.d[0][t] = in.x[j] + in.sh[0][code] - in.x[i];
    b.d[1][t] = in.y[j] + in.sh[1][code] - in.y[i];
    b.d[2][t] = in.z[j] + in.sh[2][code] - in.z[i];
    b.ri[t] = in.r[i]; b.rj[t] = in.r[j];
    b.mi[t] = in.m[i]; b.mj[t] = in.m[j];
    b.dv[0][t] = in.vx[j] - in.vx[i]; b.dv[1][t] = in.vy[j] - in.vy[i]; b.dv[2][t] = in.vz[j] - in.vz[i];
    b.wi[0][t] = in.wx[i]; b.wi[1][t] = in.wy[i]; b.wi[2][t] = in.wz[i];
    b.wj[0][t] = in.wx[j]; b.wj[1][t] = in.wy[j]; b.wj[2][t] = in.wz[j];
    const PairHistory& h = in.hist[q];
    b.xi[0][t] = h.xi[0]; b.xi[1][t] = h.xi[1]; b.xi[2][t] = h.xi[2];
    if constexpr (!Uniform) {
      const PairMaterial& pm = in.pm[q];
      b.E[t] = pm.E_star; b.G[t] = pm.G_star; b.mu[t] = pm.mu; b.dE[t] = pm.damping_E;
    }
  }
}

// Love–Weber sums of the block in registers: force of i on j (= −f_i) ⊗ branch x_j − x_i.
struct BlockSums {
  double s[9];
  std::size_t sliding;
};

template <class Law, bool Affine, bool Uniform>
[[gnu::always_inline]] inline BlockSums pair_forces(const LoopInput& in, const Law& law, const BlockIn& b,
                                                    std::size_t cnt, BlockOut& out) {
  double s00 = 0, s01 = 0, s02 = 0, s10 = 0, s11 = 0, s12 = 0, s20 = 0, s21 = 0, s22 = 0;
  std::size_t sliding = 0;
  const double L0 = in.L[0], L1 = in.L[1], L2 = in.L[2], L3 = in.L[3], L4 = in.L[4], L5 = in.L[5],
               L6 = in.L[6], L7 = in.L[7], L8 = in.L[8];
  const PairMaterial U = in.uniform;
  const ContactModel model = in.model;
  auto body = [&](std::size_t t) __attribute__((always_inline)) {
    const double dx = b.d[0][t], dy = b.d[1][t], dz = b.d[2][t];
    const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
    const double inv_d = 1.0 / d;
    const double n[3] = {dx * inv_d, dy * inv_d, dz * inv_d};
    const double ri = b.ri[t], rj = b.rj[t];
    const double delta = ri + rj - d;
    const double arm_i = ri - 0.5 * delta, arm_j = rj - 0.5 * delta;
    // velocity of j's contact point relative to i's: u_j − u_i + L dr − (a_i ω_i + a_j ω_j) × n
    double vr[3] = {b.dv[0][t], b.dv[1][t], b.dv[2][t]};
    if constexpr (Affine) {
      vr[0] += L0 * dx + L1 * dy + L2 * dz;
      vr[1] += L3 * dx + L4 * dy + L5 * dz;
      vr[2] += L6 * dx + L7 * dy + L8 * dz;
    }
    const double ox = arm_i * b.wi[0][t] + arm_j * b.wj[0][t], oy = arm_i * b.wi[1][t] + arm_j * b.wj[1][t],
                 oz = arm_i * b.wi[2][t] + arm_j * b.wj[2][t];
    vr[0] -= oy * n[2] - oz * n[1];
    vr[1] -= oz * n[0] - ox * n[2];
    vr[2] -= ox * n[1] - oy * n[0];
    const double mi = b.mi[t], mj = b.mj[t];
    const double E = Uniform ? U.E_star : b.E[t], G = Uniform ? U.G_star : b.G[t],
                 mu = Uniform ? U.mu : b.mu[t], dE = Uniform ? U.damping_E : b.dE[t];
    const PairConstants pc{effective_radius(ri, rj), E, G, mu, dE * (mi * mj / (mi + mj))};
    double xi[3] = {b.xi[0][t], b.xi[1][t], b.xi[2][t]};
    const ContactResult c = contact_force(law, n, delta, vr, pc, xi, model);
    // torques of the tangential part about each centre: a_i n × F_t and a_j n × F_t
    const double cx = n[1] * c.ft[2] - n[2] * c.ft[1], cy = n[2] * c.ft[0] - n[0] * c.ft[2],
                 cz = n[0] * c.ft[1] - n[1] * c.ft[0];
    out.f[0][t] = c.f[0]; out.f[1][t] = c.f[1]; out.f[2][t] = c.f[2];
    out.ti[0][t] = arm_i * cx; out.ti[1][t] = arm_i * cy; out.ti[2][t] = arm_i * cz;
    out.tj[0][t] = arm_j * cx; out.tj[1][t] = arm_j * cy; out.tj[2][t] = arm_j * cz;
    out.xi[0][t] = xi[0]; out.xi[1][t] = xi[1]; out.xi[2][t] = xi[2];
    s00 -= c.f[0] * dx; s01 -= c.f[0] * dy; s02 -= c.f[0] * dz;
    s10 -= c.f[1] * dx; s11 -= c.f[1] * dy; s12 -= c.f[1] * dz;
    s20 -= c.f[2] * dx; s21 -= c.f[2] * dy; s22 -= c.f[2] * dz;
    sliding += c.sliding ? 1 : 0;
  };
  if constexpr (Law::vectorizable) {
    // The reduction lets the compiler keep one partial sum per lane; GCC 12 adds the lanes
    // back in order, so the stress has the same bits on every path (checked by
    // EveryForceLoopIsaGivesTheSameBits, which compares σ): a compiler that reassociates
    // them would show there.
#pragma omp simd reduction(+ : s00, s01, s02, s10, s11, s12, s20, s21, s22, sliding)
    for (std::size_t t = 0; t < cnt; ++t) body(t);
  } else {
    for (std::size_t t = 0; t < cnt; ++t) body(t);
  }
  return BlockSums{{s00, s01, s02, s10, s11, s12, s20, s21, s22}, sliding};
}

template <class Law, bool Affine, bool Uniform>
[[gnu::target("avx2")]] BlockSums pair_forces_avx2(const LoopInput& in, const Law& law, const BlockIn& b,
                                                   std::size_t cnt, BlockOut& out) {
  return pair_forces<Law, Affine, Uniform>(in, law, b, cnt, out);
}
// flatten: the law's kernels are inlined into this clone too (without it GCC calls the
// generic contact_force per pair, and the loop does not vectorise)
template <class Law, bool Affine, bool Uniform>
[[gnu::target("avx512f,avx512dq,avx512vl,prefer-vector-width=512"), gnu::flatten]] BlockSums pair_forces_avx512(
    const LoopInput& in, const Law& law, const BlockIn& b, std::size_t cnt, BlockOut& out) {
  return pair_forces<Law, Affine, Uniform>(in, law, b, cnt, out);
}
template <class Law, bool Affine, bool Uniform>
BlockSums pair_forces_base(const LoopInput& in, const Law& law, const BlockIn& b, std::size_t cnt, BlockOut& out) {
  return pair_forces<Law, Affine, Uniform>(in, law, b, cnt, out);
}


// Where a thread adds its forces: its own rows [lo, hi) (the pairs' rows i, and partners
// among them) into the particles' arrays, partners outside (other threads' rows) into its
// buffers. Split is false with one thread (every row its own).
struct ForceTargets {
  double* own[6];                   // fx fy fz tx ty tz
  double* foreign[6];
  std::uint32_t lo, hi;
};

template <bool Commit, bool Split>
void scatter_block(const LoopInput& in, std::size_t k0, std::size_t cnt, const BlockOut& o,
                   const ForceTargets& ft, PairHistory* __restrict hist, std::uint32_t* __restrict img) {
  double *const fx = ft.own[0], *const fy = ft.own[1], *const fz = ft.own[2], *const tx = ft.own[3],
                *const ty = ft.own[4], *const tz = ft.own[5];
  for (std::size_t t = 0; t < cnt; ++t) {
    const std::uint32_t i = in.cand[k0 + t].i, q = in.cand[k0 + t].q, j = in.lj[q];
    double* const* dj = (Split && j - ft.lo >= ft.hi - ft.lo) ? ft.foreign : ft.own;  // i is own
    fx[i] += o.f[0][t]; fy[i] += o.f[1][t]; fz[i] += o.f[2][t];
    dj[0][j] -= o.f[0][t]; dj[1][j] -= o.f[1][t]; dj[2][j] -= o.f[2][t];
    tx[i] += o.ti[0][t]; ty[i] += o.ti[1][t]; tz[i] += o.ti[2][t];
    dj[3][j] += o.tj[0][t]; dj[4][j] += o.tj[1][t]; dj[5][j] += o.tj[2][t];
    if constexpr (Commit) {
      hist[q].xi[0] = o.xi[0][t]; hist[q].xi[1] = o.xi[1][t]; hist[q].xi[2] = o.xi[2][t];
      img[q] |= NeighbourList::kLive;
    }
  }
}

template <class Law, bool Affine, bool Uniform, bool Commit, bool Split>
void contact_loop(System::Impl& s, ThreadBuffer& b, std::size_t count, const ForceTargets& ft,
                  const LoopInput& in, const Law& law) {
  BlockIn bin;
  BlockOut out;
  double sig[9] = {};
  std::size_t sliding = 0;
  const ForceLoopIsa isa = s.isa;
  for (std::size_t k0 = 0; k0 < count; k0 += kBlock) {
    const std::size_t cnt = std::min(kBlock, count - k0);
    gather_block<Uniform>(in, k0, cnt, bin);
    const BlockSums bs = isa == ForceLoopIsa::avx512 ? pair_forces_avx512<Law, Affine, Uniform>(in, law, bin, cnt, out)
                         : isa == ForceLoopIsa::avx2 ? pair_forces_avx2<Law, Affine, Uniform>(in, law, bin, cnt, out)
                                                     : pair_forces_base<Law, Affine, Uniform>(in, law, bin, cnt, out);
    for (int a = 0; a < 9; ++a) sig[a] += bs.s[a];
    sliding += bs.sliding;
    scatter_block<Commit, Split>(in, k0, cnt, out, ft, s.list.state.data(), s.list.image.data());
  }
  std::copy(sig, sig + 9, b.stress);
  b.contacts = count;
  b.sliding = sliding;
}

template <class Law, bool Affine, bool Uniform>
void contact_loop_dispatch(bool commit, bool split, System::Impl& s, ThreadBuffer& b, std::size_t count,
                           const ForceTargets& ft, const LoopInput& in, const Law& law) {
  if (commit) {
    if (split) contact_loop<Law, Affine, Uniform, true, true>(s, b, count, ft, in, law);
    else contact_loop<Law, Affine, Uniform, true, false>(s, b, count, ft, in, law);
  } else {
    if (split) contact_loop<Law, Affine, Uniform, false, true>(s, b, count, ft, in, law);
    else contact_loop<Law, Affine, Uniform, false, false>(s, b, count, ft, in, law);
  }
}

}  // namespace

const char* name(ForceLoopIsa isa) {
  switch (isa) {
    case ForceLoopIsa::automatic: return "automatic";
    case ForceLoopIsa::avx512: return "avx512";
    case ForceLoopIsa::avx2: return "avx2";
    case ForceLoopIsa::baseline: return "baseline";
  }
  return "?";
}

bool cpu_supports(ForceLoopIsa isa) {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  static const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                             __builtin_cpu_supports("avx512vl");
  switch (isa) {
    case ForceLoopIsa::avx512: return avx512;
    case ForceLoopIsa::avx2: return avx2;
    default: return true;
  }
}

// Thread t's share of the force loop: the pairs of its rows [lo, hi). Forces on those rows
// go straight into the particles' arrays (the thread zeroes its own rows first: no other
// thread writes them), those on other threads' rows into the thread's buffers, all zero
// on entry (reduce_forces re-zeroes what it has added).
void System::Impl::force_rows(int t, bool commit) {
  const std::size_t n = p.size();
  const int T = thread_count();
  const ContactModel model{settings.tangential_damping_ratio, commit ? dt : 0.0};
  const bool aff = affine, uni = uniform_material, split = T > 1;
  LoopInput in{};
  in.x = p.x.data(); in.y = p.y.data(); in.z = p.z.data(); in.r = p.radius.data(); in.m = p.mass.data();
  in.vx = p.vx.data(); in.vy = p.vy.data(); in.vz = p.vz.data();
  in.wx = p.wx.data(); in.wy = p.wy.data(); in.wz = p.wz.data();
  in.lj = list.j.data(); in.img = list.image.data(); in.hist = list.state.data();
  in.pm = pair_material.data(); in.uniform = uniform_pair;
  for (std::uint32_t c = 0; c < 27; ++c) {
    const Eigen::Vector3d shift = cell.h * image_shift_multiplier(c);
    for (int a = 0; a < 3; ++a) in.sh[a][c] = shift[a];
  }
  for (int a = 0; a < 9; ++a) in.L[a] = cell.velocity_gradient(a / 3, a % 3);
  in.model = model;

  ThreadBuffer& b = threads[t];
  PhaseClock clock(phase_timing ? &b : nullptr);
  ForceTargets ft{{p.fx.data(), p.fy.data(), p.fz.data(), p.tx.data(), p.ty.data(), p.tz.data()},
                  {b.fx.data(), b.fy.data(), b.fz.data(), b.tx.data(), b.ty.data(), b.tz.data()},
                  std::uint32_t(split ? b.lo : 0), std::uint32_t(split ? b.hi : n)};
  for (double* a : ft.own) std::fill(a + (split ? b.lo : 0), a + (split ? b.hi : n), 0.0);
  if (b.candidates.size() < list.begin[b.hi] - list.begin[b.lo] + 1)
    b.candidates.resize(list.begin[b.hi] - list.begin[b.lo] + 1);
  const std::size_t k = commit ? find_touching<true>(*this, b, in.sh) : find_touching<false>(*this, b, in.sh);
  clock.lap(PhaseTimes::kTouch);
  in.cand = b.candidates.data();
  with_normal_law(settings.normal_law, [&](const auto& law) {
    using Law = std::decay_t<decltype(law)>;
    if (aff) {
      if (uni) contact_loop_dispatch<Law, true, true>(commit, split, *this, b, k, ft, in, law);
      else contact_loop_dispatch<Law, true, false>(commit, split, *this, b, k, ft, in, law);
    } else {
      if (uni) contact_loop_dispatch<Law, false, true>(commit, split, *this, b, k, ft, in, law);
      else contact_loop_dispatch<Law, false, false>(commit, split, *this, b, k, ft, in, law);
    }
  });
  clock.lap(PhaseTimes::kPairs);
}

// Rows [lo, hi) of thread t: the other threads' contributions (their foreign partners in
// these rows) added in thread order, each buffer entry set back to zero: the same order for
// a given thread count, hence the same bits.
void System::Impl::reduce_forces(int t) {
  const int T = thread_count();
  if (T == 1) return;
  PhaseClock clock(phase_timing ? &threads[t] : nullptr);
  const std::size_t lo = threads[t].lo, hi = threads[t].hi;
  double* __restrict f[6] = {p.fx.data(), p.fy.data(), p.fz.data(), p.tx.data(), p.ty.data(), p.tz.data()};
  for (int u = 0; u < T; ++u) {
    if (u == t) continue;
    ThreadBuffer& o = threads[u];
    const auto first = std::lower_bound(o.foreign.begin(), o.foreign.end(), std::uint32_t(lo));
    const auto last = std::lower_bound(first, o.foreign.end(), std::uint32_t(hi));
    double* __restrict g[6] = {o.fx.data(), o.fy.data(), o.fz.data(), o.tx.data(), o.ty.data(), o.tz.data()};
    for (auto it = first; it != last; ++it) {
      const std::uint32_t j = *it;
      for (int a = 0; a < 6; ++a) {
        f[a][j] += g[a][j];
        g[a][j] = 0.0;
      }
    }
  }
  clock.lap(PhaseTimes::kReduce);
}

void System::Impl::finish_force_measures() {
  const std::size_t n = p.size();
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

void System::Impl::compute_forces(bool commit) {
  const int T = thread_count();
  if (T == 1) {
    force_rows(0, commit);
  } else {
#pragma omp parallel num_threads(T)
    {
      const int t = omp_get_thread_num();
      force_rows(t, commit);
#pragma omp barrier
      reduce_forces(t);
    }
  }
  PhaseClock clock(phase_timing ? &threads[0] : nullptr);
  finish_force_measures();
  clock.lap(PhaseTimes::kSerial);
}

}  // namespace graincal::dem
