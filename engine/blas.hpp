#pragma once
// Threads inside the libraries we call. The engine runs its own threads (OpenMP over elements);
// the libraries would start theirs on top, which on a small machine costs more than it gains.
#include <omp.h>

namespace taut {

// Asks OpenBLAS, when it is the BLAS in use, for one thread (CHOLMOD's and SDPA's BLAS calls come
// from our own threads). Safe to call repeatedly.
void limit_blas_threads();

// Runs f (a CHOLMOD analysis, factorisation or solve) with the library's own OpenMP regions
// reduced to one thread. CHOLMOD 3 opens `num_threads(4)` regions inside every large supernode, a
// compile-time choice: on 2 cores that oversubscribes, and a 15k-unknown factorisation ran 1.9x
// slower (27 ms against 51 ms). A host teams region with thread_limit(1) caps every parallel
// region nested in it (OpenMP 5.0), so f runs on the calling thread alone.
template <typename F>
void with_serial_library(F&& f) {
  if (omp_in_parallel()) {
    f();
    return;
  }
#pragma omp teams num_teams(1) thread_limit(1)
  f();
}

}  // namespace taut
