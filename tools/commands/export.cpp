// graincal export P.toml --engine lammps|liggghts|yade [--state STATE.h5] --out DIR
//   [--probe gmax|two-sphere]
// Writes a runnable deck for another DEM engine with the same contact law as the file:
//  - gmax: the packing of the state (DIR/state.data; LAMMPS can also generate one in the
//    deck), relaxed at fixed volume (a data file has no contact history) and written to
//    DIR/relaxed.data, then the strain-controlled load–unload G probe, printing a
//    GRAINCAL_GMAX line — LAMMPS and YADE in simple shear xy, LIGGGHTS in pure shear x–y
//    (no periodic triclinic box there);
//  - two-sphere (all three): two spheres pressed to --overlap-m and sheared by --shear-m,
//    printing a GRAINCAL_CONTACT line with the normal and tangential force.
// What an engine cannot express is said on stderr and in the deck's comment block, with
// the nearest that was written (lib/calibration/engine_mapping.hpp).
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

#include "data_formats/hash/sha256.hpp"
#include "data_formats/lammps/lammps_box.hpp"
#include "data_formats/lammps/lammps_writer.hpp"
#include "data_formats/params/dem_params.hpp"
#include "data_formats/params/engine_decks.hpp"
#include "data_formats/state/dem_state.hpp"
#include "data_formats/text/output_folder.hpp"
#include "dem_core/integrate/timestep.hpp"
#include "lib/calibration/engine_mapping.hpp"
#include "lib/calibration/parameter_ranges.hpp"
#include "lib/version.hpp"
#include "tools/commands/command.hpp"

namespace graincal::cli {
namespace {

struct ExportOptions {
  std::string params, engine, out, state, probe = "gmax";
  // two-sphere
  double radius1_m = 0.72e-3, radius2_m = 0.81e-3, overlap_m = 1e-6, shear_m = 1e-7;
  std::uint64_t contact_steps = 1000;
  // gmax
  double pressure_Pa = 1e5, d_min_m = 1e-3, d_max_m = 2e-3, gamma = 1e-6;
  int cells = 8;
  std::size_t types = 8;
  std::uint64_t seed = 4928459;
  std::uint64_t compress_steps = 30000, damped_steps = 20000, relax_steps = 10000, ramp_steps = 10000;
  double dt_safety = 0.17;
};

std::string file_sha256(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return sha256_hex(ss.str());
}

calibration::Engine engine_of(const std::string& name) {
  if (name == "lammps") return calibration::Engine::lammps;
  if (name == "liggghts") return calibration::Engine::liggghts;
  return calibration::Engine::yade;
}

int run_export(const ExportOptions& o) {
  const formats::DemParams params = formats::read_dem_params(o.params);
  const calibration::Engine engine = engine_of(o.engine);
  // What the engine cannot express of the law is said once, in the deck's deviation list
  // (lib/calibration/engine_mapping.cpp, from the law's registry row), and printed below.
  for (const auto& w : params.warnings) std::fprintf(stderr, "graincal export: %s\n", w.c_str());
  // Made here, the folder goes again if the export fails before writing into it; the deck
  // and data files are written atomically (open_for_writing, data_formats/text/text_output.hpp).
  const formats::OutputFolder folder(o.out);
  const double E_max = params.E.is_fixed() ? params.E.mean_Pa
                       : std::isfinite(params.E.max_Pa) ? params.E.max_Pa
                                                        : params.E.mean_Pa + 4 * params.E.std_Pa;

  std::vector<std::string> header = {
      "parameters: " + o.params + " (sha256 " + file_sha256(o.params) + ")" +
          (params.provenance.tool_version.empty() ? std::string() : ", made by graincal " + params.provenance.tool_version),
      "exported by graincal " + std::string(graincal::version()) + " for " + o.engine + ", probe " + o.probe};
  for (const auto& in : params.provenance.inputs)
    header.push_back("  from " + in.kind + " " + in.file + (in.log_file.empty() ? "" : " of log " + in.log_file) +
                     (in.log_sha256.empty() ? "" : " (sha256 " + in.log_sha256.substr(0, 16) + "...)"));

  auto report = [&](const formats::EngineContactLaw& law, const std::string& deck) {
    for (const auto& d : law.deviations) std::cerr << "graincal export: warning: " << o.engine << " cannot express " << d << "\n";
    std::cout << "wrote " << deck << "\n";
  };

  if (o.probe == "two-sphere") {
    calibration::EngineMapping m = calibration::map_to_engine(params, engine, {});
    m.law.header = header;
    formats::TwoSphereProbe probe;
    probe.R1_m = o.radius1_m;
    probe.R2_m = o.radius2_m;
    probe.overlap_m = o.overlap_m;
    probe.shear_m = o.shear_m;
    probe.steps = o.contact_steps;
    probe.dt_s = o.dt_safety *
                 dem::rayleigh_time_step(std::min(o.radius1_m, o.radius2_m), params.density_kg_m3, E_max, params.poisson);
    const std::string deck = o.out + (engine == calibration::Engine::yade ? "/graincal.py" : "/in.graincal");
    if (engine == calibration::Engine::lammps) formats::write_lammps_two_sphere(deck, m.law, probe);
    if (engine == calibration::Engine::liggghts) formats::write_liggghts_two_sphere(deck, m.law, probe);
    if (engine == calibration::Engine::yade) formats::write_yade_two_sphere(deck, m.law, probe);
    report(m.law, deck);
    return 0;
  }

  if (engine != calibration::Engine::lammps && o.state.empty()) {
    std::cerr << "graincal export: the " << o.engine << " G_max deck reads a packing: pass --state STATE.h5 "
              << "(a packing generated in the deck is written for --engine lammps)\n";
    return 2;
  }
  formats::GmaxProbe probe;
  probe.gamma = o.gamma;
  probe.compress_steps = o.compress_steps;
  probe.damped_steps = o.damped_steps;
  probe.relax_steps = o.relax_steps;
  probe.ramp_steps = o.ramp_steps;
  std::vector<double> particle_E;
  double r_min = 0.5 * o.d_min_m, mean_mass = 0;
  if (!o.state.empty()) {
    const formats::DemState state = formats::read_dem_state(o.state);
    state.check_shapes();
    if (state.particles() == 0) throw std::runtime_error(o.state + ": the state holds no particles");
    formats::write_lammps_data(o.out + "/state.data", state, /*zero_velocities=*/true,
                               "GrainCal state " + o.state);
    probe.data_file = "state.data";
    probe.data_is_triclinic = formats::lammps_box_from_cell(state.cell_m).triclinic();
    r_min = *std::min_element(state.radius_m.begin(), state.radius_m.end());
    double m_sum = 0;
    for (std::size_t i = 0; i < state.particles(); ++i)
      m_sum += state.density_kg_m3[i] * 4.0 / 3.0 * M_PI * std::pow(state.radius_m[i], 3);
    mean_mass = m_sum / static_cast<double>(state.particles());
    if (!state.E_Pa.empty()) particle_E = state.E_Pa;
    else if (!params.E.is_fixed()) particle_E = calibration::draw_moduli(params.E, state.particles());
    header.push_back("packing: " + o.state + " (sha256 " + file_sha256(o.state) + "), " +
                     std::to_string(state.particles()) + " spheres" +
                     (state.E_Pa.empty() ? "" : ", per-particle E from the state"));
    header.push_back("the state's tangential springs are not carried over: every contact starts with a zero spring");
  } else {
    const double d_mean = 0.5 * (o.d_min_m + o.d_max_m);
    mean_mass = params.density_kg_m3 * M_PI / 6.0 * d_mean * d_mean * d_mean;
    probe.cells = o.cells;
    probe.d_min_m = o.d_min_m;
    probe.d_max_m = o.d_max_m;
    probe.seed = o.seed;
    probe.pressure_Pa = o.pressure_Pa;
    header.push_back("packing: generated in the deck, " + std::to_string(4 * o.cells * o.cells * o.cells) +
                     " spheres, d uniform " + std::to_string(o.d_min_m) + "-" + std::to_string(o.d_max_m) +
                     " m, compressed to " + std::to_string(o.pressure_Pa) + " Pa");
  }
  calibration::EngineMapping m = calibration::map_to_engine(params, engine, particle_E, o.types);
  m.law.header = header;
  probe.particle_type = m.particle_type;
  probe.mean_mass_kg = mean_mass;
  double E_step = E_max;
  for (double e : particle_E) E_step = std::max(E_step, e);
  probe.dt_s = o.dt_safety * dem::rayleigh_time_step(r_min, params.density_kg_m3, E_step, params.poisson);
  probe.skin_m = 0.4 * r_min;
  if (engine == calibration::Engine::liggghts)
    m.law.deviations.push_back(
        "G_max probe in simple shear (it needs a triclinic periodic box, in which LIGGGHTS loses its periodic ghost "
        "atoms) -> nearest written: pure shear in x-y in the orthogonal box, G = -d(pxx-pyy)/(2 d(eps_xx-eps_yy)), "
        "the same G for an isotropic sample");
  if (engine == calibration::Engine::yade)
    m.law.deviations.push_back(
        "tangential spring scaled with k_t = 8 G* a as the overlap changes (F_t = k_t xi, GrainCal and LAMMPS) -> "
        "nearest written: YADE's incremental Mindlin (dF_t = k_t du_t), the same for a contact at constant overlap "
        "and for contacts without history");
  const std::string deck = o.out + (engine == calibration::Engine::yade ? "/graincal.py" : "/in.graincal");
  if (engine == calibration::Engine::lammps) formats::write_lammps_gmax(deck, m.law, probe);
  if (engine == calibration::Engine::liggghts) formats::write_liggghts_gmax(deck, m.law, probe);
  if (engine == calibration::Engine::yade) formats::write_yade_gmax(deck, m.law, probe);
  report(m.law, deck);
  return 0;
}

}  // namespace

Action configure_export(CLI::App& sub) {
  auto o = std::make_shared<ExportOptions>();
  sub.add_option("params", o->params, "DEM parameter file (graincal params)")->required()->check(CLI::ExistingFile);
  sub.add_option("--engine", o->engine, "lammps, liggghts or yade")->required()->check(CLI::IsMember({"lammps", "liggghts", "yade"}));
  sub.add_option("--out", o->out, "directory for the deck (in.graincal or graincal.py) and data")->required();
  sub.add_option("--state", o->state, "DEM state (HDF5, graincal dem prepare) whose packing the deck reads")->check(CLI::ExistingFile);
  sub.add_option("--probe", o->probe, "gmax (G_max probe deck) or two-sphere")->capture_default_str()->check(CLI::IsMember({"gmax", "two-sphere"}));
  sub.add_option("--radius1-m", o->radius1_m, "two-sphere: radius of sphere 1")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--radius2-m", o->radius2_m, "two-sphere: radius of sphere 2")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--overlap-m", o->overlap_m, "two-sphere: normal overlap")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--shear-m", o->shear_m, "two-sphere: tangential displacement")->capture_default_str()->check(CLI::NonNegativeNumber);
  sub.add_option("--contact-steps", o->contact_steps, "two-sphere: steps over which the shear is applied")->capture_default_str();
  sub.add_option("--pressure-Pa", o->pressure_Pa, "gmax, generated packing: target pressure")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--cells", o->cells, "gmax, generated packing: fcc cells per side (4 cells^3 spheres)")->capture_default_str()->check(CLI::Range(1, 200));
  sub.add_option("--d-min-m", o->d_min_m, "gmax, generated packing: smallest diameter")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--d-max-m", o->d_max_m, "gmax, generated packing: largest diameter")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--seed", o->seed, "gmax, generated packing: seed of the diameters")->capture_default_str();
  sub.add_option("--gamma", o->gamma, "gmax: shear strain of each probe leg")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--types", o->types, "gmax, LAMMPS: particle types for a per-particle E")->capture_default_str()->check(CLI::Range(1, 64));
  sub.add_option("--compress-steps", o->compress_steps, "gmax: press/berendsen steps (generated packing)")->capture_default_str();
  sub.add_option("--damped-steps", o->damped_steps, "gmax: press/berendsen + viscous steps (generated packing)")->capture_default_str();
  sub.add_option("--relax-steps", o->relax_steps, "gmax: fixed-volume damped steps before the probe")->capture_default_str();
  sub.add_option("--ramp-steps", o->ramp_steps, "gmax: steps of each probe leg")->capture_default_str();
  sub.add_option("--dt-safety", o->dt_safety, "time step as this fraction of the Rayleigh step")->capture_default_str()->check(CLI::Range(1e-6, 1.0));
  return [o] {
    try {
      if (o->d_min_m > o->d_max_m) throw std::invalid_argument("--d-min-m must not exceed --d-max-m");
      return run_export(*o);
    } catch (const std::exception& e) {
      std::cerr << "graincal export: " << e.what() << "\n";
      return 1;
    }
  };
}

}  // namespace graincal::cli
