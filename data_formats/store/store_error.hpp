#pragma once
// StoreError: every failure of the HDF5 store; what() names the store file and says
// what was wrong or expected.
#include <stdexcept>

namespace graincal::store {

struct StoreError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace graincal::store
