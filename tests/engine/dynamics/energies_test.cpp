// Finite-difference checks of every energy's analytic gradient and Hessian.
#include <catch2/catch.hpp>
#include <map>
#include <random>

#include "bench/fixtures.hpp"
#include "engine/dynamics/energies.hpp"

using namespace taut;

namespace {

// Central differences have error O(eps^2 * f''') ~ 1e-10 relative here; with roundoff
// O(1e-16 / eps) ~ 1e-11. A relative tolerance of 1e-6 sits far above both and far below
// the size of any real mistake (a wrong term changes entries by O(1) relative).
constexpr double kEps = 1e-5;
constexpr double kRelTol = 1e-6;

template <int N, typename F>
void check_derivatives(const Eigen::Matrix<double, N, 1>& x0, F energy) {
  Eigen::Matrix<double, N, 1> g;
  Eigen::Matrix<double, N, N> H;
  energy(x0, &g, &H);
  Eigen::Matrix<double, N, 1> g_fd;
  Eigen::Matrix<double, N, N> H_fd;
  for (int i = 0; i < N; ++i) {
    Eigen::Matrix<double, N, 1> xp = x0, xm = x0;
    xp[i] += kEps;
    xm[i] -= kEps;
    Eigen::Matrix<double, N, 1> gp, gm;
    const double ep = energy(xp, &gp, nullptr), em = energy(xm, &gm, nullptr);
    g_fd[i] = (ep - em) / (2 * kEps);
    H_fd.col(i) = (gp - gm) / (2 * kEps);
  }
  const double gscale = std::max(1.0, g.norm()), hscale = std::max(1.0, H.norm());
  INFO("gradient error " << (g - g_fd).norm() / gscale << ", Hessian error " << (H - H_fd).norm() / hscale);
  CHECK((g - g_fd).norm() <= kRelTol * gscale);
  CHECK((H - H_fd).norm() <= kRelTol * hscale);
  CHECK((H - H.transpose()).norm() <= 1e-12 * hscale);
}

template <int N>
Eigen::Matrix<double, N, 1> stack(const Vec3 (&x)[N / 3]) {
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N / 3; ++i) v.template segment<3>(3 * i) = x[i];
  return v;
}

}  // namespace

TEST_CASE("membrane energy: gradient and Hessian match finite differences", "[energy]") {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  const Vec3 X[3] = {{0, 0, 0}, {0.1, 0, 0}, {0.02, 0.09, 0}};
  const TriRest rest = triangle_rest(X[0], X[1], X[2]);
  const MembraneParams p{500.0, 50.0};
  for (int trial = 0; trial < 20; ++trial) {
    // stretched, compressed and sheared configurations
    Vec3 x[3];
    for (int i = 0; i < 3; ++i) x[i] = X[i] * (0.5 + std::abs(u(rng)) * 3) + 0.1 * Vec3(u(rng), u(rng), u(rng));
    check_derivatives<9>(stack<9>(x), [&](const Vec9& q, Vec9* g, Mat9* H) {
      const Vec3 y[3] = {q.segment<3>(0), q.segment<3>(3), q.segment<3>(6)};
      return membrane_energy(y, rest, p, g, H);
    });
  }
}

TEST_CASE("membrane energy: zero at rest and invariant under rotation", "[energy]") {
  const Vec3 X[3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const TriRest rest = triangle_rest(X[0], X[1], X[2]);
  CHECK(rest.area == Approx(0.5));
  const MembraneParams p{500.0, 50.0};
  const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 y[3] = {R * X[0] + Vec3(1, 2, 3), R * X[1] + Vec3(1, 2, 3), R * X[2] + Vec3(1, 2, 3)};
  Vec9 g;
  CHECK(membrane_energy(y, rest, p, &g, nullptr) == Approx(0).margin(1e-20));
  CHECK(g.norm() == Approx(0).margin(1e-12));
  // uniaxial stretch by s along the first axis: E_uu = (s^2 - 1) / 2, energy = area * stretch / 2 * E_uu^2
  const double s = 1.1, Euu = 0.5 * (s * s - 1);
  const Vec3 z[3] = {X[0], s * X[1], X[2]};
  CHECK(membrane_energy(z, rest, p, nullptr, nullptr) == Approx(0.5 * 0.5 * 500.0 * Euu * Euu));
}

TEST_CASE("membrane projected tangent is positive semi-definite, and exact in tension", "[energy]") {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  const MembraneParams p{500.0, 50.0};
  for (int trial = 0; trial < 50; ++trial) {
    Mat32 F;
    for (int k = 0; k < 6; ++k) F.data()[k] = u(rng);
    Mat6 exact, projected;
    membrane_psi(F, p, nullptr, &exact, false);
    membrane_psi(F, p, nullptr, &projected, true);
    const double lmin = Eigen::SelfAdjointEigenSolver<Mat6>(projected).eigenvalues().minCoeff();
    CHECK(lmin >= -1e-9 * projected.norm());
    const Mat2 E = 0.5 * (F.transpose() * F - Mat2::Identity());
    Mat2 S;
    S << p.stretch * E(0, 0), p.shear * E(0, 1), p.shear * E(1, 0), p.stretch * E(1, 1);
    if (Eigen::SelfAdjointEigenSolver<Mat2>(S).eigenvalues().minCoeff() >= 0)
      CHECK((exact - projected).norm() <= 1e-12 * exact.norm());
  }
}

TEST_CASE("membrane: the projected Hessian plus what it dropped is the exact Hessian", "[energy]") {
  // Newton factorises H + N (x) I_3 first (the exact Hessian); N must be exactly what the stress
  // clamp removed, negative semi-definite, and zero in tension. 1e-12 relative: rounding only.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  const Vec3 X[3] = {{0, 0, 0}, {0.1, 0, 0}, {0.02, 0.09, 0}};
  const TriRest rest = triangle_rest(X[0], X[1], X[2]);
  const MembraneParams p{500.0, 50.0};
  int compressed = 0;
  for (int trial = 0; trial < 40; ++trial) {
    Vec3 x[3];
    const double scale = trial % 2 ? 0.7 + 0.2 * std::abs(u(rng)) : 1.1 + std::abs(u(rng));
    for (int i = 0; i < 3; ++i) x[i] = X[i] * scale + 0.02 * Vec3(u(rng), u(rng), u(rng));
    Mat9 exact, projected;
    Mat3 N;
    membrane_energy(x, rest, p, nullptr, &exact, false);
    membrane_energy(x, rest, p, nullptr, &projected, true, &N);
    Mat9 sum = projected;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) sum.block<3, 3>(3 * a, 3 * b).diagonal().array() += N(a, b);
    CHECK((sum - exact).norm() <= 1e-12 * exact.norm());
    CHECK(Eigen::SelfAdjointEigenSolver<Mat9>(projected).eigenvalues().minCoeff() >= -1e-12 * exact.norm());
    const double nmax = Eigen::SelfAdjointEigenSolver<Mat3>(N).eigenvalues().maxCoeff();
    CHECK(nmax <= 1e-12 * exact.norm());
    compressed += N.norm() > 0 ? 1 : 0;
  }
  CHECK(compressed >= 10);  // the compressed half of the trials exercises the dropped part
}

TEST_CASE("project_psd: the result plus what it dropped is the input", "[energy]") {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 10; ++trial) {
    Mat12 A;
    for (int k = 0; k < 144; ++k) A.data()[k] = u(rng);
    A = (A + A.transpose()).eval();
    if (trial == 0) A = A * A.transpose();  // already PSD: nothing dropped
    Mat12 H = A, dropped;
    project_psd(H, &dropped);
    CHECK((H + dropped - A).norm() <= 1e-12 * A.norm());
    CHECK(Eigen::SelfAdjointEigenSolver<Mat12>(H).eigenvalues().minCoeff() >= -1e-12 * A.norm());
    CHECK(Eigen::SelfAdjointEigenSolver<Mat12>(dropped).eigenvalues().maxCoeff() <= 1e-12 * A.norm());
    if (trial == 0) CHECK(dropped.norm() == 0);
  }
}

TEST_CASE("neo-Hookean energy: gradient and Hessian match finite differences, inverted too", "[energy]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  const Vec3 X[4] = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}};
  const TetRest rest = tet_rest(X[0], X[1], X[2], X[3]);
  CHECK(rest.volume == Approx(0.1 * 0.1 * 0.1 / 6));
  const NeoHookeanParams p = neo_hookean_from_young(1e5, 0.4);
  for (int trial = 0; trial < 20; ++trial) {
    Vec3 x[4];
    for (int i = 0; i < 4; ++i) x[i] = X[i] + Vec3(u(rng), u(rng), u(rng));
    if (trial % 4 == 0) std::swap(x[1], x[2]);  // inverted element
    check_derivatives<12>(stack<12>(x), [&](const Vec12& q, Vec12* g, Mat12* H) {
      const Vec3 y[4] = {q.segment<3>(0), q.segment<3>(3), q.segment<3>(6), q.segment<3>(9)};
      return tet_energy(y, rest, p, g, H);
    });
  }
}

TEST_CASE("neo-Hookean energy: zero with zero stress at rest: matches linear elasticity", "[energy]") {
  const double E = 1e5, nu = 0.3;
  const NeoHookeanParams p = neo_hookean_from_young(E, nu);
  Mat3 P;
  Mat9 dPdF;
  CHECK(neo_hookean_psi(Mat3::Identity(), p, &P, &dPdF) == Approx(0).margin(1e-12));
  CHECK(P.norm() == Approx(0).margin(1e-9));
  // small uniaxial strain eps with no lateral strain: psi = (lambda_L / 2 + mu) eps^2
  const double mu = E / (2 * (1 + nu)), lame = E * nu / ((1 + nu) * (1 - 2 * nu)), eps = 1e-4;
  Mat3 F = Mat3::Identity();
  F(0, 0) += eps;
  CHECK(neo_hookean_psi(F, p, nullptr, nullptr) == Approx((0.5 * lame + mu) * eps * eps).epsilon(1e-3));
}

TEST_CASE("bending: gradient and Hessian match finite differences: zero for rigid and in-plane motion", "[energy]") {
  const Vec3 X[4] = {{0, 0, 0}, {1, 0, 0}, {0.4, 0.8, 0}, {0.6, -0.7, 0}};
  Hinge h;
  REQUIRE(make_hinge(X[0], X[1], X[2], X[3], 1e-3, h));
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  Vec3 x[4];
  for (int i = 0; i < 4; ++i) x[i] = X[i] + Vec3(u(rng), u(rng), u(rng));
  check_derivatives<12>(stack<12>(x), [&](const Vec12& q, Vec12* g, Mat12* H) {
    const Vec3 y[4] = {q.segment<3>(0), q.segment<3>(3), q.segment<3>(6), q.segment<3>(9)};
    return hinge_energy(h, y, g, H);
  });
  // any affine map of the flat hinge (rotation, in-plane stretch, translation) costs nothing
  Mat3 A = Eigen::AngleAxisd(0.9, Vec3(0.2, 1, 0.4).normalized()).toRotationMatrix();
  A.col(0) *= 1.3;
  Vec3 y[4];
  for (int i = 0; i < 4; ++i) y[i] = A * X[i] + Vec3(0.3, -2, 5);
  CHECK(hinge_energy(h, y, nullptr, nullptr) == Approx(0).margin(1e-18));
}

TEST_CASE("bending: a small fold by theta costs bend * |e|^2 / (A0 + A1) * theta^2 / 2", "[energy]") {
  const Vec3 X[4] = {{0, 0, 0}, {1, 0, 0}, {0.5, 0.5, 0}, {0.5, -0.5, 0}};
  Hinge h;
  const double bend = 2e-3;
  REQUIRE(make_hinge(X[0], X[1], X[2], X[3], bend, h));
  const double theta = 1e-3;
  Vec3 y[4] = {X[0], X[1], Eigen::AngleAxisd(theta, Vec3::UnitX()) * X[2], X[3]};
  const double areas = 0.25 + 0.25;
  // first-order in theta: the model linearises the angle
  CHECK(hinge_energy(h, y, nullptr, nullptr) == Approx(0.5 * bend * 1.0 / areas * theta * theta).epsilon(1e-3));
}

namespace {

// The hinges of a flat mesh (rest positions X in the z = 0 plane, triangles F) wrapped onto a
// cylinder of curvature k whose axis lies at `angle` to x: their energy per area, over B k^2 / 2.
// The area is each hinge's share, a third of its two triangles, so that the border (where
// triangles have fewer hinges) does not count.
double cylinder_energy_ratio(const TriMesh& mesh, double k, double angle, double bend) {
  std::vector<Vec3> X;
  std::vector<std::array<int, 3>> F;
  for (int v = 0; v < int(mesh.x.rows()); ++v) X.push_back(mesh.x.row(v).transpose());
  for (int t = 0; t < int(mesh.f.rows()); ++t) F.push_back({mesh.f(t, 0), mesh.f(t, 1), mesh.f(t, 2)});
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (int f = 0; f < int(F.size()); ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = F[f][e], b = F[f][(e + 1) % 3];
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  const Vec3 u(std::cos(angle), std::sin(angle), 0), w(-std::sin(angle), std::cos(angle), 0);
  auto wrap = [&](const Vec3& p) {
    const double s = p.dot(u);
    return Vec3(std::sin(k * s) / k, p.dot(w), (1 - std::cos(k * s)) / k);
  };
  auto opposite = [&](int f, int a, int b) {
    for (int v : F[f])
      if (v != a && v != b) return v;
    return -1;
  };
  auto area = [&](int f) { return 0.5 * (X[F[f][1]] - X[F[f][0]]).cross(X[F[f][2]] - X[F[f][0]]).norm(); };
  double energy = 0, share = 0;
  for (const auto& [e, faces] : edge_faces) {
    if (faces.size() != 2) continue;
    const int v[4] = {e.first, e.second, opposite(faces[0], e.first, e.second), opposite(faces[1], e.first, e.second)};
    Hinge h;
    REQUIRE(make_hinge(X[v[0]], X[v[1]], X[v[2]], X[v[3]], bend, h));
    Vec3 y[4];
    for (int i = 0; i < 4; ++i) y[i] = wrap(X[v[i]]);
    energy += hinge_energy(h, y, nullptr, nullptr);
    share += (area(faces[0]) + area(faces[1])) / 3;
  }
  return energy / (share * bend * k * k / 2);
}

}  // namespace

TEST_CASE("bending: bend is the flexural rigidity, B k^2 / 2 per area on a cylinder", "[energy]") {
  // An equilateral mesh of 20 x 20 vertices, 5 cm edges, bent to a radius of 1 m (hinge angles of
  // about 0.03 rad, where the model's linearised angle is exact to 1e-4). The hinge sum is a
  // discretisation of the integral of k^2 / 2: measured 0.98 to 1.01 of it at any axis. 2% is
  // that error; a wrong weight (discrete shells' 3 |e|^2 / (A0 + A1)) is off by 200%.
  const double bend = 1e-4;
  const TriMesh mesh = equilateral_mesh(0.05, 20, 20);
  for (double angle : {0.0, 0.3, M_PI / 4, M_PI / 2}) {
    INFO("axis at " << angle << " rad");
    CHECK(cylinder_energy_ratio(mesh, 1.0, angle, bend) == Approx(1.0).epsilon(0.02));
  }
}

TEST_CASE("project_psd clamps negative eigenvalues and keeps the rest", "[energy]") {
  Mat9 H = Mat9::Random();
  H = 0.5 * (H + H.transpose()).eval();
  Mat9 P = H;
  project_psd(P);
  const auto before = Eigen::SelfAdjointEigenSolver<Mat9>(H).eigenvalues();
  const auto after = Eigen::SelfAdjointEigenSolver<Mat9>(P).eigenvalues();
  for (int i = 0; i < 9; ++i) CHECK(after[i] == Approx(std::max(0.0, before[i])).margin(1e-12));
}
