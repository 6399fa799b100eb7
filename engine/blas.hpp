#pragma once
// Threads inside the libraries we call. The engine runs its own threads (OpenMP over elements);
// the libraries would start theirs on top, which on a small machine costs more than it gains.
#include <omp.h>

namespace taut {

// Asks OpenBLAS, when it is the BLAS in use, for one thread (CHOLMOD's and SDPA's BLAS calls come
// from our own threads). Safe to call repeatedly.
void limit_blas_threads();

// Set while with_serial_library runs f on a thread outside any active parallel region: the
// OpenMP regions f's library opens then run their bodies directly (blas.cpp, GOMP_parallel).
extern thread_local bool inline_library_regions;

// Runs f (a CHOLMOD analysis, factorisation or solve) with the library's own OpenMP regions
// reduced to one thread. CHOLMOD 3 opens `num_threads(4)` regions inside every large supernode, a
// compile-time choice: on 2 cores that oversubscribes, and a 15k-unknown factorisation ran 1.9x
// slower (27 ms against 51 ms). A `num_threads` clause overrides omp_set_num_threads, but no
// region is active while max-active-levels is 0, so every region f opens runs on the calling
// thread alone. (A host `teams thread_limit(1)` region did the same, but LLVM 14's Archer, which
// ThreadSanitizer runs need, crashes on it.) Outside an active region those one-thread regions
// also skip libgomp's team set-up (inline_library_regions).
template <typename F>
void with_serial_library(F&& f) {
  if (omp_in_parallel()) {
    f();
    return;
  }
  struct Restore {
    int levels = omp_get_max_active_levels();
    bool inlined = inline_library_regions;
    ~Restore() {
      inline_library_regions = inlined;
      omp_set_max_active_levels(levels);
    }
  } restore;
  omp_set_max_active_levels(0);
  inline_library_regions = true;
  f();
}

}  // namespace taut
