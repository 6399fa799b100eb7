#pragma once
// Elastic energies with analytic gradients and Hessians.
//
// Each energy is a density psi(F) of the deformation gradient F (per rest area for triangles,
// per rest volume for tetrahedra) with its first Piola stress P = dpsi/dF and the tangent
// dP/dF, written for vec(F) in column-major order. The element functions chain these through
// F = D_x D_m^-1, which is linear in the vertex positions.
#include <Eigen/Core>
#include <array>

#include "engine/types.hpp"

namespace taut {

using Vec9 = Eigen::Matrix<double, 9, 1>;
using Vec12 = Eigen::Matrix<double, 12, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat9 = Eigen::Matrix<double, 9, 9>;
using Mat12 = Eigen::Matrix<double, 12, 12>;

// Membrane (cloth in-plane) energy on the Green strain E = (F^T F - I) / 2 of the 3x2 gradient:
//   psi = stretch / 2 (E_uu^2 + E_vv^2) + shear E_uv^2.
// Both moduli in N/m (energy per rest area per unit strain squared).
struct MembraneParams {
  double stretch;
  double shear;
};

// Volumetric energy, a rest-stable neo-Hookean model (Smith et al. 2018 without the log term):
//   psi = mu / 2 (tr(F^T F) - 3) - mu (J - 1) + lambda / 2 (J - 1)^2,  J = det F.
// Finite and smooth for inverted elements. Linearised it is mu |eps|^2 + (lambda - mu)/2 tr(eps)^2,
// so lambda here is the Lame lambda plus mu (see neo_hookean_from_young).
struct NeoHookeanParams {
  double mu;      // Pa
  double lambda;  // Pa
};
NeoHookeanParams neo_hookean_from_young(double young, double poisson);

// `project`: return a positive semi-definite tangent instead of the exact one, by clamping the
// eigenvalues of the stress S in the geometric term dF S (the other term, F C[dE], is PSD already).
// Exact wherever S >= 0 (stretched in both directions); much cheaper than projecting the 9x9 Hessian.
double membrane_psi(const Mat32& F, const MembraneParams& p, Mat32* P, Mat6* dPdF, bool project = false);
double neo_hookean_psi(const Mat3& F, const NeoHookeanParams& p, Mat3* P, Mat9* dPdF);

// Rest shape of a triangle in its own plane: D_m^-1 and area.
struct TriRest {
  Mat2 Dm_inv;
  double area;
};
TriRest triangle_rest(const Vec3& X0, const Vec3& X1, const Vec3& X2);
// A direction d of the rest shape in the rest frame triangle_rest uses (first axis along X1 - X0):
// d projected onto the triangle's plane, normalised; zero when d is within 1e-6 of its normal.
Vec2 rest_direction(const Vec3& X0, const Vec3& X1, const Vec3& X2, const Vec3& d);
Mat32 triangle_F(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Mat2& Dm_inv);

struct TetRest {
  Mat3 Dm_inv;
  double volume;  // signed: positive for a positively oriented tetrahedron
};
TetRest tet_rest(const Vec3& X0, const Vec3& X1, const Vec3& X2, const Vec3& X3);
Mat3 tet_F(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Vec3& x3, const Mat3& Dm_inv);

// Element energies: value, and optionally gradient and Hessian w.r.t. the stacked vertex positions.
// `dropped` (with `project`): what the projection left out of H, which is N (x) I_3 for a
// negative semi-definite 3 x 3 N over the vertices (the geometric term is isotropic in space);
// H + N (x) I_3 is the exact Hessian.
double membrane_energy(const Vec3 x[3], const TriRest& r, const MembraneParams& p, Vec9* g, Mat9* H,
                       bool project = false, Mat3* dropped = nullptr);
double tet_energy(const Vec3 x[4], const TetRest& r, const NeoHookeanParams& p, Vec12* g, Mat12* H);

// Bending: the quadratic model of Bergou et al. 2006 for a hinge (edge x0-x1, opposite x2, x3):
//   energy = weight / 2 |sum_i K_i x_i|^2,
// where K annihilates affine maps of the flattened rest hinge and is scaled so that |sum K_i x_i|
// is the dihedral angle for small bends, and weight = bend * |e|^2 / (A0 + A1). Exact for isometric
// bending from a flat rest state; the Hessian is constant. With this weight `bend` is the flexural
// rigidity B of the continuum plate (energy density B k^2 / 2 at curvature k): on an equilateral
// mesh a cylinder's hinges sum to B k^2 / 2 per area; on the grid's alternating right triangles
// to 0.97 B k^2 / 2 bent about a grid axis and 1.47 B k^2 / 2 about a diagonal (docs/scenes.md).
// (Discrete shells' weight 3 |e|^2 / (A0 + A1) is three times that B; Taut used it until issue 22.)
struct Hinge {
  std::array<int, 4> v;
  Eigen::Vector4d K;
  double weight;  // N m
};
// `bend` is the bending stiffness in N m; fails (returns false) for a degenerate hinge.
bool make_hinge(const Vec3& X0, const Vec3& X1, const Vec3& X2, const Vec3& X3, double bend, Hinge& h);
double hinge_energy(const Hinge& h, const Vec3 x[4], Vec12* g, Mat12* H);

// Nearest positive semi-definite matrix (negative eigenvalues clamped to zero), for Newton.
// `dropped`: the original minus the result (zero when H was positive semi-definite already).
template <int N>
void project_psd(Eigen::Matrix<double, N, N>& H, Eigen::Matrix<double, N, N>* dropped = nullptr);

}  // namespace taut
