#include "dem_core/gmax/single_precision_cholesky.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include <sys/mman.h>

#include <cholmod.h>

extern "C" {
// single-precision BLAS / LAPACK (Fortran interface; OpenBLAS, linked first by dem_core)
void ssyrk_(const char* uplo, const char* trans, const int* n, const int* k, const float* alpha, const float* a,
            const int* lda, const float* beta, float* c, const int* ldc);
void sgemm_(const char* ta, const char* tb, const int* m, const int* n, const int* k, const float* alpha,
            const float* a, const int* lda, const float* b, const int* ldb, const float* beta, float* c,
            const int* ldc);
void strsm_(const char* side, const char* uplo, const char* ta, const char* diag, const int* m, const int* n,
            const float* alpha, const float* a, const int* lda, float* b, const int* ldb);
void spotrf_(const char* uplo, const int* n, float* a, const int* lda, int* info);
}

namespace graincal::dem {

bool SinglePrecisionCholesky::analyze(const SpMat& A, const std::vector<int>& perm) {
  n_ = 0;
  cholmod_common c;
  cholmod_start(&c);
  c.print = 0;
  c.supernodal = CHOLMOD_SUPERNODAL;
  c.nmethods = 1;
  c.method[0].ordering = perm.empty() ? CHOLMOD_METIS : CHOLMOD_GIVEN;
  c.postorder = 1;
  cholmod_sparse a{};
  a.nrow = a.ncol = std::size_t(A.rows());
  a.nzmax = std::size_t(A.nonZeros());
  a.p = const_cast<int*>(A.outerIndexPtr());
  a.i = const_cast<int*>(A.innerIndexPtr());
  a.nz = nullptr;
  a.x = nullptr;
  a.stype = -1;  // the lower triangle is read
  a.itype = CHOLMOD_INT;
  a.xtype = CHOLMOD_PATTERN;
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = 1;
  a.packed = 1;
  cholmod_factor* L =
      perm.empty() ? cholmod_analyze(&a, &c) : cholmod_analyze_p(&a, const_cast<int*>(perm.data()), nullptr, 0, &c);
  if (!L || !L->is_super) {
    if (L) cholmod_free_factor(&L, &c);
    cholmod_finish(&c);
    return false;
  }
  const int n = int(L->n), ns = int(L->nsuper);
  const int* Lsuper = static_cast<const int*>(L->super);
  const int* Lpi = static_cast<const int*>(L->pi);
  const int* Lpx = static_cast<const int*>(L->px);
  const int* Ls = static_cast<const int*>(L->s);
  const int* Lperm = static_cast<const int*>(L->Perm);
  super_.assign(Lsuper, Lsuper + ns + 1);
  pi_.assign(Lpi, Lpi + ns + 1);
  px_.assign(Lpx, Lpx + ns + 1);
  s_.assign(Ls, Ls + Lpi[ns]);
  perm_.assign(Lperm, Lperm + n);
  lnz_ = std::size_t(c.lnz);
  flops_ = c.fl;
  max_update_ = int(L->maxcsize);
  cholmod_free_factor(&L, &c);
  cholmod_finish(&c);
  nsuper_ = ns;
  n_ = n;
  super_of_col_.assign(std::size_t(n), 0);
  for (int k = 0; k < ns; ++k)
    for (int j = super_[k]; j < super_[k + 1]; ++j) super_of_col_[j] = k;
  // the factor's storage, 2 MiB aligned and advised for transparent huge pages; it is
  // first touched (zeroed) supernode by supernode in factorize()
  lx_size_ = px_[ns];
  constexpr std::size_t huge = std::size_t(2) << 20;
  const std::size_t bytes = ((std::max<std::size_t>(lx_size_, 1) * sizeof(float) + huge - 1) / huge) * huge;
  lx_.reset(static_cast<float*>(std::aligned_alloc(huge, bytes)));
  if (!lx_) { n_ = 0; return false; }
#ifdef MADV_HUGEPAGE
  madvise(lx_.get(), bytes, MADV_HUGEPAGE);
#endif

  // where each value of A lands in the factor
  std::vector<int> pinv(static_cast<std::size_t>(n)), map(static_cast<std::size_t>(n), -1);
  for (int k = 0; k < n; ++k) pinv[perm_[k]] = k;
  scatter_begin_.assign(std::size_t(ns) + 1, 0);
  scatter_.clear();
  scatter_.reserve(std::size_t(A.nonZeros()) / 2 + std::size_t(n));
  diag_pos_.assign(std::size_t(n), 0);
  const int* Ap = A.outerIndexPtr();
  const int* Ai = A.innerIndexPtr();
  for (int k = 0; k < ns; ++k) {
    const int nsrow = pi_[k + 1] - pi_[k];
    for (int r = 0; r < nsrow; ++r) map[s_[pi_[k] + r]] = r;
    for (int pj = super_[k]; pj < super_[k + 1]; ++pj) {
      const std::size_t col0 = px_[k] + std::size_t(pj - super_[k]) * std::size_t(nsrow);
      diag_pos_[pj] = col0 + std::size_t(map[pj]);
      const int j = perm_[pj];
      for (int p = Ap[j]; p < Ap[j + 1]; ++p) {
        const int pr = pinv[Ai[p]];
        if (pr >= pj) scatter_.emplace_back(p, col0 + std::size_t(map[pr]));
      }
    }
    scatter_begin_[k + 1] = scatter_.size();
  }
  return true;
}

bool SinglePrecisionCholesky::factorize(const SpMat& A, double shift) {
  const double* Ax = A.valuePtr();

  // left-looking supernodal: head[k] lists the supernodes whose next unused rows fall in
  // supernode k's columns; next_row[d] is that row's position in s_
  std::vector<int> head(std::size_t(nsuper_), -1), link(std::size_t(nsuper_), -1), next_row(std::size_t(nsuper_), 0);
  std::vector<int> map(std::size_t(n_), -1);
  std::vector<float> C(std::size_t(std::max(1, max_update_)));
  const float one = 1.0f, zero = 0.0f;
  float* Lx = lx_.get();
  for (int k = 0; k < nsuper_; ++k) {
    const int k1 = super_[k], k2 = super_[k + 1], nscol = k2 - k1;
    const int psi = pi_[k], nsrow = pi_[k + 1] - psi;
    float* Lk = Lx + px_[k];
    // this supernode's columns of P A Pᵀ (+ shift I), just before its updates
    std::memset(Lk, 0, sizeof(float) * (px_[k + 1] - px_[k]));
    for (std::size_t q = scatter_begin_[k]; q < scatter_begin_[k + 1]; ++q)
      Lx[scatter_[q].second] = float(Ax[scatter_[q].first]);
    if (shift != 0)
      for (int j = k1; j < k2; ++j) Lx[diag_pos_[j]] += float(shift);
    for (int r = 0; r < nsrow; ++r) map[s_[psi + r]] = r;
    for (int d = head[k]; d != -1;) {
      const int dnext = link[d];
      const int ndcol = super_[d + 1] - super_[d], pdi = pi_[d], pdend = pi_[d + 1], ndrow = pdend - pdi;
      const int pdi1 = next_row[d];
      int pdi2 = pdi1;
      while (pdi2 < pdend && s_[pdi2] < k2) ++pdi2;
      const int ndrow1 = pdi2 - pdi1, ndrow2 = pdend - pdi1;
      const float* Ld = Lx + px_[d] + (pdi1 - pdi);
      if (C.size() < std::size_t(ndrow1) * std::size_t(ndrow2)) C.resize(std::size_t(ndrow1) * std::size_t(ndrow2));
      // C = L_d[rows ≥ k1] · L_d[rows in k]ᵀ  (ndrow2 × ndrow1, lower part of the top square)
      ssyrk_("L", "N", &ndrow1, &ndcol, &one, Ld, &ndrow, &zero, C.data(), &ndrow2);
      if (ndrow2 > ndrow1) {
        const int m = ndrow2 - ndrow1;
        sgemm_("N", "T", &m, &ndrow1, &ndcol, &one, Ld + ndrow1, &ndrow, Ld, &ndrow, &zero, C.data() + ndrow1, &ndrow2);
      }
      for (int j = 0; j < ndrow1; ++j) {
        float* col = Lk + std::size_t(s_[pdi1 + j] - k1) * std::size_t(nsrow);
        const float* cj = C.data() + std::size_t(j) * std::size_t(ndrow2);
        for (int i = j; i < ndrow2; ++i) col[map[s_[pdi1 + i]]] -= cj[i];
      }
      next_row[d] = pdi2;
      if (pdi2 < pdend) {
        const int dd = super_of_col_[s_[pdi2]];
        link[d] = head[dd];
        head[dd] = d;
      }
      d = dnext;
    }
    int info = 0;
    spotrf_("L", &nscol, Lk, &nsrow, &info);
    if (info != 0) return false;
    if (nsrow > nscol) {
      const int m = nsrow - nscol;
      strsm_("R", "L", "T", "N", &m, &nscol, &one, Lk, &nsrow, Lk + nscol, &nsrow);
      next_row[k] = psi + nscol;
      const int dd = super_of_col_[s_[psi + nscol]];
      link[k] = head[dd];
      head[dd] = k;
    }
  }
  return true;
}

Eigen::MatrixXd SinglePrecisionCholesky::solve(const Eigen::MatrixXd& B) const {
  // Xᵀ (m × n, row of the permuted system contiguous for the m right-hand sides)
  const int m = int(B.cols());
  Eigen::MatrixXf XT(m, n_);
  for (int k = 0; k < n_; ++k) XT.col(k) = B.row(perm_[k]).transpose().cast<float>();
  float* X = XT.data();
  // Per supernode, its rows of X are copied out as a column-major nscol × m block T, so that
  // the BLAS calls run with the supernode's long dimension as M and the m right-hand sides as
  // N (OpenBLAS' kernels block M by 16: M = m = 6 left most of each block empty).
  std::vector<float> W, T;
  const float one = 1.0f, zero = 0.0f, minus_one = -1.0f;
  const auto copy_out = [&](int k1, int nscol) {
    T.resize(std::size_t(nscol) * std::size_t(m));
    const float* Xk = X + std::size_t(k1) * std::size_t(m);
    for (int j = 0; j < nscol; ++j)
      for (int c = 0; c < m; ++c) T[std::size_t(j) + std::size_t(c) * std::size_t(nscol)] = Xk[std::size_t(j) * std::size_t(m) + c];
  };
  const auto copy_in = [&](int k1, int nscol) {
    float* Xk = X + std::size_t(k1) * std::size_t(m);
    for (int j = 0; j < nscol; ++j)
      for (int c = 0; c < m; ++c) Xk[std::size_t(j) * std::size_t(m) + c] = T[std::size_t(j) + std::size_t(c) * std::size_t(nscol)];
  };
  for (int k = 0; k < nsuper_; ++k) {  // L Y = B:  T = L_kk⁻¹ T, then the rows below −= L_below T
    const int k1 = super_[k], nscol = super_[k + 1] - k1, psi = pi_[k], nsrow = pi_[k + 1] - psi;
    const float* Lk = lx_.get() + px_[k];
    copy_out(k1, nscol);
    strsm_("L", "L", "N", "N", &nscol, &m, &one, Lk, &nsrow, T.data(), &nscol);
    copy_in(k1, nscol);
    const int nr = nsrow - nscol;
    if (nr > 0) {
      W.resize(std::size_t(nr) * std::size_t(m));
      sgemm_("N", "N", &nr, &m, &nscol, &one, Lk + nscol, &nsrow, T.data(), &nscol, &zero, W.data(), &nr);
      for (int i = 0; i < nr; ++i) {
        float* xr = X + std::size_t(s_[psi + nscol + i]) * std::size_t(m);
        for (int c = 0; c < m; ++c) xr[c] -= W[std::size_t(i) + std::size_t(c) * std::size_t(nr)];
      }
    }
  }
  for (int k = nsuper_ - 1; k >= 0; --k) {  // Lᵀ X = Y:  T −= L_belowᵀ X_below, T = L_kk⁻ᵀ T
    const int k1 = super_[k], nscol = super_[k + 1] - k1, psi = pi_[k], nsrow = pi_[k + 1] - psi;
    const float* Lk = lx_.get() + px_[k];
    copy_out(k1, nscol);
    const int nr = nsrow - nscol;
    if (nr > 0) {
      W.resize(std::size_t(nr) * std::size_t(m));
      for (int i = 0; i < nr; ++i) {
        const float* xr = X + std::size_t(s_[psi + nscol + i]) * std::size_t(m);
        for (int c = 0; c < m; ++c) W[std::size_t(i) + std::size_t(c) * std::size_t(nr)] = xr[c];
      }
      sgemm_("T", "N", &nscol, &m, &nr, &minus_one, Lk + nscol, &nsrow, W.data(), &nr, &one, T.data(), &nscol);
    }
    strsm_("L", "L", "T", "N", &nscol, &m, &one, Lk, &nsrow, T.data(), &nscol);
    copy_in(k1, nscol);
  }
  Eigen::MatrixXd out(n_, m);
  for (int k = 0; k < n_; ++k) out.row(perm_[k]) = XT.col(k).transpose().cast<double>();
  return out;
}

void SinglePrecisionCholesky::FreeBuffer::operator()(float* p) const { std::free(p); }

Eigen::VectorXd SinglePrecisionCholesky::pivots() const {
  Eigen::VectorXd d(n_);
  for (int j = 0; j < n_; ++j) {
    const double l = lx_[diag_pos_[j]];
    d[perm_[j]] = l * l;
  }
  return d;
}

}  // namespace graincal::dem
