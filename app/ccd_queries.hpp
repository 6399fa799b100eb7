#pragma once
// taut ccd-queries: scores the CCD against labelled queries (the format of shared/data/ccd-queries/FORMAT.txt).
#include <string>

#include "engine/collision/ccd.hpp"

namespace taut {

struct CcdQueriesOptions {
  std::string dir;
  bool json = false;
  int repeat = 1;  // passes over the data; times are per query and pass
  double thickness = 0;
  double tolerance = CcdOptions{}.tolerance;
  bool verbose = false;  // name every false positive on stderr too
  std::string out;       // also write the figures to OUT/bench.json, with provenance (a bench cell)
};

// Reads one query file and runs the CCD on each of its queries: how many hit (the fuzz target's
// entry). Throws std::runtime_error "FILE:LINE: why" for a malformed file.
int check_query_file(const std::string& path, bool edge_edge);

// 0 no false negative, 1 some, 2 bad input (a malformed file, named with its line)
int ccd_queries_command(const CcdQueriesOptions& opt);

}  // namespace taut
