#pragma once
// Builders of the projection problem from a model's meshes (DESIGN.md section 2, the paper's 3.1
// and 3.3): triangles become tetrahedra through one auxiliary vertex each, tetrahedra are taken as
// they are, pinned vertices are fixed points, glue pairs are linear rows.
#include <vector>

#include "engine/projection/problem.hpp"
#include "engine/step/model.hpp"

namespace taut {

// A triangle (points i, j, k) with rest inverse Dm_inv (2x2, its own rest frame) and auxiliary
// point `aux`: F = [x_j - x_i, x_k - x_i, x_aux - x_i] blockdiag(Dm_inv, 1).
ProjElement triangle_element(int i, int j, int k, int aux, const Mat2& Dm_inv, const Vec3& normal0, double s_min,
                             double s_max);
// A tetrahedron (points v) with rest inverse Dm_inv: F = [x1 - x0, x2 - x0, x3 - x0] Dm_inv.
ProjElement tet_element(const std::array<int, 4>& v, const Mat3& Dm_inv, double s_min, double s_max);

// A thread of an anisotropic triangle `tri`: |F_tri d| <= s_max (d a unit rest-frame direction)
// as the upper LMI of a rank-one F (ProjElement::directional).
ProjElement directional_element(const ProjElement& tri, const Vec2& d, double s_max);
// A frame row of `tri` (FrameRow) along the rest-frame direction d: lo <= value <= hi. Its terms
// are written by update_frame_row.
LinearRow frame_row(const ProjElement& tri, FrameRow::Kind kind, const Vec2& d, std::array<int, 3> signs, double lo,
                    double hi);

// The problem of one mesh of the model whose material has strain limits. Points: the mesh's
// vertices in order (local index = global - first_vertex), then one auxiliary point per triangle.
// x_start: positions at the start of the step (the triangles' reference normals); candidate: x*.
// aux_mass: each auxiliary point's mass as a fraction of its triangle's mass / 3.
// The model's glue on this mesh becomes linear rows.
ProjectionProblem strain_problem(const Model& model, int mesh, const Points& x_start, const Points& candidate,
                                 double aux_mass);

// The strain stage's metric blocks for a mesh's problem (points as strain_problem numbers them):
// dt^2 times each element's elastic Hessian at x (membranes with their stress clamped to PSD,
// tetrahedra projected to PSD; bending left out: its hinges reach beyond the elements' pattern and
// are soft next to the membrane). With the masses this is the incremental potential's Hessian, so
// the projection is one SQP step of the constrained backward Euler step.
std::vector<MetricBlock> elastic_metric(const Model& model, int mesh, const Points& x);

// Glue (the paper's Eq. 13): d_min <= n . (x_i - x_j) <= d_max.
LinearRow glue_row(int i, int j, const Vec3& n, double d_min, double d_max);

}  // namespace taut
