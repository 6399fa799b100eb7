#pragma once
// Scenes and problems built in code, shared by the test suite and the benches (`taut bench`): a
// grid sheet, pins on its corners or border, and the projection problems the tests and benches
// stretch or pull apart. Nothing here is a shipped scene; those are Lua (assets/scenes/).
#include <array>
#include <optional>

#include "engine/projection/problem.hpp"
#include "engine/step/model.hpp"
#include "engine/step/state.hpp"

namespace taut {

struct SheetSpec {
  std::array<int, 2> cells{8, 8};
  Vec2 size{1.0, 1.0};  // m
  Plane plane = Plane::XY;
  Vec3 center = Vec3::Zero();
  double density = ClothParams{}.density;       // kg/m^2
  std::optional<std::array<double, 2>> limits;  // strain limits of its material, if any
};

// One cloth material "cloth" and one grid mesh "sheet" (vertex (i, j) has index j * (nx + 1) + i).
SimDef sheet_def(const SheetSpec& spec);
Model sheet_model(const SheetSpec& spec);

// The projection tests' and benches' sheet: nx x ny cells of w x h m in the XY plane, centred at
// the origin, 1 kg/m^2, strain limits [lo, hi].
Model limited_sheet(int nx, int ny, double lo, double hi, double w = 1.0, double h = 1.0);

// An equilateral mesh in the XY plane: ny + 1 rows of nx + 1 vertices, `edge` apart, odd rows
// shifted by edge / 2 (vertex (i, j) has index j * (nx + 1) + i, at (edge (i + (j % 2) / 2),
// edge j sqrt(3) / 2, 0)), two triangles per cell. Hinge bending is isotropic on it, unlike on the
// grid's right triangles (docs/scenes.md, "Materials").
TriMesh equilateral_mesh(double edge, int nx, int ny);

// The two corners of the grid's last row (j = ny) as one pin group.
PinDef far_corners_pin(const SheetSpec& spec);
// Every vertex of mesh `m` of `model` on the border of its bounding rectangle (the sheet's plane).
PinDef border_pin(const Model& model, int m);

// A 1 x 0.5 m sheet of 20 x 10 cells, limits [0.9, 1.1], local mode, no gravity, its left edge
// held (pin group 0, "left") and its right edge free to be turned (pin group 1, "right").
SimDef twisted_sheet();
// The turn of twisted_sheet's right edge by `half_turns` of pi about the x axis through the origin.
PinTransform edge_turn(double half_turns);

// Positions X scaled by (sx, sy) along x and y about their centre.
Points scaled(const Points& X, double sx, double sy);
// The rest positions of a sheet in the XY plane with the corner region x, y > 0.2 stretched by 30%
// along x.
Points stretched_corner(const Model& model);
// Mesh 0 of `model` (a sheet in the XY plane with limits) with two opposite corners pinned twice
// as far apart as at rest, everything moved `offset` metres along x: with limits of a few percent,
// no placement of the rest keeps every triangle within them.
ProjectionProblem pinned_apart(const Model& model, double offset = 0.0);

}  // namespace taut
