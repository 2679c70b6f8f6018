#pragma once
// Small-strain stiffness of a DEM packing by linear response (no time stepping):
// the packing's stiffness matrix K for the fluctuating displacements u_i and rotations
// θ_i of its non-rattler particles (6 dof each), relaxed under a unit macroscopic strain E:
//   contact displacement  Δ = u_b − u_a + E l − (r_a θ_a + r_b θ_b) × n
//   contact force (a on b)  Δf = −K_c Δ − G_c Δ_c,   Δ_c = u_b − u_a + E l (centres)
//   sticking  K_c = k_n n nᵀ + k_t P + f_t nᵀ/(2δ)          (k_t = 8G*a grows as δ^½)
//   sliding   K_c = k_n n nᵀ + k_t (P − t tᵀ) + μ k_n t nᵀ   (|f_t| = μ f_n along t)
//   geometric G_c = −(f_n/|l|) P + n f_tᵀ/|l|   (f_n turning with the normal; f_t kept in
//             the turning tangent plane, as the engine's history update does)
// with P = I − n nᵀ, k_n = 2E*a, k_t = 8G*a, t the unit tangential force. Contacts at the
// Coulomb limit slide when their sticking trial increment leaves the cone (d|f_t| > μ df_n)
// on the triaxial loading path (an active set iterated to a fixed point; a contact that
// alternates — no consistent state, friction being non-associated — is kept sliding after its
// third change and counted in alternating_contacts). The small torque
// of f_t about the turning normal is left out (|f_t|/|l| ≪ k_t). Equilibrium of the
// generalised forces Bᵀ Δf gives K q = −K_{qE} E (K is slightly non-symmetric through the
// tangential terms: SparseLU; the zero modes are counted on the LDLᵀ pivots of its
// symmetric part); the stress increment is
//   Δσ = (1/V) Σ_c [Δf ⊗ l + f ⊗ Δl] − σ tr E     (Love–Weber, compression positive)
// so it measures what the engine's Love–Weber stress would read after the increment.
// Solver: the symmetric spring part S = Σ Bᵀ K_s B (K_s = k_n n nᵀ + k_t P, or k_t (P − t tᵀ)
// at a sliding contact) is positive semi-definite; it is assembled straight into the block
// pattern of the particle adjacency (6×6 blocks, built once), scaled to a unit diagonal, and
// factorised once by a supernodal LLᵀ in single precision (single_precision_cholesky.hpp;
// METIS order of the particle graph, expanded to the dofs). That factor is only the
// preconditioner: the residuals are double, so G is the double-precision one; where a pivot
// comes within single precision's noise of the zero-mode threshold, or the iteration does not
// converge, CHOLMOD's double supernodal LLᵀ takes over (its pivots count the zero modes:
// < 1e-6 of the dof's own stiffness; S is shifted by 1e-10 when singular, and K by the same).
// S⁻¹ preconditions BiCGSTAB on the full K for the six unit strains, run in lockstep so that
// each preconditioner application is one CHOLMOD solve with all unconverged strains as
// right-hand sides. K is not symmetric even with every contact sticking: the engine's
// Δk_t ξ term f_t nᵀ/(2δ) (up to μ k_n/3) and f_t turning with the plane have no transposed
// partners, so a Cholesky factor of K itself does not exist; what K differs from S by
// (those terms, the geometric ones and the sliding coupling μ k_n t nᵀ) is small against S,
// and a few iterations remove it. The active set reuses the symbolic analysis. If the
// iteration fails, the former path (SparseLU) solves it.
// The periodic translation null space is removed by pinning the first stable particle.
// A mechanism (zero modes, or G collapsing once contacts slide) is reported, not hidden.
// References: Agnolin & Roux (2007) Phys. Rev. E 76, 061304 (stiffness matrix of
// frictional packings, rattlers, geometric terms); Makse, Gland, Johnson & Schwartz
// (2004) Phys. Rev. E 70, 061302 (why the affine effective medium fails);
// Walton (1987) J. Mech. Phys. Solids 35, 213 (affine moduli).
#include <string>

#include <Eigen/Core>

#include "dem_core/gmax/contact_network.hpp"
#include "dem_core/system.hpp"

namespace graincal::dem {

using Voigt6 = Eigen::Matrix<double, 6, 6>;  // order xx yy zz yz xz xy, engineering shear

// Where a solve's time went (seconds), and how it was solved.
struct SolveTimings {
  double assembly_s = 0, analysis_s = 0, factorisation_s = 0, solve_s = 0;  // analysis: ordering + symbolic
  // the same phases in process CPU time (all threads: OpenMP and OpenBLAS), s
  double assembly_cpu_s = 0, analysis_cpu_s = 0, factorisation_cpu_s = 0, solve_cpu_s = 0;
  long iterations = 0;             // preconditioned BiCGSTAB iterations, summed over the six strains
  long factorisations = 0;         // numeric factorisations (the active set adds some)
  std::size_t factor_entries = 0;  // stored entries of the supernodal factor (dense blocks, CHOLMOD xsize)
  std::size_t factor_nonzeros = 0; // nnz(L), structural (CHOLMOD lnz): the figure to compare fill by
  double factor_flops = 0;         // floating-point operations of one numeric factorisation
  std::string solver;              // which path solved it
};

struct LinearResponseSettings {
  bool frictionless = false;       // normal springs only (3 dof, rotations dropped)
  bool geometric_terms = true;     // the pre-stress terms: G_c in K, f ⊗ Δl − σ tr E in Δσ
                                   // (false: a bare spring network, Walton's setting)
  bool engine_tangential_terms = true;  // Δk_t ξ and f_t turning with the plane (as the engine)
  bool active_set = true;          // also the sliding (Coulomb) response
  double near_limit_tolerance = 1e-3;  // |f_t| ≥ (1 − tol) μ f_n: at the limit
  int max_active_iterations = 40;
  double mechanism_ratio = 1e-3;   // G_active < ratio × G_stick: a mechanism
  int axial = 2;                   // the triaxial axis (z)
  // The preconditioner: a single-precision supernodal factor of S (the double CHOLMOD factor
  // takes over when a pivot is within single precision's noise of the zero-mode threshold or
  // the iteration does not converge); the fill-reducing order from METIS on the particle
  // graph, expanded to each particle's dofs (false: METIS on the dof graph).
  bool single_precision_factor = true;
  bool particle_ordering = true;
  // BiCGSTAB stops at |r| ≤ this × |b| on the unit-diagonal system. G is a smooth functional
  // of the relaxation: at 1e-6 it moves 7e-9 relative from its 1e-12 value on the 13,000-
  // sphere state (13 column iterations instead of 24), 2e-11 on the 300-sphere test sample
  double relative_residual = 1e-6;
  bool sparse_lu = false;          // the former solver (Eigen SimplicialLDLT pivots + SparseLU),
                                   // for comparison; default: CHOLMOD supernodal LLᵀ (below)
};

// Moduli derived from one stiffness tensor C (Δσ = C Δε, compression positive).
struct Moduli {
  Voigt6 C = Voigt6::Zero();       // Pa
  double G_triaxial_Pa = 0;        // dq / (3 dε_q), axial strain with lateral Δσ = 0
  double lateral_ratio = 0;        // −dε_lateral / dε_axial on that path (Poisson-like)
  double G_isotropic_Pa = 0;       // Voigt isotropic average [ΣC_ii − ΣC_ij(i<j) + 3ΣC_44..66]/15
  double K_isotropic_Pa = 0;       // [ΣC_ii + 2ΣC_ij(i<j)]/9
  bool valid = false;
  std::string note;                // why not valid (mechanism, singular, …)
};

struct LinearResponseResult {
  Moduli affine;                   // no relaxation (q = 0): the effective-medium value
  Moduli stick;                    // every contact sticks: the elastic response on reversal
  Moduli active;                   // Coulomb active set on the triaxial loading path
  bool has_active = false;
  std::size_t particles = 0, rattlers = 0, contacts = 0, dofs = 0;
  std::size_t near_limit_contacts = 0, sliding_contacts = 0;
  int active_iterations = 0;       // solves of the active set (each new set tested afterwards)
  bool active_settled = false;     // the active set reached a fixed point (else: active invalid)
  bool active_mechanism = false;   // the sliding contacts free a mechanism (singular, or G ≈ 0)
  std::size_t alternating_contacts = 0;  // kept sliding after alternating (no consistent state)
  std::size_t zero_modes_stick = 0, zero_modes_active = 0;
  double seconds = 0;
  SolveTimings stick_timings;      // the sticking solve
  SolveTimings active_timings;     // the active-set iterations, summed
};

LinearResponseResult linear_response(const System& system, const LinearResponseSettings& s = {});
LinearResponseResult linear_response(const ContactNetwork& net, const LinearResponseSettings& s = {});

// Moduli of a tensor C (helper, also used by the probe comparison).
Moduli moduli_from_tensor(const Voigt6& C, int axial = 2);

// Walton (1987) affine moduli at the network's actual contacts with an isotropic fabric:
//   K = (1/9V) Σ k_n |l|²,  G_frictionless = (1/15V) Σ k_n |l|²,
//   G_no_slip = (1/V) Σ (k_n/15 + k_t/10) |l|²
// (identical spheres: K = Zφ k_n/(6πR), G = Zφ (2k_n + 3k_t)/(20πR)).
struct WaltonModuli {
  double K_Pa = 0, G_frictionless_Pa = 0, G_no_slip_Pa = 0;
};
WaltonModuli walton_moduli(const ContactNetwork& net, bool rattlers_removed = true);

}  // namespace graincal::dem
