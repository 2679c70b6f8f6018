#pragma once
// A supernodal Cholesky factor L Lᵀ = P A Pᵀ held in single precision, used as the
// preconditioner of the linear response (dem_core/gmax/linear_response.cpp).
//
// Why single precision: the factor is only a preconditioner. BiCGSTAB computes its residuals
// with the double-precision K, so the solution converges to double accuracy as long as the
// preconditioned operator stays a contraction; a float factor of the unit-diagonal spring
// part S is S + E with |E| ~ ε_f |S| (ε_f = 6e-8), which adds ~cond(S) ε_f to the small
// K − S the iteration already removes. In exchange the factorisation runs at the single-
// precision BLAS rate (twice the double rate per SIMD lane) and every pass over L in the
// solves reads half the bytes (the solves are memory-bound). The caller checks convergence
// and falls back to CHOLMOD's double factor when it is not reached.
//
// CHOLMOD (3.0 in Debian: no single-precision numeric factorisation) does the symbolic part:
// the ordering, the elimination tree and the relaxed supernodes. The numeric factorisation
// here is the left-looking supernodal algorithm of CHOLMOD's t_cholmod_super_numeric
// (Ng & Peyton 1993; Chen, Davis, Hager & Rajamanickam 2008, ACM TOMS 35(3) 22): for each
// supernode, the updates of its descendants by SSYRK/SGEMM, then SPOTRF and STRSM, with
// OpenBLAS threading each call. The values of A are scattered straight into the factor
// through a map built once per pattern.
#include <cstddef>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Sparse>

namespace graincal::dem {

class SinglePrecisionCholesky {
 public:
  using SpMat = Eigen::SparseMatrix<double>;  // column-major, int indices
  // Symbolic analysis of the symmetric pattern of A (both triangles stored; only the lower
  // one in the permuted order is read). `perm` (size n) is the fill-reducing order to use
  // (row k of P A Pᵀ is row perm[k] of A) or empty for CHOLMOD's METIS order.
  // Returns false if CHOLMOD fails.
  bool analyze(const SpMat& A, const std::vector<int>& perm = {});
  // Numeric factorisation of A + shift I (A with the analysed pattern). False if a pivot is
  // not positive (in single precision).
  bool factorize(const SpMat& A, double shift = 0.0);
  // X = A⁻¹ B (through the single-precision factor; double in, double out)
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;
  // The LDLᵀ pivots L_jj² of the factor, in the original order.
  Eigen::VectorXd pivots() const;
  std::size_t factor_entries() const { return lx_size_; }
  std::size_t factor_nonzeros() const { return lnz_; }
  double factor_flops() const { return flops_; }
  bool analyzed() const { return n_ > 0; }

 private:
  int n_ = 0, nsuper_ = 0;
  std::vector<int> super_, pi_, s_, perm_, super_of_col_;
  std::vector<std::size_t> px_;
  // A's values scattered into the factor, supernode by supernode: entries
  // scatter_begin_[k] … scatter_begin_[k+1] − 1 of (A value index, position in lx_)
  std::vector<std::size_t> scatter_begin_;
  std::vector<std::pair<int, std::size_t>> scatter_;
  std::vector<std::size_t> diag_pos_;     // position of L_jj in lx_, permuted column j
  struct FreeBuffer { void operator()(float* p) const; };
  std::unique_ptr<float[], FreeBuffer> lx_;  // the factor's values, on huge pages where the
                                             // kernel allows (first touch of 4 KiB pages of a
                                             // ~250 MB factor costs more than its arithmetic)
  std::size_t lx_size_ = 0;
  std::size_t lnz_ = 0;
  double flops_ = 0;
  int max_update_ = 0;                    // largest descendant update block (rows × cols)
};

}  // namespace graincal::dem
