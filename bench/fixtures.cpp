#include "bench/fixtures.hpp"

#include <cmath>

#include "engine/projection/strain_problem.hpp"

namespace taut {

SimDef sheet_def(const SheetSpec& spec) {
  SimDef d;
  MaterialDef m;
  m.name = "cloth";
  m.cloth.density = spec.density;
  m.strain_limits = spec.limits;
  d.materials.push_back(m);
  MeshDef md;
  md.name = "sheet";
  md.grid.size = spec.size;
  md.grid.resolution = spec.cells;
  md.grid.plane = spec.plane;
  md.grid.center = spec.center;
  d.meshes.push_back(md);
  return d;
}

Model sheet_model(const SheetSpec& spec) { return build_model(sheet_def(spec)); }

Model limited_sheet(int nx, int ny, double lo, double hi, double w, double h) {
  SheetSpec spec;
  spec.cells = {nx, ny};
  spec.size = {w, h};
  spec.density = 1.0;
  spec.limits = std::array<double, 2>{lo, hi};
  return sheet_model(spec);
}

TriMesh equilateral_mesh(double edge, int nx, int ny) {
  TriMesh m;
  const int row = nx + 1;
  m.x.resize(row * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i < row; ++i)
      m.x.row(j * row + i) << edge * (i + 0.5 * (j % 2)), edge * j * std::sqrt(3.0) / 2, 0.0;
  m.f.resize(2 * nx * ny, 3);
  int t = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * row + i, b = a + 1, c = a + row, d = c + 1;
      if (j % 2 == 0) {
        m.f.row(t++) << a, b, c;
        m.f.row(t++) << b, d, c;
      } else {
        m.f.row(t++) << a, d, c;
        m.f.row(t++) << a, b, d;
      }
    }
  return m;
}

PinDef far_corners_pin(const SheetSpec& spec) {
  const auto [nx, ny] = spec.cells;
  PinDef pin;
  pin.name = "corners";
  pin.vertices = {ny * (nx + 1), ny * (nx + 1) + nx};
  return pin;
}

PinDef border_pin(const Model& model, int m) {
  PinDef pin;
  pin.name = "border" + std::to_string(m);
  pin.mesh = m;
  const MeshInfo& mi = model.meshes[m];
  const auto X = model.X.middleRows(mi.first_vertex, mi.num_vertices);
  const Vec3 lo = X.colwise().minCoeff(), hi = X.colwise().maxCoeff();
  constexpr double kOnBorder = 1e-9;  // m: a grid vertex on the border is there to rounding
  for (int v = 0; v < mi.num_vertices; ++v)
    for (int a = 0; a < 3; ++a) {
      const double p = X(v, a);
      if (hi[a] - lo[a] > kOnBorder && (p < lo[a] + kOnBorder || p > hi[a] - kOnBorder)) {
        pin.vertices.push_back(v);
        break;
      }
    }
  return pin;
}

Points scaled(const Points& X, double sx, double sy) {
  Points x = X;
  const Vec3 c = X.colwise().mean();
  for (int i = 0; i < x.rows(); ++i) {
    x(i, 0) = c[0] + sx * (X(i, 0) - c[0]);
    x(i, 1) = c[1] + sy * (X(i, 1) - c[1]);
  }
  return x;
}

Points stretched_corner(const Model& model) {
  Points cand = model.X;
  for (int i = 0; i < cand.rows(); ++i)
    if (model.X(i, 0) > 0.2 && model.X(i, 1) > 0.2) cand(i, 0) += 0.3 * (model.X(i, 0) - 0.2);
  return cand;
}

ProjectionProblem pinned_apart(const Model& model, double offset) {
  Points cand = model.X, start = model.X;
  const int a = 0, b = int(model.X.rows()) - 1;
  const Vec3 c = model.X.colwise().mean();
  for (int v : {a, b}) cand.row(v) = (c + 2.0 * (model.X.row(v).transpose() - c)).transpose();
  for (Points* q : {&cand, &start}) q->col(0).array() += offset;
  ProjectionProblem p = strain_problem(model, 0, start, cand, 0.01);
  p.fixed[a] = p.fixed[b] = 1;
  return p;
}

PinTransform edge_turn(double half_turns) {
  PinTransform turn;
  turn.axis = Vec3::UnitX();
  turn.angle = half_turns * 3.141592653589793;
  return turn;
}

SimDef twisted_sheet() {
  SheetSpec spec;
  spec.cells = {20, 10};
  spec.size = {1.0, 0.5};
  spec.limits = std::array<double, 2>{0.9, 1.1};
  SimDef d = sheet_def(spec);
  d.materials[0].limiting.mode = StrainMode::Local;
  d.gravity = Vec3::Zero();
  PinDef left, right;
  left.name = "left";
  right.name = "right";
  for (int j = 0; j <= 10; ++j) {
    left.vertices.push_back(j * 21);
    right.vertices.push_back(j * 21 + 20);
  }
  d.pins = {left, right};
  return d;
}

}  // namespace taut
