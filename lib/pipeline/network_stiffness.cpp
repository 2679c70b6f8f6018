#include "lib/pipeline/network_stiffness.hpp"

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <stdexcept>
#include <string>

namespace graincal::pipeline {

namespace {

Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& n) {
  Eigen::Matrix3d m;
  m << 0, -n.z(), n.y(), n.z(), 0, -n.x(), -n.y(), n.x(), 0;
  return m;
}

struct ContactBlock {
  std::size_t i, j;
  Eigen::Matrix<double, 3, 12> B;  // Δ = B [u_i θ_i u_j θ_j]
  Eigen::Matrix3d D;
  Eigen::Vector3d l;
};

}  // namespace

NetworkModuli network_shear_modulus(const ContactNetwork& net, const StiffnessLaw& law) {
  const std::size_t np = net.radius_m.size();
  const std::size_t ndof = 6 * np;
  std::vector<ContactBlock> blocks;
  blocks.reserve(net.contacts.size());
  for (const auto& c : net.contacts) {
    if (c.i >= np || c.j >= np || c.i == c.j)
      throw std::invalid_argument("network stiffness: contact (" + std::to_string(c.i) + ", " + std::to_string(c.j) +
                                  ") does not join two of the " + std::to_string(np) + " particles");
    const ContactStiffness k = law(c);
    if (!(k.kn_N_per_m >= 0) || !(k.kt_N_per_m >= 0))
      throw std::invalid_argument("network stiffness: negative or NaN contact stiffness");
    ContactBlock b;
    b.i = c.i, b.j = c.j;
    b.l = Eigen::Vector3d(c.branch_m[0], c.branch_m[1], c.branch_m[2]);
    const Eigen::Vector3d n = b.l.normalized();
    const Eigen::Matrix3d N = cross_matrix(n);
    const Eigen::Matrix3d nn = n * n.transpose();
    b.D = k.kn_N_per_m * nn + k.kt_N_per_m * (Eigen::Matrix3d::Identity() - nn);
    b.B.block<3, 3>(0, 0) = -Eigen::Matrix3d::Identity();
    b.B.block<3, 3>(0, 3) = net.radius_m[c.i] * N;
    b.B.block<3, 3>(0, 6) = Eigen::Matrix3d::Identity();
    b.B.block<3, 3>(0, 9) = net.radius_m[c.j] * N;
    blocks.push_back(b);
  }
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(blocks.size() * 144 + ndof);
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(ndof);
  for (const auto& b : blocks) {
    const Eigen::Matrix<double, 12, 12> k = b.B.transpose() * b.D * b.B;
    const std::size_t base[2] = {6 * b.i, 6 * b.j};
    for (int r = 0; r < 12; ++r)
      for (int s = 0; s < 12; ++s)
        if (k(r, s) != 0.0) trip.emplace_back(int(base[r / 6] + r % 6), int(base[s / 6] + s % 6), k(r, s));
    for (int r = 0; r < 12; ++r) diag[base[r / 6] + r % 6] += k(r, r);
  }
  const double mean_diag = ndof ? diag.sum() / double(ndof) : 1.0;
  const double reg = 1e-10 * (mean_diag > 0 ? mean_diag : 1.0);
  for (std::size_t d = 0; d < ndof; ++d) trip.emplace_back(int(d), int(d), reg);
  const Eigen::Index n_dof = Eigen::Index(ndof);
  Eigen::SparseMatrix<double> K(n_dof, n_dof);
  K.setFromTriplets(trip.begin(), trip.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  solver.compute(K);
  if (solver.info() != Eigen::Success) throw std::runtime_error("network stiffness: factorisation failed");

  const double V = net.volume();
  NetworkModuli out;
  out.contacts = blocks.size();
  const int planes[3][2] = {{0, 1}, {1, 2}, {0, 2}};
  for (int pl = 0; pl < 3; ++pl) {
    const int a = planes[pl][0], c = planes[pl][1];
    const double gamma = 1.0;  // linear: the unit engineering shear strain
    Eigen::Matrix3d eps = Eigen::Matrix3d::Zero();
    eps(a, c) = eps(c, a) = 0.5 * gamma;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(ndof);
    for (const auto& b : blocks) {
      const Eigen::Matrix<double, 12, 1> g = -(b.B.transpose() * (b.D * (eps * b.l)));
      rhs.segment<6>(6 * b.i) += g.head<6>();
      rhs.segment<6>(6 * b.j) += g.tail<6>();
    }
    const Eigen::VectorXd q = solver.solve(rhs);
    double s_relaxed = 0, s_affine = 0;
    for (const auto& b : blocks) {
      Eigen::Matrix<double, 12, 1> qc;
      qc.head<6>() = q.segment<6>(6 * b.i);
      qc.tail<6>() = q.segment<6>(6 * b.j);
      const Eigen::Vector3d f_aff = -b.D * (eps * b.l);
      const Eigen::Vector3d f = -b.D * (b.B * qc + eps * b.l);
      // f is the force on j; with l = x_j − x_i, −Σ f ⊗ l / V is the tension-positive stress
      s_relaxed += -0.5 * (f[a] * b.l[c] + f[c] * b.l[a]);
      s_affine += -0.5 * (f_aff[a] * b.l[c] + f_aff[c] * b.l[a]);
    }
    out.G_planes_Pa[pl] = s_relaxed / V / gamma;
    out.G_affine_Pa += s_affine / V / gamma / 3.0;
  }
  out.G_Pa = (out.G_planes_Pa[0] + out.G_planes_Pa[1] + out.G_planes_Pa[2]) / 3.0;
  return out;
}

}  // namespace graincal::pipeline
