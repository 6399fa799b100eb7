#include "engine/blas.hpp"

#include <dlfcn.h>

#include <cstdio>
#include <cstdlib>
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

thread_local bool inline_library_regions = false;

}  // namespace taut

// libgomp's entry point for `#pragma omp parallel`, defined here so that it takes precedence for
// the libraries we link (CHOLMOD calls no other libgomp entry point than this one,
// omp_get_num_threads and omp_get_thread_num). CHOLMOD's supernodal factorisation opens three
// regions per supernode and one per update from a descendant: about 2,600 per step on
// hanging_cloth. Even with max-active-levels 0 (one thread), libgomp allocates a team for each,
// frees it, and ends it with a futex wake on the team's barrier, a system call, which costs
// microseconds on a paravirtualised machine; that was 27% of a one-thread run of hanging_cloth
// (docs/architecture.md, "Threads"). Inside with_serial_library, on a thread in no active
// region, a region can only have one thread, so its body runs here directly: outside a team,
// omp_get_num_threads() is 1 and omp_get_thread_num() 0, as in a team of one, and the orphaned
// constructs a body may contain (loops, barriers, critical sections) are defined for that case.
// Every other region, ours included, goes to the OpenMP runtime's own GOMP_parallel.
extern "C" void GOMP_parallel(void (*fn)(void*), void* data, unsigned num_threads, unsigned flags) {
  if (taut::inline_library_regions) {
    fn(data);
    return;
  }
  using Entry = void (*)(void (*)(void*), void*, unsigned, unsigned);
  static const Entry runtime = [] {
    auto* e = reinterpret_cast<Entry>(dlsym(RTLD_NEXT, "GOMP_parallel"));
    if (!e) {
      std::fprintf(stderr, "taut: internal error: the OpenMP runtime's GOMP_parallel was not found\n");
      std::abort();
    }
    return e;
  }();
  runtime(fn, data, num_threads, flags);
}
