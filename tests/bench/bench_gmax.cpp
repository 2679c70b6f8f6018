// bench_gmax — time to one G_max on the same state: the linear response (one supernodal
// Cholesky factorisation, six strains; plus the Coulomb active set unless --stick) against our
// own strain probe (load + unload ramps and the no-strain control, steps per ramp as given).
// Goal: the linear response ≥ 10× faster than the probe.
//
//   bench_gmax STATE.h5 [--repeat R] [--probe-steps S] [--stick] [--threads T]
//              [--sparse-lu]   the former solver (SimplicialLDLT pivots + SparseLU) instead of CHOLMOD
//              [--no-probe]    the linear response only (profiling)
//              [--double-factor] CHOLMOD's double factor as the preconditioner (the former default)
//              [--dof-ordering]  METIS on the dof graph (the former order) instead of the particle graph
//              [--tol T]       BiCGSTAB's relative residual (default: LinearResponseSettings)
//   bench_gmax --generate N [...]      a sample of N spheres prepared here to 100 kPa
//                                      (E 50 GPa, ν 0.12, μ 0.23, default grading)
// Prints one JSON object: n, the medians of R runs (s) of each method (wall and process CPU
// time), their G (Pa), the ratio, and where the linear response's time went (last run):
// factor_nonzeros is nnz(L), factor_entries the supernodal storage; stick_cpu_s the process CPU
// seconds of assembly, analysis (ordering + symbolic), numeric factorisation and solve; G_linear_xy_Pa is C_66
// (simple shear xy, the mode of the LAMMPS deck's probe).
// system_from_state_cpu_s, contact_network_cpu_s: process CPU of building the System and the
// network; rest_cpu_s: the CPU outside every phase (rattlers, operators, the
// affine moduli, ...).
// Timings on a shared machine are noise: compare CPU seconds, or runs in the same command.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "data_formats/state/dem_state.hpp"
#include "dem_core/gmax/linear_response.hpp"
#include "dem_core/gmax/strain_probe.hpp"
#include "dem_core/prepare/grading.hpp"
#include "dem_core/prepare/isotropic_compression.hpp"
#include "dem_core/prepare/loose_gas.hpp"
#include "dem_core/prepare/system_state.hpp"

using namespace graincal;

namespace {
double cpu_seconds() { return double(std::clock()) / CLOCKS_PER_SEC; }
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  std::string state_path;
  std::size_t generate = 0;
  int repeat = 3, threads = 1;
  long probe_steps = 10000;
  bool stick = false, sparse_lu = false, no_probe = false, double_factor = false, dof_ordering = false;
  double tol = dem::LinearResponseSettings{}.relative_residual;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { if (i + 1 >= argc) { std::fprintf(stderr, "%s needs a value\n", a.c_str()); std::exit(2); } return std::string(argv[++i]); };
    if (a == "--repeat") repeat = std::stoi(next());
    else if (a == "--probe-steps") probe_steps = std::stol(next());
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--generate") generate = std::stoul(next());
    else if (a == "--stick") stick = true;
    else if (a == "--sparse-lu") sparse_lu = true;
    else if (a == "--no-probe") no_probe = true;
    else if (a == "--double-factor") double_factor = true;
    else if (a == "--dof-ordering") dof_ordering = true;
    else if (a == "--tol") tol = std::stod(next());
    else if (a[0] != '-') state_path = a;
    else { std::fprintf(stderr, "unknown option %s\n", a.c_str()); return 2; }
  }
  formats::DemState st;
  if (!state_path.empty()) {
    st = formats::read_dem_state(state_path);
  } else if (generate > 0) {
    const auto d = dem::sample_diameters(dem::default_grading(), generate, 1);
    dem::LooseGas g = dem::make_loose_gas(d, 0.3, 1);
    dem::EngineSettings e;
    e.threads = threads;
    dem::System sys(g.cell, std::move(g.particles), {dem::Material{}}, e);
    dem::CompressionSettings cs;
    cs.inertial_number = 9e-4;
    const auto r = dem::compress_isotropic(sys, cs);
    if (!r.converged) std::fprintf(stderr, "bench_gmax: sample not converged (%s), timing anyway\n", r.failure.c_str());
    st = dem::to_state(sys);
  } else {
    std::fprintf(stderr, "usage: bench_gmax STATE.h5 | --generate N [--repeat R] [--probe-steps S] [--stick]\n");
    return 2;
  }
  std::vector<double> t_lin, t_probe, c_lin, c_probe, c_system, c_network, c_rest;
  double G_lin = 0, G_probe = 0;
  dem::LinearResponseResult last;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    dem::System sys = dem::system_from_state(st, threads);
    const double c1 = cpu_seconds();
    const dem::ContactNetwork net = dem::contact_network(sys);
    const double c2 = cpu_seconds();
    c_system.push_back(c1 - c0);
    c_network.push_back(c2 - c1);
    dem::LinearResponseSettings ls;
    ls.active_set = !stick;
    ls.sparse_lu = sparse_lu;
    ls.single_precision_factor = !double_factor;
    ls.particle_ordering = !dof_ordering;
    ls.relative_residual = tol;
    last = dem::linear_response(net, ls);
    t_lin.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    c_lin.push_back(cpu_seconds() - c0);
    G_lin = last.stick.G_triaxial_Pa;
    const dem::SolveTimings& lt = last.stick_timings;
    c_rest.push_back(c_lin.back() - c_system.back() - c_network.back() - lt.assembly_cpu_s - lt.analysis_cpu_s -
                     lt.factorisation_cpu_s - lt.solve_cpu_s);
    std::fprintf(stderr, "bench_gmax: run %d: %.3f s wall, %.3f s CPU\n", r, t_lin.back(), c_lin.back());
  }
  for (int r = 0; r < (no_probe ? 0 : repeat); ++r) {
    dem::StrainProbeSettings ps;
    ps.stick = stick;
    ps.steps_per_ramp = probe_steps;
    ps.threads = threads;
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_seconds();
    const auto pr = dem::strain_probe(st, ps);
    t_probe.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    c_probe.push_back(cpu_seconds() - c0);
    G_probe = stick ? pr.G_Pa : pr.G_unload_Pa;
  }
  const double ml = median(t_lin), mp = median(t_probe), cl = median(c_lin), cp = median(c_probe);
  const dem::SolveTimings& t = last.stick_timings;
  std::printf("{\"n\": %zu, \"dofs\": %zu, \"stick\": %s, \"repeat\": %d, \"probe_steps_per_ramp\": %ld, "
              "\"linear_seconds\": %.4g, \"probe_seconds\": %.4g, \"speedup\": %.3g, "
              "\"linear_cpu_seconds\": %.4g, \"probe_cpu_seconds\": %.4g, \"cpu_speedup\": %.3g, "
              "\"G_linear_Pa\": %.10g, \"G_active_Pa\": %.6g, \"G_probe_Pa\": %.6g, \"G_ratio_probe_linear\": %.5g, "
              "\"solver\": \"%s\", \"stick_assembly_s\": %.3g, \"stick_analysis_s\": %.3g, \"stick_factorisation_s\": %.3g, "
              "\"stick_solve_s\": %.3g, \"stick_cpu_s\": [%.3g, %.3g, %.3g, %.3g], \"stick_iterations\": %ld, \"factor_entries\": %zu, "
              "\"factor_nonzeros\": %zu, \"factor_flops\": %.4g, \"G_linear_xy_Pa\": %.6g, "
              "\"active_iterations\": %d, \"active_seconds\": %.3g, \"zero_modes_stick\": %zu, "
              "\"system_from_state_cpu_s\": %.3g, \"contact_network_cpu_s\": %.3g, \"rest_cpu_s\": %.3g}\n",
              st.particles(), last.dofs, stick ? "true" : "false", repeat, probe_steps, ml, mp,
              no_probe ? 0.0 : mp / ml, cl, cp, no_probe ? 0.0 : cp / cl, G_lin,
              last.has_active ? last.active.G_triaxial_Pa : 0.0, G_probe, no_probe ? 0.0 : G_probe / G_lin,
              t.solver.c_str(), t.assembly_s, t.analysis_s, t.factorisation_s, t.solve_s, t.assembly_cpu_s, t.analysis_cpu_s, t.factorisation_cpu_s, t.solve_cpu_s, t.iterations, t.factor_entries,
              t.factor_nonzeros, t.factor_flops, last.stick.C(5, 5),
              last.active_iterations,
              last.active_timings.assembly_s + last.active_timings.factorisation_s + last.active_timings.solve_s,
              last.zero_modes_stick, median(c_system), median(c_network),
              median(c_rest));
  return 0;
}
