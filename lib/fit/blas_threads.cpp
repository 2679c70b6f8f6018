#include "lib/fit/blas_threads.hpp"

#include <dlfcn.h>

namespace graincal::fit {

bool release_idle_blas_threads() {
  using Shutdown = int (*)();
  // RTLD_DEFAULT: the library as loaded through CHOLMOD's dependencies, if it is.
  const auto shutdown = reinterpret_cast<Shutdown>(dlsym(RTLD_DEFAULT, "blas_thread_shutdown_"));
  if (!shutdown) return false;
  shutdown();
  return true;
}

}  // namespace graincal::fit
