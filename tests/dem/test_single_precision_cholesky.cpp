// The single-precision supernodal factor against Eigen's double-precision Cholesky on a
// spring network of the linear response's shape (3-dof nodes on a periodic 3-D grid, one
// dense 6×6 block per spring): solves, log-determinant, shift, a given order, and refusal of
// a matrix that is not positive definite.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "dem_core/gmax/single_precision_cholesky.hpp"

using graincal::dem::SinglePrecisionCholesky;
using SpMat = Eigen::SparseMatrix<double>;

namespace {

// Springs between grid neighbours (periodic, n³ nodes, 3 dof each) with random stiffness
// k_n n nᵀ + k_t (I − n nᵀ), plus `ground` on the diagonal so that the rigid translations
// are held; both triangles stored, as the linear response stores S.
SpMat spring_network(int n, double ground, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.5, 2.0), dir(-1.0, 1.0);
  const auto node = [n](int i, int j, int k) { return ((i + n) % n) + n * (((j + n) % n) + n * ((k + n) % n)); };
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        for (int d = 0; d < 3; ++d) {
          const int a = node(i, j, k), b = node(i + (d == 0), j + (d == 1), k + (d == 2));
          Eigen::Vector3d nv(d == 0, d == 1, d == 2);
          nv += 0.3 * Eigen::Vector3d(dir(rng), dir(rng), dir(rng));
          nv.normalize();
          const Eigen::Matrix3d nn = nv * nv.transpose();
          const Eigen::Matrix3d s = u(rng) * nn + 0.9 * u(rng) * (Eigen::Matrix3d::Identity() - nn);
          for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
              t.emplace_back(3 * a + r, 3 * a + c, s(r, c));
              t.emplace_back(3 * b + r, 3 * b + c, s(r, c));
              t.emplace_back(3 * a + r, 3 * b + c, -s(r, c));
              t.emplace_back(3 * b + r, 3 * a + c, -s(r, c));
            }
        }
  const int dofs = 3 * n * n * n;
  for (int q = 0; q < dofs; ++q) t.emplace_back(q, q, ground);
  SpMat A(dofs, dofs);
  A.setFromTriplets(t.begin(), t.end());
  A.makeCompressed();
  return A;
}

double relative_error(const Eigen::MatrixXd& x, const Eigen::MatrixXd& ref) { return (x - ref).norm() / ref.norm(); }

class SinglePrecisionCholeskyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    A = spring_network(10, 0.05, 7);
    B = Eigen::MatrixXd::Random(A.rows(), 4);
    ref.compute(A);
    ASSERT_EQ(ref.info(), Eigen::Success);
  }
  SpMat A;
  Eigen::MatrixXd B;
  Eigen::SimplicialLLT<SpMat> ref;
};

}  // namespace

TEST_F(SinglePrecisionCholeskyTest, SolvesSeveralRightHandSidesToSinglePrecisionTimesTheConditionNumber) {
  SinglePrecisionCholesky f;
  ASSERT_TRUE(f.analyze(A));
  ASSERT_TRUE(f.factorize(A));
  EXPECT_GT(f.factor_nonzeros(), std::size_t(A.nonZeros() / 2)) << "fill-in is counted";
  EXPECT_GT(f.factor_flops(), 0.0);
  const Eigen::MatrixXd x = f.solve(B), x_ref = ref.solve(B);
  // the ground spring 0.05 against springs of ~1 per direction: cond(A) ≈ 12·2/0.05 ≈ 500,
  // so a float factor solves to ~500 × 6e-8 ≈ 3e-5; it must not be better than float either
  const double err = relative_error(x, x_ref);
  EXPECT_LT(err, 1e-4);
  EXPECT_GT(err, 1e-12) << "the factor really is single precision";
  // one refinement step with the double matrix gains the factor's accuracy again
  const Eigen::MatrixXd x1 = x + f.solve(B - A * x);
  EXPECT_LT(relative_error(x1, x_ref), 1e-3 * err);
}

TEST_F(SinglePrecisionCholeskyTest, PivotsGiveTheLogDeterminant) {
  SinglePrecisionCholesky f;
  ASSERT_TRUE(f.analyze(A));
  ASSERT_TRUE(f.factorize(A));
  const Eigen::VectorXd d = f.pivots();
  ASSERT_EQ(d.size(), A.rows());
  EXPECT_GT(d.minCoeff(), 0.0);
  // det A = Π L_jj² in any elimination order; Eigen's LDLᵀ in its own (AMD) order
  const double logdet = d.array().log().sum();
  const Eigen::SimplicialLDLT<SpMat> ldlt(A);
  const double logdet_ref = ldlt.vectorD().array().log().sum();
  EXPECT_NEAR(logdet, logdet_ref, 1e-5 * std::abs(logdet_ref));
}

TEST_F(SinglePrecisionCholeskyTest, ShiftFactorsTheShiftedMatrixOnTheSamePattern) {
  SinglePrecisionCholesky f;
  ASSERT_TRUE(f.analyze(A));
  const double shift = 0.3;
  ASSERT_TRUE(f.factorize(A, shift));
  SpMat I(A.rows(), A.cols());
  I.setIdentity();
  Eigen::SimplicialLLT<SpMat> shifted(A + shift * I);
  EXPECT_LT(relative_error(f.solve(B), shifted.solve(B)), 1e-5);
}

TEST_F(SinglePrecisionCholeskyTest, AGivenOrderGivesTheSameSolution) {
  std::vector<int> natural(std::size_t(A.rows()));
  std::iota(natural.begin(), natural.end(), 0);
  SinglePrecisionCholesky given, metis;
  ASSERT_TRUE(given.analyze(A, natural));
  ASSERT_TRUE(metis.analyze(A));
  ASSERT_TRUE(given.factorize(A));
  ASSERT_TRUE(metis.factorize(A));
  EXPECT_LT(relative_error(given.solve(B), ref.solve(B)), 1e-4);
  EXPECT_GT(given.factor_nonzeros(), metis.factor_nonzeros()) << "the natural order of a 3-D grid fills more";
}

TEST(SinglePrecisionCholesky, RefusesAMatrixThatIsNotPositiveDefinite) {
  SpMat A = spring_network(6, 0.05, 3);
  for (int q = 0; q < A.rows(); q += 17) A.coeffRef(q, q) = -1.0;
  SinglePrecisionCholesky f;
  ASSERT_TRUE(f.analyze(A));
  EXPECT_FALSE(f.factorize(A));
}
