#pragma once
// The GrainCal store: one HDF5 file holding imported apparatus logs and every result
// the later stages compute from them, so a pipeline can resume and skip stages whose
// inputs have not changed.
//
// Layout (format 1; every float dataset is float64 in SI units, with a `units` attribute):
//   /                          attrs graincal_store_format = 1
//   /index                     table of imported logs, in import order:
//                              {sha256, source_name, test, specimen, rows}
//   /logs/<sha256>/            one group per log, named by the SHA-256 of its file bytes
//       time_s normal_disp_m normal_force_N tangential_disp_m tangential_force_N
//       phases                 table {kind (string), begin, end (row, end exclusive), direction}
//       attrs                  test, specimen, material, phases_from_column, content_sha256
//                              (content_hash.hpp) and, when known,
//                              radius1_m, radius2_m, poisson, normal_force_setpoint_N
//       metadata/  attrs       every metadata key of the log, as written (text)
//       provenance/ attrs      source_path, source_name, source_sha256, reader_version,
//                              header_line, metadata_origin (JSON: key -> {file, line, column})
//   A channel may be empty (e.g. no tangential columns in a normal test); else it has
//   as many samples as time_s.
//   /fits/<sha>/, /diagnoses/<sha>/, /dem/...   results, through put_document/put_array
//   /stages/<stage>/ attrs     key -> input hash, for skipping unchanged stages
//
// Writes go through a StoreTransaction, which works on a copy and renames it over the
// store on commit (see atomic_file.hpp): an interrupted write leaves the old store intact.
// Objects carry no modification times, so the same imports give the same bytes.
//
// Damage is detected, not carried forward: arrays and tables are written with HDF5's
// Fletcher32 checksum, each log's data with its content_sha256, each document with its
// text_sha256; a read checks them, and a transaction checks every log before it copies
// the store forward.
//
// Identity: a log is its bytes (source_sha256) and its metadata. The same bytes with other
// metadata are refused, and so is a result document whose "metadata" differs from that of
// the stored log it is attached to: results stay computed from what the store records.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "data_formats/log/apparatus_log.hpp"
#include "data_formats/store/store_error.hpp"

namespace graincal::store {

inline constexpr int kStoreFormat = 1;

struct LogEntry {
  std::string sha256;
  std::string source_name;  // file name of the log as imported
  TestKind test = TestKind::normal;
  std::string specimen;
  std::size_t rows = 0;
};

struct OpenFile;  // the HDF5 file and the index read from it (store.cpp)

// What StoreView::verify found for one log.
struct LogCheck {
  LogEntry entry;
  std::string problem;  // empty: readable, and its data match their content hash
  bool hashed = true;   // false: stored without content_sha256 (older GrainCal)
};

struct VerifyReport {
  std::vector<LogCheck> logs;
  std::vector<std::string> other_problems;  // "/fits/<sha>/fit: what is wrong", outside /logs
  std::size_t damaged_logs() const;
  bool ok() const { return damaged_logs() == 0 && other_problems.empty(); }
};

// Everything that can be read: what Store (read-only) and StoreTransaction (its own
// uncommitted writes included) both offer.
class StoreView {
 public:
  const std::filesystem::path& path() const { return path_; }

  std::vector<LogEntry> list_logs() const;
  bool has_log(std::string_view sha256) const;
  // Throws StoreError when absent, or when its data fail their checksums or content hash.
  ApparatusLog load_log(std::string_view sha256) const;

  // Reads every log and every result dataset, checking each checksum and hash: what
  // `graincal store verify` reports. Throws only when the store cannot be read at all.
  VerifyReport verify() const;

  // Results written by later stages; nullopt when the object does not exist.
  // group_path is absolute ("/fits/<sha>"); name is one path component.
  std::optional<nlohmann::json> get_document(std::string_view group_path, std::string_view name) const;
  std::optional<std::vector<double>> get_array(std::string_view group_path, std::string_view name) const;
  std::optional<std::string> get_stage_hash(std::string_view stage, std::string_view key) const;

 protected:
  StoreView();
  ~StoreView();
  StoreView(StoreView&&) noexcept;
  std::filesystem::path path_;
  std::unique_ptr<OpenFile> file_;
};

// A store opened read-only. Throws StoreError naming the file when it does not exist,
// is not HDF5, or is HDF5 but not a GrainCal store (or a newer format).
class Store : public StoreView {
 public:
  static Store open(const std::filesystem::path& path);
  Store(Store&&) noexcept = default;

 private:
  Store() = default;
};

struct TransactionOptions {
  // Called at each named point of the write: "copied", "log-written" (after each new
  // log), "index-written", "closed", "synced", "renamed". For fault-injection tests.
  std::function<void(std::string_view point)> on_step;
};

// One atomic write. Until commit() nothing is visible at path(); destroying an
// uncommitted transaction (or the process dying) leaves the store as it was.
// A missing store file is created on commit.
class StoreTransaction : public StoreView {
 public:
  explicit StoreTransaction(const std::filesystem::path& path, TransactionOptions options = {});
  ~StoreTransaction();
  StoreTransaction(const StoreTransaction&) = delete;
  StoreTransaction& operator=(const StoreTransaction&) = delete;

  // Opening checks every stored log (load_log) before anything is written, and throws a
  // StoreError naming the store and the damaged log: a damaged store is not carried forward.
  // Adds a log under /logs/<log.source_sha256>; returns false (and writes nothing) when
  // those bytes are already in the store with the same metadata and data. The same bytes
  // with other metadata (or read into other data) throw a StoreError naming each key and
  // both values; the stored log is kept. reader_version goes into its provenance.
  bool put_log(const ApparatusLog& log, std::string_view reader_version);

  // JSON text as a scalar UTF-8 string dataset (attrs content_type = application/json,
  // text_sha256); an existing object of that name is replaced, unless it already holds the
  // same text: then nothing is written (changed() stays false), so an identical rerun
  // leaves the store's bytes as they were. /logs, /index and /stages are reserved.
  // A document with a "metadata" object, in a group one of whose components is the SHA-256
  // of a stored log (/fits/<sha>, /pipeline/fits/<sha>), is a result computed from that
  // log: when its metadata differ from the stored log's it is refused (StoreError naming
  // each key and both values), so no result is filed under metadata it was not computed with.
  void put_document(std::string_view group_path, std::string_view name, const nlohmann::json& document);
  void put_array(std::string_view group_path, std::string_view name, std::span<const double> values,
                 std::string_view units = "");
  void put_stage_hash(std::string_view stage, std::string_view key, std::string_view hash);  // equal: no write

  bool changed() const { return changed_; }
  void commit();  // flush, close, fsync, rename over the store, fsync the directory

  // Leftover copies of killed writers that opening this transaction removed.
  const std::vector<std::filesystem::path>& removed_leftovers() const;

 private:
  struct Pending;
  std::unique_ptr<Pending> pending_;
  TransactionOptions options_;
  bool changed_ = false;
  void step(std::string_view point) const;
  void write_log_group(const ApparatusLog& log, const std::string& name, std::string_view reader_version);
  void check_logs_before_copying_forward() const;
  void check_same_log(const ApparatusLog& log) const;
  void check_result_metadata(const std::vector<std::string>& components, std::string_view where,
                             const nlohmann::json& document) const;
};

}  // namespace graincal::store
