// The libraries' threads (engine/blas.hpp): with_serial_library runs the OpenMP regions a library
// opens on the calling thread, inline where that is the same as a team of one, and nowhere else.
#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <vector>

#include <omp.h>

#include "engine/blas.hpp"

// libgomp's entry point for a parallel region, which GCC-compiled libraries (CHOLMOD) call
extern "C" void GOMP_parallel(void (*fn)(void*), void* data, unsigned num_threads, unsigned flags);

using namespace taut;

namespace {

struct RegionSeen {
  std::atomic<int> level{-1};      // omp_get_level() inside the region
  std::atomic<int> team{-1};       // omp_get_num_threads() inside it
  std::atomic<int> bodies{0};      // how many threads ran its body
  std::atomic<int> iterations{0};  // loop iterations run, over all threads
};

constexpr int kIterations = 1000;

// The body of `#pragma omp parallel for schedule(static)` as GCC outlines it: each thread takes
// its share of the iterations by omp_get_num_threads() and omp_get_thread_num().
void region_body(void* data) {
  auto& seen = *static_cast<RegionSeen*>(data);
  seen.level = omp_get_level();
  seen.team = omp_get_num_threads();
  seen.bodies++;
  const int threads = omp_get_num_threads(), me = omp_get_thread_num();
  const int chunk = (kIterations + threads - 1) / threads;
  for (int i = me * chunk; i < std::min(kIterations, (me + 1) * chunk); ++i) seen.iterations++;
}

// A region as CHOLMOD opens one, with its num_threads(4) clause.
void open_region(RegionSeen& seen) { GOMP_parallel(region_body, &seen, 4, 0); }

}  // namespace

TEST_CASE("with_serial_library runs a library's regions inline on the calling thread, every iteration once") {
  RegionSeen seen;
  with_serial_library([&] { open_region(seen); });
  // level 0: no team was made (through the runtime it would be 1, an inactive region)
  CHECK(seen.level == 0);
  CHECK(seen.team == 1);
  CHECK(seen.bodies == 1);
  CHECK(seen.iterations == kIterations);
  CHECK_FALSE(inline_library_regions);  // restored on the way out
  // outside it, regions go to the OpenMP runtime as before
  RegionSeen outside;
  open_region(outside);
  CHECK(outside.level == 1);
  CHECK(outside.iterations == kIterations);
}

TEST_CASE("with_serial_library inside an active region leaves a library's regions to the runtime") {
  // Run inline there, a region's loop would split its iterations by the outer team's size and
  // each thread would do only its share: every thread of the outer team must see all of them.
  std::vector<RegionSeen> seen(2);
  int team = 0;
#pragma omp parallel num_threads(2)
  {
#pragma omp single
    team = omp_get_num_threads();
    with_serial_library([&] { open_region(seen[size_t(omp_get_thread_num())]); });
  }
  for (int t = 0; t < team; ++t) {
    CAPTURE(t);
    CHECK(seen[size_t(t)].team == 1);
    CHECK(seen[size_t(t)].bodies == 1);
    CHECK(seen[size_t(t)].iterations == kIterations);
  }
}
