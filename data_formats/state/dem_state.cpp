#include "data_formats/state/dem_state.hpp"

#include <H5Cpp.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace graincal::formats {
namespace {

constexpr const char* kFormat = "graincal-dem-state";
constexpr int kVersion = 1;

void check_len(const char* name, std::size_t got, std::size_t want, bool optional = false) {
  if (optional && got == 0) return;
  if (got != want)
    throw std::invalid_argument(std::string("DEM state: array '") + name + "' has " +
                                std::to_string(got) + " values, expected " + std::to_string(want));
}

template <class T>
H5::PredType h5_type();
template <>
H5::PredType h5_type<double>() { return H5::PredType::NATIVE_DOUBLE; }
template <>
H5::PredType h5_type<std::uint64_t>() { return H5::PredType::NATIVE_UINT64; }
template <>
H5::PredType h5_type<std::int32_t>() { return H5::PredType::NATIVE_INT32; }

template <class T>
void write_array(H5::Group& g, const std::string& name, const T* data, std::size_t rows,
                 std::size_t cols) {
  hsize_t dims[2] = {rows, cols};
  H5::DataSpace space(cols == 0 ? 1 : 2, dims);
  H5::DataSet ds = g.createDataSet(name, h5_type<T>(), space);
  if (rows > 0) ds.write(data, h5_type<T>());
}

template <class T>
std::vector<T> read_array(const H5::Group& g, const std::string& name, const std::string& file,
                          std::size_t cols) {
  if (!g.nameExists(name))
    throw std::runtime_error(file + ": missing dataset '" + name + "'");
  H5::DataSet ds = g.openDataSet(name);
  H5::DataSpace space = ds.getSpace();
  const int rank = space.getSimpleExtentNdims();
  hsize_t dims[2] = {0, 0};
  space.getSimpleExtentDims(dims);
  const std::size_t want_rank = cols == 0 ? 1 : 2;
  if (static_cast<std::size_t>(rank) != want_rank || (cols != 0 && dims[1] != cols))
    throw std::runtime_error(file + ": dataset '" + name + "' has the wrong shape (expected " +
                             (cols == 0 ? std::string("1-D") : "N×" + std::to_string(cols)) + ")");
  std::vector<T> out(dims[0] * (cols == 0 ? 1 : cols));
  if (!out.empty()) ds.read(out.data(), h5_type<T>());
  return out;
}

template <class T>
void write_attr(H5::H5Object& obj, const std::string& name, const T& v) {
  H5::Attribute a = obj.createAttribute(name, h5_type<T>(), H5::DataSpace());
  a.write(h5_type<T>(), &v);
}

void write_text_attr(H5::H5Object& obj, const std::string& name, const std::string& v) {
  H5::StrType t(H5::PredType::C_S1, v.empty() ? 1 : v.size());
  H5::Attribute a = obj.createAttribute(name, t, H5::DataSpace());
  a.write(t, v);
}

template <class T>
T read_attr(const H5::H5Object& obj, const std::string& name, const std::string& file) {
  if (!obj.attrExists(name)) throw std::runtime_error(file + ": missing attribute '" + name + "'");
  T v{};
  obj.openAttribute(name).read(h5_type<T>(), &v);
  return v;
}

std::string read_text_attr(const H5::H5Object& obj, const std::string& name,
                           const std::string& file) {
  if (!obj.attrExists(name)) throw std::runtime_error(file + ": missing attribute '" + name + "'");
  H5::Attribute a = obj.openAttribute(name);
  std::string v;
  a.read(a.getStrType(), v);
  return v;
}

void write_text_dataset(H5::Group& g, const std::string& name, const std::string& v) {
  H5::StrType t(H5::PredType::C_S1, v.empty() ? 1 : v.size());
  H5::DataSet ds = g.createDataSet(name, t, H5::DataSpace());
  ds.write(v, t);
}

std::string read_text_dataset(const H5::Group& g, const std::string& name) {
  H5::DataSet ds = g.openDataSet(name);
  std::string v;
  ds.read(v, ds.getStrType());
  return v;
}

std::vector<std::string> member_names(const H5::Group& g) {
  std::vector<std::string> names;
  for (hsize_t k = 0; k < g.getNumObjs(); ++k) names.push_back(g.getObjnameByIdx(k));
  return names;
}

}  // namespace

void DemState::check_shapes() const {
  const std::size_t n = particles(), m = contacts();
  check_len("position_m", position_m.size(), 3 * n);
  check_len("velocity_m_s", velocity_m_s.size(), 3 * n);
  check_len("spin_rad_s", spin_rad_s.size(), 3 * n);
  check_len("density_kg_m3", density_kg_m3.size(), n);
  check_len("E_Pa", E_Pa.size(), n, true);
  check_len("poisson", poisson.size(), n, true);
  check_len("mu", mu.size(), n, true);
  check_len("contact_j", contact_j.size(), m);
  check_len("contact_image", contact_image.size(), 3 * m);
  check_len("contact_tangential_m", contact_tangential_m.size(), 3 * m);
}

void write_dem_state(const std::string& path, const DemState& s) {
  s.check_shapes();
  H5::Exception::dontPrint();
  try {
    // Write to a sibling temporary and rename, so that an interrupted checkpoint never
    // leaves a truncated file where the previous good one was.
    const std::string tmp = path + ".tmp";
    {
      H5::H5File f(tmp, H5F_ACC_TRUNC);
      write_text_attr(f, "format", kFormat);
      write_attr<std::int32_t>(f, "version", kVersion);
      write_attr<std::uint64_t>(f, "step", s.step);
      write_attr<double>(f, "time_s", s.time_s);
      write_attr<double>(f, "dt_s", s.dt_s);
      write_attr<std::uint64_t>(f, "seed", s.seed);
      write_text_attr(f, "rng_state", s.rng_state);
      const std::size_t n = s.particles(), m = s.contacts();
      H5::Group p = f.createGroup("particles");
      write_array(p, "position", s.position_m.data(), n, 3);
      write_array(p, "velocity", s.velocity_m_s.data(), n, 3);
      write_array(p, "spin", s.spin_rad_s.data(), n, 3);
      write_array(p, "radius", s.radius_m.data(), n, 0);
      write_array(p, "density", s.density_kg_m3.data(), n, 0);
      if (!s.E_Pa.empty()) write_array(p, "E", s.E_Pa.data(), n, 0);
      if (!s.poisson.empty()) write_array(p, "poisson", s.poisson.data(), n, 0);
      if (!s.mu.empty()) write_array(p, "mu", s.mu.data(), n, 0);
      H5::Group c = f.createGroup("cell");
      write_array(c, "h", s.cell_m.data(), 3, 3);
      write_array(c, "origin", s.cell_origin_m.data(), 3, 0);
      write_array(c, "strain_rate", s.strain_rate_1_s.data(), 3, 3);
      H5::Group k = f.createGroup("contacts");
      write_array(k, "i", s.contact_i.data(), m, 0);
      write_array(k, "j", s.contact_j.data(), m, 0);
      write_array(k, "image", s.contact_image.data(), m, 3);
      write_array(k, "tangential", s.contact_tangential_m.data(), m, 3);
      H5::Group e = f.createGroup("extra");
      for (const auto& [name, v] : s.extra_arrays) write_array(e, name, v.data(), v.size(), 0);
      H5::Group r = f.createGroup("run");
      for (const auto& [name, v] : s.run) write_attr<double>(r, name, v);
      H5::Group t = f.createGroup("text");
      for (const auto& [name, v] : s.text) write_text_dataset(t, name, v);
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0)
      throw std::runtime_error(path + ": cannot rename the temporary " + tmp + " onto it");
  } catch (const H5::Exception& e) {
    throw std::runtime_error(path + ": HDF5 write failed in " + e.getFuncName() + ": " +
                             e.getDetailMsg());
  }
}

DemState read_dem_state(const std::string& path) {
  H5::Exception::dontPrint();
  DemState s;
  try {
    H5::H5File f(path, H5F_ACC_RDONLY);
    const std::string format = read_text_attr(f, "format", path);
    if (format != kFormat)
      throw std::runtime_error(path + ": attribute 'format' is '" + format + "', expected '" +
                               kFormat + "'");
    const auto version = read_attr<std::int32_t>(f, "version", path);
    if (version != kVersion)
      throw std::runtime_error(path + ": version " + std::to_string(version) +
                               " is not supported (expected " + std::to_string(kVersion) + ")");
    s.step = read_attr<std::uint64_t>(f, "step", path);
    s.time_s = read_attr<double>(f, "time_s", path);
    s.dt_s = read_attr<double>(f, "dt_s", path);
    s.seed = read_attr<std::uint64_t>(f, "seed", path);
    s.rng_state = read_text_attr(f, "rng_state", path);
    const H5::Group p = f.openGroup("particles");
    s.position_m = read_array<double>(p, "position", path, 3);
    s.velocity_m_s = read_array<double>(p, "velocity", path, 3);
    s.spin_rad_s = read_array<double>(p, "spin", path, 3);
    s.radius_m = read_array<double>(p, "radius", path, 0);
    s.density_kg_m3 = read_array<double>(p, "density", path, 0);
    if (p.nameExists("E")) s.E_Pa = read_array<double>(p, "E", path, 0);
    if (p.nameExists("poisson")) s.poisson = read_array<double>(p, "poisson", path, 0);
    if (p.nameExists("mu")) s.mu = read_array<double>(p, "mu", path, 0);
    const H5::Group c = f.openGroup("cell");
    const auto h = read_array<double>(c, "h", path, 3);
    const auto o = read_array<double>(c, "origin", path, 0);
    const auto L = read_array<double>(c, "strain_rate", path, 3);
    if (h.size() != 9 || o.size() != 3 || L.size() != 9)
      throw std::runtime_error(path + ": /cell arrays must be 3×3 (h, strain_rate) and 3 (origin)");
    std::copy(h.begin(), h.end(), s.cell_m.begin());
    std::copy(o.begin(), o.end(), s.cell_origin_m.begin());
    std::copy(L.begin(), L.end(), s.strain_rate_1_s.begin());
    const H5::Group k = f.openGroup("contacts");
    s.contact_i = read_array<std::uint64_t>(k, "i", path, 0);
    s.contact_j = read_array<std::uint64_t>(k, "j", path, 0);
    s.contact_image = read_array<std::int32_t>(k, "image", path, 3);
    s.contact_tangential_m = read_array<double>(k, "tangential", path, 3);
    const H5::Group e = f.openGroup("extra");
    for (const auto& name : member_names(e)) s.extra_arrays[name] = read_array<double>(e, name, path, 0);
    const H5::Group r = f.openGroup("run");
    for (int a = 0; a < r.getNumAttrs(); ++a) {
      H5::Attribute attr = r.openAttribute(static_cast<unsigned>(a));
      double v = 0;
      attr.read(H5::PredType::NATIVE_DOUBLE, &v);
      s.run[attr.getName()] = v;
    }
    const H5::Group t = f.openGroup("text");
    for (const auto& name : member_names(t)) s.text[name] = read_text_dataset(t, name);
  } catch (const H5::Exception& e) {
    throw std::runtime_error(path + ": cannot read a DEM state (" + e.getFuncName() + ": " +
                             e.getDetailMsg() + ")");
  }
  try {
    s.check_shapes();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  return s;
}

}  // namespace graincal::formats
