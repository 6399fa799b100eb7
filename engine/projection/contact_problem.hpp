#pragma once
// Projection problems of the collision stage (DESIGN.md section 3, the paper's 4.2): contact rows,
// the obstacles' points as fixed points, the paper's determinant constraints as lower LMIs, and the
// one problem that holds the strain constraints and the contacts together.
#include <array>
#include <optional>
#include <vector>

#include "engine/projection/contact.hpp"
#include "engine/projection/problem.hpp"
#include "engine/step/model.hpp"

namespace taut {

// The linear row of a contact (constant points folded into its bound).
LinearRow contact_row(const Contact& c);

// Appends a fixed point at x (an obstacle's point at the end of the step); returns its index.
int add_fixed_point(ProjectionProblem& p, const Vec3& x);

// The paper's determinant constraint: det[q1 - q0, q2 - q0, q3 - q0] > 0, the sign it has at the
// start of the step, through Kovalsky's convex subset with the start's frame (a 3x3 lower LMI).
// `order` gives, per element point, which of the contact's points it is (two may be swapped to
// make the start's determinant positive); the caller sets the element's point indices. None for
// a pair that keeps no side (it meets beside the face or edge, or starts flat).
std::optional<ProjElement> determinant_element(const Contact& c, const Points& x0, std::array<int, 4>& order);

// The strain constraints (and glue) of every strain-limited mesh in global point indices (each
// mesh's auxiliary points after the model's vertices), then a row per contact and a determinant
// element per contact that has one (source: the contact's index). Points: the model's vertices
// (pinned ones fixed), the auxiliary points, then the obstacles' fixed points.
struct ContactProblem {
  ProjectionProblem problem;
  size_t first_det = 0;      // elements before this are strain elements, from it determinants
  size_t first_contact = 0;  // rows before this are glue, from it contact rows
};
ContactProblem strain_and_contacts_problem(const Model& model, const Points& x0, const Points& target,
                                           const std::vector<Contact>& contacts);

// Harmon et al.'s impact zones: the model's vertices and one row per contact, nothing else.
ProjectionProblem contact_rows_problem(const Model& model, const Points& target, const std::vector<Contact>& contacts);

}  // namespace taut
