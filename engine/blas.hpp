#pragma once
// The engine runs its own threads (OpenMP over elements) and calls BLAS from CHOLMOD and SDPA; a
// threaded OpenBLAS would start its own threads on top, which on a small machine spin against
// ours. Asks OpenBLAS, when it is the BLAS in use, for one thread. Safe to call repeatedly.
namespace taut {
void limit_blas_threads();
}
