#pragma once
// Damage to a stored dataset, as a bad disk or a stray write would leave it: for the tests
// that the store notices (tests/formats/test_store.cpp, tests/tools/test_store_cli.cpp).
#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

namespace graincal::test {

// File offset of the first stored byte of `dataset`: the data of a contiguous dataset, or
// its first chunk when chunked (as the checksummed datasets are).
inline haddr_t data_offset(const std::filesystem::path& file, const std::string& dataset) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  const hid_t d = H5Dopen2(f, dataset.c_str(), H5P_DEFAULT);
  const hid_t creation = H5Dget_create_plist(d);
  haddr_t at = HADDR_UNDEF;
  if (H5Pget_layout(creation) == H5D_CHUNKED) {
    hsize_t origin[1] = {0}, size = 0;
    unsigned mask = 0;
    H5Dget_chunk_info_by_coord(d, origin, &mask, &at, &size);
  } else {
    at = H5Dget_offset(d);
  }
  H5Pclose(creation);
  H5Dclose(d);
  H5Fclose(f);
  return at;
}

// Writes 4 KiB of garbage (5e307 and NaN, as in the hostile user's report) into the stored
// bytes of `dataset`, `skip` bytes past its start.
inline void corrupt_dataset(const std::filesystem::path& file, const std::string& dataset, std::size_t skip = 1024) {
  const haddr_t at = data_offset(file, dataset);
  ASSERT_NE(at, HADDR_UNDEF) << dataset;
  std::vector<double> garbage(512);
  for (std::size_t i = 0; i < garbage.size(); ++i)
    garbage[i] = i % 2 ? std::numeric_limits<double>::quiet_NaN() : 5e307;
  std::fstream out(file, std::ios::in | std::ios::out | std::ios::binary);
  out.seekp(static_cast<std::streamoff>(at + skip));
  out.write(reinterpret_cast<const char*>(garbage.data()), 4096);
  ASSERT_TRUE(out.good());
}

}  // namespace graincal::test
