#include "engine/solvers/narain.hpp"
#include "engine/stop.hpp"

#include "engine/timer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include <optimization.h>  // ALGLIB
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace taut {
namespace narain {

namespace {

// ARCSim's clamp_violation: the part of c that violates a constraint of the given sign.
inline double clamp_violation(double c, int sign) {
  return sign < 0 ? std::max(c, 0.0) : sign > 0 ? std::min(c, 0.0) : c;
}

// A unit vector perpendicular to the unit vector a.
Vec3 perpendicular(const Vec3& a) {
  Vec3 axis = Vec3::Zero();
  int i = 0;
  a.cwiseAbs().minCoeff(&i);
  axis[i] = 1.0;
  return a.cross(axis).normalized();
}

// SVD of the 3x2 part of F in closed form, singular values ascending: V from the eigenvectors of
// F^T F, u_k = F v_k / s_k, completed to an orthonormal pair where a singular value vanishes
// (there d s / d F is a subgradient; any completion serves). U and V come back as the first two
// columns of 3x3 matrices (V's third row and column zero), so that d s_k / d F = u_k v_k^T
// applies to the full F of a triangle element without touching its auxiliary column.
void svd32(const Mat3& F, Vec3& s, Mat3& U, Mat3& V) {
  const Mat32 A = F.leftCols<2>();
  Eigen::SelfAdjointEigenSolver<Mat2> es;
  es.computeDirect(A.transpose() * A);
  const Vec2 l = es.eigenvalues();  // ascending
  const Mat2 W = es.eigenvectors();
  s = Vec3(std::sqrt(std::max(0.0, l[0])), std::sqrt(std::max(0.0, l[1])), 0.0);
  Vec3 u1 = A * W.col(1);
  const double n1 = u1.norm();
  u1 = n1 > 0.0 ? Vec3(u1 / n1) : Vec3::UnitX();
  Vec3 u0 = A * W.col(0);
  u0 -= u1.dot(u0) * u1;
  const double n0 = u0.norm();
  u0 = n0 > 0.0 ? Vec3(u0 / n0) : perpendicular(u1);
  U.setZero();
  U.col(0) = u0;
  U.col(1) = u1;
  V.setZero();
  V.topLeftCorner<2, 2>() = W;
}

// SVD of a 3x3 F, singular values ascending (non-negative: an inverted element is not seen).
void svd33(const Mat3& F, Vec3& s, Mat3& U, Mat3& V) {
  const Eigen::JacobiSVD<Mat3> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 d = svd.singularValues();  // descending
  for (int k = 0; k < 3; ++k) {
    s[k] = d[2 - k];
    U.col(k) = svd.matrixU().col(2 - k);
    V.col(k) = svd.matrixV().col(2 - k);
  }
}

}  // namespace

// The set-up of ARCSim's formulation: unknowns, elements in its triangle and tetrahedron forms and
// rows, in the order its equations number them.
AugmentedLagrangian::AugmentedLagrangian(const ProjectionProblem& p, double mu) : p_(p), mu_(mu) {
  const int n = p.num_points();
  const int ne = int(p.elements.size());

  // unknowns: points neither fixed nor only a triangle's auxiliary vertex
  std::vector<char> aux(n, 0), used(n, 0);
  for (const auto& e : p.elements) {
    for (int a = 0; a < 4; ++a) (e.triangle && a == 3 ? aux : used)[e.v[a]] = 1;
  }
  for (const auto& r : p.rows)
    for (const auto& t : r.terms) used[t.point] = 1;
  var_of_.assign(n, -1);
  double inv_m = 0;
  for (int i = 0; i < n; ++i) {
    if (p.fixed[i] || (aux[i] && !used[i])) continue;
    var_of_[i] = int(vars_.size());
    vars_.push_back(i);
    inv_m += 1.0 / p.mass[i];
  }
  mbar_ = vars_.empty() ? 1.0 : inv_m / double(vars_.size());
  weight_.resize(Eigen::Index(vars_.size()));
  for (size_t j = 0; j < vars_.size(); ++j) weight_[Eigen::Index(j)] = mbar_ * p.mass[vars_[j]];

  // element constraints: per singular value, lower then upper (one equality when they coincide)
  sqrt_measure_.assign(ne, 0.0);
  con_begin_.assign(ne + 1, 0);
  for (int e = 0; e < ne; ++e) {
    const ProjElement& el = p.elements[e];
    con_begin_[e] = int(cons_.size());
    if (!el.upper && !el.lower) continue;
    const double det = el.triangle ? el.G.block<2, 2>(1, 0).determinant() : el.G.block<3, 3>(1, 0).determinant();
    const double measure = el.triangle ? 0.5 / std::abs(det) : 1.0 / (6.0 * std::abs(det));
    if (!(std::isfinite(measure) && measure > 0.0))
      throw std::invalid_argument("narain: element " + std::to_string(e) + " has no positive finite rest " +
                                  (el.triangle ? "area" : "volume"));
    sqrt_measure_[e] = std::sqrt(measure);
    const int dims = el.triangle ? 2 : 3;
    for (int k = 0; k < dims; ++k) {
      if (el.upper && el.lower && el.s_min == el.s_max) {
        cons_.push_back({k, 0, el.s_min});
        continue;
      }
      if (el.lower) cons_.push_back({k, +1, el.s_min});
      if (el.upper) cons_.push_back({k, -1, el.s_max});
    }
  }
  con_begin_[ne] = int(cons_.size());
  for (const auto& c : cons_) sign_.push_back(c.sign);

  // row constraints
  for (int r = 0; r < int(p.rows.size()); ++r) {
    const double lo = p.rows[r].lo, hi = p.rows[r].hi;
    if (lo == hi && std::isfinite(lo)) {
      row_cons_.push_back({r, 0, lo});
      continue;
    }
    if (std::isfinite(lo)) row_cons_.push_back({r, +1, lo});
    if (std::isfinite(hi)) row_cons_.push_back({r, -1, hi});
  }
  for (const auto& c : row_cons_) sign_.push_back(c.sign);
  lambda_.assign(sign_.size(), 0.0);

  // gradient gather: per unknown point, the element slots that touch it
  adj_begin_.assign(vars_.size() + 1, 0);
  for (int e = 0; e < ne; ++e)
    if (con_begin_[e + 1] > con_begin_[e])
      for (int a = 0; a < 4; ++a)
        if (var_of_[p.elements[e].v[a]] >= 0) ++adj_begin_[var_of_[p.elements[e].v[a]] + 1];
  for (size_t j = 0; j < vars_.size(); ++j) adj_begin_[j + 1] += adj_begin_[j];
  adj_.resize(adj_begin_.back());
  std::vector<int> fill(adj_begin_.begin(), adj_begin_.end() - 1);
  for (int e = 0; e < ne; ++e)
    if (con_begin_[e + 1] > con_begin_[e])
      for (int a = 0; a < 4; ++a)
        if (const int j = var_of_[p.elements[e].v[a]]; j >= 0) adj_[fill[j]++] = 4 * e + a;

  x_ = p.target;
  elem_grad_.assign(4 * size_t(ne), Vec3::Zero());
  elem_value_.assign(ne, 0.0);
  elem_violation_.assign(ne, 0.0);
  elem_flipped_.assign(ne, 0);
  row_value_.assign(p.rows.size(), 0.0);
}

void AugmentedLagrangian::gather(const Points& x, double* u) const {
  for (size_t j = 0; j < vars_.size(); ++j)
    for (int c = 0; c < 3; ++c) u[3 * j + c] = x(vars_[j], c);
}

void AugmentedLagrangian::scatter(const double* u, Points& x) const {
  for (size_t j = 0; j < vars_.size(); ++j)
    for (int c = 0; c < 3; ++c) x(vars_[j], c) = u[3 * j + c];
}

double AugmentedLagrangian::evaluate(const double* u, double* grad) { return pass(u, grad, Pass::Evaluate); }

void AugmentedLagrangian::update_multipliers(const double* u) { pass(u, nullptr, Pass::Update); }

// One pass over every constraint evaluates (or updates the multipliers of) the augmented
// Lagrangian; the two modes share the per-constraint arithmetic, so they stay one function.
double AugmentedLagrangian::pass(const double* u, double* grad, Pass mode) {
  const bool eval = mode == Pass::Evaluate;
  scatter(u, x_);
  const int ne = int(p_.elements.size());

  // elements: SVD, their constraint terms and slot gradients, and the statistics check_element keeps
#pragma omp parallel for schedule(static) if (ne > 4096)
  for (int e = 0; e < ne; ++e) {
    const ProjElement& el = p_.elements[e];
    const Mat3 F = element_F(el, x_);
    Vec3 s;
    Mat3 U, V;
    if (el.triangle)
      svd32(F, s, U, V);
    else
      svd33(F, s, U, V);
    const int dims = el.triangle ? 2 : 3;

    double violation = 0.0;
    if (el.upper) violation = std::max(violation, s[dims - 1] - el.s_max);
    if (el.lower) violation = std::max(violation, el.s_min - s[0]);
    elem_violation_[e] = violation;
    if (el.triangle) {
      const Vec3 x0 = x_.row(el.v[0]), x1 = x_.row(el.v[1]), x2 = x_.row(el.v[2]);
      elem_flipped_[e] = (x1 - x0).cross(x2 - x0).dot(el.normal0) <= 0.0;
    } else {
      elem_flipped_[e] = F.determinant() <= 0.0;
    }

    const double w = sqrt_measure_[e];
    double value = 0.0;
    Mat3 P = Mat3::Zero();  // dL/dF of this element's terms
    for (int j = con_begin_[e]; j < con_begin_[e + 1]; ++j) {
      const ElementCon& c = cons_[j];
      const double g = w * (s[c.k] - c.bound);
      if (!eval) {
        lambda_[j] = clamp_violation(lambda_[j] + mu_ * g, c.sign);
        continue;
      }
      const double cj = clamp_violation(g + lambda_[j] / mu_, c.sign);
      if (cj == 0.0) continue;
      value += 0.5 * mu_ * cj * cj;
      P += (mu_ * cj * w) * U.col(c.k) * V.col(c.k).transpose();
    }
    elem_value_[e] = value;
    if (eval)
      for (int a = 0; a < 4; ++a) elem_grad_[4 * e + a] = P * el.G.row(a).transpose();
  }

  // statistics, in a fixed order
  stats_ = Stats{};
  double value = 0.0;
  for (int e = 0; e < ne; ++e) {
    stats_.max_violation = std::max(stats_.max_violation, elem_violation_[e]);
    stats_.flipped += elem_flipped_[e];
    value += elem_value_[e];
  }
  for (size_t r = 0; r < p_.rows.size(); ++r) {
    const double v = row_value(p_.rows[r], x_);
    row_value_[r] = v;
    stats_.max_row_violation = std::max({stats_.max_row_violation, p_.rows[r].lo - v, v - p_.rows[r].hi});
  }

  // objective, and the gradient gathered per unknown point
  for (size_t j = 0; j < vars_.size(); ++j) {
    const int i = vars_[j];
    const Vec3 d = (x_.row(i) - p_.target.row(i)).transpose();
    const double wi = weight_[Eigen::Index(j)];
    stats_.objective += p_.mass[i] * d.squaredNorm();
    if (!eval) continue;
    value += 0.5 * wi * d.squaredNorm();
    Vec3 gj = wi * d;
    for (int k = adj_begin_[j]; k < adj_begin_[j + 1]; ++k) gj += elem_grad_[adj_[k]];
    for (int c = 0; c < 3; ++c) grad[3 * j + c] = gj[c];
  }

  // rows: v - bound against its sign
  const size_t first = cons_.size();
  for (size_t q = 0; q < row_cons_.size(); ++q) {
    const RowCon& c = row_cons_[q];
    double& lambda = lambda_[first + q];
    const double g = row_value_[c.row] - c.bound;
    if (!eval) {
      lambda = clamp_violation(lambda + mu_ * g, c.sign);
      continue;
    }
    const double cj = clamp_violation(g + lambda / mu_, c.sign);
    if (cj == 0.0) continue;
    value += 0.5 * mu_ * cj * cj;
    for (const auto& t : p_.rows[c.row].terms)
      if (const int j = var_of_[t.point]; j >= 0)
        for (int k = 0; k < 3; ++k) grad[3 * j + k] += mu_ * cj * t.coef[k];
  }
  return value;
}

}  // namespace narain

namespace {

// ARCSim's OptOptions defaults (eps_g, eps_f, eps_x) for every sub-solve.
constexpr double kEpsG = 1e-6, kEpsF = 1e-12, kEpsX = 1e-6;
// ARCSim's suggested first step of a sub-solve, per unknown.
constexpr double kSuggestedStepPerUnknown = 1e-3;

// What ALGLIB's callbacks share.
struct Run {
  narain::AugmentedLagrangian* al;
  Clock::time_point start;
  std::vector<TracePoint>* trace;
  std::vector<double> last_eval;  // where the last evaluation was (its stats are the AL's)
  std::vector<double> last_traced;
  std::vector<double> scratch;
  bool finite = true;

  double elapsed() const { return seconds_since(start); }

  bool same(const double* u, const std::vector<double>& v) const {
    return !v.empty() && std::equal(v.begin(), v.end(), u);
  }

  // A trace point at u, unless u is where the last one was.
  void record(const double* u) {
    if (same(u, last_traced)) return;
    if (!same(u, last_eval)) {  // the line search moved on: measure u again
      scratch.resize(last_eval.size());
      al->evaluate(u, scratch.data());
      last_eval.assign(u, u + scratch.size());
    }
    const auto& st = al->stats();
    TracePoint t{};
    t.wall_s = elapsed();
    t.max_violation = st.max_violation;
    t.flipped = st.flipped;
    t.objective = st.objective;
    t.primal_residual = st.max_row_violation;
    trace->push_back(t);
    last_traced.assign(u, u + last_eval.size());
  }
};

void value_and_gradient(const alglib::real_1d_array& u, double& f, alglib::real_1d_array& g, void* ptr) {
  Run& run = *static_cast<Run*>(ptr);
  const double* x = u.getcontent();
  f = run.al->evaluate(x, g.getcontent());
  run.last_eval.assign(x, x + u.length());
  if (!std::isfinite(f)) run.finite = false;
}

void report_iteration(const alglib::real_1d_array& u, double, void* ptr) {
  static_cast<Run*>(ptr)->record(u.getcontent());
}

std::string describe(const ProblemCheck& c, const ProjectionProblem& p) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "max violation %.3e, %d flipped", c.max_violation, c.flipped);
  std::string m = buf;
  if (!p.rows.empty()) {
    std::snprintf(buf, sizeof buf, ", max row violation %.3e", c.max_row_violation);
    m += buf;
  }
  return m;
}

class NarainSolver final : public ProjectionSolver {
 public:
  explicit NarainSolver(const SolverSettings& s) : s_(s) {}
  std::string name() const override { return "narain"; }
  bool uses_frames() const override { return false; }
  SolveReport solve(const ProjectionProblem& p, Points& x, bool warm) override;

 private:
  SolverSettings s_;
};

// ARCSim's outer loop (sub-solves with ALGLIB, multiplier updates, its stopping rules) with the
// trace and report kept as it goes.
SolveReport NarainSolver::solve(const ProjectionProblem& p, Points& x, bool warm) {
  SolveReport rep;
  rep.solver = "narain";
  rep.rounds = 1;
  const Clock::time_point start = Clock::now();
  auto finish = [&](SolveStatus status, std::string message) {
    rep.status = status;
    rep.message = std::move(message);
    record_result(rep, p, x);
    rep.wall_s = seconds_since(start);
    return rep;
  };
  // NumericalFailure with x = the targets (measured only when the problem is valid)
  auto fail = [&](std::string message, bool measure = true) {
    x = p.target;
    if (!measure) {
      if (!x.allFinite()) x.setZero();
      rep.status = SolveStatus::NumericalFailure;
      rep.message = "narain: " + std::move(message);
      rep.wall_s = seconds_since(start);
      return rep;
    }
    return finish(SolveStatus::NumericalFailure, "narain: " + std::move(message));
  };

  try {
    validate(p);
  } catch (const std::invalid_argument& e) {
    return fail(e.what(), false);
  }
  if (!(s_.narain_mu > 0.0 && std::isfinite(s_.narain_mu))) return fail("narain_mu must be positive and finite");
  const bool start_warm = warm && x.rows() == p.target.rows() && x.allFinite();
  std::unique_ptr<narain::AugmentedLagrangian> al;
  try {
    al = std::make_unique<narain::AugmentedLagrangian>(p, s_.narain_mu);
  } catch (const std::invalid_argument& e) {
    return fail(e.what());
  }
  const int n = al->num_unknowns();
  std::vector<double> u(n), grad(n);
  al->gather(start_warm ? x : p.target, u.data());
  x = p.target;  // fixed points and auxiliary vertices stay at their targets
  al->scatter(u.data(), x);

  const double tol = s_.tolerance;
  auto violation = [](const ProblemCheck& c) { return std::max(c.max_violation, c.max_row_violation); };
  ProblemCheck c = check_problem(p, x);
  if (n == 0) {  // nothing to move
    if (violation(c) <= tol) return finish(SolveStatus::Optimal, "");
    for (int e = 0; e < int(p.elements.size()); ++e)
      if (check_element(p.elements[e], x).violation > tol) rep.offending.push_back(e);
    return finish(SolveStatus::Infeasible,
                  "narain: no free point, and the fixed ones violate the limits: " + describe(c, p));
  }

  Run run{al.get(), start, &rep.trace, {}, {}, {}, true};
  al->evaluate(u.data(), grad.data());
  run.last_eval = u;
  run.record(u.data());
  if (violation(c) <= tol) return finish(SolveStatus::Optimal, "");

  const int budget = std::max(0, s_.max_iterations);
  const int inner = std::max(1, s_.narain_inner);
  int total = 0, sub = 0, last_count = -1, termination = 0;
  try {
    alglib::real_1d_array ua;
    ua.setcontent(n, u.data());
    alglib::mincgstate state;
    alglib::mincgreport cg;
    alglib::mincgcreate(ua, state);
    alglib::mincgsetxrep(state, true);
    while (total < budget) {
      check_stop();  // between batches: nothing may be thrown through ALGLIB's own frames
      alglib::mincgsetcond(state, kEpsG, kEpsF, kEpsX, std::min(inner, budget - total));
      if (sub > 0) alglib::mincgrestartfrom(state, ua);
      alglib::mincgsuggeststep(state, kSuggestedStepPerUnknown * n);
      alglib::mincgoptimize(state, value_and_gradient, report_iteration, &run);
      alglib::mincgresults(state, ua, cg);
      ++sub;
      termination = int(cg.terminationtype);
      last_count = int(cg.iterationscount);
      const double* ux = ua.getcontent();
      if (termination < 0 || !run.finite || !std::all_of(ux, ux + n, [](double v) { return std::isfinite(v); })) {
        rep.iterations = total + last_count;
        return fail("non-finite iterate after " + std::to_string(total + last_count) +
                    " CG iterations (ALGLIB termination " + std::to_string(termination) + "); returned the targets");
      }
      total += last_count;
      rep.iterations = total;
      run.record(ux);
      al->update_multipliers(ux);
      al->scatter(ux, x);
      c = check_problem(p, x);
      if (s_.verbose)
        std::fprintf(stderr, "narain: sub-solve %d: %d CG iterations (%d total), violation %.3e, %d flipped\n", sub,
                     last_count, total, violation(c), c.flipped);
      if (violation(c) <= tol || last_count == 0) break;
    }
    std::copy(ua.getcontent(), ua.getcontent() + n, u.begin());
  } catch (const alglib::ap_error& e) {
    return fail("ALGLIB: " + e.msg);
  }

  al->scatter(u.data(), x);
  if (!x.allFinite()) return fail("non-finite positions; returned the targets");
  rep.iterations = total;
  c = check_problem(p, x);
  if (violation(c) <= tol)
    return finish(
        SolveStatus::Optimal,
        c.flipped > 0 ? "narain: within the limits, but " + std::to_string(c.flipped) + " elements flipped" : "");
  if (last_count == 0 && total < budget)
    return finish(SolveStatus::IterationLimit,
                  "narain: the CG stopped moving after " + std::to_string(total) + " of " + std::to_string(budget) +
                      " CG iterations (a sub-solve made no iteration, ALGLIB termination " +
                      std::to_string(termination) + "; ARCSim's exit), short of the tolerance: " + describe(c, p));
  return finish(SolveStatus::IterationLimit, "narain: CG budget of " + std::to_string(budget) + " iterations spent (" +
                                                 std::to_string(sub) + " sub-solves): " + describe(c, p));
}

}  // namespace

std::unique_ptr<ProjectionSolver> make_narain_solver(const SolverSettings& s) {
  return std::make_unique<NarainSolver>(s);
}

}  // namespace taut
