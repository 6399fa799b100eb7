#pragma once
// Disjoint sets over 0..n-1 with path halving: zones that share points (local strain limiting,
// rigid impact zones).
#include <numeric>
#include <vector>

namespace taut {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(int a, int b) { parent[find(a)] = find(b); }
};

}  // namespace taut
