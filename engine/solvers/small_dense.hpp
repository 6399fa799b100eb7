// Fixed-size dense kernels for ipm's per-element cones (3x3 and 6x6): Cholesky, a positive
// definiteness test and the symmetric eigenproblem. ipm calls them millions of times per solve;
// Eigen's LLT and SelfAdjointEigenSolver were a quarter of its time, and these take about two
// thirds of theirs (docs/solvers.md, "Small dense kernels").
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace taut::small {

// sqrt(x^2 + y^2), through std::hypot only where the squares could overflow or underflow (hypot's
// care costs more than the rest of a Givens rotation)
inline double norm2(double x, double y) {
  const double m = std::max(std::abs(x), std::abs(y));
  if (m > 1e-150 && m < 1e150) return std::sqrt(x * x + y * y);
  return std::hypot(x, y);
}

template <int K>
using Mat = Eigen::Matrix<double, K, K>;
template <int K>
using Vec = Eigen::Matrix<double, K, 1>;

// A = L L^T from A's lower triangle. False (L unspecified) when a pivot is not positive or not
// finite, as Eigen::LLT reports NumericalIssue.
template <int K>
bool cholesky(const Mat<K>& A, Mat<K>& L) {
  for (int j = 0; j < K; ++j) {
    double d = A(j, j);
    for (int p = 0; p < j; ++p) d -= L(j, p) * L(j, p);
    if (!(d > 0.0)) return false;
    const double ljj = std::sqrt(d), inv = 1.0 / ljj;
    L(j, j) = ljj;
    for (int i = j + 1; i < K; ++i) {
      double s = A(i, j);
      for (int p = 0; p < j; ++p) s -= L(i, p) * L(j, p);
      L(i, j) = s * inv;
    }
    for (int i = 0; i < j; ++i) L(i, j) = 0.0;
  }
  return true;
}

template <int K>
bool positive_definite(const Mat<K>& A) {
  Mat<K> L;
  return cholesky<K>(A, L);
}

// Symmetric eigenproblem A = V diag(w) V^T, eigenvalues ascending, V orthonormal. Householder
// reduction to tridiagonal form, then implicit QR steps with Wilkinson shifts (Golub and Van Loan,
// "Matrix Computations", 8.3). Reads A's lower triangle, as Eigen's solver does. False when a
// value is not finite or the QR steps do not converge (30 K of them; about 2 per eigenvalue is
// usual).
template <int K, bool kVectors>
bool sym_eigen_impl(const Mat<K>& A, Vec<K>& w, Mat<K>& V) {
  constexpr double eps = std::numeric_limits<double>::epsilon();
  Mat<K> T = A;
  for (int j = 1; j < K; ++j)
    for (int i = 0; i < j; ++i) T(i, j) = T(j, i);
  if constexpr (kVectors) V.setIdentity();
  // Householder: T <- H T H with H = I - beta v v^T zeroing column k below k + 1; V <- V H
  for (int k = 0; k + 2 < K; ++k) {
    double tail = 0.0;
    for (int i = k + 2; i < K; ++i) tail += T(i, k) * T(i, k);
    if (tail == 0.0) continue;
    const double x0 = T(k + 1, k);
    const double norm = std::sqrt(x0 * x0 + tail);
    const double alpha = x0 > 0 ? -norm : norm;
    double v[K];
    v[k + 1] = x0 - alpha;
    for (int i = k + 2; i < K; ++i) v[i] = T(i, k);
    const double vv = v[k + 1] * v[k + 1] + tail;
    const double beta = 2.0 / vv;
    double p[K];
    for (int i = k + 1; i < K; ++i) {
      double s = 0.0;
      for (int j = k + 1; j < K; ++j) s += T(i, j) * v[j];
      p[i] = beta * s;
    }
    double pv = 0.0;
    for (int i = k + 1; i < K; ++i) pv += p[i] * v[i];
    const double half = 0.5 * beta * pv;
    for (int i = k + 1; i < K; ++i) p[i] -= half * v[i];  // p is now w
    for (int i = k + 1; i < K; ++i)
      for (int j = k + 1; j < K; ++j) T(i, j) -= v[i] * p[j] + p[i] * v[j];
    T(k + 1, k) = T(k, k + 1) = alpha;
    for (int i = k + 2; i < K; ++i) T(i, k) = T(k, i) = 0.0;
    if constexpr (kVectors)
      for (int r = 0; r < K; ++r) {
        double s = 0.0;
        for (int j = k + 1; j < K; ++j) s += V(r, j) * v[j];
        s *= beta;
        for (int j = k + 1; j < K; ++j) V(r, j) -= s * v[j];
      }
  }
  double d[K], e[K];
  for (int i = 0; i < K; ++i) d[i] = T(i, i);
  for (int i = 0; i + 1 < K; ++i) e[i] = T(i + 1, i);
  e[K - 1] = 0.0;
  for (int i = 0; i < K; ++i)
    if (!std::isfinite(d[i]) || !std::isfinite(e[i])) return false;

  int end = K - 1, steps = 0;
  while (end > 0) {
    for (int i = 0; i < end; ++i)
      if (std::abs(e[i]) <= eps * (std::abs(d[i]) + std::abs(d[i + 1])) || std::abs(e[i]) < 1e-300) e[i] = 0.0;
    while (end > 0 && e[end - 1] == 0.0) --end;
    if (end == 0) break;
    if (++steps > 30 * K) return false;
    int start = end - 1;
    while (start > 0 && e[start - 1] != 0.0) --start;
    // Wilkinson shift: the eigenvalue of the trailing 2x2 block closer to its last entry
    const double td = 0.5 * (d[end - 1] - d[end]), ee = e[end - 1];
    const double h = norm2(td, ee);
    const double mu = td == 0.0 ? d[end] - std::abs(ee) : d[end] - ee * ee / (td + (td > 0 ? h : -h));
    double x = d[start] - mu, z = e[start];
    for (int k = start; k < end; ++k) {
      // G = [[c, s], [-s, c]] in the (k, k + 1) plane with G^T (x, z) = (r, 0); T <- G^T T G
      const double r = norm2(x, z);
      double c = 1.0, s = 0.0;
      if (r > 0.0) {
        c = x / r;
        s = -z / r;
      }
      if (k > start) e[k - 1] = r;
      const double a = d[k], b = e[k], dd = d[k + 1];
      d[k] = c * c * a - 2.0 * c * s * b + s * s * dd;
      d[k + 1] = s * s * a + 2.0 * c * s * b + c * c * dd;
      e[k] = c * s * (a - dd) + (c * c - s * s) * b;
      if (k + 1 < end) {
        x = e[k];
        z = -s * e[k + 1];
        e[k + 1] *= c;
      }
      if constexpr (kVectors)
        for (int i = 0; i < K; ++i) {
          const double vk = V(i, k), vk1 = V(i, k + 1);
          V(i, k) = c * vk - s * vk1;
          V(i, k + 1) = s * vk + c * vk1;
        }
    }
  }
  // ascending, vectors with their values
  for (int i = 0; i < K; ++i) {
    int m = i;
    for (int j = i + 1; j < K; ++j)
      if (d[j] < d[m]) m = j;
    if (m != i) {
      std::swap(d[i], d[m]);
      if constexpr (kVectors) V.col(i).swap(V.col(m));
    }
    w[i] = d[i];
  }
  if constexpr (kVectors) return w.allFinite() && V.allFinite();
  return w.allFinite();
}

template <int K>
bool sym_eigen(const Mat<K>& A, Vec<K>& w, Mat<K>& V) {
  return sym_eigen_impl<K, true>(A, w, V);
}

// Eigenvalues only (ascending): the same reduction and steps without the vectors.
template <int K>
bool sym_eigenvalues(const Mat<K>& A, Vec<K>& w) {
  Mat<K> unused;
  return sym_eigen_impl<K, false>(A, w, unused);
}

}  // namespace taut::small
