#include "data_formats/store/store.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <map>
#include <set>

#include "data_formats/hash/sha256.hpp"
#include "data_formats/store/atomic_file.hpp"
#include "data_formats/store/content_hash.hpp"
#include "data_formats/store/hdf5_io.hpp"

namespace graincal::store {
namespace fs = std::filesystem;

struct OpenFile {
  std::optional<H5::H5File> file;  // optional: H5File has no non-deprecated assignment
  std::vector<LogEntry> index;
  H5::Group root() const { return file->openGroup("/"); }
};

namespace {

constexpr const char* kFormatAttr = "graincal_store_format";
constexpr const char* kContentHashAttr = "content_sha256";  // on /logs/<sha>
constexpr const char* kTextHashAttr = "text_sha256";        // on each document

// The five sampled channels, in the order they are written.
struct Channel {
  const char* name;
  const char* units;
  std::vector<double> ApparatusLog::*member;
};
constexpr std::array<Channel, 5> kChannels{{
    {"time_s", "s", &ApparatusLog::time_s},
    {"normal_disp_m", "m", &ApparatusLog::normal_disp_m},
    {"normal_force_N", "N", &ApparatusLog::normal_force_N},
    {"tangential_disp_m", "m", &ApparatusLog::tangential_disp_m},
    {"tangential_force_N", "N", &ApparatusLog::tangential_force_N},
}};

struct OptionalNumber {
  const char* name;
  std::optional<double> ApparatusLog::*member;
};
constexpr std::array<OptionalNumber, 4> kOptionalNumbers{{
    {"radius1_m", &ApparatusLog::radius1_m},
    {"radius2_m", &ApparatusLog::radius2_m},
    {"poisson", &ApparatusLog::poisson},
    {"normal_force_setpoint_N", &ApparatusLog::normal_force_setpoint_N},
}};

// One row of /logs/<sha>/phases.
struct PhaseRecord {
  char kind[16];
  std::uint64_t begin;
  std::uint64_t end;
  std::int32_t direction;
};

H5::CompType phase_type() {
  H5::CompType type(sizeof(PhaseRecord));
  H5::StrType kind(H5::PredType::C_S1, sizeof(PhaseRecord::kind));
  kind.setStrpad(H5T_STR_NULLTERM);
  type.insertMember("kind", HOFFSET(PhaseRecord, kind), kind);
  type.insertMember("begin", HOFFSET(PhaseRecord, begin), H5::PredType::NATIVE_UINT64);
  type.insertMember("end", HOFFSET(PhaseRecord, end), H5::PredType::NATIVE_UINT64);
  type.insertMember("direction", HOFFSET(PhaseRecord, direction), H5::PredType::NATIVE_INT32);
  return type;
}

// One row of /index; strings are variable-length UTF-8.
struct IndexRecord {
  const char* sha256;
  const char* source_name;
  const char* test;
  const char* specimen;
  std::uint64_t rows;
};

H5::CompType index_type() {
  H5::CompType type(sizeof(IndexRecord));
  H5::StrType text(H5::PredType::C_S1, H5T_VARIABLE);
  text.setCset(H5T_CSET_UTF8);
  type.insertMember("sha256", HOFFSET(IndexRecord, sha256), text);
  type.insertMember("source_name", HOFFSET(IndexRecord, source_name), text);
  type.insertMember("test", HOFFSET(IndexRecord, test), text);
  type.insertMember("specimen", HOFFSET(IndexRecord, specimen), text);
  type.insertMember("rows", HOFFSET(IndexRecord, rows), H5::PredType::NATIVE_UINT64);
  return type;
}

TestKind test_kind_from(const std::string& text) {
  for (TestKind kind : {TestKind::normal, TestKind::tangential, TestKind::combined})
    if (text == to_string(kind)) return kind;
  throw StoreError("unknown test kind '" + text + "'");
}

PhaseKind phase_kind_from(const std::string& text) {
  for (PhaseKind kind : {PhaseKind::approach, PhaseKind::load, PhaseKind::hold, PhaseKind::unload,
                         PhaseKind::shear, PhaseKind::unclassified})
    if (text == to_string(kind)) return kind;
  throw StoreError("unknown phase kind '" + text + "'");
}

bool is_sha256(std::string_view text) {
  return text.size() == 64 && std::all_of(text.begin(), text.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

void check_component(std::string_view what, std::string_view name) {
  if (name.empty() || name == "." || name == ".." || name.find('/') != std::string_view::npos)
    throw StoreError(std::string(what) + " '" + std::string(name) +
                     "' must be one non-empty path component (no '/')");
}

// Groups the generic result API may not write: their layout belongs to the store.
void check_writable(const std::vector<std::string>& components, std::string_view path) {
  if (!components.empty() &&
      (components[0] == "logs" || components[0] == "index" || components[0] == "stages"))
    throw StoreError("store path '" + std::string(path) + "' is reserved (/logs, /index, /stages)");
}

const LogEntry* find_entry(const std::vector<LogEntry>& index, std::string_view sha256) {
  for (const auto& entry : index)
    if (entry.sha256 == sha256) return &entry;
  return nullptr;
}

// How messages name a stored log: by the file it was imported from and its group.
std::string describe_log(const LogEntry& entry) {
  return "log " + entry.source_name + " (/logs/" + entry.sha256 + ")";
}

std::string describe(const H5::Exception& e) {
  return "HDF5 error in " + e.getFuncName() + ": " + e.getDetailMsg();
}

std::map<std::string, std::string> read_metadata(const H5::Group& log_group) {
  std::map<std::string, std::string> metadata;
  H5::Group group = log_group.openGroup("metadata");
  for (const auto& key : h5::attr_names(group)) metadata[key] = *h5::read_string_attr(group, key);
  return metadata;
}

// A result's "metadata" object as the log's key -> text map (non-text values as JSON).
std::map<std::string, std::string> metadata_of(const nlohmann::json& object) {
  std::map<std::string, std::string> metadata;
  for (const auto& [key, value] : object.items())
    metadata[key] = value.is_string() ? value.get<std::string>() : value.dump();
  return metadata;
}

std::string quoted(const std::map<std::string, std::string>& metadata, const std::string& key) {
  const auto found = metadata.find(key);
  return found == metadata.end() ? "(absent)" : "'" + found->second + "'";
}

// "radius1_mm is '0.72' in the store, '0.5' in this import; ..." for every key whose value
// differs; empty when the two agree.
std::string metadata_differences(const std::map<std::string, std::string>& stored,
                                 const std::map<std::string, std::string>& given, const std::string& given_where) {
  std::set<std::string> keys;
  for (const auto& [key, value] : stored) keys.insert(key);
  for (const auto& [key, value] : given) keys.insert(key);
  std::string text;
  for (const auto& key : keys) {
    if (quoted(stored, key) == quoted(given, key)) continue;
    text += (text.empty() ? "" : "; ") + key + " is " + quoted(stored, key) + " in the store, " +
            quoted(given, key) + " " + given_where;
  }
  return text;
}

// A document's text, checked against its text_sha256 when it has one (older stores do not).
std::string checked_text(const H5::DataSet& dataset) {
  std::string text = h5::read_text(dataset);
  const auto recorded = h5::read_string_attr(dataset, kTextHashAttr);
  if (recorded && *recorded != sha256_hex(text))
    throw StoreError("its text does not match its " + std::string(kTextHashAttr) + " (the store is damaged)");
  return text;
}

std::vector<LogEntry> read_index(const H5::Group& root) {
  std::vector<LogEntry> entries;
  if (!h5::has_link(root, "index")) return entries;
  H5::DataSet dataset = root.openDataSet("index");
  H5::DataSpace space = dataset.getSpace();
  const auto count = static_cast<std::size_t>(space.getSimpleExtentNpoints());
  if (count == 0) return entries;
  std::vector<IndexRecord> records(count);
  H5::CompType type = index_type();
  dataset.read(records.data(), type);
  for (const auto& record : records) {
    LogEntry entry;
    entry.sha256 = record.sha256 ? record.sha256 : "";
    entry.source_name = record.source_name ? record.source_name : "";
    entry.test = test_kind_from(record.test ? record.test : "");
    entry.specimen = record.specimen ? record.specimen : "";
    entry.rows = static_cast<std::size_t>(record.rows);
    entries.push_back(std::move(entry));
  }
  H5Dvlen_reclaim(type.getId(), space.getId(), H5P_DEFAULT, records.data());
  return entries;
}

void write_index(const H5::Group& root, const std::vector<LogEntry>& entries) {
  if (h5::has_link(root, "index")) root.unlink("index");
  std::vector<std::string> tests;
  for (const auto& entry : entries) tests.emplace_back(to_string(entry.test));
  std::vector<IndexRecord> records;
  for (std::size_t i = 0; i < entries.size(); ++i)
    records.push_back({entries[i].sha256.c_str(), entries[i].source_name.c_str(), tests[i].c_str(),
                       entries[i].specimen.c_str(), entries[i].rows});
  const hsize_t size = records.size();
  H5::CompType type = index_type();
  H5::DataSet dataset =
      root.createDataSet("index", type, H5::DataSpace(1, &size), h5::dataset_creation());
  if (!records.empty()) dataset.write(records.data(), type);
}

// Whether group_path/name already holds exactly this JSON text (a scalar string dataset
// with content_type application/json); anything unreadable counts as different.
bool same_document(const H5::Group& root, const std::vector<std::string>& components, const std::string& name,
                   const std::string& text) {
  try {
    auto group = h5::find_group(root, components);
    if (!group || !h5::has_link(*group, name)) return false;
    H5::DataSet dataset = group->openDataSet(name);
    return dataset.getTypeClass() == H5T_STRING && dataset.getSpace().getSimpleExtentNdims() == 0 &&
           h5::read_string_attr(dataset, "content_type") == std::optional<std::string>("application/json") &&
           h5::read_text(dataset) == text;
  } catch (...) {
    return false;
  }
}

// Whether the group's text attribute `key` already equals value.
bool same_text_attr(const H5::Group& root, const std::vector<std::string>& components, const std::string& key,
                    std::string_view value) {
  try {
    auto group = h5::find_group(root, components);
    if (!group) return false;
    const auto existing = h5::read_string_attr(*group, key);
    return existing && *existing == value;
  } catch (...) {
    return false;
  }
}

// Runs `body`, turning HDF5's exceptions into a StoreError that names the store.
template <class Body>
auto guarded(const fs::path& path, std::string_view doing, Body&& body) -> decltype(body()) {
  try {
    return body();
  } catch (const StoreError& e) {
    throw StoreError(path.string() + ": " + std::string(doing) + ": " + e.what());
  } catch (const H5::Exception& e) {
    throw StoreError(path.string() + ": " + std::string(doing) + ": HDF5 error in " +
                     e.getFuncName() + ": " + e.getDetailMsg());
  }
}

// Opens `file` (the store itself, or a transaction's copy of it) and checks it is a
// store this version reads; messages name `shown` (what the user passed).
std::unique_ptr<OpenFile> open_checked(const fs::path& file, const fs::path& shown, unsigned flags) {
  h5::silence_error_stack();
  std::error_code ec;
  if (!fs::exists(file, ec)) throw StoreError(shown.string() + ": no such store file");
  if (H5Fis_hdf5(file.c_str()) <= 0)
    throw StoreError(shown.string() +
                     ": not an HDF5 file (a GrainCal store is the HDF5 file `graincal import` writes)");
  auto open = std::make_unique<OpenFile>();
  try {
    open->file.emplace(file.string(), flags, H5::FileCreatPropList::DEFAULT, h5::file_access());
  } catch (const H5::Exception& e) {
    throw StoreError(shown.string() + ": cannot open as HDF5 (damaged or truncated?): " +
                     e.getDetailMsg());
  }
  return guarded(shown, "reading the store", [&] {
    H5::Group root = open->root();
    auto format = h5::read_int_attr(root, kFormatAttr);
    if (!format)
      throw StoreError("an HDF5 file but not a GrainCal store (no " + std::string(kFormatAttr) +
                       " attribute on /)");
    if (*format > kStoreFormat)
      throw StoreError("store format " + std::to_string(*format) +
                       " is newer than this GrainCal reads (" + std::to_string(kStoreFormat) + ")");
    open->index = read_index(root);
    return std::move(open);
  });
}

void read_attributes(const H5::Group& group, ApparatusLog& log) {
  log.test = test_kind_from(h5::read_string_attr(group, "test").value_or(""));
  log.specimen = h5::read_string_attr(group, "specimen").value_or("");
  log.material = h5::read_string_attr(group, "material").value_or("");
  for (const auto& number : kOptionalNumbers) log.*number.member = h5::read_double_attr(group, number.name);
  log.phases_from_column = h5::read_int_attr(group, "phases_from_column").value_or(0) != 0;
  log.metadata = read_metadata(group);
}

void read_provenance(const H5::Group& group, ApparatusLog& log) {
  H5::Group provenance = group.openGroup("provenance");
  log.source_path = h5::read_string_attr(provenance, "source_path").value_or("");
  log.source_sha256 = h5::read_string_attr(provenance, "source_sha256").value_or("");
  log.header_line = static_cast<std::size_t>(h5::read_int_attr(provenance, "header_line").value_or(0));
  const auto origins = nlohmann::json::parse(h5::read_string_attr(provenance, "metadata_origin").value_or("{}"));
  for (const auto& [key, origin] : origins.items())
    log.metadata_origin[key] = {origin.at("file").get<std::string>(), origin.at("line").get<std::size_t>(),
                                origin.at("column").get<std::size_t>()};
}

std::vector<Phase> read_phases(const H5::DataSet& dataset) {
  std::vector<PhaseRecord> records(static_cast<std::size_t>(dataset.getSpace().getSimpleExtentNpoints()));
  const H5::CompType type = phase_type();  // outside the try: closing it would clear the error stack
  if (!records.empty()) {
    try {
      dataset.read(records.data(), type);
    } catch (const H5::Exception&) {
      throw StoreError("cannot read phases: " + h5::innermost_error() + " (the store is damaged)");
    }
  }
  std::vector<Phase> phases;
  for (const auto& record : records) {
    std::string kind(record.kind, strnlen(record.kind, sizeof(record.kind)));
    phases.push_back({phase_kind_from(kind), static_cast<std::size_t>(record.begin),
                      static_cast<std::size_t>(record.end), record.direction});
  }
  return phases;
}

// The stored data must still hash to what put_log recorded: the store keeps arrays, not
// the file's bytes, so this is the check source_sha256 cannot be. Logs stored before
// content hashes have none; for them only HDF5's own checks apply.
void check_content(const H5::Group& group, const ApparatusLog& log) {
  const auto recorded = h5::read_string_attr(group, kContentHashAttr);
  if (!recorded) return;
  const std::string actual = log_content_sha256(log);
  if (actual != *recorded)
    throw StoreError("its data do not match their " + std::string(kContentHashAttr) + " (recorded " + *recorded +
                     ", now " + actual + "): the store is damaged");
}

// Reads /logs/<sha> and checks it; throws StoreError or H5::Exception, unprefixed.
ApparatusLog read_log_group(const H5::Group& root, const LogEntry& entry) {
  H5::Group group = root.openGroup("logs").openGroup(entry.sha256);
  ApparatusLog log;
  read_attributes(group, log);
  read_provenance(group, log);
  for (const auto& channel : kChannels) log.*channel.member = h5::read_array(group.openDataSet(channel.name));
  log.phases = read_phases(group.openDataSet("phases"));
  check_content(group, log);
  return log;
}

LogCheck check_log(const H5::Group& root, const LogEntry& entry) {
  LogCheck check{entry, "", true};
  try {
    check.hashed = root.openGroup("logs").openGroup(entry.sha256).attrExists(kContentHashAttr);
    read_log_group(root, entry);
  } catch (const StoreError& e) {
    check.problem = e.what();
  } catch (const H5::Exception& e) {
    check.problem = describe(e);
  } catch (const std::exception& e) {  // e.g. provenance JSON that no longer parses
    check.problem = e.what();
  }
  return check;
}

// Reads one result dataset through its checks; a JSON document must also still parse.
void check_dataset(const H5::DataSet& dataset) {
  if (dataset.getTypeClass() == H5T_FLOAT) {
    h5::read_array(dataset);
  } else if (dataset.getTypeClass() == H5T_STRING) {
    const std::string text = checked_text(dataset);
    if (h5::read_string_attr(dataset, "content_type") == std::optional<std::string>("application/json") &&
        !nlohmann::json::accept(text))
      throw StoreError("its text is no longer JSON (the store is damaged)");
  }
}

// Every dataset outside /logs and /index (which check_log and open_checked read).
void check_results(const H5::Group& group, const std::string& where, std::vector<std::string>& problems) {
  for (hsize_t i = 0; i < group.getNumObjs(); ++i) {
    const std::string name = group.getObjnameByIdx(i);
    const std::string path = where + "/" + name;
    if (path == "/logs" || path == "/index") continue;
    try {
      const H5O_type_t type = group.childObjType(name);
      if (type == H5O_TYPE_GROUP) check_results(group.openGroup(name), path, problems);
      if (type == H5O_TYPE_DATASET) check_dataset(group.openDataSet(name));
    } catch (const H5::Exception& e) {
      problems.push_back(path + ": " + describe(e));
    } catch (const std::exception& e) {
      problems.push_back(path + ": " + e.what());
    }
  }
}

}  // namespace

// ---------------------------------------------------------------- reading

StoreView::StoreView() = default;
StoreView::~StoreView() = default;
StoreView::StoreView(StoreView&&) noexcept = default;

static const OpenFile& require_open(const std::unique_ptr<OpenFile>& file, const fs::path& path) {
  if (!file) throw StoreError(path.string() + ": the store is closed (transaction committed)");
  return *file;
}

std::vector<LogEntry> StoreView::list_logs() const { return require_open(file_, path_).index; }

bool StoreView::has_log(std::string_view sha256) const {
  const auto& index = require_open(file_, path_).index;
  return std::any_of(index.begin(), index.end(), [&](const LogEntry& e) { return e.sha256 == sha256; });
}

ApparatusLog StoreView::load_log(std::string_view sha256) const {
  const OpenFile& open = require_open(file_, path_);
  const LogEntry* entry = find_entry(open.index, sha256);
  if (!entry) throw StoreError(path_.string() + ": no log " + std::string(sha256) + " in the store");
  return guarded(path_, "reading " + describe_log(*entry), [&] { return read_log_group(open.root(), *entry); });
}

std::size_t VerifyReport::damaged_logs() const {
  return static_cast<std::size_t>(
      std::count_if(logs.begin(), logs.end(), [](const LogCheck& check) { return !check.problem.empty(); }));
}

VerifyReport StoreView::verify() const {
  const OpenFile& open = require_open(file_, path_);
  VerifyReport report;
  for (const auto& entry : open.index) report.logs.push_back(check_log(open.root(), entry));
  guarded(path_, "checking the results", [&] { check_results(open.root(), "", report.other_problems); });
  return report;
}

std::optional<nlohmann::json> StoreView::get_document(std::string_view group_path, std::string_view name) const {
  const OpenFile& open = require_open(file_, path_);
  check_component("document name", name);
  const std::string where = std::string(group_path) + "/" + std::string(name);
  return guarded(path_, "reading " + where, [&]() -> std::optional<nlohmann::json> {
    auto group = h5::find_group(open.root(), h5::split_path(group_path));
    if (!group || !h5::has_link(*group, std::string(name))) return std::nullopt;
    std::string text = checked_text(group->openDataSet(std::string(name)));
    try {
      return nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw StoreError(std::string("not JSON: ") + e.what());
    }
  });
}

std::optional<std::vector<double>> StoreView::get_array(std::string_view group_path, std::string_view name) const {
  const OpenFile& open = require_open(file_, path_);
  check_component("array name", name);
  const std::string where = std::string(group_path) + "/" + std::string(name);
  return guarded(path_, "reading " + where, [&]() -> std::optional<std::vector<double>> {
    auto group = h5::find_group(open.root(), h5::split_path(group_path));
    if (!group || !h5::has_link(*group, std::string(name))) return std::nullopt;
    return h5::read_array(group->openDataSet(std::string(name)));
  });
}

std::optional<std::string> StoreView::get_stage_hash(std::string_view stage, std::string_view key) const {
  const OpenFile& open = require_open(file_, path_);
  check_component("stage", stage);
  return guarded(path_, "reading /stages/" + std::string(stage), [&]() -> std::optional<std::string> {
    auto group = h5::find_group(open.root(), {"stages", std::string(stage)});
    if (!group) return std::nullopt;
    return h5::read_string_attr(*group, std::string(key));
  });
}

Store Store::open(const fs::path& path) {
  Store store;
  store.path_ = path;
  store.file_ = open_checked(path, path, H5F_ACC_RDONLY);
  return store;
}

// ---------------------------------------------------------------- writing

struct StoreTransaction::Pending {
  explicit Pending(const fs::path& path) : replacement(path) {}
  AtomicReplacement replacement;
};

StoreTransaction::StoreTransaction(const fs::path& path, TransactionOptions options)
    : options_(std::move(options)) {
  path_ = path;
  h5::silence_error_stack();
  pending_ = std::make_unique<Pending>(path);
  const fs::path& temporary = pending_->replacement.temporary();
  if (pending_->replacement.target_existed()) {
    file_ = open_checked(temporary, path, H5F_ACC_RDWR);
    try {
      check_logs_before_copying_forward();
    } catch (...) {
      file_.reset();  // close the copy before AtomicReplacement removes it
      pending_.reset();
      throw;
    }
  } else {
    file_ = std::make_unique<OpenFile>();
    guarded(path, "creating the store", [&] {
      file_->file.emplace(temporary.string(), H5F_ACC_TRUNC, h5::file_creation(), h5::file_access());
      H5::Group root = file_->root();
      h5::write_int_attr(root, kFormatAttr, kStoreFormat);
      h5::create_group(root, "logs");
    });
    changed_ = true;  // committing creates the (empty) store
  }
  step("copied");
}

StoreTransaction::~StoreTransaction() {
  // Close the HDF5 file before AtomicReplacement removes the uncommitted copy.
  file_.reset();
  pending_.reset();
}

const std::vector<fs::path>& StoreTransaction::removed_leftovers() const {
  return pending_->replacement.removed_leftovers();
}

// The copy is byte for byte the store: a log damaged there would be carried into every
// later version of the store. Reading each log checks its checksums and content hash.
void StoreTransaction::check_logs_before_copying_forward() const {
  for (const auto& entry : file_->index) {
    try {
      load_log(entry.sha256);
    } catch (const StoreError& e) {
      throw StoreError(std::string(e.what()) + "; nothing is written to a damaged store (`graincal store verify " +
                       path_.string() + "` lists every damaged log)");
    }
  }
}

// The same bytes again: the same log only if read with the same metadata into the same data.
void StoreTransaction::check_same_log(const ApparatusLog& log) const {
  const LogEntry& stored = *find_entry(file_->index, log.source_sha256);
  guarded(path_, log.source_path + " has the bytes of the stored " + describe_log(stored), [&] {
    H5::Group group = file_->root().openGroup("logs").openGroup(log.source_sha256);
    const std::string differences = metadata_differences(read_metadata(group), log.metadata, "in this import");
    if (!differences.empty())
      throw StoreError("other metadata: " + differences +
                       ". A log is its bytes and its metadata, and what the store holds for it was computed "
                       "with the stored values; the stored log is kept (import the corrected log into a new store)");
    const auto recorded = h5::read_string_attr(group, kContentHashAttr);
    if (recorded && *recorded != log_content_sha256(log))
      throw StoreError("the same metadata, but read into other data (other --column, --skip-lines or --encoding, "
                       "or another reader version); the stored log is kept");
  });
}

// A result names the metadata it was computed with; filing it under a stored log recorded
// with other metadata would pair numbers with inputs they did not come from.
void StoreTransaction::check_result_metadata(const std::vector<std::string>& components, std::string_view where,
                                             const nlohmann::json& document) const {
  if (!document.is_object() || !document.contains("metadata") || !document["metadata"].is_object()) return;
  for (const auto& component : components) {
    const LogEntry* entry = find_entry(file_->index, component);
    if (!entry) continue;
    const std::string differences = guarded(path_, "reading " + describe_log(*entry), [&] {
      return metadata_differences(read_metadata(file_->root().openGroup("logs").openGroup(component)),
                                  metadata_of(document["metadata"]), "in the result");
    });
    if (!differences.empty())
      throw StoreError(path_.string() + ": " + std::string(where) + " was computed with other metadata than the stored " +
                       describe_log(*entry) + ": " + differences +
                       "; not stored (compute it with the stored metadata, or import the log with the new metadata "
                       "into a new store)");
  }
}

void StoreTransaction::step(std::string_view point) const {
  if (options_.on_step) options_.on_step(point);
}

bool StoreTransaction::put_log(const ApparatusLog& log, std::string_view reader_version) {
  require_open(file_, path_);
  if (!is_sha256(log.source_sha256))
    throw StoreError(path_.string() + ": log " + log.source_path + " has source_sha256 '" +
                     log.source_sha256 + "'; expected 64 lowercase hex digits (the reader fills it)");
  if (has_log(log.source_sha256)) {
    check_same_log(log);
    return false;
  }
  for (const auto& channel : kChannels)
    if (!(log.*channel.member).empty() && (log.*channel.member).size() != log.rows())
      throw StoreError(path_.string() + ": log " + log.source_path + ": " + channel.name + " has " +
                       std::to_string((log.*channel.member).size()) + " samples; expected " +
                       std::to_string(log.rows()) + " (as time_s) or none");
  const std::string name = fs::path(log.source_path).filename().string();
  try {
    write_log_group(log, name, reader_version);
  } catch (...) {
    // No partial log: drop whatever of its group was written before the failure.
    try {
      H5::Group logs = file_->root().openGroup("logs");
      if (h5::has_link(logs, log.source_sha256)) logs.unlink(log.source_sha256);
    } catch (...) {
    }
    throw;
  }
  file_->index.push_back({log.source_sha256, name, log.test, log.specimen, log.rows()});
  changed_ = true;
  step("log-written");
  return true;
}

void StoreTransaction::write_log_group(const ApparatusLog& log, const std::string& name,
                                       std::string_view reader_version) {
  guarded(path_, "writing /logs/" + log.source_sha256, [&] {
    H5::Group logs = h5::require_group(file_->root(), {"logs"});
    H5::Group group = h5::create_group(logs, log.source_sha256);
    h5::write_string_attr(group, "test", to_string(log.test));
    h5::write_string_attr(group, "specimen", log.specimen);
    h5::write_string_attr(group, "material", log.material);
    for (const auto& number : kOptionalNumbers)
      if (const auto& value = log.*number.member) h5::write_double_attr(group, number.name, *value);
    h5::write_int_attr(group, "phases_from_column", log.phases_from_column ? 1 : 0);
    h5::write_string_attr(group, kContentHashAttr, log_content_sha256(log));

    H5::Group metadata = h5::create_group(group, "metadata");
    for (const auto& [key, value] : log.metadata) h5::write_string_attr(metadata, key, value);
    H5::Group provenance = h5::create_group(group, "provenance");
    h5::write_string_attr(provenance, "source_path", log.source_path);
    h5::write_string_attr(provenance, "source_name", name);
    h5::write_string_attr(provenance, "source_sha256", log.source_sha256);
    h5::write_string_attr(provenance, "reader_version", reader_version);
    h5::write_int_attr(provenance, "header_line", static_cast<long long>(log.header_line));
    nlohmann::json origins = nlohmann::json::object();
    for (const auto& [key, origin] : log.metadata_origin)
      origins[key] = {{"file", origin.file}, {"line", origin.line}, {"column", origin.column}};
    h5::write_string_attr(provenance, "metadata_origin", origins.dump());

    for (const auto& channel : kChannels)
      h5::write_array(group, channel.name, log.*channel.member, channel.units);

    std::vector<PhaseRecord> records;
    for (const auto& phase : log.phases) {
      PhaseRecord record{};
      std::strncpy(record.kind, to_string(phase.kind), sizeof(record.kind) - 1);
      record.begin = phase.begin;
      record.end = phase.end;
      record.direction = phase.direction;
      records.push_back(record);
    }
    const hsize_t size = records.size();
    H5::DataSet phases = group.createDataSet("phases", phase_type(), H5::DataSpace(1, &size),
                                             h5::checksummed_creation(size, 4096));
    if (!records.empty()) phases.write(records.data(), phase_type());
  });
}

void StoreTransaction::put_document(std::string_view group_path, std::string_view name,
                                    const nlohmann::json& document) {
  require_open(file_, path_);
  check_component("document name", name);
  auto components = h5::split_path(group_path);
  check_writable(components, group_path);
  check_result_metadata(components, std::string(group_path) + "/" + std::string(name), document);
  const std::string text = document.dump();
  const bool written = guarded(path_, "writing " + std::string(group_path) + "/" + std::string(name), [&] {
    // The same document already there: no write. HDF5 does not reuse the space of a
    // replaced dataset byte for byte, so rewriting equal text would still change the
    // file; skipping it keeps an identical rerun (graincal fit --store) byte-identical.
    if (same_document(file_->root(), components, std::string(name), text)) return false;
    H5::Group group = h5::require_group(file_->root(), components);
    h5::write_text(group, std::string(name), text);
    H5::DataSet dataset = group.openDataSet(std::string(name));
    h5::write_string_attr(dataset, "content_type", "application/json");
    // A scalar string cannot be chunked, so Fletcher32 cannot cover it; the hash does.
    h5::write_string_attr(dataset, kTextHashAttr, sha256_hex(text));
    return true;
  });
  changed_ = changed_ || written;
}

void StoreTransaction::put_array(std::string_view group_path, std::string_view name,
                                 std::span<const double> values, std::string_view units) {
  require_open(file_, path_);
  check_component("array name", name);
  auto components = h5::split_path(group_path);
  check_writable(components, group_path);
  guarded(path_, "writing " + std::string(group_path) + "/" + std::string(name), [&] {
    h5::write_array(h5::require_group(file_->root(), components), std::string(name), values, units);
  });
  changed_ = true;
}

void StoreTransaction::put_stage_hash(std::string_view stage, std::string_view key, std::string_view hash) {
  require_open(file_, path_);
  check_component("stage", stage);
  if (key.empty()) throw StoreError(path_.string() + ": a stage hash needs a non-empty key");
  const bool written = guarded(path_, "writing /stages/" + std::string(stage), [&] {
    // An equal hash already recorded: no write (see put_document).
    if (same_text_attr(file_->root(), {"stages", std::string(stage)}, std::string(key), hash)) return false;
    h5::write_string_attr(h5::require_group(file_->root(), {"stages", std::string(stage)}),
                          std::string(key), hash);
    return true;
  });
  changed_ = changed_ || written;
}

void StoreTransaction::commit() {
  require_open(file_, path_);
  if (!changed_) {  // nothing to write: leave the store (or its absence) as it is
    file_.reset();
    return;
  }
  guarded(path_, "committing", [&] {
    write_index(file_->root(), file_->index);
    step("index-written");
    file_->file->flush(H5F_SCOPE_GLOBAL);
    file_->file->close();
  });
  file_.reset();
  step("closed");
  pending_->replacement.sync_temporary();
  step("synced");
  pending_->replacement.rename_over();
  step("renamed");
  pending_->replacement.sync_directory();
}

}  // namespace graincal::store
