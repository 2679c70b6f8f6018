#pragma once
// Small-strain (linear-response) shear modulus of a contact network in a periodic cell:
// the packing is frozen, every contact is a pair of springs (k_n along n, k_t in the
// tangent plane) at its contact point, a homogeneous strain ε is imposed and the particle
// translations u and rotations θ relax to the minimum of the elastic energy:
//   Δ_c = u_j − u_i + r_j [n]× θ_j + r_i [n]× θ_i + ε l_c      (j relative to i at the contact)
//   W   = ½ Σ_c Δ_cᵀ D_c Δ_c,  D_c = k_n n nᵀ + k_t (I − n nᵀ)   →  K q = −Σ B_cᵀ D_c ε l_c
//   σ   = (1/V) Σ_c f_c ⊗ l_c  (f_c = −D_c Δ_c on j; tension positive here)
//   G   = mean over the three shear planes of σ_ab / γ_ab   (γ_ab = 2 ε_ab)
// No sliding (small strain: G_max) and no geometric stiffness from the existing forces
// (f/k_n ≪ grain size). Rigid motions and rattlers are removed by a tiny diagonal
// regularisation (1e-10 × mean diagonal), which cannot change a stress.
// Contact stiffnesses come from a contact law at each contact's force, so the same frozen
// network gives the smooth-Hertz and the rough-Hertz G_max (force-matched: at a given p′
// the forces are fixed by statics, only the stiffness law differs).
// References: Agnolin, I. & Roux, J.-N. (2007) Phys. Rev. E 76, 061304 (static stiffness
// matrix of granular packings, G from the relaxed response); Makse et al. (1999) Phys.
// Rev. Lett. 83, 5070 (affine + relaxation, Hertz-Mindlin G ∝ p′^{1/3}).
// Plain arrays only (lib never includes dem_core): the caller extracts the network.
#include <array>
#include <functional>
#include <vector>

#include <Eigen/Core>

namespace graincal::pipeline {

struct NetworkContact {
  std::size_t i = 0, j = 0;
  std::array<double, 3> branch_m{0, 0, 0};  // l = x_j − x_i (minimum image), m
  double force_N = 0;                        // elastic normal force it carries
  double R_star_m = 0;
};

struct ContactNetwork {
  Eigen::Matrix3d cell_h = Eigen::Matrix3d::Identity();  // columns: cell edges, m
  std::vector<double> radius_m;
  std::vector<NetworkContact> contacts;
  double volume() const { return cell_h.determinant(); }
};

struct ContactStiffness {
  double kn_N_per_m = 0, kt_N_per_m = 0;
};
using StiffnessLaw = std::function<ContactStiffness(const NetworkContact&)>;

struct NetworkModuli {
  double G_Pa = 0;          // relaxed, mean of the 3 shear planes
  double G_affine_Pa = 0;   // without relaxation (upper bound, Voigt-like)
  std::array<double, 3> G_planes_Pa{0, 0, 0};  // xy, yz, xz
  std::size_t contacts = 0;
};

// Throws std::invalid_argument if a contact indexes a missing particle or a stiffness is
// negative; std::runtime_error if the factorisation fails.
NetworkModuli network_shear_modulus(const ContactNetwork& network, const StiffnessLaw& law);

}  // namespace graincal::pipeline
