// The projection problem: deformation gradients and Kovalsky frames.
#include <catch2/catch.hpp>

#include <random>

#include "bench/fixtures.hpp"
#include "engine/projection/strain_problem.hpp"

using namespace taut;

TEST_CASE("projection: F is linear in the points and matches the direct computation", "[projection]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  Points x(8, 3);
  for (int i = 0; i < x.rows(); ++i) x.row(i) << u(rng), u(rng), u(rng);
  // triangle: the first two columns are the triangle's own gradient, the third x_aux - x_0
  const TriRest tr = triangle_rest(Vec3(0, 0, 0), Vec3(1, 0.1, 0), Vec3(0.2, 0.8, 0.1));
  const ProjElement t = triangle_element(0, 1, 2, 3, tr.Dm_inv, Vec3::UnitZ(), 0.9, 1.1);
  const Mat3 Ft = element_F(t, x);
  const Mat32 F2 = triangle_F(x.row(0), x.row(1), x.row(2), tr.Dm_inv);
  CHECK((Ft.leftCols<2>() - F2).norm() < 1e-13);
  CHECK((Ft.col(2) - (x.row(3) - x.row(0)).transpose()).norm() < 1e-13);
  // tetrahedron
  const TetRest te = tet_rest(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0.1, 1, 0), Vec3(0.2, 0.3, 0.9));
  const ProjElement k = tet_element({4, 5, 6, 7}, te.Dm_inv, 0.9, 1.1);
  CHECK((element_F(k, x) - tet_F(x.row(4), x.row(5), x.row(6), x.row(7), te.Dm_inv)).norm() < 1e-13);
  // linear (no constant part): F(a x + b y) = a F(x) + b F(y)
  Points y = Points::Random(8, 3);
  const double a = 0.7, b = -1.3;
  for (const ProjElement* e : {&t, &k})
    CHECK((element_F(*e, Points(a * x + b * y)) - (a * element_F(*e, x) + b * element_F(*e, y))).norm() < 1e-12);
}

TEST_CASE("projection: Kovalsky frames are rotations, with the reflection removed", "[projection]") {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    Mat3 F;
    for (int i = 0; i < 9; ++i) F.data()[i] = n(rng);
    const Mat3 R = polar_rotation(F);
    CHECK((R.transpose() * R - Mat3::Identity()).norm() < 1e-12);
    CHECK(R.determinant() == Approx(1.0).margin(1e-12));
    if (F.determinant() > 0) {
      // the polar factor: R^T F symmetric positive definite
      const Mat3 S = R.transpose() * F;
      CHECK((S - S.transpose()).norm() < 1e-10);
      CHECK(Eigen::SelfAdjointEigenSolver<Mat3>(S).eigenvalues().minCoeff() > 0);
    }
  }
}

TEST_CASE("projection: the metric's objective and checks", "[projection]") {
  // Two points of mass 2 and 3 and one block over them (point -1 absent): the objective is
  // sum m |d|^2 + d^T K d; validate refuses a block that is not symmetric or names no point.
  ProjectionProblem p;
  p.mass = Eigen::Vector2d(2.0, 3.0);
  p.target = Points::Zero(2, 3);
  p.fixed = {0, 0};
  MetricBlock b;
  b.v = {1, -1, 0, -1};
  Eigen::Matrix<double, 12, 12> A = Eigen::Matrix<double, 12, 12>::Random();
  b.K = A * A.transpose();
  p.metric.push_back(b);
  Points x(2, 3);
  x << 0.1, -0.2, 0.3, 0.5, 0.4, -0.1;
  Eigen::Matrix<double, 12, 1> d = Eigen::Matrix<double, 12, 1>::Zero();
  d.segment<3>(0) = x.row(1).transpose();
  d.segment<3>(6) = x.row(0).transpose();
  const double expect = 2.0 * x.row(0).squaredNorm() + 3.0 * x.row(1).squaredNorm() + d.dot(b.K * d);
  CHECK(std::abs(projection_objective(p, x) - expect) <= 1e-12 * expect);
  CHECK_NOTHROW(validate(p));
  ProjectionProblem bad = p;
  bad.metric[0].K(0, 1) += 1.0;  // not symmetric
  CHECK_THROWS_AS(validate(bad), std::invalid_argument);
  bad = p;
  bad.metric[0].v[1] = 2;  // no such point
  CHECK_THROWS_AS(validate(bad), std::invalid_argument);
}

TEST_CASE("projection: the elastic metric is dt^2 times PSD element Hessians over real points", "[projection]") {
  SheetSpec spec;
  spec.cells = {3, 3};
  spec.limits = std::array<double, 2>{0.9, 1.1};
  SimDef d = sheet_def(spec);
  d.dt = 0.02;
  const Model model = build_model(d);
  Points x = model.X;
  x.col(0) *= 1.2;  // stretched: the stress is positive, and the Hessian is not the rest one
  const std::vector<MetricBlock> m = elastic_metric(model, 0, x);
  REQUIRE(m.size() == model.tris.size());
  for (const MetricBlock& b : m) {
    CHECK(b.v[3] == -1);  // a triangle's auxiliary point is not elastic
    for (int a = 0; a < 3; ++a) CHECK((b.v[size_t(a)] >= 0 && b.v[size_t(a)] < model.num_vertices()));
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> eig(b.K);
    CHECK(eig.eigenvalues().minCoeff() >= -1e-12 * eig.eigenvalues().maxCoeff());
    CHECK(eig.eigenvalues().maxCoeff() > 0);
  }
  // dt^2 scaling: half the step, a quarter of the metric
  d.dt = 0.01;
  const std::vector<MetricBlock> m2 = elastic_metric(build_model(d), 0, x);
  CHECK((m2[0].K - 0.25 * m[0].K).norm() <= 1e-12 * m[0].K.norm());
}

TEST_CASE("projection: update_frames tells the frames of binding lower limits from the others", "[projection]") {
  // Two unit tetrahedra turned by 0.2 rad about z from their frames (the identity), one stretched
  // to 1.02 within [0.95, 1.05] (its lower LMI slack: sym(F) >= 1.02 cos 0.2 = 0.9997), one at
  // sigma = 0.95 (its lower LMI, sym(F) >= 0.95 cos 0.2, below the limit: binding). Both frames
  // turn by |Rz - I|; only the second counts as binding (solver.cpp stops rounds on that figure).
  const double theta = 0.2;
  const Mat3 Rz = Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
  const Mat3 rest = Mat3::Identity();
  auto problem = [&](double sigma) {
    ProjectionProblem p;
    p.mass = Eigen::VectorXd::Ones(4);
    p.target = Points::Zero(4, 3);
    p.fixed.assign(4, 0);
    p.elements.push_back(tet_element({0, 1, 2, 3}, rest, 0.95, 1.05));
    p.elements[0].frame = Mat3::Identity();
    Points x = Points::Zero(4, 3);
    for (int a = 1; a < 4; ++a) x.row(a) = (sigma * Rz * rest.col(a - 1)).transpose();
    return std::make_pair(p, x);
  };
  const double turn = (Rz - Mat3::Identity()).norm();
  {
    auto [p, x] = problem(1.02);
    double binding = -1;
    CHECK(update_frames(p, x, &binding) == Approx(turn).epsilon(1e-12));
    CHECK(binding == 0.0);
    CHECK((p.elements[0].frame - Rz).norm() < 1e-12);  // the frame still moves
  }
  {
    auto [p, x] = problem(0.95);
    double binding = -1;
    CHECK(update_frames(p, x, &binding) == Approx(turn).epsilon(1e-12));
    CHECK(binding == Approx(turn).epsilon(1e-12));
  }
}
