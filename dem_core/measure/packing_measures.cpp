// Packing measures that need a pass over contacts and particles (not every step):
//   mechanical coordination: rattlers removed iteratively, the contacts of removed
//     particles subtracted from their partners (Thornton 2000, Géotechnique 50, 43:
//     Z_m = (2C − N1)/(N − N0 − N1)). With friction a sphere can be held by 2 or 3
//     contacts, so a rattler is one with fewer than 2; the frictionless d+1 = 4 rule
//     would strip every sphere of a frictional packing at Z ≈ 4.3;
//   unbalanced force ratio: mean_i |Σ_c f| / mean_c |f_c| (elastic contact forces);
//   elastic energy: ∫₀^δ F dδ of the System's normal law per contact (Hertz: (2/5) F δ;
//     rough Hertz: dem_core/contact/normal_law_policy.hpp) plus ½ k_t |ξ|² of the springs.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "dem_core/system_impl.hpp"
#include "dem_core/contact/normal_law_policy.hpp"
#include "lib/laws/mindlin.hpp"

namespace graincal::dem {

namespace {

struct Touch {
  std::uint32_t i, j, q;
  double fn, ft, delta, energy_n;  // elastic normal force, k_t|ξ|, overlap, ∫F dδ
};

std::vector<Touch> live_contacts(const System::Impl& s) {
  const Particles& p = s.p;
  std::vector<Touch> out;
  Eigen::Vector3d shift[27];
  for (std::uint32_t c = 0; c < 27; ++c) shift[c] = s.cell.h * image_shift_multiplier(c);
  for (std::size_t i = 0; i + 1 < s.list.begin.size(); ++i)
    for (std::uint32_t q = s.list.begin[i]; q < s.list.begin[i + 1]; ++q) {
      const std::uint32_t j = s.list.j[q];
      const Eigen::Vector3d& sh = shift[s.list.image[q] & 31u];
      const Eigen::Vector3d dr(p.x[j] + sh[0] - p.x[i], p.y[j] + sh[1] - p.y[i],
                               p.z[j] + sh[2] - p.z[i]);
      const double delta = p.radius[i] + p.radius[j] - dr.norm();
      if (!(delta > 0)) continue;
      const PairHistory& st = s.list.state[q];
      const PairConstants pc = s.pair_constants(i, j, q);
      const NormalLawPoint law = normal_law_point(s.settings.normal_law, delta, pc.E_star, pc.R_star);
      const double kt = laws::mindlin_no_slip_stiffness(pc.G_star, law.response.contact_radius_m);
      const double xi = std::sqrt(st.xi[0] * st.xi[0] + st.xi[1] * st.xi[1] + st.xi[2] * st.xi[2]);
      out.push_back({std::uint32_t(i), j, q, law.response.force_N, kt * xi, delta, law.elastic_energy_J});
    }
  return out;
}

}  // namespace

PackingMeasures System::packing_measures() const {
  const Impl& s = *impl_;
  const Particles& p = s.p;
  const std::size_t n = p.size();
  PackingMeasures m;
  m.step = s.measures;
  const double V = s.cell.volume();

  double solid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    solid += 4.0 / 3.0 * std::numbers::pi * p.radius[i] * p.radius[i] * p.radius[i];
    const Eigen::Vector3d u(p.vx[i], p.vy[i], p.vz[i]);
    m.kinetic_stress_Pa += p.mass[i] * u * u.transpose();
  }
  m.kinetic_stress_Pa /= V;
  m.solid_fraction = solid / V;

  const std::vector<Touch> c = live_contacts(s);
  std::vector<int> count(n, 0);
  double fsum = 0, energy = 0;
  for (const Touch& t : c) {
    ++count[t.i];
    ++count[t.j];
    fsum += std::hypot(t.fn, t.ft);
    const PairHistory& st = s.list.state[t.q];
    const double xi = std::sqrt(st.xi[0] * st.xi[0] + st.xi[1] * st.xi[1] + st.xi[2] * st.xi[2]);
    energy += t.energy_n + 0.5 * t.ft * xi;  // ft = k_t |ξ|
  }
  m.elastic_energy_J = energy;

  constexpr int kMinContacts = 2;  // fewer cannot carry a force in equilibrium
  std::vector<char> gone(n, 0);
  std::vector<std::vector<std::uint32_t>> nb(n);
  for (const Touch& t : c) {
    nb[t.i].push_back(t.j);
    nb[t.j].push_back(t.i);
  }
  std::vector<std::uint32_t> stack;
  for (std::size_t i = 0; i < n; ++i)
    if (count[i] < kMinContacts) {
      gone[i] = 1;
      stack.push_back(std::uint32_t(i));
    }
  while (!stack.empty()) {
    const std::uint32_t i = stack.back();
    stack.pop_back();
    for (std::uint32_t j : nb[i])
      if (!gone[j] && --count[j] < kMinContacts) {
        gone[j] = 1;
        stack.push_back(j);
      }
  }
  std::size_t kept = 0, kept_contacts = 0;
  for (std::size_t i = 0; i < n; ++i) kept += !gone[i];
  for (const Touch& t : c) kept_contacts += !gone[t.i] && !gone[t.j];
  m.mechanical_coordination = kept ? 2.0 * double(kept_contacts) / double(kept) : 0.0;
  m.rattler_fraction = double(n - kept) / double(n);

  double fnet = 0;
  for (std::size_t i = 0; i < n; ++i) fnet += std::sqrt(p.fx[i] * p.fx[i] + p.fy[i] * p.fy[i] + p.fz[i] * p.fz[i]);
  m.unbalanced_force_ratio = c.empty() ? 0.0 : (fnet / double(n)) / (fsum / double(c.size()));
  m.sliding_fraction = m.step.contacts ? double(m.step.sliding_contacts) / double(m.step.contacts) : 0.0;
  return m;
}

std::vector<ContactRecord> System::contacts() const {
  const Impl& s = *impl_;
  std::vector<ContactRecord> out;
  std::vector<char> touching(s.list.size(), 0);
  for (const Touch& t : live_contacts(s)) touching[t.q] = 1;
  for (std::size_t i = 0; i + 1 < s.list.begin.size(); ++i)
    for (std::uint32_t q = s.list.begin[i]; q < s.list.begin[i + 1]; ++q) {
      if (!touching[q] && !(s.list.image[q] & NeighbourList::kLive)) continue;
      const std::uint32_t j = s.list.j[q];
      const double* xi = s.list.state[q].xi;
      const std::uint32_t a = s.p.id[i], b = s.p.id[j];
      const double sg = a < b ? 1.0 : -1.0;
      out.push_back({std::min(a, b), std::max(a, b), sg * xi[0], sg * xi[1], sg * xi[2]});
    }
  std::sort(out.begin(), out.end(), [](const ContactRecord& l, const ContactRecord& r) {
    return l.id_a != r.id_a ? l.id_a < r.id_a : l.id_b < r.id_b;
  });
  return out;
}

}  // namespace graincal::dem
