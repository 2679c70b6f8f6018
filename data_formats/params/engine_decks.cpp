#include "data_formats/params/engine_decks.hpp"

#include "data_formats/text/text_output.hpp"
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace graincal::formats {
namespace {

void check(const EngineContactLaw& law) {
  const std::size_t k = law.type_E_Pa.size();
  if (k == 0) throw std::invalid_argument("engine deck: no particle type");
  if (law.pair_E_Pa.size() != k || law.pair_kt_Pa.size() != k)
    throw std::invalid_argument("engine deck: pair tables must be K x K");
  for (std::size_t i = 0; i < k; ++i)
    if (law.pair_E_Pa[i].size() != k || law.pair_kt_Pa[i].size() != k)
      throw std::invalid_argument("engine deck: pair tables must be K x K");
}

void comment_block(std::ostream& o, const EngineContactLaw& law, const char* c, const std::string& run_line) {
  o << c << " Written by GrainCal (graincal export). SI units.\n";
  for (const auto& h : law.header) o << c << " " << h << "\n";
  o << c << " Run: " << run_line << "\n";
  if (law.deviations.empty()) {
    o << c << " Every parameter of the file is expressed exactly by this engine's law.\n";
  } else {
    o << c << " NOT EXPRESSIBLE in this engine (the nearest that is written is named):\n";
    for (const auto& d : law.deviations) o << c << "   - " << d << "\n";
  }
  o << c << "\n";
}

std::string base_name(const std::string& path) { return path.substr(path.find_last_of('/') + 1); }

// One pair_coeff line per type pair: hertz/material with the pair's equivalent E,
// tangential mindlin with k_t (NULL: 8 G_eff a), Tsuji damping from e.
void lammps_pair_coeffs(std::ostream& o, const EngineContactLaw& law, const std::string& mu) {
  const std::size_t k = law.type_E_Pa.size();
  for (std::size_t i = 0; i < k; ++i)
    for (std::size_t j = i; j < k; ++j) {
      const double kt = law.pair_kt_Pa[i][j];
      o << "pair_coeff      " << (k == 1 ? std::string("* *") : std::to_string(i + 1) + " " + std::to_string(j + 1))
        << " hertz/material " << exact_decimal(law.pair_E_Pa[i][j]) << " " << exact_decimal(law.restitution) << " " << exact_decimal(law.poisson)
        << " tangential mindlin " << (kt > 0 ? exact_decimal(kt) : std::string("NULL")) << " "
        << exact_decimal(law.tangential_damping_ratio) << " " << mu << " damping tsuji\n";
    }
}

// Normal and tangential components of the force on atom 2 from the line of centres.
void lammps_contact_print(std::ostream& o, double R1, double R2, double shear_m) {
  o << "variable        dx equal x[2]-x[1]\n"
    << "variable        dy equal y[2]-y[1]\n"
    << "variable        dz equal z[2]-z[1]\n"
    << "variable        r equal sqrt(v_dx^2+v_dy^2+v_dz^2)\n"
    << "variable        fn equal (fx[2]*v_dx+fy[2]*v_dy+fz[2]*v_dz)/v_r\n"
    << "variable        ftx equal fx[2]-v_fn*v_dx/v_r\n"
    << "variable        fty equal fy[2]-v_fn*v_dy/v_r\n"
    << "variable        ftz equal fz[2]-v_fn*v_dz/v_r\n"
    << "variable        ft equal sqrt(v_ftx^2+v_fty^2+v_ftz^2)\n"
    << "variable        ov equal " << exact_decimal(R1 + R2) << "-v_r\n"
    << "variable        sh equal " << exact_decimal(shear_m) << "\n"
    << "print           \"GRAINCAL_CONTACT Fn_N=${fn} Ft_N=${ft} overlap_m=${ov} shear_m=${sh}\"\n";
}

void check_probe(const TwoSphereProbe& p) {
  if (!(p.R1_m > 0 && p.R2_m > 0)) throw std::invalid_argument("two-sphere probe: radii must be > 0");
  if (!(p.overlap_m > 0 && p.overlap_m < std::min(p.R1_m, p.R2_m)))
    throw std::invalid_argument("two-sphere probe: overlap must be > 0 and below the smaller radius");
  if (!(p.shear_m >= 0)) throw std::invalid_argument("two-sphere probe: shear displacement must be >= 0");
  if (!(p.dt_s > 0) || p.steps == 0) throw std::invalid_argument("two-sphere probe: dt and steps must be > 0");
}

}  // namespace

void write_lammps_two_sphere(const std::string& path, const EngineContactLaw& law, const TwoSphereProbe& p) {
  check(law);
  check_probe(p);
  const double z2 = p.R1_m + p.R2_m - p.overlap_m, L = 10 * (p.R1_m + p.R2_m);
  const double v = p.shear_m / (static_cast<double>(p.steps) * p.dt_s);
  auto o = open_for_writing(path);
  comment_block(o, law, "#", "lmp -in " + base_name(path));
  o << "# Two-sphere check: sphere 2 pressed onto sphere 1 to the overlap, then moved\n"
    << "# tangentially (fix move) by the shear displacement; the force is read with both at rest.\n"
    << "units           si\natom_style      sphere\natom_modify     map array\nboundary        f f f\n"
    << "comm_modify     vel yes\nnewton          off\n"
    << "region          box block " << exact_decimal(-L) << " " << exact_decimal(L) << " " << exact_decimal(-L) << " " << exact_decimal(L) << " " << exact_decimal(-L) << " "
    << exact_decimal(L) << " units box\n"
    << "create_box      1 box\n"
    << "create_atoms    1 single 0 0 0 units box\n"
    << "create_atoms    1 single 0 0 " << exact_decimal(z2) << " units box\n"
    << "set             atom 1 diameter " << exact_decimal(2 * p.R1_m) << "\n"
    << "set             atom 2 diameter " << exact_decimal(2 * p.R2_m) << "\n"
    << "set             group all density " << exact_decimal(law.density_kg_m3) << "\n"
    << "pair_style      granular\n";
  lammps_pair_coeffs(o, law, exact_decimal(law.mu));
  o << "neighbor        " << exact_decimal(0.1 * std::min(p.R1_m, p.R2_m)) << " bin\n"
    << "timestep        " << exact_decimal(p.dt_s) << "\n"
    << "group           g1 id 1\ngroup           g2 id 2\n"
    << "velocity        all set 0 0 0\n"
    << "fix             m1 g1 move linear 0 0 0 units box\n"
    << "fix             m2 g2 move linear " << exact_decimal(v) << " 0 0 units box\n"
    << "thermo          " << p.steps << "\n"
    << "run             " << p.steps << "\n"
    << "unfix           m1\nunfix           m2\n"
    << "velocity        all set 0 0 0\n"
    << "run             0\n";
  lammps_contact_print(o, p.R1_m, p.R2_m, p.shear_m);
  if (!o) throw std::runtime_error(path + ": write failed");
}

void write_liggghts_two_sphere(const std::string& path, const EngineContactLaw& law, const TwoSphereProbe& p) {
  check(law);
  check_probe(p);
  if (law.type_E_Pa.size() != 1) throw std::invalid_argument("LIGGGHTS two-sphere deck: one particle type only");
  const double z2 = p.R1_m + p.R2_m - p.overlap_m, L = 10 * (p.R1_m + p.R2_m);
  const double v = p.shear_m / (static_cast<double>(p.steps) * p.dt_s);
  auto o = open_for_writing(path);
  comment_block(o, law, "#", "liggghts -in " + base_name(path));
  o << "# Two-sphere check (see the LAMMPS deck): LIGGGHTS pair gran hertz + tangential history,\n"
    << "# k_n = 4/3 Y* sqrt(R* d), k_t = 8 G* sqrt(R* d) with LIGGGHTS' Y*, G* = GrainCal's E*, G*.\n"
    << "units           si\n"
    << "hard_particles  yes\n"  // LIGGGHTS refuses Y > 1e9 Pa in SI without it
    << "atom_style      granular\natom_modify     map array\nboundary        f f f\nnewton          off\n"
    << "communicate     single vel yes\n"
    << "region          box block " << exact_decimal(-L) << " " << exact_decimal(L) << " " << exact_decimal(-L) << " " << exact_decimal(L) << " " << exact_decimal(-L) << " "
    << exact_decimal(L) << " units box\n"
    << "create_box      1 box\n"
    << "neighbor        " << exact_decimal(0.1 * std::min(p.R1_m, p.R2_m)) << " bin\n"
    << "neigh_modify    delay 0\n"
    << "fix             m1 all property/global youngsModulus peratomtype " << exact_decimal(law.type_E_Pa[0]) << "\n"
    << "fix             m2 all property/global poissonsRatio peratomtype " << exact_decimal(law.poisson) << "\n"
    << "fix             m3 all property/global coefficientRestitution peratomtypepair 1 " << exact_decimal(law.restitution) << "\n"
    << "fix             m4 all property/global coefficientFriction peratomtypepair 1 " << exact_decimal(law.mu) << "\n"
    << "pair_style      gran model hertz tangential history\n"
    << "pair_coeff      * *\n"
    << "timestep        " << exact_decimal(p.dt_s) << "\n"
    << "create_atoms    1 single 0 0 0 units box\n"
    << "create_atoms    1 single 0 0 " << exact_decimal(z2) << " units box\n"
    << "set             atom 1 diameter " << exact_decimal(2 * p.R1_m) << "\n"
    << "set             atom 2 diameter " << exact_decimal(2 * p.R2_m) << "\n"
    << "set             group all density " << exact_decimal(law.density_kg_m3) << "\n"
    << "group           g1 id 1\ngroup           g2 id 2\n"
    << "velocity        all set 0 0 0\n"
    << "fix             mv1 g1 move linear 0 0 0 units box\n"
    << "fix             mv2 g2 move linear " << exact_decimal(v) << " 0 0 units box\n"
    << "thermo          " << p.steps << "\n"
    << "run             " << p.steps << "\n"
    << "unfix           mv1\nunfix           mv2\n"
    << "velocity        all set 0 0 0\n"
    << "run             0\n";
  lammps_contact_print(o, p.R1_m, p.R2_m, p.shear_m);
  if (!o) throw std::runtime_error(path + ": write failed");
}

void write_yade_two_sphere(const std::string& path, const EngineContactLaw& law, const TwoSphereProbe& p) {
  check(law);
  check_probe(p);
  if (law.type_E_Pa.size() != 1) throw std::invalid_argument("YADE two-sphere script: one material only");
  const double z2 = p.R1_m + p.R2_m - p.overlap_m;
  const double v = p.shear_m / (static_cast<double>(p.steps) * p.dt_s);
  auto o = open_for_writing(path);
  comment_block(o, law, "#", "yade -n -x " + base_name(path) + "   (-n: no GUI, -x: exit when the script ends)");
  o << "# Two-sphere check: Hertz-Mindlin of YADE (Ip2_FrictMat_FrictMat_MindlinPhys,\n"
    << "# Law2_ScGeom_MindlinPhys_Mindlin): k_n from E* and R*, k_s = 4 a G/(2-nu) = 8 G* a.\n"
    << "# Both spheres are kinematic (fixed=True); sphere 2 moves along +x for `steps` steps.\n"
    << "import math\n"
    << "mat = O.materials.append(FrictMat(young=" << exact_decimal(law.type_E_Pa[0]) << ", poisson=" << exact_decimal(law.poisson)
    << ", density=" << exact_decimal(law.density_kg_m3) << ", frictionAngle=math.atan(" << exact_decimal(law.mu) << ")))\n"
    << "b1 = O.bodies.append(sphere((0, 0, 0), " << exact_decimal(p.R1_m) << ", material=mat, fixed=True))\n"
    << "b2 = O.bodies.append(sphere((0, 0, " << exact_decimal(z2) << "), " << exact_decimal(p.R2_m) << ", material=mat, fixed=True))\n"
    << "O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),\n"
    << "             InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_MindlinPhys()],\n"
    << "                             [Law2_ScGeom_MindlinPhys_Mindlin()]),\n"
    << "             NewtonIntegrator(damping=" << exact_decimal(law.local_damping) << ")]\n"
    << "O.dt = " << exact_decimal(p.dt_s) << "\n"
    << "O.run(2, True)  # the contact is made at rest\n"
    << "O.bodies[b2].state.vel = Vector3(" << exact_decimal(v) << ", 0, 0)\n"
    << "O.run(" << p.steps << ", True)\n"
    << "O.bodies[b2].state.vel = Vector3(0, 0, 0)\n"
    << "O.run(1, True)  # read at rest\n"
    << "i = O.interactions[b1, b2]\n"
    << "print(\"GRAINCAL_CONTACT Fn_N=%.17g Ft_N=%.17g overlap_m=%.17g shear_m=%.17g\" % (i.phys.normalForce.norm(), "
       "i.phys.shearForce.norm(), i.geom.penetrationDepth, O.bodies[b2].state.pos[0] - O.bodies[b1].state.pos[0]))\n";
  if (!o) throw std::runtime_error(path + ": write failed");
}

void write_lammps_gmax(const std::string& path, const EngineContactLaw& law, const GmaxProbe& p) {
  check(law);
  if (!(p.dt_s > 0) || !(p.skin_m > 0)) throw std::invalid_argument("G_max deck: dt and skin must be > 0");
  if (!(p.gamma > 0)) throw std::invalid_argument("G_max deck: the probe strain must be > 0");
  const bool generate = p.data_file.empty();
  const std::size_t K = law.type_E_Pa.size();
  if (generate && K != 1) throw std::invalid_argument("G_max deck: a generated packing has one particle type");
  auto o = open_for_writing(path);
  comment_block(o, law, "#",
                "lmp -in " + base_name(path) + "   or   mpirun -np 64 lmp -in " + base_name(path) +
                    "   (steps: -var nA/nE/nF/nL N; probe strain: -var gam G; probe friction: -var mu_probe M)");
  o << "# G_max probe: " << (generate ? "an fcc lattice of random diameters compressed to the target pressure,"
                                      : "the packing of a GrainCal DEM state, relaxed at fixed volume,")
    << "\n# then a strain-controlled simple-shear ramp to +gam and back (fix deform xy erate, remap v,\n"
    << "# with a matching streaming velocity so the tangential springs load). G is the slope\n"
    << "# -d(pxy)/d(gamma) over the second half of each leg (the first half lets the ramp settle);\n"
    << "# the mean of the load and unload slopes cancels a steady drift.\n"
    << "units           si\natom_style      sphere\natom_modify     map array\nboundary        p p p\n"
    << "comm_modify     vel yes\nnewton          off\n"
    << "variable        nA     index " << p.compress_steps << "\n"
    << "variable        nE     index " << p.damped_steps << "\n"
    << "variable        nF     index " << p.relax_steps << "\n"
    << "variable        nL     index " << p.ramp_steps << "\n"
    << "variable        gam    index " << exact_decimal(p.gamma) << "\n"
    << "variable        mu_probe index " << exact_decimal(law.mu) << "\n"
    << "variable        dt     equal " << exact_decimal(p.dt_s) << "\n";
  if (generate) {
    const double a = p.d_max_m * std::sqrt(2.0);  // fcc nearest-neighbour distance = d_max
    o << "variable        ptgt   index " << exact_decimal(p.pressure_Pa) << "\n"
      << "variable        a      equal " << exact_decimal(a) << "\n"
      << "variable        nc     equal " << p.cells << "\n"
      << "variable        L      equal ${a}*${nc}\n"
      << "lattice         fcc ${a}\n"
      << "region          box block 0 ${L} 0 ${L} 0 ${L} units box\n"
      << "create_box      1 box\n"
      << "create_atoms    1 box\n"
      << "variable        dd atom " << exact_decimal(p.d_min_m) << "+" << exact_decimal(p.d_max_m - p.d_min_m) << "*random(0,1," << p.seed
      << ")\n"
      << "set             group all diameter v_dd\n"
      << "set             group all density " << exact_decimal(law.density_kg_m3) << "\n"
      << "velocity        all create 1.0 " << (p.seed % 900000000 + 1) << " loop geom\n";
  } else {
    if (p.data_is_triclinic) o << "box             tilt large\n";
    o << "read_data       " << p.data_file;
    if (K > 1) o << " extra/atom/types " << K - 1;
    o << "\n";
    if (K > 1 && !p.particle_type.empty()) {
      o << "# per-particle E as " << K << " types (see above)\n";
      for (std::size_t t = 1; t <= K; ++t) {
        std::size_t on_line = 0;
        bool any = false;
        for (std::size_t i = 0; i < p.particle_type.size(); ++i) {
          if (static_cast<std::size_t>(p.particle_type[i]) != t) continue;
          if (on_line == 0) o << "group           t" << t << " id";
          o << " " << i + 1;
          any = true;
          if (++on_line == 400) {
            o << "\n";
            on_line = 0;
          }
        }
        if (on_line) o << "\n";
        if (any) o << "set             group t" << t << " type " << t << "\n";
      }
    }
  }
  o << "pair_style      granular\n";
  lammps_pair_coeffs(o, law, law.mu_prep ? exact_decimal(*law.mu_prep) : exact_decimal(law.mu));
  o << "neighbor        " << exact_decimal(p.skin_m) << " bin\n"
    << "neigh_modify    delay 0 every 1 check yes\n"
    << "timestep        ${dt}\n"
    << "compute         cn all contact/atom\n"
    << "compute         zsum all reduce sum c_cn\n"
    << "variable        Z equal c_zsum/atoms\n"
    << "compute         rad all property/atom radius\n"
    << "variable        vs atom 4.0/3.0*PI*c_rad^3\n"
    << "compute         vsum all reduce sum v_vs\n"
    << "variable        phi equal c_vsum/vol\n"
    << "thermo_style    custom step atoms press pxx pyy pzz pxy v_phi v_Z ke cpu\n"
    << "thermo_modify   norm no lost error\n"
    << "thermo          1000\n"
    << "fix             1 all nve/sphere\n";
  const double visc = p.viscous_rate_1_s * p.mean_mass_kg;
  if (generate) {
    o << "fix             2 all press/berendsen iso ${ptgt} ${ptgt} " << exact_decimal(1000 * p.dt_s) << " modulus $(20.0*v_ptgt) dilate all\n"
      << "run             ${nA}\n"
      << "fix             3 all viscous " << exact_decimal(visc) << "\n"
      << "run             ${nE}\n"
      << "unfix           2\n"
      << "change_box      all triclinic\n";
  } else {
    o << "fix             3 all viscous " << exact_decimal(visc) << "\n";
    if (!p.data_is_triclinic) o << "change_box      all triclinic\n";
  }
  if (law.mu_prep) {
    o << "# preparation friction done: the file's friction from here on\n";
    lammps_pair_coeffs(o, law, exact_decimal(law.mu));
  }
  o << "run             ${nF}\n";
  if (!p.relaxed_data_file.empty())
    o << "# the packing the probe starts from (a data file holds no contact history)\n"
      << "write_data      " << p.relaxed_data_file << " nocoeff\n";
  o << "# ---- probe (viscous damping kept on: a constant-rate offset does not change the slopes) ----\n";
  lammps_pair_coeffs(o, law, "${mu_probe}");
  o << "variable        nH     equal floor(${nL}/2)\n"
    << "variable        rate   equal ${gam}/(${nL}*${dt})\n"
    << "variable        ly     equal ly\n"
    << "variable        ylo    equal ylo\n"
    << "variable        yhi    equal yhi\n"
    << "variable        vtop   equal ${rate}*${ly}\n"
    << "variable        m2vtop equal -2.0*${vtop}\n"
    << "variable        mrate  equal -1.0*${rate}\n"
    << "variable        gnow   equal xy/ly\n"
    << "variable        pnow   equal pxy\n"
    << "variable        prnow  equal press\n"
    << "thermo_style    custom step time v_gnow pxy press v_phi v_Z ke\n"
    << "thermo_modify   norm no lost error\n"
    << "thermo          $(floor(v_nL/10)+1)\n"
    << "run             0\n"
    << "variable        p0     equal ${prnow}\n"
    << "variable        Z0     equal ${Z}\n"
    << "variable        phi0   equal ${phi}\n"
    << "velocity        all ramp vx 0.0 ${vtop} y ${ylo} ${yhi} sum yes units box\n"
    << "fix             4 all deform 1 xy erate ${rate} remap v\n"
    << "run             ${nH}\n"
    << "variable        g1 equal ${gnow}\nvariable        s1 equal ${pnow}\n"
    << "run             ${nH}\n"
    << "variable        g2 equal ${gnow}\nvariable        s2 equal ${pnow}\n"
    << "unfix           4\n"
    << "velocity        all ramp vx 0.0 ${m2vtop} y ${ylo} ${yhi} sum yes units box\n"
    << "fix             4 all deform 1 xy erate ${mrate} remap v\n"
    << "run             ${nH}\n"
    << "variable        g3 equal ${gnow}\nvariable        s3 equal ${pnow}\n"
    << "run             ${nH}\n"
    << "variable        g4 equal ${gnow}\nvariable        s4 equal ${pnow}\n"
    << "unfix           4\n"
    << "variable        Gload   equal -(${s2}-${s1})/(${g2}-${g1})\n"
    << "variable        Gunload equal -(${s4}-${s3})/(${g4}-${g3})\n"
    << "variable        Gmean   equal 0.5*(${Gload}+${Gunload})\n"
    << "print           \"GRAINCAL_GMAX G_Pa=${Gmean} G_load_Pa=${Gload} G_unload_Pa=${Gunload} p_Pa=${p0} phi=${phi0} "
       "Z=${Z0} gamma=${gam} atoms=$(atoms)\"\n"
    << "print           \"GRAINCAL_GMAX_MODE simple_shear_xy\"\n";
  if (!o) throw std::runtime_error(path + ": write failed");
}

namespace {

void check_gmax_from_data(const EngineContactLaw& law, const GmaxProbe& p, const char* engine) {
  check(law);
  if (p.data_file.empty())
    throw std::invalid_argument(std::string(engine) + " G_max deck: it reads a packing (graincal export --state STATE.h5); "
                                "a packing generated in the deck is written for LAMMPS only");
  if (law.type_E_Pa.size() != 1)
    throw std::invalid_argument(std::string(engine) + " G_max deck: one particle type (one material) only");
  if (!(p.dt_s > 0) || !(p.skin_m > 0)) throw std::invalid_argument("G_max deck: dt and skin must be > 0");
  if (!(p.gamma > 0)) throw std::invalid_argument("G_max deck: the probe strain must be > 0");
  if (p.ramp_steps < 2) throw std::invalid_argument("G_max deck: at least 2 steps per probe leg");
}

}  // namespace

void write_liggghts_gmax(const std::string& path, const EngineContactLaw& law, const GmaxProbe& p) {
  check_gmax_from_data(law, p, "LIGGGHTS");
  if (p.data_is_triclinic)
    throw std::invalid_argument(
        "LIGGGHTS G_max deck: the state's cell is sheared (triclinic), and LIGGGHTS loses its periodic ghost atoms "
        "in a triclinic box; nothing near can be written — export this state to LAMMPS (--engine lammps)");
  const double visc = p.viscous_rate_1_s * p.mean_mass_kg;
  const std::uint64_t thermo_every = p.ramp_steps / 10 + 1;
  auto o = open_for_writing(path);
  comment_block(o, law, "#",
                "liggghts -in " + base_name(path) + "   or   mpirun -np 64 liggghts -in " + base_name(path) +
                    "   (steps: -var nF/nL N; probe strain: -var gam G; probe friction: -var mu_probe M)");
  o << "# G_max probe: the packing of a GrainCal DEM state (its tangential springs are not in a data\n"
    << "# file: every contact starts with a zero spring), relaxed at fixed volume, written to\n"
    << "# " << p.relaxed_data_file << ", then a strain-controlled PURE SHEAR in x-y (eps_xx = +gam/2,\n"
    << "# eps_yy = -gam/2) and back, fix deform x/y erate with remap v and the matching streaming\n"
    << "# velocity, so the tangential springs load. LIGGGHTS cannot express simple shear here: its\n"
    << "# periodic ghost atoms are lost in a triclinic box; pure shear is the nearest and gives the\n"
    << "# same G for an isotropic sample. G = -d(pxx-pyy)/(2 d(eps_xx-eps_yy)) over the second half\n"
    << "# of each leg; the mean of the load and unload slopes cancels a steady drift.\n"
    << "units           si\n"
    << "hard_particles  yes\n"
    << "atom_style      granular\natom_modify     map array\nboundary        p p p\nnewton          off\n"
    << "communicate     single vel yes\n"
    << "variable        nF     index " << p.relax_steps << "\n"
    << "variable        nL     index " << p.ramp_steps << "\n"
    << "variable        gam    index " << exact_decimal(p.gamma) << "\n"
    << "variable        mu_probe index " << exact_decimal(law.mu) << "\n"
    << "variable        dt     equal " << exact_decimal(p.dt_s) << "\n"
    << "read_data       " << p.data_file << "\n"
    << "neighbor        " << exact_decimal(p.skin_m) << " bin\n"
    << "neigh_modify    delay 0\n"
    << "fix             m1 all property/global youngsModulus peratomtype " << exact_decimal(law.type_E_Pa[0]) << "\n"
    << "fix             m2 all property/global poissonsRatio peratomtype " << exact_decimal(law.poisson) << "\n"
    << "fix             m3 all property/global coefficientRestitution peratomtypepair 1 " << exact_decimal(law.restitution) << "\n"
    << "fix             m4 all property/global coefficientFriction peratomtypepair 1 "
    << exact_decimal(law.mu_prep ? *law.mu_prep : law.mu) << "\n"
    << "pair_style      gran model hertz tangential history\n"
    << "pair_coeff      * *\n"
    << "timestep        ${dt}\n"
    << "compute         cn all contact/atom\n"
    << "compute         zsum all reduce sum c_cn\n"
    << "variable        Z equal c_zsum/atoms\n"
    << "compute         rad all property/atom radius\n"
    << "variable        vs atom 4.0/3.0*PI*c_rad^3\n"
    << "compute         vsum all reduce sum v_vs\n"
    << "variable        phi equal c_vsum/vol\n"
    << "# LIGGGHTS has no thermo pressure compute: the virial pressure of the contacts\n"
    << "compute         tt all temp\n"
    << "compute         pr all pressure tt virial\n"
    << "variable        press equal c_pr\n"
    << "variable        pxx equal c_pr[1]\nvariable        pyy equal c_pr[2]\nvariable        pzz equal c_pr[3]\n"
    << "variable        pxy equal c_pr[4]\n"
    << "thermo_style    custom step atoms v_press v_pxx v_pyy v_pzz v_pxy v_phi v_Z ke\n"
    << "thermo_modify   norm no lost error\n"
    << "thermo          1000\n"
    << "fix             1 all nve/sphere\n"
    << "fix             3 all viscous " << exact_decimal(visc) << "\n";
  if (law.mu_prep) {
    o << "# preparation friction done: the file's friction from here on\n"
      << "fix             m4 all property/global coefficientFriction peratomtypepair 1 " << exact_decimal(law.mu) << "\n";
  }
  o << "run             ${nF}\n";
  if (!p.relaxed_data_file.empty())
    o << "# the packing the probe starts from (a data file holds no contact history)\n"
      << "write_data      " << p.relaxed_data_file << "\n";
  o << "# ---- probe (viscous damping kept on: a constant-rate offset does not change the slopes) ----\n"
    << "fix             m4 all property/global coefficientFriction peratomtypepair 1 ${mu_probe}\n"
    << "variable        nH     equal floor(${nL}/2)\n"
    << "variable        rate   equal 0.5*${gam}/(${nL}*${dt})\n"
    << "variable        mrate  equal -1.0*${rate}\n"
    << "variable        lxnow  equal lx\nvariable        lynow  equal ly\n"
    << "variable        lx0    equal ${lxnow}\nvariable        ly0    equal ${lynow}\n"
    << "variable        xlo    equal xlo\nvariable        xhi    equal xhi\n"
    << "variable        ylo    equal ylo\nvariable        yhi    equal yhi\n"
    << "variable        vxa    equal -0.5*${rate}*${lx0}\nvariable        vxb    equal 0.5*${rate}*${lx0}\n"
    << "variable        vya    equal 0.5*${rate}*${ly0}\nvariable        vyb    equal -0.5*${rate}*${ly0}\n"
    << "variable        m2vxa  equal -2.0*${vxa}\nvariable        m2vxb  equal -2.0*${vxb}\n"
    << "variable        m2vya  equal -2.0*${vya}\nvariable        m2vyb  equal -2.0*${vyb}\n"
    << "variable        ednow  equal lx/${lx0}-ly/${ly0}\n"
    << "variable        sdnow  equal c_pr[1]-c_pr[2]\n"
    << "variable        prnow  equal c_pr\n"
    << "thermo_style    custom step time v_ednow v_sdnow v_press v_phi v_Z ke\n"
    << "thermo_modify   norm no lost error\n"
    << "thermo          " << thermo_every << "\n"
    << "run             0\n"
    << "variable        p0     equal ${prnow}\n"
    << "variable        Z0     equal ${Z}\n"
    << "variable        phi0   equal ${phi}\n"
    << "variable        natoms equal atoms\n"
    << "variable        N0     equal ${natoms}\n"
    << "velocity        all ramp vx ${vxa} ${vxb} x ${xlo} ${xhi} sum yes units box\n"
    << "velocity        all ramp vy ${vya} ${vyb} y ${ylo} ${yhi} sum yes units box\n"
    << "fix             4 all deform 1 x erate ${rate} y erate ${mrate} remap v\n"
    << "run             ${nH}\n"
    << "variable        g1 equal ${ednow}\nvariable        s1 equal ${sdnow}\n"
    << "run             ${nH}\n"
    << "variable        g2 equal ${ednow}\nvariable        s2 equal ${sdnow}\n"
    << "unfix           4\n"
    << "velocity        all ramp vx ${m2vxa} ${m2vxb} x ${xlo} ${xhi} sum yes units box\n"
    << "velocity        all ramp vy ${m2vya} ${m2vyb} y ${ylo} ${yhi} sum yes units box\n"
    << "fix             4 all deform 1 x erate ${mrate} y erate ${rate} remap v\n"
    << "run             ${nH}\n"
    << "variable        g3 equal ${ednow}\nvariable        s3 equal ${sdnow}\n"
    << "run             ${nH}\n"
    << "variable        g4 equal ${ednow}\nvariable        s4 equal ${sdnow}\n"
    << "unfix           4\n"
    << "variable        Gload   equal -0.5*(${s2}-${s1})/(${g2}-${g1})\n"
    << "variable        Gunload equal -0.5*(${s4}-${s3})/(${g4}-${g3})\n"
    << "variable        Gmean   equal 0.5*(${Gload}+${Gunload})\n"
    << "print           \"GRAINCAL_GMAX G_Pa=${Gmean} G_load_Pa=${Gload} G_unload_Pa=${Gunload} p_Pa=${p0} phi=${phi0} "
       "Z=${Z0} gamma=${gam} atoms=${N0}\"\n"
    << "print           \"GRAINCAL_GMAX_MODE pure_shear_xy\"\n";
  if (!o) throw std::runtime_error(path + ": write failed");
}

void write_yade_gmax(const std::string& path, const EngineContactLaw& law, const GmaxProbe& p) {
  check_gmax_from_data(law, p, "YADE");
  auto o = open_for_writing(path);
  comment_block(o, law, "#",
                "yade -n -x " + base_name(path) + "   (-n: no GUI, -x: exit at the end; -j N: N threads; steps and " +
                    "strain from the environment: GRAINCAL_NF, GRAINCAL_NL, GRAINCAL_GAM, GRAINCAL_MU_PROBE)");
  o << "# G_max probe: the packing of a GrainCal DEM state (read from the LAMMPS data file " << p.data_file << ";\n"
    << "# its tangential springs are not in it: every contact starts with a zero spring), relaxed at\n"
    << "# fixed volume (NewtonIntegrator local damping), written to " << p.relaxed_data_file << " (LAMMPS layout),\n"
    << "# then a strain-controlled simple shear xy to +gam and back by the periodic Cell's velGrad\n"
    << "# (homoDeform gives every body the affine velocity, so the tangential springs load).\n"
    << "# G = d(sigma_xy)/d(gamma) (utils.getStress, Love-Weber) over the second half of each leg; the\n"
    << "# mean of the load and unload slopes cancels a steady drift.\n"
    << "# Contact law: Ip2_FrictMat_FrictMat_MindlinPhys + Law2_ScGeom_MindlinPhys_Mindlin (Hertz, k_s =\n"
    << "# 8 G* a); its shear force is incremental (no d(k_s) x history term), which is zero on a\n"
    << "# state without history and small after the relaxation.\n"
    << "import math, os\n"
    << "nF = int(os.environ.get('GRAINCAL_NF', '" << p.relax_steps << "'))\n"
    << "nL = int(os.environ.get('GRAINCAL_NL', '" << p.ramp_steps << "'))\n"
    << "gam = float(os.environ.get('GRAINCAL_GAM', '" << exact_decimal(p.gamma) << "'))\n"
    << "mu_probe = float(os.environ.get('GRAINCAL_MU_PROBE', '" << exact_decimal(law.mu) << "'))\n"
    << "mu = " << exact_decimal(law.mu) << "\n"
    << "mu_prep = " << exact_decimal(law.mu_prep ? *law.mu_prep : law.mu) << "\n"
    << "dt = " << exact_decimal(p.dt_s) << "\n"
    << "\n"
    << "def is_number(w):\n"
    << "    return w[0].isdigit() or w[0] in '+-.'\n"
    << "\n"
    << "def read_lammps_data(name):\n"
    << "    lo, hi, tilt, atoms, section = [0.0] * 3, [0.0] * 3, [0.0] * 3, [], None\n"
    << "    for line in open(name).read().split('\\n')[1:]:\n"
    << "        w = line.split('#')[0].split()\n"
    << "        if not w:\n"
    << "            continue\n"
    << "        if not is_number(w):\n"
    << "            section = w[0]\n"
    << "        elif section is None and w[-1] in ('xhi', 'yhi', 'zhi'):\n"
    << "            k = 'xyz'.index(w[-1][0])\n"
    << "            lo[k], hi[k] = float(w[0]), float(w[1])\n"
    << "        elif section is None and w[-3:] == ['xy', 'xz', 'yz']:\n"
    << "            tilt = [float(v) for v in w[:3]]\n"
    << "        elif section == 'Atoms':\n"
    << "            atoms.append((int(w[0]), 0.5 * float(w[2]), float(w[4]), float(w[5]), float(w[6])))\n"
    << "    return lo, hi, tilt, sorted(atoms)\n"
    << "\n"
    << "def write_lammps_data(name):\n"
    << "    h = O.cell.hSize\n"
    << "    with open(name, 'w') as f:\n"
    << "        f.write('LAMMPS data file: YADE relaxed packing (written by the GrainCal script)\\n\\n')\n"
    << "        f.write('%d atoms\\n1 atom types\\n\\n' % len(O.bodies))\n"
    << "        f.write('0 %.17g xlo xhi\\n0 %.17g ylo yhi\\n0 %.17g zlo zhi\\n' % (h[0, 0], h[1, 1], h[2, 2]))\n"
    << "        f.write('%.17g %.17g %.17g xy xz yz\\n\\nAtoms # sphere\\n\\n' % (h[0, 1], h[0, 2], h[1, 2]))\n"
    << "        for b in O.bodies:\n"
    << "            x = O.cell.wrap(b.state.pos)\n"
    << "            f.write('%d 1 %.17g %.17g %.17g %.17g %.17g\\n' % (b.id + 1, 2 * b.shape.radius, b.material.density, x[0], x[1], x[2]))\n"
    << "\n"
    << "lo, hi, tilt, atoms = read_lammps_data('" << p.data_file << "')\n"
    << "O.periodic = True\n"
    << "O.cell.hSize = Matrix3(hi[0] - lo[0], tilt[0], tilt[1], 0, hi[1] - lo[1], tilt[2], 0, 0, hi[2] - lo[2])\n"
    << "mat = O.materials.append(FrictMat(young=" << exact_decimal(law.type_E_Pa[0]) << ", poisson=" << exact_decimal(law.poisson)
    << ", density=" << exact_decimal(law.density_kg_m3) << ", frictionAngle=math.atan(mu_prep)))\n"
    << "for (i, r, x, y, z) in atoms:\n"
    << "    O.bodies.append(sphere((x - lo[0], y - lo[1], z - lo[2]), r, material=mat))\n"
    << "O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()], allowBiggerThanPeriod=True),\n"
    << "             InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_MindlinPhys()],\n"
    << "                             [Law2_ScGeom_MindlinPhys_Mindlin()]),\n"
    << "             NewtonIntegrator(damping=" << exact_decimal(p.yade_local_damping) << ")]\n"
    << "O.dt = dt\n"
    << "\n"
    << "def set_friction(m):\n"
    << "    O.materials[mat].frictionAngle = math.atan(m)\n"
    << "    for i in O.interactions:\n"
    << "        if i.isReal:\n"
    << "            i.phys.tangensOfFrictionAngle = m\n"
    << "\n"
    << "def measures():\n"
    << "    s = utils.getStress()  # tension positive\n"
    << "    n_real = sum(1 for i in O.interactions if i.isReal)\n"
    << "    vs = sum(4.0 / 3.0 * math.pi * b.shape.radius ** 3 for b in O.bodies)\n"
    << "    return s, -(s[0, 0] + s[1, 1] + s[2, 2]) / 3.0, vs / O.cell.volume, 2.0 * n_real / len(O.bodies)\n"
    << "\n"
    << "def gamma():\n"
    << "    h = O.cell.hSize\n"
    << "    return h[0, 1] / h[1, 1]\n"
    << "\n"
    << "O.run(1, True)\n"
    << "if mu_prep != mu:  # preparation friction done: the file's friction from here on\n"
    << "    set_friction(mu)\n"
    << "O.run(nF, True)\n";
  if (!p.relaxed_data_file.empty()) o << "write_lammps_data('" << p.relaxed_data_file << "')\n";
  o << "# ---- probe ----\n"
    << "set_friction(mu_probe)\n"
    << "s, p0, phi0, Z0 = measures()\n"
    << "rate, nH = gam / (nL * dt), nL // 2\n"
    << "points = []\n"
    << "for sign in (1.0, -1.0):\n"
    << "    O.cell.velGrad = Matrix3(0, sign * rate, 0, 0, 0, 0, 0, 0, 0)\n"
    << "    for half in range(2):\n"
    << "        O.run(nH, True)\n"
    << "        points.append((gamma(), utils.getStress()[0, 1]))\n"
    << "O.cell.velGrad = Matrix3.Zero\n"
    << "G_load = (points[1][1] - points[0][1]) / (points[1][0] - points[0][0])\n"
    << "G_unload = (points[3][1] - points[2][1]) / (points[3][0] - points[2][0])\n"
    << "print('GRAINCAL_GMAX G_Pa=%.17g G_load_Pa=%.17g G_unload_Pa=%.17g p_Pa=%.17g phi=%.17g Z=%.17g gamma=%.17g atoms=%d'\n"
    << "      % (0.5 * (G_load + G_unload), G_load, G_unload, p0, phi0, Z0, gam, len(O.bodies)))\n"
    << "print('GRAINCAL_GMAX_MODE simple_shear_xy')\n";
  if (!o) throw std::runtime_error(path + ": write failed");
}

}  // namespace graincal::formats
