#include "dem_core/prepare/system_state.hpp"

#include <map>
#include <stdexcept>
#include <tuple>

namespace graincal::dem {

formats::DemState to_state(const System& sys, std::uint64_t base_step, double base_time_s) {
  formats::DemState s;
  const Particles& p = sys.particles();
  const std::size_t n = p.size();
  s.position_m.resize(3 * n);
  s.velocity_m_s.resize(3 * n);
  s.spin_rad_s.resize(3 * n);
  s.radius_m.resize(n);
  s.density_kg_m3.resize(n);
  const auto& mats = sys.materials();
  const bool several = mats.size() > 1;
  if (several) { s.E_Pa.resize(n); s.poisson.resize(n); s.mu.resize(n); }
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = p.id[k];
    if (i >= n) throw std::logic_error("to_state: particle id out of range");
    const double x[3] = {p.x[k], p.y[k], p.z[k]}, v[3] = {p.vx[k], p.vy[k], p.vz[k]},
                 w[3] = {p.wx[k], p.wy[k], p.wz[k]};
    for (int c = 0; c < 3; ++c) {
      s.position_m[3 * i + c] = x[c];
      s.velocity_m_s[3 * i + c] = v[c];
      s.spin_rad_s[3 * i + c] = w[c];
    }
    s.radius_m[i] = p.radius[k];
    const Material& m = mats.at(p.material[k]);
    s.density_kg_m3[i] = m.density_kg_m3;
    if (several) { s.E_Pa[i] = m.E_Pa; s.poisson[i] = m.poisson; s.mu[i] = m.friction; }
  }
  const PeriodicCell& cell = sys.cell();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      s.cell_m[3 * r + c] = cell.h(r, c);
      s.strain_rate_1_s[3 * r + c] = cell.velocity_gradient(r, c);
    }
  std::vector<double>& order = s.extra_arrays["storage_order_id"];
  for (std::size_t k = 0; k < n; ++k) order.push_back(static_cast<double>(p.id[k]));
  // Exact restart: the forces of the last step (id order, like the positions) and the
  // neighbour list (storage rows; ids and image codes are < 2^53, so doubles hold them).
  std::vector<double>& force = s.extra_arrays["force_N"];
  std::vector<double>& torque = s.extra_arrays["torque_N_m"];
  std::vector<double>& disp = s.extra_arrays["list_displacement_m"];
  force.resize(3 * n);
  torque.resize(3 * n);
  disp.resize(3 * n);
  const System::RestartList rl = sys.restart_list();
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = p.id[k];
    const double f[3] = {p.fx[k], p.fy[k], p.fz[k]}, t[3] = {p.tx[k], p.ty[k], p.tz[k]},
                 d[3] = {rl.dsx[k], rl.dsy[k], rl.dsz[k]};
    for (int c = 0; c < 3; ++c) {
      force[3 * i + c] = f[c];
      torque[3 * i + c] = t[c];
      disp[3 * i + c] = d[c];
    }
  }
  s.extra_arrays["list_begin"].assign(rl.begin.begin(), rl.begin.end());
  s.extra_arrays["list_j"].assign(rl.j.begin(), rl.j.end());
  s.extra_arrays["list_image"].assign(rl.image.begin(), rl.image.end());
  std::vector<double>& hr = s.extra_arrays["list_h_at_rebuild_m"];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) hr.push_back(rl.h_at_rebuild(r, c));
  for (const ContactRecord& c : sys.contacts()) {
    s.contact_i.push_back(c.id_a);
    s.contact_j.push_back(c.id_b);
    for (int k = 0; k < 3; ++k) s.contact_image.push_back(0);  // the engine finds images itself
    s.contact_tangential_m.insert(s.contact_tangential_m.end(), {c.xi_x, c.xi_y, c.xi_z});
  }
  s.step = base_step + static_cast<std::uint64_t>(sys.steps_done());
  s.time_s = base_time_s + sys.time();
  s.dt_s = sys.time_step();
  const EngineSettings& e = sys.settings();
  s.run["skin_m"] = e.skin_m;
  s.run["restitution"] = e.restitution;
  s.run["contact_damping"] = e.contact_damping ? 1.0 : 0.0;
  s.run["tangential_damping_ratio"] = e.tangential_damping_ratio;
  s.run["local_damping"] = e.local_damping;
  s.run["density_scale"] = e.density_scale;
  s.run["threads"] = e.threads;
  write_normal_law(s, e.normal_law);
  if (!several) {
    s.run["E_Pa"] = mats.at(0).E_Pa;
    s.run["poisson"] = mats.at(0).poisson;
    s.run["mu"] = mats.at(0).friction;
  }
  return s;
}

formats::DemState checkpoint_state(System& sys, std::uint64_t base_step, double base_time_s) {
  // to_state carries everything System::restore needs; the running System is not touched.
  return to_state(sys, base_step, base_time_s);
}

namespace {
double need(const formats::DemState& s, const char* key) {
  auto it = s.run.find(key);
  if (it == s.run.end())
    throw std::runtime_error(std::string("DEM state: run parameter '") + key + "' is missing");
  return it->second;
}
}  // namespace

// The law by its registry name (text "normal_law"), its parameters as run scalars under
// their spec names: roughness_m, roughness_force_N, linear_limit_force_N, ...
void write_normal_law(formats::DemState& s, const NormalLawSettings& law) {
  validate(law);
  for (const auto& row : laws::normal_law_rows())
    for (const auto& spec : row.parameters) s.run.erase(std::string(spec.name));
  s.text["normal_law"] = to_string(law.kind);
  for (const auto& [name, value] : normal_law_values(law)) s.run[name] = value;
}

NormalLawSettings read_normal_law(const formats::DemState& s) {
  const auto it = s.text.find("normal_law");
  if (it == s.text.end()) return {};  // older states: smooth Hertz
  NormalLawSettings law;
  try {
    law.kind = normal_law_kind(it->second);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("DEM state: ") + e.what());
  }
  laws::ParameterValues values;
  for (const auto& spec : laws::normal_law_row(law.kind.index).parameters) {
    const std::string key(spec.name);
    values[key] = need(s, key.c_str());
  }
  return normal_law_settings(it->second, values);
}

System system_from_state(const formats::DemState& s, int threads) {
  s.check_shapes();
  const std::size_t n = s.particles();
  // Particles in the storage order the running System had (restart determinism).
  std::vector<std::size_t> order(n);
  for (std::size_t k = 0; k < n; ++k) order[k] = k;
  if (auto it = s.extra_arrays.find("storage_order_id"); it != s.extra_arrays.end()) {
    if (it->second.size() != n) throw std::runtime_error("DEM state: storage_order_id has the wrong length");
    std::vector<char> seen(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
      const double v = it->second[k];
      if (!(v >= 0 && v < double(n)) || seen[std::size_t(v)]++)
        throw std::runtime_error("DEM state: storage_order_id is not a permutation");
      order[k] = std::size_t(v);
    }
  }
  Particles p;
  p.resize(n);
  std::vector<Material> mats;
  std::map<std::tuple<double, double, double, double>, std::uint16_t> index;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    p.x[k] = s.position_m[3 * i]; p.y[k] = s.position_m[3 * i + 1]; p.z[k] = s.position_m[3 * i + 2];
    p.vx[k] = s.velocity_m_s[3 * i]; p.vy[k] = s.velocity_m_s[3 * i + 1]; p.vz[k] = s.velocity_m_s[3 * i + 2];
    p.wx[k] = s.spin_rad_s[3 * i]; p.wy[k] = s.spin_rad_s[3 * i + 1]; p.wz[k] = s.spin_rad_s[3 * i + 2];
    p.radius[k] = s.radius_m[i];
    p.id[k] = static_cast<std::uint32_t>(i);
    const auto key = s.E_Pa.empty()
                         ? std::make_tuple(need(s, "E_Pa"), need(s, "poisson"), need(s, "mu"), s.density_kg_m3[i])
                         : std::make_tuple(s.E_Pa[i], s.poisson[i], s.mu[i], s.density_kg_m3[i]);
    auto [it, fresh] = index.try_emplace(key, static_cast<std::uint16_t>(mats.size()));
    if (fresh) mats.push_back(Material{std::get<0>(key), std::get<1>(key), std::get<2>(key), std::get<3>(key)});
    p.material[k] = it->second;
  }
  PeriodicCell cell;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      cell.h(r, c) = s.cell_m[3 * r + c];
      cell.velocity_gradient(r, c) = s.strain_rate_1_s[3 * r + c];
    }
  EngineSettings e;
  e.time_step_s = s.dt_s;
  e.skin_m = need(s, "skin_m");
  e.restitution = need(s, "restitution");
  e.contact_damping = need(s, "contact_damping") != 0.0;
  e.tangential_damping_ratio = need(s, "tangential_damping_ratio");
  e.local_damping = need(s, "local_damping");
  e.density_scale = need(s, "density_scale");
  e.threads = threads > 0 ? threads : static_cast<int>(need(s, "threads"));
  e.normal_law = read_normal_law(s);
  std::vector<ContactRecord> records(s.contacts());
  for (std::size_t c = 0; c < records.size(); ++c)
    records[c] = ContactRecord{static_cast<std::uint32_t>(s.contact_i[c]),
                               static_cast<std::uint32_t>(s.contact_j[c]), s.contact_tangential_m[3 * c],
                               s.contact_tangential_m[3 * c + 1], s.contact_tangential_m[3 * c + 2]};
  const auto array = [&](const char* key) -> const std::vector<double>* {
    auto it = s.extra_arrays.find(key);
    return it == s.extra_arrays.end() ? nullptr : &it->second;
  };
  const std::vector<double>*force = array("force_N"), *torque = array("torque_N_m"),
                           *disp = array("list_displacement_m"), *begin = array("list_begin"),
                           *lj = array("list_j"), *image = array("list_image"),
                           *hr = array("list_h_at_rebuild_m");
  const bool exact = force && torque && disp && begin && lj && image && hr &&
                     s.extra_arrays.count("storage_order_id");
  if (!exact) {  // an older state (or one written elsewhere): rebuild from the positions
    System sys(cell, std::move(p), std::move(mats), e);
    sys.set_contacts(records);
    return sys;
  }
  if (force->size() != 3 * n || torque->size() != 3 * n || disp->size() != 3 * n || hr->size() != 9)
    throw std::runtime_error("DEM state: force_N, torque_N_m, list_displacement_m (3N) or list_h_at_rebuild_m (9) has the wrong length");
  System::RestartList rl;
  rl.begin.assign(begin->begin(), begin->end());
  rl.j.assign(lj->begin(), lj->end());
  rl.image.assign(image->begin(), image->end());
  rl.dsx.resize(n); rl.dsy.resize(n); rl.dsz.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    p.fx[k] = (*force)[3 * i]; p.fy[k] = (*force)[3 * i + 1]; p.fz[k] = (*force)[3 * i + 2];
    p.tx[k] = (*torque)[3 * i]; p.ty[k] = (*torque)[3 * i + 1]; p.tz[k] = (*torque)[3 * i + 2];
    rl.dsx[k] = (*disp)[3 * i]; rl.dsy[k] = (*disp)[3 * i + 1]; rl.dsz[k] = (*disp)[3 * i + 2];
  }
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) rl.h_at_rebuild(r, c) = (*hr)[3 * r + c];
  // a System to hold the settings, then the exact state (no re-wrap, no force re-evaluation)
  System sys(cell, p, mats, e);
  sys.restore(cell, p, records, rl);
  return sys;
}

}  // namespace graincal::dem
