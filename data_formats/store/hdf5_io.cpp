#include "data_formats/store/hdf5_io.hpp"

#include <algorithm>

#include "data_formats/store/store_error.hpp"

namespace graincal::store::h5 {

namespace {

H5::StrType utf8_string() {
  H5::StrType type(H5::PredType::C_S1, H5T_VARIABLE);
  type.setCset(H5T_CSET_UTF8);
  return type;
}

// Adopts a C handle into the C++ wrapper (which takes its own reference).
H5::Group adopt_group(hid_t id) {
  if (id < 0) throw H5::GroupIException("create_group", "H5Gcreate2 failed");
  H5::Group group(id);
  H5Gclose(id);
  return group;
}

void remove_attr_if_present(const H5::H5Object& object, const std::string& name) {
  if (object.attrExists(name)) object.removeAttr(name);
}

}  // namespace

void silence_error_stack() { H5::Exception::dontPrint(); }

std::string innermost_error() {
  std::string text;
  auto keep_last = [](unsigned, const H5E_error2_t* entry, void* out) -> herr_t {
    if (entry->desc) *static_cast<std::string*>(out) = entry->desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, keep_last, &text);
  return text;
}

H5::FileAccPropList file_access() {
  H5::FileAccPropList access;
  // Lower bound "earliest": each object gets the oldest header format that holds its features.
  // With a 1.8 lower bound the root group (made with the file, from a default group creation
  // list: HDF5 1.10 ignores track_times on the file creation list) gets a v2 header with
  // four timestamps, and stores written a second apart differ in those bytes.
  access.setLibverBounds(H5F_LIBVER_EARLIEST, H5F_LIBVER_LATEST);
  access.setFcloseDegree(H5F_CLOSE_STRONG);
  return access;
}

H5::FileCreatPropList file_creation() {
  H5::FileCreatPropList creation;
  // Replaced documents and the rewritten index free space; keep track of it in the
  // file so the next transaction reuses it instead of growing the store.
  creation.setFileSpaceStrategy(H5F_FSPACE_STRATEGY_FSM_AGGR, true, 1);
  return creation;
}

std::vector<std::string> split_path(std::string_view path) {
  if (path.empty() || path.front() != '/')
    throw StoreError("store path '" + std::string(path) + "' must be absolute (start with '/')");
  std::vector<std::string> components;
  std::size_t begin = 1;
  while (begin <= path.size()) {
    std::size_t end = path.find('/', begin);
    if (end == std::string_view::npos) end = path.size();
    std::string part(path.substr(begin, end - begin));
    if (part.empty()) {
      if (end == path.size() && begin == path.size()) break;  // "/" or a trailing slash
      throw StoreError("store path '" + std::string(path) + "' has an empty component");
    }
    if (part == "." || part == "..")
      throw StoreError("store path '" + std::string(path) + "' may not contain '" + part + "'");
    components.push_back(std::move(part));
    begin = end + 1;
  }
  return components;
}

bool has_link(const H5::Group& group, const std::string& name) {
  return H5Lexists(group.getId(), name.c_str(), H5P_DEFAULT) > 0;
}

H5::Group create_group(const H5::Group& parent, const std::string& name) {
  hid_t creation = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(creation, false);
  H5Pset_attr_creation_order(creation, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
  H5Pset_link_creation_order(creation, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
  hid_t id = H5Gcreate2(parent.getId(), name.c_str(), H5P_DEFAULT, creation, H5P_DEFAULT);
  H5Pclose(creation);
  return adopt_group(id);
}

// H5::Group has no (non-deprecated) assignment, so a walk re-seats a std::optional.
H5::Group require_group(const H5::Group& root, const std::vector<std::string>& components) {
  std::optional<H5::Group> group(root);
  for (const auto& name : components) {
    H5::Group next = has_link(*group, name) ? group->openGroup(name) : create_group(*group, name);
    group.reset();
    group.emplace(next);
  }
  return *group;
}

std::optional<H5::Group> find_group(const H5::Group& root, const std::vector<std::string>& components) {
  std::optional<H5::Group> group(root);
  for (const auto& name : components) {
    if (!has_link(*group, name)) return std::nullopt;
    H5::Group next = group->openGroup(name);
    group.reset();
    group.emplace(next);
  }
  return group;
}

void write_string_attr(const H5::H5Object& object, const std::string& name, std::string_view value) {
  remove_attr_if_present(object, name);
  H5::StrType type = utf8_string();
  H5::Attribute attribute = object.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  attribute.write(type, std::string(value));
}

std::optional<std::string> read_string_attr(const H5::H5Object& object, const std::string& name) {
  if (!object.attrExists(name)) return std::nullopt;
  H5::Attribute attribute = object.openAttribute(name);
  if (attribute.getTypeClass() != H5T_STRING)
    throw StoreError("attribute '" + name + "' is not text");
  std::string value;
  attribute.read(attribute.getStrType(), value);
  return value;
}

void write_double_attr(const H5::H5Object& object, const std::string& name, double value) {
  remove_attr_if_present(object, name);
  H5::Attribute attribute =
      object.createAttribute(name, H5::PredType::IEEE_F64LE, H5::DataSpace(H5S_SCALAR));
  attribute.write(H5::PredType::NATIVE_DOUBLE, &value);
}

std::optional<double> read_double_attr(const H5::H5Object& object, const std::string& name) {
  if (!object.attrExists(name)) return std::nullopt;
  H5::Attribute attribute = object.openAttribute(name);
  if (attribute.getTypeClass() != H5T_FLOAT)
    throw StoreError("attribute '" + name + "' is not a floating-point number");
  double value = 0;
  attribute.read(H5::PredType::NATIVE_DOUBLE, &value);
  return value;
}

void write_int_attr(const H5::H5Object& object, const std::string& name, long long value) {
  remove_attr_if_present(object, name);
  H5::Attribute attribute =
      object.createAttribute(name, H5::PredType::STD_I64LE, H5::DataSpace(H5S_SCALAR));
  attribute.write(H5::PredType::NATIVE_LLONG, &value);
}

std::optional<long long> read_int_attr(const H5::H5Object& object, const std::string& name) {
  if (!object.attrExists(name)) return std::nullopt;
  H5::Attribute attribute = object.openAttribute(name);
  if (attribute.getTypeClass() != H5T_INTEGER)
    throw StoreError("attribute '" + name + "' is not an integer");
  long long value = 0;
  attribute.read(H5::PredType::NATIVE_LLONG, &value);
  return value;
}

std::vector<std::string> attr_names(const H5::H5Object& object) {
  std::vector<std::string> names;
  const hsize_t count = static_cast<hsize_t>(object.getNumAttrs());
  for (hsize_t i = 0; i < count; ++i) {
    ssize_t size = H5Aget_name_by_idx(object.getId(), ".", H5_INDEX_CRT_ORDER, H5_ITER_INC, i,
                                      nullptr, 0, H5P_DEFAULT);
    if (size < 0) throw StoreError("cannot read an attribute name");
    std::string name(static_cast<std::size_t>(size), '\0');
    H5Aget_name_by_idx(object.getId(), ".", H5_INDEX_CRT_ORDER, H5_ITER_INC, i, name.data(),
                       name.size() + 1, H5P_DEFAULT);
    names.push_back(std::move(name));
  }
  return names;
}

H5::DSetCreatPropList dataset_creation() {
  H5::DSetCreatPropList creation;
  H5Pset_obj_track_times(creation.getId(), false);
  H5Pset_attr_creation_order(creation.getId(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
  return creation;
}

H5::DSetCreatPropList checksummed_creation(hsize_t count, hsize_t chunk_elements) {
  H5::DSetCreatPropList creation = dataset_creation();
  if (count == 0) return creation;
  const hsize_t chunk = std::min(count, chunk_elements);
  creation.setChunk(1, &chunk);
  creation.setFletcher32();
  return creation;
}

void write_array(const H5::Group& group, const std::string& name, std::span<const double> values,
                 std::string_view units) {
  if (has_link(group, name)) group.unlink(name);
  const hsize_t size = values.size();
  H5::DataSpace space(1, &size);
  // 16 Ki doubles (128 KiB) a chunk: one checksum per chunk, and HDF5's default 1 MiB
  // chunk cache holds several.
  H5::DataSet dataset =
      group.createDataSet(name, H5::PredType::IEEE_F64LE, space, checksummed_creation(size, 16384));
  if (!values.empty()) dataset.write(values.data(), H5::PredType::NATIVE_DOUBLE);
  if (!units.empty()) write_string_attr(dataset, "units", units);
}

std::vector<double> read_array(const H5::DataSet& dataset) {
  H5::DataSpace space = dataset.getSpace();
  if (dataset.getTypeClass() != H5T_FLOAT || space.getSimpleExtentNdims() != 1)
    throw StoreError("dataset " + dataset.getObjName() + " is not a 1-D floating-point array");
  std::vector<double> values(static_cast<std::size_t>(space.getSimpleExtentNpoints()));
  if (values.empty()) return values;
  try {
    dataset.read(values.data(), H5::PredType::NATIVE_DOUBLE);
  } catch (const H5::Exception&) {
    const std::string cause = innermost_error();  // first: getObjName clears the stack
    throw StoreError("cannot read " + dataset.getObjName() + ": " + cause + " (the store is damaged)");
  }
  return values;
}

void write_text(const H5::Group& group, const std::string& name, std::string_view text) {
  if (has_link(group, name)) group.unlink(name);
  H5::StrType type = utf8_string();
  H5::DataSet dataset =
      group.createDataSet(name, type, H5::DataSpace(H5S_SCALAR), dataset_creation());
  dataset.write(std::string(text), type);
}

std::string read_text(const H5::DataSet& dataset) {
  if (dataset.getTypeClass() != H5T_STRING || dataset.getSpace().getSimpleExtentNdims() != 0)
    throw StoreError("dataset " + dataset.getObjName() + " is not a text document");
  std::string text;
  dataset.read(text, dataset.getStrType());
  return text;
}

}  // namespace graincal::store::h5
