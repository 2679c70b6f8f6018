#include "dem_core/gmax/linear_response.hpp"

#include <algorithm>

#include <chrono>
#include <cmath>
#include <ctime>

#include <Eigen/CholmodSupport>
#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>
#include <cholmod.h>

#include "dem_core/gmax/single_precision_cholesky.hpp"

namespace graincal::dem {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Unit compressive strain k in Voigt order (engineering shear): E = −e_k.
Eigen::Matrix3d unit_strain(int k) {
  Eigen::Matrix3d E = Eigen::Matrix3d::Zero();
  static const int ij[6][2] = {{0, 0}, {1, 1}, {2, 2}, {1, 2}, {0, 2}, {0, 1}};
  const int i = ij[k][0], j = ij[k][1];
  if (i == j) E(i, i) = -1.0;
  else E(i, j) = E(j, i) = -0.5;
  return E;
}

Eigen::Matrix<double, 6, 1> to_voigt(const Eigen::Matrix3d& s) {
  const Eigen::Matrix3d m = 0.5 * (s + s.transpose());
  Eigen::Matrix<double, 6, 1> v;
  v << m(0, 0), m(1, 1), m(2, 2), m(1, 2), m(0, 2), m(0, 1);
  return v;
}

// The network restricted to stable particles, with the dof numbering.
struct Problem {
  const ContactNetwork* net;
  std::vector<const NetworkContact*> contacts;
  std::vector<long> slot;   // particle → stable index or −1
  int nd = 6;               // dof per particle
  long dofs = 0;
  Eigen::Matrix3d sigma0 = Eigen::Matrix3d::Zero();  // of the kept contacts
  bool prestress = true;    // the f ⊗ Δl and −σ tr E terms of Δσ (with geometric_terms)
  // global dof of particle slot k, component d (translation of slot 0 pinned: −1)
  long dof(long k, int d) const { return (k == 0 && d < 3) ? -1 : k * nd + d - 3; }
};

// Per-contact matrices: Δ = B q_local + E l with q_local = [u_a θ_a u_b θ_b] (or [u_a u_b]).
struct ContactOperator {
  Eigen::Matrix<double, 3, 12> B;      // full displacement at the contact
  Eigen::Matrix<double, 3, 12> Bc;     // centre relative displacement
  Eigen::Matrix3d Kc, Gm;              // contact and geometric stiffness
};

ContactOperator contact_operator(const NetworkContact& c, bool sliding, const LinearResponseSettings& s) {
  ContactOperator op;
  op.B.setZero();
  op.Bc.setZero();
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  op.B.block<3, 3>(0, 0) = -I;
  op.B.block<3, 3>(0, 6) = I;
  op.Bc = op.B;
  if (!s.frictionless) {
    op.B.block<3, 3>(0, 3) = c.arm_a * skew(c.n);   // −(r θ) × n = r n × θ
    op.B.block<3, 3>(0, 9) = c.arm_b * skew(c.n);
  }
  const Eigen::Matrix3d nn = c.n * c.n.transpose();
  const Eigen::Matrix3d P = I - nn;
  op.Kc = c.kn * nn;
  const double ft = c.ft.norm();
  if (!s.frictionless) {
    if (sliding && ft > 0) {
      // at the Coulomb limit: |f_t| = μ f_n along t, the spring acts only across t
      const Eigen::Vector3d t = c.ft / ft;
      op.Kc += c.kt * (P - t * t.transpose()) + c.mu * c.kn * t * c.n.transpose();
    } else {
      // sticking: Δξ = P Δ, and k_t = 8G*a grows with the overlap (Δk_t/k_t = Δa/a =
      // kt_log_slope Δδ, from the normal law; Hertz: Δδ/2δ)
      op.Kc += c.kt * P;
      if (s.engine_tangential_terms) op.Kc += c.ft * c.n.transpose() * c.kt_log_slope;
    }
  }
  op.Gm = Eigen::Matrix3d::Zero();
  if (s.geometric_terms) {
    op.Gm = -(c.fn / c.l.norm()) * P;  // f_n turns with the normal
    if (!s.frictionless && s.engine_tangential_terms)
      op.Gm += c.n * c.ft.transpose() / c.l.norm();  // f_t kept in the turning tangent plane
  }
  return op;
}

struct Solution {
  Voigt6 C = Voigt6::Zero();
  Eigen::MatrixXd q;            // dofs × 6 relaxed responses to the unit strains
  std::size_t zero_modes = 0;
  bool factored = true;
  SolveTimings timings;
};

// Stress increment and contact force increments for dof vector q under strain E.
Eigen::Matrix3d stress_increment(const Problem& pb, const std::vector<ContactOperator>& ops,
                                 const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Matrix3d& E,
                                 std::vector<Eigen::Vector3d>* df_out = nullptr,
                                 std::vector<Eigen::Vector3d>* D_out = nullptr,
                                 std::vector<Eigen::Vector3d>* Dc_out = nullptr) {
  Eigen::Matrix3d ds = Eigen::Matrix3d::Zero();
  if (df_out) df_out->resize(pb.contacts.size());
  if (D_out) D_out->resize(pb.contacts.size());
  if (Dc_out) Dc_out->resize(pb.contacts.size());
  for (std::size_t m = 0; m < pb.contacts.size(); ++m) {
    const NetworkContact& c = *pb.contacts[m];
    const ContactOperator& op = ops[m];
    Eigen::Matrix<double, 12, 1> ql = Eigen::Matrix<double, 12, 1>::Zero();
    const long ka = pb.slot[c.a], kb = pb.slot[c.b];
    for (int d = 0; d < pb.nd; ++d) {
      const long ga = pb.dof(ka, d), gb = pb.dof(kb, d);
      const int la = d < 3 ? d : d, lb = d < 3 ? 6 + d : 6 + d;
      if (ga >= 0 && q.size()) ql[la] = q[ga];
      if (gb >= 0 && q.size()) ql[lb] = q[gb];
    }
    const Eigen::Vector3d El = E * c.l;
    const Eigen::Vector3d D = op.B * ql + El, Dc = op.Bc * ql + El;
    const Eigen::Vector3d df = -(op.Kc * D + op.Gm * Dc);
    ds += df * c.l.transpose();
    if (pb.prestress) ds += (c.fn * c.n + c.ft) * Dc.transpose();
    if (df_out) (*df_out)[m] = df;
    if (D_out) (*D_out)[m] = D;
    if (Dc_out) (*Dc_out)[m] = Dc;
  }
  ds /= pb.net->volume_m3;
  if (pb.prestress) ds -= pb.sigma0 * E.trace();
  return ds;
}

using SpMat = Eigen::SparseMatrix<double>;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}
// wall and process-CPU time of one phase, added to the timings' fields
struct PhaseTimer {
  Clock::time_point t0 = Clock::now();
  double c0 = process_cpu_s();
  void add(double& wall, double& cpu) {
    wall += since(t0);
    cpu += process_cpu_s() - c0;
    t0 = Clock::now();
    c0 = process_cpu_s();
  }
};

// CHOLMOD's supernodal LLᵀ with its pivots L_jj² readable (the LDLᵀ pivots of the same
// elimination order): the tiny ones are the zero modes.
class SupernodalLLT : public Eigen::CholmodSupernodalLLT<SpMat, Eigen::Lower> {
 public:
  SupernodalLLT() {
    cholmod().print = 0;  // "not positive definite" is handled, not printed
    // METIS nested dissection straight away: CHOLMOD's default tries AMD first and keeps
    // METIS for these 3-D contact graphs anyway (13,000 spheres: nnz(L) 43 M against AMD's
    // larger fill); skipping the AMD trial saves its analysis time
    cholmod().nmethods = 1;
    cholmod().method[0].ordering = CHOLMOD_METIS;
    cholmod().postorder = 1;
  }
  bool positive_definite() const { return m_cholmodFactor && m_cholmodFactor->minor == m_cholmodFactor->n; }
  // stored entries of the supernodal factor (dense supernode blocks, upper halves of their
  // diagonal blocks and the relaxed-amalgamation zeros included)
  std::size_t factor_entries() const { return m_cholmodFactor ? m_cholmodFactor->xsize : 0; }
  // nnz(L), the structural entries of the factor, and the flop count of the factorisation,
  // from the symbolic analysis
  std::size_t factor_nonzeros() const { return std::size_t(const_cast<SupernodalLLT*>(this)->cholmod().lnz); }
  double factor_flops() const { return const_cast<SupernodalLLT*>(this)->cholmod().fl; }
  Eigen::VectorXd pivots() const {
    const cholmod_factor* L = m_cholmodFactor;
    Eigen::VectorXd d = Eigen::VectorXd::Zero(Eigen::Index(L->n));
    const double* x = static_cast<const double*>(L->x);
    const int* super = static_cast<const int*>(L->super);
    const int* pi = static_cast<const int*>(L->pi);
    const int* px = static_cast<const int*>(L->px);
    for (std::size_t k = 0; k < L->nsuper; ++k) {
      const int ncols = super[k + 1] - super[k], nrows = pi[k + 1] - pi[k];
      for (int j = 0; j < ncols; ++j) {
        const double l = x[px[k] + j * (nrows + 1)];
        d[super[k] + j] = l * l;
      }
    }
    return d;
  }
};

// BiCGSTAB (van der Vorst 1992, right-preconditioned by M = S⁻¹) on several right-hand
// sides in lockstep: each column keeps its own recurrence, but the preconditioner is applied
// to all unconverged columns in one CHOLMOD solve (one pass over L for every column at once,
// where the solve is memory-bound), and K to all in one sparse product. Converged columns are
// frozen. Returns the summed column iterations; `converged` false if a column failed both the
// tolerance and the round-off floor (the caller then falls back).
struct BlockSolve {
  Eigen::MatrixXd X;
  long iterations = 0;
  bool converged = true;
};

template <class Matrix, class Preconditioner>
BlockSolve block_bicgstab(const Matrix& A, const Preconditioner& M, const Eigen::MatrixXd& B, double tol,
                          int max_iterations, double floor) {
  const Eigen::Index m = B.cols();
  BlockSolve out;
  out.X = M.solve(B);  // the spring part's solution: the start
  Eigen::MatrixXd R = B - A * out.X, R0 = R;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(B.rows(), m), V = P;
  Eigen::VectorXd rho = Eigen::VectorXd::Ones(m), alpha = rho, w = rho;
  const Eigen::VectorXd b2 = B.colwise().squaredNorm().transpose();
  std::vector<Eigen::Index> act;
  const auto refresh = [&] {
    act.clear();
    for (Eigen::Index k = 0; k < m; ++k)
      if (b2[k] > 0 && R.col(k).squaredNorm() > tol * tol * b2[k]) act.push_back(k);
  };
  const auto gather = [&](const Eigen::MatrixXd& Y) {
    Eigen::MatrixXd g(Y.rows(), Eigen::Index(act.size()));
    for (std::size_t j = 0; j < act.size(); ++j) g.col(Eigen::Index(j)) = Y.col(act[j]);
    return g;
  };
  refresh();
  for (int it = 0; it < max_iterations && !act.empty(); ++it) {
    for (Eigen::Index k : act) {
      double rho_new = R0.col(k).dot(R.col(k));
      if (std::abs(rho_new) < 1e-30 * R0.col(k).squaredNorm()) {
        // the shadow residual has become orthogonal: restart this column from its residual
        R0.col(k) = R.col(k);
        rho_new = R.col(k).squaredNorm();
        rho[k] = alpha[k] = w[k] = 1.0;
        P.col(k).setZero();
        V.col(k).setZero();
      }
      const double beta = (rho_new / rho[k]) * (alpha[k] / w[k]);
      P.col(k) = R.col(k) + beta * (P.col(k) - w[k] * V.col(k));
      rho[k] = rho_new;
    }
    const Eigen::MatrixXd Y = M.solve(gather(P));
    const Eigen::MatrixXd AY = A * Y;
    Eigen::MatrixXd Sr(B.rows(), Eigen::Index(act.size()));
    for (std::size_t j = 0; j < act.size(); ++j) {
      const Eigen::Index k = act[j], jj = Eigen::Index(j);
      V.col(k) = AY.col(jj);
      alpha[k] = rho[k] / R0.col(k).dot(V.col(k));
      Sr.col(jj) = R.col(k) - alpha[k] * V.col(k);
    }
    const Eigen::MatrixXd Z = M.solve(Sr);
    const Eigen::MatrixXd T = A * Z;
    for (std::size_t j = 0; j < act.size(); ++j) {
      const Eigen::Index k = act[j], jj = Eigen::Index(j);
      const double tt = T.col(jj).squaredNorm();
      w[k] = tt > 0 ? T.col(jj).dot(Sr.col(jj)) / tt : 0.0;
      out.X.col(k) += alpha[k] * Y.col(jj) + w[k] * Z.col(jj);
      R.col(k) = Sr.col(jj) - w[k] * T.col(jj);
    }
    out.iterations += long(act.size());
    refresh();
  }
  // not converged to tol: accept a stall at round-off (as Eigen's BiCGSTAB error estimate)
  for (Eigen::Index k : act)
    if (!(R.col(k).norm() < floor * std::sqrt(b2[k]))) out.converged = false;
  return out;
}

// The symmetric spring part of a contact: sticking k_n n nᵀ + k_t P; sliding k_t across t only.
Eigen::Matrix3d spring_part(const NetworkContact& c, bool sliding, bool frictionless) {
  const Eigen::Matrix3d nn = c.n * c.n.transpose();
  Eigen::Matrix3d S = c.kn * nn;
  if (frictionless) return S;
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - nn;
  const double ft = c.ft.norm();
  if (sliding && ft > 0) {
    const Eigen::Vector3d t = c.ft / ft;
    S += c.kt * (P - t * t.transpose());
  } else {
    S += c.kt * P;
  }
  return S;
}

// The dof layout of the stable particles in blocks: particle k owns the global dofs
// [first[k], first[k] + count[k]), its local components lo[k] … nd−1 (slot 0's translations
// are pinned). The pattern of K (and of S, the same) is the particle adjacency expanded to
// these blocks, built once; it is structurally symmetric, so K is stored by rows (for the
// threaded product in the iteration) and S by columns on the same index arrays.
struct BlockPattern {
  struct Incidence { int m, side, off_a, off_b; };  // contact m seen from one of its particles
  std::vector<int> first, count, lo, self_off;
  std::vector<std::vector<Incidence>> incident;      // per particle, in contact order
  std::vector<std::vector<int>> neighbours;          // per particle, sorted, self included
  std::vector<int> outer, inner;
};

BlockPattern block_pattern(const Problem& pb) {
  BlockPattern bp;
  const long np = long(pb.slot.empty() ? 0 : *std::max_element(pb.slot.begin(), pb.slot.end()) + 1);
  bp.first.resize(np);
  bp.count.resize(np);
  bp.lo.resize(np);
  bp.self_off.resize(np);
  bp.incident.resize(np);
  bp.neighbours.resize(np);
  for (long k = 0; k < np; ++k) {
    bp.lo[k] = (k == 0) ? 3 : 0;
    bp.count[k] = std::max(0, pb.nd - bp.lo[k]);
    bp.first[k] = int(std::max<long>(0, pb.dof(k, bp.lo[k] < pb.nd ? bp.lo[k] : 0)));
    bp.neighbours[k].push_back(int(k));
  }
  for (std::size_t m = 0; m < pb.contacts.size(); ++m) {
    const long ka = pb.slot[pb.contacts[m]->a], kb = pb.slot[pb.contacts[m]->b];
    bp.neighbours[ka].push_back(int(kb));
    bp.neighbours[kb].push_back(int(ka));
  }
  std::vector<std::vector<int>> prefix(np);
  for (long k = 0; k < np; ++k) {
    auto& nb = bp.neighbours[k];
    std::sort(nb.begin(), nb.end());
    nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
    prefix[k].resize(nb.size());
    int off = 0;
    for (std::size_t j = 0; j < nb.size(); ++j) { prefix[k][j] = off; off += bp.count[nb[j]]; }
  }
  const auto offset_in = [&](long row_particle, long of) {
    const auto& nb = bp.neighbours[of];
    return prefix[of][std::size_t(std::lower_bound(nb.begin(), nb.end(), int(row_particle)) - nb.begin())];
  };
  for (long k = 0; k < np; ++k) bp.self_off[k] = offset_in(k, k);
  for (std::size_t m = 0; m < pb.contacts.size(); ++m) {
    const long ka = pb.slot[pb.contacts[m]->a], kb = pb.slot[pb.contacts[m]->b];
    bp.incident[ka].push_back({int(m), 0, offset_in(ka, ka), offset_in(kb, ka)});
    bp.incident[kb].push_back({int(m), 1, offset_in(ka, kb), offset_in(kb, kb)});
  }
  bp.outer.assign(std::size_t(pb.dofs) + 1, 0);
  for (long k = 0; k < np; ++k) {
    int len = 0;
    for (int r : bp.neighbours[k]) len += bp.count[r];
    for (int d = 0; d < bp.count[k]; ++d) bp.outer[bp.first[k] + d + 1] = len;
  }
  for (long j = 0; j < pb.dofs; ++j) bp.outer[j + 1] += bp.outer[j];
  bp.inner.resize(std::size_t(bp.outer[pb.dofs]));
  for (long k = 0; k < np; ++k)
    for (int d = 0; d < bp.count[k]; ++d) {
      int p = bp.outer[bp.first[k] + d];
      for (int r : bp.neighbours[k])
        for (int e = 0; e < bp.count[r]; ++e) bp.inner[p++] = bp.first[r] + e;
    }
  return bp;
}

// The particle adjacency as a symmetric pattern (lower triangle read) for the ordering.
std::vector<int> particle_ordering(const BlockPattern& bp, long dofs) {
  const long np = long(bp.neighbours.size());
  std::vector<int> p(std::size_t(np) + 1, 0), i;
  for (long k = 0; k < np; ++k) {
    for (int r : bp.neighbours[k]) if (r >= k) i.push_back(r);
    p[k + 1] = int(i.size());
  }
  cholmod_common c;
  cholmod_start(&c);
  c.print = 0;
  cholmod_sparse a{};
  a.nrow = a.ncol = std::size_t(np);
  a.nzmax = i.size();
  a.p = p.data();
  a.i = i.data();
  a.stype = -1;
  a.itype = CHOLMOD_INT;
  a.xtype = CHOLMOD_PATTERN;
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = 1;
  a.packed = 1;
  std::vector<int> order(static_cast<std::size_t>(np));
  const int ok = cholmod_metis(&a, nullptr, 0, 0, order.data(), &c);
  cholmod_finish(&c);
  if (!ok) return {};
  std::vector<int> perm;
  perm.reserve(std::size_t(dofs));
  for (int k : order)
    for (int d = 0; d < bp.count[k]; ++d) perm.push_back(bp.first[k] + d);
  return perm;
}

using RowSpMat = Eigen::SparseMatrix<double, Eigen::RowMajor>;

struct Assembled {
  RowSpMat K;              // full stiffness (by rows)
  SpMat S;                 // its symmetric spring part (same pattern, by columns)
  Eigen::MatrixXd rhs;     // dofs × 6: −K_qE E for the unit strains
  Eigen::VectorXd scale;   // 1/√S_ii: translations (N/m) and rotations (N·m) on one footing
  std::vector<int> diag;   // value index of each diagonal entry
};

template <class M>
void share_pattern(M& A, const BlockPattern& bp, long n) {
  A.resize(n, n);
  A.makeCompressed();
  A.resizeNonZeros(Eigen::Index(bp.inner.size()));
  std::copy(bp.outer.begin(), bp.outer.end(), A.outerIndexPtr());
  std::copy(bp.inner.begin(), bp.inner.end(), A.innerIndexPtr());
}

// Every block entry of the pattern is stored (zeros included) so that the pattern is the
// same for every active set and the symbolic analysis is done once. Each particle's rows are
// summed by one thread in contact order (deterministic); a contact's 12×12 block is formed
// once from each of its two particles.
Assembled assemble(const Problem& pb, const BlockPattern& bp, const std::vector<ContactOperator>& ops,
                   const std::vector<bool>& sliding, bool frictionless) {
  Assembled a;
  share_pattern(a.K, bp, pb.dofs);
  share_pattern(a.S, bp, pb.dofs);
  a.rhs = Eigen::MatrixXd::Zero(pb.dofs, 6);
  double* Kv = a.K.valuePtr();
  double* Sv = a.S.valuePtr();
  const long np = long(bp.first.size());
  const int nd = pb.nd;
  a.diag.resize(std::size_t(pb.dofs));
#pragma omp parallel for schedule(dynamic, 64)
  for (long k = 0; k < np; ++k) {
    const int f = bp.first[k], lo = bp.lo[k];
    for (int d = 0; d < bp.count[k]; ++d) {
      std::fill(Kv + bp.outer[f + d], Kv + bp.outer[f + d + 1], 0.0);
      std::fill(Sv + bp.outer[f + d], Sv + bp.outer[f + d + 1], 0.0);
      a.diag[std::size_t(f + d)] = bp.outer[f + d] + bp.self_off[k] + d;
    }
    for (const BlockPattern::Incidence& in : bp.incident[k]) {
      const NetworkContact& c = *pb.contacts[std::size_t(in.m)];
      const ContactOperator& op = ops[std::size_t(in.m)];
      const long ka = pb.slot[c.a], kb = pb.slot[c.b];
      const int lo_a = bp.lo[ka], lo_b = bp.lo[kb];
      const Eigen::Matrix3d Sc = spring_part(c, sliding[std::size_t(in.m)], frictionless);
      // this particle's six rows of the contact's block: rows r0 … r0+5 of Bᵀ K B + Bcᵀ G Bc
      const int r0 = 6 * in.side;
      const Eigen::Matrix<double, 6, 3> BtK = op.B.middleCols<6>(r0).transpose() * op.Kc,
                                        BctG = op.Bc.middleCols<6>(r0).transpose() * op.Gm,
                                        BtS = op.B.middleCols<6>(r0).transpose() * Sc;
      const Eigen::Matrix<double, 6, 12> Kl = BtK * op.B + BctG * op.Bc, Sl = BtS * op.B;
      for (int d = lo; d < nd; ++d) {
        const int row = f + d - lo, base = bp.outer[row];
        for (int e = lo_a; e < nd; ++e) {
          Kv[base + in.off_a + e - lo_a] += Kl(d, e);
          Sv[base + in.off_a + e - lo_a] += Sl(d, e);
        }
        for (int e = lo_b; e < nd; ++e) {
          Kv[base + in.off_b + e - lo_b] += Kl(d, 6 + e);
          Sv[base + in.off_b + e - lo_b] += Sl(d, 6 + e);
        }
      }
      for (int j = 0; j < 6; ++j) {
        const Eigen::Vector3d el = unit_strain(j) * c.l;
        const Eigen::Matrix<double, 6, 1> fr = -(BtK * el + BctG * el);
        for (int d = lo; d < nd; ++d) a.rhs(f + d - lo, j) += fr[d];
      }
    }
  }
  // symmetric diagonal scaling: unit diagonal of S, so that the shift and the zero-mode
  // threshold are relative to each dof's own stiffness
  a.scale.resize(pb.dofs);
  for (long j = 0; j < pb.dofs; ++j) a.scale[j] = 1.0 / std::sqrt(std::max(std::abs(Sv[a.diag[j]]), 1e-300));
  const int* inner = bp.inner.data();
#pragma omp parallel for schedule(static)
  for (long j = 0; j < pb.dofs; ++j) {
    const double sj = a.scale[j];
    for (int p = bp.outer[j]; p < bp.outer[j + 1]; ++p) {
      const double w = sj * a.scale[inner[p]];
      Kv[p] *= w;
      Sv[p] *= w;
    }
    a.rhs.row(j) *= sj;
  }
  return a;
}

// A preconditioner's view of the two factors.
struct SinglePrecisionSolve {
  const SinglePrecisionCholesky& f;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const { return f.solve(B); }
};

// The former path, kept as the fallback when the preconditioned iteration does not converge:
// zero modes on the LDLᵀ pivots of the symmetric part, SparseLU on K (regularised). It takes
// the assembled system back to physical units: its zero-mode threshold and regularisation
// are relative to the largest (translational) stiffness, which is what the mechanism tests
// were established with.
Solution solve_lu(const Problem& pb, const std::vector<ContactOperator>& ops, const Assembled& a) {
  const Eigen::VectorXd unscale = a.scale.cwiseInverse();
  SpMat K = unscale.asDiagonal() * SpMat(a.K) * unscale.asDiagonal();
  const SpMat Ks = unscale.asDiagonal() * a.S * unscale.asDiagonal();
  Solution sol;
  // zero modes from the pivots of the symmetric part (the tangential terms that follow the
  // engine's update make K slightly non-symmetric; they are small against k_n, k_t)
  Eigen::SimplicialLDLT<SpMat> ldlt;
  ldlt.compute(Ks);
  if (ldlt.info() == Eigen::Success) {
    // a pivot below 1e-6 of its dof's own stiffness, as on the CHOLMOD path (unit diagonal)
    const Eigen::VectorXd D = ldlt.vectorD();
    Eigen::VectorXd own(D.size());
    for (Eigen::Index i = 0; i < D.size(); ++i) own[ldlt.permutationP().indices()[i]] = Ks.coeff(i, i);
    for (Eigen::Index i = 0; i < D.size(); ++i) sol.zero_modes += D[i] <= 1e-6 * own[i];
  } else {
    sol.zero_modes = 1;
  }
  if (sol.zero_modes > 0) {
    // regularise the zero modes (local floppy rotations) and see whether G survives
    const double diag = K.diagonal().sum() / double(std::max<long>(1, pb.dofs));
    SpMat Id(pb.dofs, pb.dofs);
    Id.setIdentity();
    K += (1e-9 * diag) * Id;
  }
  K.makeCompressed();
  Eigen::SparseLU<SpMat, Eigen::COLAMDOrdering<int>> lu;
  lu.compute(K);
  if (lu.info() != Eigen::Success) { sol.factored = false; return sol; }
  sol.q = lu.solve(unscale.asDiagonal() * a.rhs);
  for (int k = 0; k < 6; ++k)
    sol.C.col(k) = to_voigt(stress_increment(pb, ops, sol.q.col(k), unit_strain(k)));
  return sol;
}

// Kept across the active-set iterations: the pattern and the symbolic analyses.
struct CholmodState {
  BlockPattern pattern;
  bool pattern_built = false;
  SupernodalLLT llt;                 // double (fallback, and the zero-mode count near zero)
  bool llt_analyzed = false;
  SinglePrecisionCholesky single;    // the default preconditioner
  bool single_failed = false;        // analysis failed: double only
};

Solution solve(const Problem& pb, const std::vector<ContactOperator>& ops, const std::vector<bool>& sliding,
               const LinearResponseSettings& s, CholmodState& cs) {
  Solution sol;
  SolveTimings& T = sol.timings;
  PhaseTimer ph;
  if (!cs.pattern_built) {
    cs.pattern = block_pattern(pb);
    cs.pattern_built = true;
  }
  Assembled a = assemble(pb, cs.pattern, ops, sliding, s.frictionless);
  ph.add(T.assembly_s, T.assembly_cpu_s);
  if (s.sparse_lu) {
    const auto t0 = Clock::now();
    Solution lu = solve_lu(pb, ops, a);
    lu.timings.assembly_s = T.assembly_s;
    lu.timings.assembly_cpu_s = T.assembly_cpu_s;
    lu.timings.solve_s = since(t0);
    lu.timings.factorisations = 1;
    lu.timings.solver = "Eigen SimplicialLDLT pivots + SparseLU (COLAMD)";
    return lu;
  }
  const auto fall_back = [&](const char* why) {
    const auto t1 = Clock::now();
    Solution lu = solve_lu(pb, ops, a);
    lu.timings = sol.timings;
    lu.timings.solve_s = since(t1);
    lu.timings.solver = std::string("SparseLU fallback (") + why + ")";
    return lu;
  };
  const auto finish = [&](const BlockSolve& bs, const char* solver) {
    sol.timings.iterations += bs.iterations;
    sol.q = a.scale.asDiagonal() * bs.X;
    for (int k = 0; k < 6; ++k)
      sol.C.col(k) = to_voigt(stress_increment(pb, ops, sol.q.col(k), unit_strain(k)));
    sol.timings.solver = solver;
  };
  const double tol = s.relative_residual;

  // 1. the single-precision factor (default): used when it is positive definite with every
  // pivot clear of the zero-mode threshold by more than single precision's noise
  if (s.single_precision_factor && !cs.single_failed) {
    if (!cs.single.analyzed()) {
      std::vector<int> perm = s.particle_ordering ? particle_ordering(cs.pattern, pb.dofs) : std::vector<int>{};
      if (!cs.single.analyze(a.S, perm)) cs.single_failed = true;
    }
    ph.add(T.analysis_s, T.analysis_cpu_s);
    bool ok = !cs.single_failed && cs.single.factorize(a.S);
    ++sol.timings.factorisations;
    ph.add(T.factorisation_s, T.factorisation_cpu_s);
    if (ok) {
      sol.timings.factor_entries = cs.single.factor_entries();
      sol.timings.factor_nonzeros = cs.single.factor_nonzeros();
      sol.timings.factor_flops = cs.single.factor_flops();
      ok = cs.single.pivots().minCoeff() > 1e-4;
    }
    if (ok) {
      const BlockSolve bs = block_bicgstab(a.K, SinglePrecisionSolve{cs.single}, a.rhs, tol, 300, 1e-9);
      if (bs.converged) {
        finish(bs, "single-precision supernodal LLT of the spring part + block BiCGSTAB");
        ph.add(T.solve_s, T.solve_cpu_s);
        return sol;
      }
      sol.timings.iterations += bs.iterations;
      ph.add(T.solve_s, T.solve_cpu_s);
    }
    cs.single_failed = true;  // near-singular or slow: the double factor from here on
  }

  // 2. CHOLMOD's double factor
  ph = PhaseTimer{};
  if (!cs.llt_analyzed) {
    cs.llt.analyzePattern(a.S);
    cs.llt_analyzed = true;
  }
  ph.add(T.analysis_s, T.analysis_cpu_s);
  double shift = 0;
  cs.llt.setShift(0.0);
  cs.llt.factorize(a.S);
  ++sol.timings.factorisations;
  if (!cs.llt.positive_definite()) {
    // zero modes (local floppy modes, or a mechanism): regularise both S and K by the shift
    shift = 1e-10;
    cs.llt.setShift(shift);
    cs.llt.factorize(a.S);
    ++sol.timings.factorisations;
  }
  ph.add(T.factorisation_s, T.factorisation_cpu_s);
  sol.timings.factor_entries = cs.llt.factor_entries();
  sol.timings.factor_nonzeros = cs.llt.factor_nonzeros();
  sol.timings.factor_flops = cs.llt.factor_flops();
  if (!cs.llt.positive_definite()) return fall_back("spring part not factorisable");
  const Eigen::VectorXd d = cs.llt.pivots();
  for (Eigen::Index i = 0; i < d.size(); ++i) sol.zero_modes += d[i] <= 1e-6;  // of the dof's stiffness

  if (shift > 0)
    for (int j : a.diag) a.K.valuePtr()[j] += shift;
  const BlockSolve bs = block_bicgstab(a.K, cs.llt, a.rhs, tol, 300, 1e-9);
  if (!bs.converged) return fall_back("BiCGSTAB did not converge");
  finish(bs, "CHOLMOD supernodal LLT of the spring part + block BiCGSTAB");
  ph.add(T.solve_s, T.solve_cpu_s);
  return sol;
}

Eigen::Matrix<double, 6, 1> triaxial_strain(const Voigt6& C, int ax) {
  const int l1 = (ax + 1) % 3, l2 = (ax + 2) % 3;
  Eigen::Matrix2d A;
  A << C(l1, l1), C(l1, l2), C(l2, l1), C(l2, l2);
  const Eigen::Vector2d b(-C(l1, ax), -C(l2, ax));
  const Eigen::Vector2d x = A.fullPivLu().solve(b);
  Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
  e[ax] = 1;
  e[l1] = x[0];
  e[l2] = x[1];
  return e;
}

}  // namespace

Moduli moduli_from_tensor(const Voigt6& C, int ax) {
  Moduli m;
  m.C = C;
  const Eigen::Matrix<double, 6, 1> e = triaxial_strain(C, ax);
  const int l1 = (ax + 1) % 3, l2 = (ax + 2) % 3;
  const Eigen::Matrix<double, 6, 1> ds = C * e;
  const double dq = ds[ax] - 0.5 * (ds[l1] + ds[l2]);
  const double deq = (2.0 / 3.0) * (e[ax] - 0.5 * (e[l1] + e[l2]));
  m.G_triaxial_Pa = dq / (3.0 * deq);
  m.lateral_ratio = -0.5 * (e[l1] + e[l2]);
  const double diag = C(0, 0) + C(1, 1) + C(2, 2);
  const double off = (C(0, 1) + C(1, 0) + C(0, 2) + C(2, 0) + C(1, 2) + C(2, 1)) / 2.0;
  const double shear = C(3, 3) + C(4, 4) + C(5, 5);
  m.G_isotropic_Pa = (diag - off + 3.0 * shear) / 15.0;
  m.K_isotropic_Pa = (diag + 2.0 * off) / 9.0;
  m.valid = std::isfinite(m.G_triaxial_Pa) && m.G_triaxial_Pa > 0;
  if (!m.valid) m.note = "triaxial modulus not positive";
  return m;
}

WaltonModuli walton_moduli(const ContactNetwork& net, bool rattlers_removed) {
  const std::vector<bool> keep = rattlers_removed ? stable_particles(net, 3)
                                                  : std::vector<bool>(net.particles, true);
  WaltonModuli w;
  for (const auto& c : net.contacts) {
    if (!keep[c.a] || !keep[c.b]) continue;
    const double l2 = c.l.squaredNorm();
    w.K_Pa += c.kn * l2 / 9.0;
    w.G_frictionless_Pa += c.kn * l2 / 15.0;
    w.G_no_slip_Pa += (c.kn / 15.0 + c.kt / 10.0) * l2;
  }
  w.K_Pa /= net.volume_m3;
  w.G_frictionless_Pa /= net.volume_m3;
  w.G_no_slip_Pa /= net.volume_m3;
  return w;
}

LinearResponseResult linear_response(const System& system, const LinearResponseSettings& s) {
  return linear_response(contact_network(system), s);
}

LinearResponseResult linear_response(const ContactNetwork& net, const LinearResponseSettings& s) {
  const auto t0 = std::chrono::steady_clock::now();
  LinearResponseResult res;
  Problem pb;
  pb.net = &net;
  pb.nd = s.frictionless ? 3 : 6;
  pb.prestress = s.geometric_terms;
  // rattlers: < 3 contacts (see contact_network.hpp). Frictionless spheres need 4 to be
  // stable; those with 3 are kept so that a hypostatic network shows up as a mechanism.
  const std::vector<bool> keep = stable_particles(net, 3);
  pb.slot.assign(net.particles, -1);
  long k = 0;
  for (std::size_t i = 0; i < net.particles; ++i)
    if (keep[i]) pb.slot[i] = k++;
  res.particles = std::size_t(k);
  res.rattlers = net.particles - res.particles;
  for (const auto& c : net.contacts)
    if (keep[c.a] && keep[c.b]) {
      pb.contacts.push_back(&c);
      pb.sigma0 += (c.fn * c.n + c.ft) * c.l.transpose();
    }
  pb.sigma0 /= net.volume_m3;
  res.contacts = pb.contacts.size();
  if (k < 2 || pb.contacts.empty()) {
    res.stick.note = res.affine.note = "no mechanically stable particles: the packing is not jammed";
    return res;
  }
  pb.dofs = k * pb.nd - 3;
  res.dofs = std::size_t(pb.dofs);

  std::vector<bool> near(pb.contacts.size(), false), sliding(pb.contacts.size(), false);
  for (std::size_t m = 0; m < pb.contacts.size(); ++m) {
    const NetworkContact& c = *pb.contacts[m];
    near[m] = !s.frictionless && c.mu > 0 && c.ft.norm() >= (1.0 - s.near_limit_tolerance) * c.mu * c.fn;
    res.near_limit_contacts += near[m];
  }
  std::vector<ContactOperator> ops(pb.contacts.size());
  for (std::size_t m = 0; m < ops.size(); ++m) ops[m] = contact_operator(*pb.contacts[m], false, s);

  // affine: no relaxation
  {
    Voigt6 C;
    const Eigen::VectorXd none;
    for (int j = 0; j < 6; ++j) C.col(j) = to_voigt(stress_increment(pb, ops, none, unit_strain(j)));
    res.affine = moduli_from_tensor(C, s.axial);
  }
  CholmodState chol;
  std::vector<bool> none_sliding(pb.contacts.size(), false);
  Solution stick = solve(pb, ops, none_sliding, s, chol);
  res.stick_timings = stick.timings;
  res.zero_modes_stick = stick.zero_modes;
  if (!stick.factored) {
    res.stick.note = "stiffness matrix could not be factorised (mechanism)";
    return res;
  }
  res.stick = moduli_from_tensor(stick.C, s.axial);
  if (stick.zero_modes > 0) {
    res.stick.note = std::to_string(stick.zero_modes) + " zero modes regularised (local floppy modes)";
    if (!(res.stick.G_triaxial_Pa > s.mechanism_ratio * res.affine.G_triaxial_Pa)) {
      res.stick.valid = false;
      res.stick.note = "mechanism: " + std::to_string(stick.zero_modes) +
                       " zero modes and G ≈ 0 (the contact network does not resist shear)";
    }
  }

  if (s.active_set && !s.frictionless) {
    res.has_active = true;
    Solution cur = stick;
    Moduli mod = res.stick;
    // A contact can have no consistent state: sticking, its trial increment leaves the cone;
    // sliding, the others' response makes it unload (friction is non-associated, so the
    // incremental problem need not have a unique solution). Left free it alternates forever;
    // on its third change it is kept sliding (the softer, first-loading choice) and counted.
    std::vector<unsigned char> changes(pb.contacts.size(), 0);
    // up to max_active_iterations solves, each set tested afterwards (the last one too)
    for (int it = 0; it <= s.max_active_iterations; ++it) {
      res.active_iterations = it;
      // loading path: drained triaxial compression on the present tangent tensor
      const Eigen::Matrix<double, 6, 1> e = triaxial_strain(cur.C, s.axial);
      Eigen::Matrix3d E = Eigen::Matrix3d::Zero();
      Eigen::VectorXd q = Eigen::VectorXd::Zero(pb.dofs);
      for (int j = 0; j < 3; ++j) { E += e[j] * unit_strain(j); q += e[j] * cur.q.col(j); }
      std::vector<Eigen::Vector3d> D, Dc;
      stress_increment(pb, ops, q, E, nullptr, &D, &Dc);
      // trial: the sticking increment; it leaves the cone when d|f_t| > μ df_n. The margin
      // d|f_t| − μ df_n of each contact at the limit, and their rms scale: a margin within
      // kTieBand of that scale is solver noise (the default solve stops at |r| ≤ 1e-6 |b|),
      // and the contact keeps its present state, so the set does not depend on the solver.
      constexpr double kTieBand = 1e-5;
      std::vector<double> margin(pb.contacts.size(), 0.0);
      double scale2 = 0;
      std::size_t counted = 0;
      for (std::size_t m = 0; m < pb.contacts.size(); ++m) {
        if (!near[m]) continue;
        const NetworkContact& c = *pb.contacts[m];
        const ContactOperator trial = contact_operator(c, false, s);
        const Eigen::Vector3d df = -(trial.Kc * D[m] + trial.Gm * Dc[m]);
        const Eigen::Vector3d t = c.ft.normalized();
        const double dfn = c.n.dot(df);
        const Eigen::Vector3d dft = df - dfn * c.n;
        margin[m] = t.dot(dft) - c.mu * dfn;
        scale2 += dft.squaredNorm() + c.mu * c.mu * dfn * dfn;
        ++counted;
      }
      const double tie = kTieBand * std::sqrt(scale2 / double(std::max<std::size_t>(1, counted)));
      bool changed = false;
      for (std::size_t m = 0; m < pb.contacts.size(); ++m) {
        if (!near[m] || changes[m] > 2 || std::abs(margin[m]) <= tie) continue;
        const NetworkContact& c = *pb.contacts[m];
        const bool slide = margin[m] > 0;
        if (slide != sliding[m]) {
          // every contact starts sticking, so a third change is to sliding, and the last
          if (++changes[m] > 2) ++res.alternating_contacts;
          changed = true;
          sliding[m] = slide;
          ops[m] = contact_operator(c, slide, s);
        }
      }
      if (!changed) {
        res.active_settled = true;
        break;
      }
      if (it == s.max_active_iterations) break;  // changed, but no solve left: not settled
      cur = solve(pb, ops, sliding, s, chol);
      res.active_timings.assembly_s += cur.timings.assembly_s;
      res.active_timings.analysis_s += cur.timings.analysis_s;
      res.active_timings.factorisation_s += cur.timings.factorisation_s;
      res.active_timings.solve_s += cur.timings.solve_s;
      res.active_timings.assembly_cpu_s += cur.timings.assembly_cpu_s;
      res.active_timings.analysis_cpu_s += cur.timings.analysis_cpu_s;
      res.active_timings.factorisation_cpu_s += cur.timings.factorisation_cpu_s;
      res.active_timings.solve_cpu_s += cur.timings.solve_cpu_s;
      res.active_timings.iterations += cur.timings.iterations;
      res.active_timings.factorisations += cur.timings.factorisations;
      res.active_timings.factor_entries = cur.timings.factor_entries;
      res.active_timings.factor_nonzeros = cur.timings.factor_nonzeros;
      res.active_timings.factor_flops = cur.timings.factor_flops;
      res.active_timings.solver = cur.timings.solver;
      if (!cur.factored) break;
    }
    res.sliding_contacts = std::size_t(std::count(sliding.begin(), sliding.end(), true));
    res.zero_modes_active = cur.zero_modes;
    if (!cur.factored) {
      res.active.note = "mechanism: the stiffness matrix with the sliding contacts is singular";
      res.active_mechanism = true;
    } else if (!res.active_settled) {
      res.active.note = "the active set did not settle in " + std::to_string(s.max_active_iterations) + " iterations";
    } else {
      res.active = moduli_from_tensor(cur.C, s.axial);
      // G ≈ 0 (or below zero: the pre-stress destabilises what the sliding contacts freed)
      if (res.stick.valid && !(res.active.G_triaxial_Pa >= s.mechanism_ratio * res.stick.G_triaxial_Pa)) {
        res.active.valid = false;
        res.active_mechanism = true;
        res.active.note = "mechanism: G collapses (" + std::to_string(res.active.G_triaxial_Pa / 1e6) +
                          " MPa) once the " + std::to_string(res.sliding_contacts) +
                          " contacts at the Coulomb limit slide; zero modes " + std::to_string(cur.zero_modes) +
                          " (sticking: " + std::to_string(res.zero_modes_stick) + ")";
      }
    }
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace graincal::dem
