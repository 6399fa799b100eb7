#pragma once
// Strain of every element: singular values of its deformation gradient, violation of its
// material's limits and whether it is flipped (DESIGN.md section 2).
#include <array>
#include <cmath>
#include <optional>
#include <vector>

#include "engine/step/model.hpp"

namespace taut {

struct ElementStrain {
  double sigma_min, sigma_max;
  bool flipped;
  // triangles of anisotropic materials: the threads' stretch and their shear (AnisotropicLimits)
  double warp = 1.0, weft = 1.0, shear = 0.0;
};

struct StrainStats {
  double max_sigma = 0, min_sigma = 0;
  std::optional<double> max_violation;  // absent when no material declares strain limits
  int flipped = 0;
  // over the triangles of anisotropic materials (absent without any): the threads' least and
  // largest stretch (warp or weft) and the largest |shear|
  std::optional<std::array<double, 3>> threads;
};

// Singular values of F (3x2 or 3x3), sorted ascending.
Vec2 singular_values(const Mat32& F);
Vec3 singular_values(const Mat3& F);

// A triangle is flipped when its normal points against `reference` (its normal at the step start);
// a tetrahedron when det F <= 0.
// tri_reference: one row per triangle (see triangle_normals); may be empty, then no triangle is flipped.
void measure_strain(const Model& model, const Points& x, const Points& tri_reference, std::vector<ElementStrain>& tris,
                    std::vector<ElementStrain>& tets, StrainStats& stats);

// Unit normals (x1 - x0) x (x2 - x0) of every triangle element.
Points triangle_normals(const Model& model, const Points& x);

// How far an element is outside its material's limits (0 within them, or without limits): the
// singular values against strain_limits, or for anisotropic limits the warp, weft and shear.
double limit_violation(const MaterialDef& m, const ElementStrain& s);

// The threads' stretch and shear of a triangle (F its 3x2 deformation gradient in the rest frame
// of its TriRest, warp the unit warp direction in that frame): writes warp, weft and shear of s.
void measure_threads(const Mat32& F, const Vec2& warp, ElementStrain& s);

// The scalar a heatmap shows: the singular value farthest from 1.
inline double dominant_strain(const ElementStrain& s) {
  return (s.sigma_max - 1.0 >= 1.0 - s.sigma_min) ? s.sigma_max : s.sigma_min;
}
// The same for a woven triangle: the thread stretch (warp or weft) farthest from 1.
inline double dominant_thread(const ElementStrain& s) {
  return std::abs(s.warp - 1.0) >= std::abs(s.weft - 1.0) ? s.warp : s.weft;
}

}  // namespace taut
