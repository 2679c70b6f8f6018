#pragma once
// Small helpers over the HDF5 C++ API for the store: groups and datasets created without
// modification times (so equal inputs give equal bytes), UTF-8 string and float64
// attributes, float64 arrays and JSON-text datasets. Every failure is an H5::Exception
// or a StoreError; store.cpp turns them into messages that name the store file.
#include <H5Cpp.h>

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace graincal::store::h5 {

void silence_error_stack();  // HDF5 prints its error stack by default; we report ourselves
// The innermost entry of HDF5's error stack (e.g. "data error detected by Fletcher32
// checksum"): the cause, where an H5::Exception only says which call failed. Read it in
// the catch block next to the failed call: any HDF5 call in between clears the stack.
std::string innermost_error();

H5::FileAccPropList file_access();     // HDF5 >= 1.8 objects, close everything on close
H5::FileCreatPropList file_creation(); // free space tracked in the file and reused

// "/a/b" -> {"a", "b"}; throws StoreError when a component is empty, "." or "..".
std::vector<std::string> split_path(std::string_view absolute_path);

bool has_link(const H5::Group& group, const std::string& name);
H5::Group create_group(const H5::Group& parent, const std::string& name);
H5::Group require_group(const H5::Group& root, const std::vector<std::string>& components);
// nullopt when any component is missing.
std::optional<H5::Group> find_group(const H5::Group& root, const std::vector<std::string>& components);

void write_string_attr(const H5::H5Object& object, const std::string& name, std::string_view value);
std::optional<std::string> read_string_attr(const H5::H5Object& object, const std::string& name);
void write_double_attr(const H5::H5Object& object, const std::string& name, double value);
std::optional<double> read_double_attr(const H5::H5Object& object, const std::string& name);
void write_int_attr(const H5::H5Object& object, const std::string& name, long long value);
std::optional<long long> read_int_attr(const H5::H5Object& object, const std::string& name);
std::vector<std::string> attr_names(const H5::H5Object& object);  // in creation order

H5::DSetCreatPropList dataset_creation();  // contiguous, no modification times
// For a 1-D dataset of `count` elements: chunked (at most chunk_elements per chunk) with
// HDF5's Fletcher32 checksum, so a damaged chunk fails the read instead of returning
// garbage. An empty dataset stays contiguous: it has no data to damage.
H5::DSetCreatPropList checksummed_creation(hsize_t count, hsize_t chunk_elements);

// Replaces any object of that name; checksummed (Fletcher32).
void write_array(const H5::Group& group, const std::string& name, std::span<const double> values,
                 std::string_view units);
// Throws StoreError if not 1-D float, or if HDF5 cannot read it (naming the cause).
std::vector<double> read_array(const H5::DataSet& dataset);
void write_text(const H5::Group& group, const std::string& name, std::string_view text);
std::string read_text(const H5::DataSet& dataset);  // throws StoreError if not a string

}  // namespace graincal::store::h5
