// The force loop: every listed pair once (half list), forces on both partners.
// Threads own contiguous row ranges; thread 0 writes into the particles' arrays, the others
// into private buffers that are added in thread order afterwards — so a given thread count
// always gives the same bits.
// sqrt is pure here (no errno), so the compiler may share and schedule it freely.
#pragma GCC optimize("no-math-errno")
#include <omp.h>

#include <algorithm>
#include <cmath>

#include "dem_core/system_impl.hpp"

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
  PairState* __restrict st = list.state.data();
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

// Pass 2: the touching pairs. Commit = false evaluates the forces of the present state
// without advancing or writing the tangential history (construction, restart).
// Candidates come grouped by row i (pass 1 walks the rows in order), so the data of i and
// its force and torque sums live in registers for the whole row: fx[i] already holds every
// contribution of the earlier rows (partners j > i only), and adding the row's forces to it
// in list order is the same sequence of additions as the plain pair loop (same bits).
template <bool Affine, bool Commit>
void contact_loop(System::Impl& s, ThreadBuffer& b, std::size_t count, double* __restrict fx,
                  double* __restrict fy, double* __restrict fz, double* __restrict tx,
                  double* __restrict ty, double* __restrict tz, const Eigen::Vector3d* shift,
                  const ContactModel& model) {
  const Particles& p = s.p;
  NeighbourList& list = s.list;
  const double *__restrict x = p.x.data(), *__restrict y = p.y.data(),
               *__restrict z = p.z.data(), *__restrict r = p.radius.data();
  const std::uint32_t* __restrict lj = list.j.data();
  const double *__restrict vx = p.vx.data(), *__restrict vy = p.vy.data(),
               *__restrict vz = p.vz.data();
  const double *__restrict wx = p.wx.data(), *__restrict wy = p.wy.data(),
               *__restrict wz = p.wz.data();
  std::uint32_t* __restrict img = list.image.data();
  PairState* __restrict st = list.state.data();
  const Candidate* __restrict cand = b.candidates.data();
  const Eigen::Matrix3d& L = s.cell.velocity_gradient;
  const double L00 = L(0, 0), L01 = L(0, 1), L02 = L(0, 2), L10 = L(1, 0), L11 = L(1, 1),
               L12 = L(1, 2), L20 = L(2, 0), L21 = L(2, 1), L22 = L(2, 2);
  // Love–Weber sums in registers (an array indexed in the loop is kept in memory)
  double s00 = 0, s01 = 0, s02 = 0, s10 = 0, s11 = 0, s12 = 0, s20 = 0, s21 = 0, s22 = 0;
  std::size_t sliding = 0;

  std::size_t k = 0;
  while (k < count) {
    const std::uint32_t i = cand[k].i;
    const double xi = x[i], yi = y[i], zi = z[i], ri = r[i];
    const double vxi = vx[i], vyi = vy[i], vzi = vz[i], wxi = wx[i], wyi = wy[i], wzi = wz[i];
    double fxi = fx[i], fyi = fy[i], fzi = fz[i], txi = tx[i], tyi = ty[i], tzi = tz[i];
    do {
      const std::uint32_t q = cand[k].q, j = lj[q];
      const Eigen::Vector3d& sh = shift[img[q] & 31u];
      const double dx = x[j] + sh[0] - xi, dy = y[j] + sh[1] - yi, dz = z[j] + sh[2] - zi;
      const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
      const double inv_d = 1.0 / d;
      const double n[3] = {dx * inv_d, dy * inv_d, dz * inv_d};
      const double rj = r[j];
      const double delta = ri + rj - d;
      const double arm_i = ri - 0.5 * delta, arm_j = rj - 0.5 * delta;
      // velocity of j's contact point relative to i's: u_j − u_i + L dr − (a_i ω_i + a_j ω_j) × n
      double vr[3] = {vx[j] - vxi, vy[j] - vyi, vz[j] - vzi};
      if constexpr (Affine) {
        vr[0] += L00 * dx + L01 * dy + L02 * dz;
        vr[1] += L10 * dx + L11 * dy + L12 * dz;
        vr[2] += L20 * dx + L21 * dy + L22 * dz;
      }
      const double ox = arm_i * wxi + arm_j * wx[j], oy = arm_i * wyi + arm_j * wy[j],
                   oz = arm_i * wzi + arm_j * wz[j];
      vr[0] -= oy * n[2] - oz * n[1];
      vr[1] -= oz * n[0] - ox * n[2];
      vr[2] -= ox * n[1] - oy * n[0];

      ContactResult c;
      if constexpr (Commit) {
        c = hertz_mindlin_contact(n, delta, vr, st[q], model);
        img[q] |= NeighbourList::kLive;
      } else {
        PairState copy = st[q];
        c = hertz_mindlin_contact(n, delta, vr, copy, model);
      }
      sliding += c.sliding;
      fxi += c.f[0]; fyi += c.f[1]; fzi += c.f[2];
      fx[j] -= c.f[0]; fy[j] -= c.f[1]; fz[j] -= c.f[2];
      // torques of the tangential part about each centre: a_i n × F_t and a_j n × F_t
      const double cx = n[1] * c.ft[2] - n[2] * c.ft[1], cy = n[2] * c.ft[0] - n[0] * c.ft[2],
                   cz = n[0] * c.ft[1] - n[1] * c.ft[0];
      txi += arm_i * cx; tyi += arm_i * cy; tzi += arm_i * cz;
      tx[j] += arm_j * cx; ty[j] += arm_j * cy; tz[j] += arm_j * cz;
      // Love–Weber: force of i on j (= −f_i) ⊗ branch vector x_j − x_i
      s00 -= c.f[0] * dx; s01 -= c.f[0] * dy; s02 -= c.f[0] * dz;
      s10 -= c.f[1] * dx; s11 -= c.f[1] * dy; s12 -= c.f[1] * dz;
      s20 -= c.f[2] * dx; s21 -= c.f[2] * dy; s22 -= c.f[2] * dz;
      ++k;
    } while (k < count && cand[k].i == i);
    fx[i] = fxi; fy[i] = fyi; fz[i] = fzi;
    tx[i] = txi; ty[i] = tyi; tz[i] = tzi;
  }
  const double sig[9] = {s00, s01, s02, s10, s11, s12, s20, s21, s22};
  std::copy(sig, sig + 9, b.stress);
  b.contacts = count;
  b.sliding = sliding;
}

}  // namespace

void System::Impl::compute_forces(bool commit) {
  const std::size_t n = p.size();
  Eigen::Vector3d shift[27];
  for (std::uint32_t c = 0; c < 27; ++c) shift[c] = cell.h * image_shift_multiplier(c);
  const ContactModel model{settings.tangential_damping_ratio, commit ? dt : 0.0};
  const int T = thread_count();
  const bool aff = affine;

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
    if (commit) {
      if (aff) contact_loop<true, true>(*this, b, k, fx, fy, fz, tx, ty, tz, shift, model);
      else contact_loop<false, true>(*this, b, k, fx, fy, fz, tx, ty, tz, shift, model);
    } else {
      if (aff) contact_loop<true, false>(*this, b, k, fx, fy, fz, tx, ty, tz, shift, model);
      else contact_loop<false, false>(*this, b, k, fx, fy, fz, tx, ty, tz, shift, model);
    }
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
