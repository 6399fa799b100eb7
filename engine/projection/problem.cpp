#include "engine/projection/problem.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <stdexcept>

#include "engine/measure/strain.hpp"

namespace taut {

Mat3 element_F(const ProjElement& e, const Points& x) {
  Mat3 F = Mat3::Zero();
  for (int a = 0; a < 4; ++a) F += x.row(e.v[a]).transpose() * e.G.row(a);
  return F;
}

ElementCheck check_element(const ProjElement& e, const Points& x) {
  const Mat3 F = element_F(e, x);
  ElementCheck c{};
  if (e.directional) {
    c.sigma_min = c.sigma_max = F.col(0).norm();
    c.flipped = false;
  } else if (e.triangle) {
    const Vec2 s = singular_values(Mat32(F.leftCols<2>()));
    c.sigma_min = s[0];
    c.sigma_max = s[1];
    const Vec3 x0 = x.row(e.v[0]), x1 = x.row(e.v[1]), x2 = x.row(e.v[2]);
    c.flipped = (x1 - x0).cross(x2 - x0).dot(e.normal0) <= 0.0;
  } else {
    const Vec3 s = singular_values(F);
    c.sigma_min = s[0];
    c.sigma_max = s[2];
    c.flipped = F.determinant() <= 0.0;
  }
  c.violation = 0.0;
  if (e.upper) c.violation = std::max(c.violation, c.sigma_max - e.s_max);
  if (e.lower) c.violation = std::max(c.violation, e.s_min - c.sigma_min);
  return c;
}

double projection_objective(const ProjectionProblem& p, const Points& x) {
  double f = (p.mass.array() * (x - p.target).rowwise().squaredNorm().array()).sum();
  for (const MetricBlock& b : p.metric) {
    Eigen::Matrix<double, 12, 1> d = Eigen::Matrix<double, 12, 1>::Zero();
    for (int a = 0; a < 4; ++a)
      if (b.v[a] >= 0) d.segment<3>(3 * a) = (x.row(b.v[a]) - p.target.row(b.v[a])).transpose();
    f += d.dot(b.K * d);
  }
  return f;
}

double row_value(const LinearRow& r, const Points& x) {
  double v = 0;
  for (const auto& t : r.terms) v += t.coef.dot(x.row(t.point).transpose());
  return v;
}

namespace {

Mat32 frame_row_F2(const FrameRow& f, const Points& x) {
  Mat32 F = Mat32::Zero();
  for (int a = 0; a < 4; ++a) F += x.row(f.v[a]).transpose() * f.G.block<1, 2>(a, 0);
  return F;
}

Mat32 polar_factor(const Mat32& F) {
  Eigen::JacobiSVD<Mat32> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);  // fixed size: no thin U
  return svd.matrixU().leftCols<2>() * svd.matrixV().transpose();
}

}  // namespace

double row_truth(const LinearRow& r, const Points& x) {
  if (!r.frame) return row_value(r, x);
  const FrameRow& f = *r.frame;
  const Mat32 F = frame_row_F2(f, x);
  const double along = (F * f.d.head<2>()).norm();
  if (f.kind == FrameRow::Kind::Stretch) return along;
  return along - 0.5 * singular_values(F).sum();
}

namespace {

// update_frame_row with F2 and its polar factor R given (the rows of one triangle share them)
double update_frame_row(LinearRow& r, const Mat32& F, const Mat32& R) {
  FrameRow& f = *r.frame;
  const Vec2 d = f.d.head<2>();
  Mat32 M;
  if (f.kind == FrameRow::Kind::Stretch) {
    M = (R * d) * d.transpose();
  } else {
    Vec3 u = F * d;
    u = u.norm() > 1e-12 ? Vec3(u.normalized()) : Vec3(R * d);
    Vec3 n = R.col(0).cross(R.col(1));
    n = (n - n.dot(u) * u).normalized();
    const Vec3 g = f.signs[0] * u + f.signs[1] * n.cross(u) + f.signs[2] * n;
    M = g * d.transpose() - 0.5 * R;
  }
  const double change = (M - f.form).norm();
  f.form = M;
  r.terms.clear();
  // <M, F2> = sum_a x_a . (M G2_a^T), G2_a the first two entries of G's row a
  for (int a = 0; a < 3; ++a) r.terms.push_back({f.v[a], M * f.G.block<1, 2>(a, 0).transpose()});
  return change;
}

}  // namespace

double update_frame_row(LinearRow& r, const Points& x) {
  const Mat32 F = frame_row_F2(*r.frame, x);
  return update_frame_row(r, F, polar_factor(F));
}

namespace {
// Fewer elements are checked on one thread (a parallel region costs more).
constexpr long kParallelChecks = 1024;
}  // namespace

ProblemCheck check_problem(const ProjectionProblem& p, const Points& x, bool objective) {
  ProblemCheck c;
  double max_violation = c.max_violation;
  int flipped = 0;
  const long ne = long(p.elements.size());
  // (ipm's trace checks every iterate: 2 ms an iteration on 18,432 triangles on one thread; a
  // maximum and a count do not depend on the order)
#pragma omp parallel for schedule(static) if (ne > kParallelChecks) reduction(max : max_violation) reduction(+ : flipped)
  for (long k = 0; k < ne; ++k) {
    const ElementCheck ec = check_element(p.elements[size_t(k)], x);
    max_violation = std::max(max_violation, ec.violation);
    flipped += ec.flipped ? 1 : 0;
  }
  c.max_violation = max_violation;
  c.flipped = flipped;
  for (const auto& r : p.rows) {
    const double v = row_truth(r, x);
    c.max_row_violation = std::max({c.max_row_violation, r.lo - v, v - r.hi});
  }
  if (objective) c.objective = projection_objective(p, x);
  return c;
}

void validate(const ProjectionProblem& p) {
  const int n = p.num_points();
  auto fail = [](const std::string& what) { throw std::invalid_argument("projection problem: " + what); };
  if (p.mass.size() != n || int(p.fixed.size()) != n) fail("mass, target and fixed sizes differ");
  for (int i = 0; i < n; ++i)
    if (!p.fixed[i] && !(p.mass[i] > 0.0 && std::isfinite(p.mass[i])))
      fail("point " + std::to_string(i) + " is free but its mass is not positive");
  if (!p.target.allFinite()) fail("targets are not finite");
  for (size_t k = 0; k < p.elements.size(); ++k) {
    const auto& e = p.elements[k];
    for (int a : e.v)
      if (a < 0 || a >= n) fail("element " + std::to_string(k) + " names point " + std::to_string(a));
    if (e.upper && !(e.s_max > 0.0 && std::isfinite(e.s_max)))
      fail("element " + std::to_string(k) + ": s_max must be positive");
    if (e.lower && !(e.s_min >= 0.0 && std::isfinite(e.s_min)))
      fail("element " + std::to_string(k) + ": s_min must be >= 0");
    if (e.upper && e.lower && e.s_min > e.s_max) fail("element " + std::to_string(k) + ": s_min > s_max");
  }
  for (size_t k = 0; k < p.rows.size(); ++k) {
    const auto& r = p.rows[k];
    if (r.lo > r.hi) fail("row " + std::to_string(k) + ": lo > hi");
    for (const auto& t : r.terms)
      if (t.point < 0 || t.point >= n) fail("row " + std::to_string(k) + " names point " + std::to_string(t.point));
    if (r.frame)
      for (int a : r.frame->v)
        if (a < 0 || a >= n) fail("frame row " + std::to_string(k) + " names point " + std::to_string(a));
  }
  for (size_t k = 0; k < p.metric.size(); ++k) {
    const MetricBlock& b = p.metric[k];
    for (int a : b.v)
      if (a < -1 || a >= n) fail("metric block " + std::to_string(k) + " names point " + std::to_string(a));
    if (!b.K.allFinite() || (b.K - b.K.transpose()).cwiseAbs().maxCoeff() > 1e-12 * b.K.cwiseAbs().maxCoeff())
      fail("metric block " + std::to_string(k) + " is not a finite symmetric matrix");
  }
}

Mat3 polar_rotation(const Mat3& F) {
  Eigen::JacobiSVD<Mat3> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3 V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0.0) U.col(2) = -U.col(2);  // flip the weakest direction
  return U * V.transpose();
}

namespace {
// A lower LMI binds at x when its least eigenvalue is within this share of the element's limit
// band (s_max - s_min, or s_min alone without an upper limit). A solve meets its active
// constraints to about its tolerance, far inside this; a constraint slack by more is inactive.
constexpr double kBindingBand = 1e-2;
// Frames of fewer elements are updated on one thread (a parallel region costs more).
constexpr long kParallelFrames = 256;
}  // namespace

double update_frames(ProjectionProblem& p, const Points& x, double* binding) {
  double change = 0, bound_change = 0;
  const long ne = long(p.elements.size());
  // (a polar decomposition per element: 20 ms a call on 18,432 triangles on one thread; the
  // maxima do not depend on the order)
#pragma omp parallel for schedule(static) if (ne > kParallelFrames) reduction(max : change, bound_change)
  for (long k = 0; k < ne; ++k) {
    ProjElement& e = p.elements[size_t(k)];
    if (e.fixed_frame) continue;
    const Mat3 F = element_F(e, x);
    const Mat3 R = polar_rotation(F);
    const double d = (R - e.frame).norm();
    change = std::max(change, d);
    if (binding && e.lower && d > bound_change) {
      const Mat3 m = e.frame.transpose() * F;
      const double lmin =
          Eigen::SelfAdjointEigenSolver<Mat3>(0.5 * (m + m.transpose()), Eigen::EigenvaluesOnly).eigenvalues()[0];
      const double band = kBindingBand * (e.upper ? e.s_max - e.s_min : e.s_min);
      if (lmin - e.s_min <= band) bound_change = d;
    }
    e.frame = R;
  }
  // a woven triangle's 18 rows come one after another and share its F2 and polar factor
  const FrameRow* last = nullptr;
  Mat32 F, R;
  for (auto& r : p.rows) {
    if (!r.frame) continue;
    if (!last || last->v != r.frame->v || last->G != r.frame->G) {
      F = frame_row_F2(*r.frame, x);
      R = polar_factor(F);
    }
    const double d = update_frame_row(r, F, R);
    change = std::max(change, d);
    bound_change = std::max(bound_change, d);  // (a frame row counts wherever it lies)
    last = &*r.frame;
  }
  if (binding) *binding = bound_change;
  return change;
}

FrameSet frames_of(const ProjectionProblem& p) {
  FrameSet f;
  f.elements.reserve(p.elements.size());
  for (const auto& e : p.elements) f.elements.push_back(e.frame);
  for (size_t k = 0; k < p.rows.size(); ++k)
    if (p.rows[k].frame) f.rows.emplace_back(k, p.rows[k]);
  return f;
}

void set_frames(ProjectionProblem& p, const FrameSet& f) {
  for (size_t k = 0; k < p.elements.size(); ++k) p.elements[k].frame = f.elements[k];
  for (const auto& [k, r] : f.rows) p.rows[k] = r;
}

}  // namespace taut
