// ipm's fixed-size kernels against Eigen's solvers, on the matrices ipm meets: symmetric positive
// definite with eigenvalue spreads from 1 to 1e12, clustered and repeated eigenvalues, indefinite
// and non-finite input.
#include <catch2/catch.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <random>

#include "engine/solvers/small_dense.hpp"

using namespace taut;

namespace {

// Q diag(l) Q^T with Q a random rotation and log10 of the eigenvalues uniform in [0, spread]
template <int K>
small::Mat<K> random_spd(std::mt19937& g, double spread, double scale) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  small::Mat<K> X;
  for (int i = 0; i < K * K; ++i) X.data()[i] = n(g);
  const small::Mat<K> Q = Eigen::HouseholderQR<small::Mat<K>>(X).householderQ();
  small::Vec<K> l;
  for (int i = 0; i < K; ++i) l[i] = scale * std::pow(10.0, spread * u(g));
  small::Mat<K> A = Q * l.asDiagonal() * Q.transpose();
  return 0.5 * (A + A.transpose());
}

// Accuracy relative to |A| (backward stable methods reach a small multiple of machine epsilon)
constexpr double kTol = 1e-13;

template <int K>
void check_eigen(const small::Mat<K>& A) {
  small::Vec<K> w, w2;
  small::Mat<K> V;
  REQUIRE(small::sym_eigen<K>(A, w, V));
  REQUIRE(small::sym_eigenvalues<K>(A, w2));
  const double a = A.norm();
  CHECK((A * V - V * w.asDiagonal()).norm() <= kTol * a);
  CHECK((V.transpose() * V - small::Mat<K>::Identity()).norm() <= kTol);
  for (int i = 0; i + 1 < K; ++i) CHECK(w[i] <= w[i + 1]);
  const small::Vec<K> ref = Eigen::SelfAdjointEigenSolver<small::Mat<K>>(A).eigenvalues();
  CHECK((w - ref).cwiseAbs().maxCoeff() <= kTol * a);
  CHECK((w2 - w).cwiseAbs().maxCoeff() <= kTol * a);
}

}  // namespace

TEMPLATE_TEST_CASE_SIG("small dense: the symmetric eigenproblem matches Eigen's", "", ((int K), K), 3, 6) {
  std::mt19937 g(7);
  for (const double spread : {0.0, 0.05, 1.0, 4.0, 12.0})
    for (const double scale : {1e-20, 1.0, 1e15})
      for (int t = 0; t < 50; ++t) check_eigen<K>(random_spd<K>(g, spread, scale));
  // repeated eigenvalues, a diagonal, an indefinite matrix, a tridiagonal one, zero
  check_eigen<K>(small::Mat<K>::Identity() * 3.0);
  small::Vec<K> d;
  for (int i = 0; i < K; ++i) d[i] = double(K - i) * (i % 2 ? -1.0 : 1.0);
  check_eigen<K>(d.asDiagonal());
  small::Mat<K> T = small::Mat<K>::Zero();
  for (int i = 0; i < K; ++i) {
    T(i, i) = 2.0;
    if (i + 1 < K) T(i, i + 1) = T(i + 1, i) = -1.0;
  }
  check_eigen<K>(T);
  small::Mat<K> Z = small::Mat<K>::Zero();
  small::Vec<K> w;
  small::Mat<K> V;
  REQUIRE(small::sym_eigen<K>(Z, w, V));
  CHECK(w.isZero());
  // only the lower triangle is read
  small::Mat<K> A = random_spd<K>(g, 2.0, 1.0), B = A;
  B.template triangularView<Eigen::StrictlyUpper>().setConstant(1e3);
  small::Vec<K> wa, wb;
  REQUIRE(small::sym_eigenvalues<K>(A, wa));
  REQUIRE(small::sym_eigenvalues<K>(B, wb));
  CHECK(wa == wb);
  // non-finite input is refused, not looped on
  A(K - 1, 0) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(small::sym_eigen<K>(A, w, V));
}

TEMPLATE_TEST_CASE_SIG("small dense: Cholesky matches Eigen's LLT and refuses what it refuses", "", ((int K), K), 3,
                       6) {
  std::mt19937 g(11);
  for (const double spread : {0.0, 3.0, 12.0})
    for (int t = 0; t < 50; ++t) {
      const small::Mat<K> A = random_spd<K>(g, spread, 1.0);
      small::Mat<K> L;
      REQUIRE(small::cholesky<K>(A, L));
      // backward error at any conditioning; the factor itself agrees with Eigen's to the
      // conditioning's multiple of that (its forward error grows with cond(A) = 10^spread)
      CHECK((L * L.transpose() - A).norm() <= kTol * A.norm());
      const small::Mat<K> ref = Eigen::LLT<small::Mat<K>>(A).matrixL();
      CHECK((L - ref).norm() <= kTol * std::pow(10.0, spread) * ref.norm());
      CHECK(L.template triangularView<Eigen::StrictlyUpper>().toDenseMatrix().isZero());
    }
  small::Mat<K> A = random_spd<K>(g, 1.0, 1.0);
  A(K - 1, K - 1) = -1.0;  // no longer positive definite
  CHECK_FALSE(small::positive_definite<K>(A));
  CHECK(Eigen::LLT<small::Mat<K>>(A).info() != Eigen::Success);
  CHECK_FALSE(small::positive_definite<K>(small::Mat<K>::Zero()));
  A = small::Mat<K>::Identity();
  A(1, 1) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(small::positive_definite<K>(A));
}
