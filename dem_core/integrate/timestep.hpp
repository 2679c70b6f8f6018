#pragma once
// Rayleigh critical time step of the smallest sphere:
//   dt_R = π r_min √(ρ/G) / (0.1631 ν + 0.8766)
// Reference: Thornton, C. (2015) Granular Dynamics, Contact Mechanics and Particle
// System Simulations, §2.5; Li, Xu & Thornton (2005) Powder Technol. 160, 219.
namespace graincal::dem {
double rayleigh_time_step(double r_min_m, double density_kg_m3, double E_Pa, double poisson);
}
