#include "engine/blas.hpp"

#include <mutex>

// weak: resolved when the BLAS linked in is OpenBLAS, null otherwise
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace taut {

void limit_blas_threads() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (openblas_set_num_threads) openblas_set_num_threads(1);
  });
}

}  // namespace taut
