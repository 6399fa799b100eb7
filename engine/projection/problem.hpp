#pragma once
// The projection problem every solver takes (DESIGN.md sections 2 and 4):
//   minimise  sum_i m_i |x_i - x*_i|^2        (the paper's Eq. 1, ||M^1/2 (q' - q)||^2)
//   over the points that are not fixed, subject to
//   - linear rows        lo <= sum_k c_k . x_{p_k} <= hi          (glue; collision rows later);
//   - strain elements    F = sum_a x_{v[a]} G.row(a)  (3x3, F = D_q D_u^-1):
//       upper LMI  [[s_max I, F], [F^T, s_max I]] >= 0            (sigma_max(F) <= s_max, exact)
//       lower LMI  (R^T F + F^T R) / 2 >= s_min I                 (Kovalsky et al.'s convex subset
//                                                                 of sigma_min >= s_min, det F > 0)
// A triangle is an element whose fourth point is its auxiliary vertex; it carries its normal at the
// start of the step, against which "flipped" is measured.
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/types.hpp"

namespace taut {

using Mat43 = Eigen::Matrix<double, 4, 3>;

struct ProjElement {
  std::array<int, 4> v{};   // point indices
  Mat43 G = Mat43::Zero();  // F = sum_a x_{v[a]} * G.row(a)
  double s_min = 0, s_max = std::numeric_limits<double>::infinity();
  bool upper = true, lower = true;  // which LMIs the element imposes
  Mat3 frame = Mat3::Identity();    // R of the lower LMI (a rotation)
  bool fixed_frame = false;         // keep `frame` (collision determinants: the start of the step's frame)
  bool triangle = false;            // v[3] is the triangle's auxiliary vertex
  // A thread of an anisotropic triangle (directional_element): F = (F_tri a) e_1^T is of rank one,
  // its upper LMI is |F_tri a| <= s_max, exact, and it is never flipped.
  bool directional = false;
  Vec3 normal0 = Vec3::Zero();  // triangles: unit normal at the start of the step
  int source = -1;              // caller's index (model triangle or tetrahedron)
};

struct LinearTerm {
  int point;
  Vec3 coef;
};

// A row of an anisotropic triangle (issue 22), linear in x but built about a configuration,
// each kind conservative whatever that configuration: at any x that meets it, the limit it stands
// for holds. F2 is the 3x2 in-plane part of the triangle's F, R2 = U V^T its polar factor about the
// configuration, S = sqrt(F2^T F2) the stretch tensor.
//   stretch (lower bound lo on a thread a): (R2 a) . (F2 a) >= lo. Since |R2 a| = 1 this is at
//     most |F2 a|, so the thread's stretch is at least lo.
//   bias (upper bound s on the shear a^T S b): with d = (a + b)/sqrt 2 or (a - b)/sqrt 2,
//     +-a^T S b = d^T S d - tr(S)/2 <= |F2 d| - <R2, F2>/2 (Cauchy-Schwarz, and tr S = ||F2||_*
//     >= <R2, F2> for any R2 with orthonormal columns), and |y| <= g . y for the eight sign
//     vectors g = +-u +- e2 +- e3 of an orthonormal basis (u along F2 d at the configuration): the
//     octahedron inside the ball. So the eight rows (g d^T - R2 / 2) : F2 <= s bound the shear.
//     At the configuration itself the bound is tight up to |S d| - d^T S d, which is zero where d
//     is an eigenvector of S (threads stretched alike) and of second order otherwise.
// update_frame_row writes `form` (the row's value is <form, F2>) and the terms; row_truth gives
// the exact function each row bounds (|F2 a|, or |F2 d| - ||F2||_* / 2).
struct FrameRow {
  enum class Kind { Stretch, Bias };
  std::array<int, 4> v{};   // the triangle's element points
  Mat43 G = Mat43::Zero();  // its F = sum_a x_{v[a]} G.row(a)
  Kind kind = Kind::Stretch;
  Vec3 d = Vec3::UnitX();             // rest-frame direction: the thread, or the bias (third component 0)
  std::array<int, 3> signs{1, 1, 1};  // bias: the signs of u, e2 and e3 in g
  Mat32 form = Mat32::Zero();
};

struct LinearRow {
  std::vector<LinearTerm> terms;
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  std::string label;              // what it came from, for reports ("glue 3")
  std::optional<FrameRow> frame;  // terms follow this frame (update_frames)
};

// A stiffness term of the objective: d_b^T K d_b, with d_b the block's points' x - x* stacked.
// A point index of -1 is not in this problem (a zone's metric keeps only its own points; a
// principal submatrix of a PSD matrix is PSD, so what is left is still a metric).
struct MetricBlock {
  std::array<int, 4> v{-1, -1, -1, -1};
  Eigen::Matrix<double, 12, 12> K = Eigen::Matrix<double, 12, 12>::Zero();  // symmetric PSD, kg
};

struct ProjectionProblem {
  Eigen::VectorXd mass;     // kg, per point
  Points target;            // x*, one row per point
  std::vector<char> fixed;  // per point: held at its target
  std::vector<ProjElement> elements;
  std::vector<LinearRow> rows;
  // Optional: the objective becomes sum_i m_i |d_i|^2 + sum_b d_b^T K_b d_b (d = x - x*). The
  // strain stage sets dt^2 times the elastic Hessian at x* here, the metric of the step's own
  // incremental potential (DESIGN.md section 2; docs/solvers.md, "The projection's metric"): the
  // mass metric alone moves vertices in directions that strain their stiff neighbours.
  std::vector<MetricBlock> metric;
  // Optional, one row per point: a configuration that meets the limits (the start of the step).
  // Frames from the targets can make Kovalsky's convex subset empty (a crumpled target); frames
  // from a configuration that meets the limits never do, so project() falls back on them.
  Points fallback;

  int num_points() const { return int(target.rows()); }
};

// F of an element at positions x.
Mat3 element_F(const ProjElement& e, const Points& x);

// Strain of one element as the limits see it: for triangles the singular values of the 3x2 part
// of F (the triangle's own strain), for tetrahedra those of F.
struct ElementCheck {
  double sigma_min, sigma_max, violation;  // violation = max(0, sigma_max - s_max, s_min - sigma_min)
  bool flipped;                            // triangle: normal against normal0; tetrahedron: det F <= 0
};
ElementCheck check_element(const ProjElement& e, const Points& x);

struct ProblemCheck {
  double max_violation = 0;  // over elements
  int flipped = 0;
  double max_row_violation = 0;  // over linear rows
  double objective = 0;          // sum m_i |x_i - x*_i|^2
};
// (objective false: ProblemCheck::objective is left 0, for a caller that has it at hand)
ProblemCheck check_problem(const ProjectionProblem& p, const Points& x, bool objective = true);
// sum_k coef_k . x_point_k, the value a row bounds (what solvers see)
double row_value(const LinearRow& r, const Points& x);
// What the row promises at x: row_value, or for a frame row its exact measure (FrameRow).
double row_truth(const LinearRow& r, const Points& x);
// Linearises a frame row about positions x: its form, then its terms (one per triangle vertex, so
// that the pattern never changes); returns how far the form moved (Frobenius).
double update_frame_row(LinearRow& r, const Points& x);

double projection_objective(const ProjectionProblem& p, const Points& x);

// Throws std::invalid_argument naming the first inconsistency (sizes, indices, limits).
void validate(const ProjectionProblem& p);

// Kovalsky frames: R of the polar decomposition F = R S with the reflection removed (det R = +1).
Mat3 polar_rotation(const Mat3& F);
// Sets every element's frame from x; returns the largest change |R_new - R_old| (Frobenius).
// `binding`, when given, receives the largest change among the frames whose constraint binds at
// x with its old frame (lower LMIs within a small band of their limit, and every frame row). A
// lower LMI slack at x stays slack when its frame turns to x's polar factor (for any rotation R,
// lambda_min(sym(R^T F)) <= sigma_min(F), with equality at the polar factor), so x stays optimal
// as far as that constraint goes: its turn cannot lower the objective.
double update_frames(ProjectionProblem& p, const Points& x, double* binding = nullptr);

// What update_frames changes, kept aside to put a round's frames back (project()'s loose rounds).
struct FrameSet {
  std::vector<Mat3> elements;                      // every element's frame
  std::vector<std::pair<size_t, LinearRow>> rows;  // the frame rows, by index
};
FrameSet frames_of(const ProjectionProblem& p);
void set_frames(ProjectionProblem& p, const FrameSet& f);  // f from frames_of of this problem

}  // namespace taut
