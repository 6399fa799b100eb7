#include <catch2/catch.hpp>

#include "bench/fixtures.hpp"
#include "engine/measure/strain.hpp"

using namespace taut;

namespace {

Model one_sheet(int n) {
  SheetSpec spec;
  spec.cells = {n, n};
  spec.limits = std::array<double, 2>{0.9, 1.1};
  return sheet_model(spec);
}

}  // namespace

TEST_CASE("singular values of 3x2 and 3x3 gradients", "[strain]") {
  Mat32 F;
  F << 2, 0, 0, 0.5, 0, 0;
  const Mat3 R = Eigen::AngleAxisd(0.4, Vec3(1, 1, 0).normalized()).toRotationMatrix();
  const Vec2 s = singular_values(Mat32(R * F));
  CHECK(s[0] == Approx(0.5));
  CHECK(s[1] == Approx(2.0));
  const Vec3 t = singular_values(Mat3(R * Vec3(3, 1, 0.25).asDiagonal()));
  CHECK(t[0] == Approx(0.25));
  CHECK(t[2] == Approx(3));
}

TEST_CASE("strain of a uniformly stretched sheet, violation of its limits, flipped triangles", "[strain]") {
  const Model model = one_sheet(4);
  Points x = model.X;
  x.col(0) *= 1.2;  // stretch along x by 20%
  std::vector<ElementStrain> tris, tets;
  StrainStats stats;
  measure_strain(model, x, triangle_normals(model, model.X), tris, tets, stats);
  CHECK(stats.max_sigma == Approx(1.2));
  CHECK(stats.min_sigma == Approx(1.0));
  REQUIRE(stats.max_violation);
  CHECK(*stats.max_violation == Approx(0.1));
  CHECK(stats.flipped == 0);

  // mirror one vertex through the sheet's plane far enough to turn its triangles over
  x = model.X;
  const int v = 6;  // interior vertex of the 5x5 grid
  x(v, 0) += 0.6;
  measure_strain(model, x, triangle_normals(model, model.X), tris, tets, stats);
  CHECK(stats.flipped > 0);
  int flipped = 0;
  for (size_t e = 0; e < model.tris.size(); ++e) {
    const auto& t = model.tris[e].v;
    if (tris[e].flipped) {
      ++flipped;
      CHECK((t[0] == v || t[1] == v || t[2] == v));
    }
  }
  CHECK(flipped == stats.flipped);
}
