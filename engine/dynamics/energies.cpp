#include "engine/dynamics/energies.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace taut {

NeoHookeanParams neo_hookean_from_young(double young, double poisson) {
  const double mu = young / (2.0 * (1.0 + poisson));
  const double lame = young * poisson / ((1.0 + poisson) * (1.0 - 2.0 * poisson));
  return {mu, lame + mu};
}

namespace {

// S with its negative eigenvalues clamped to zero
Mat2 clamp_psd(const Mat2& S) {
  Eigen::SelfAdjointEigenSolver<Mat2> es;
  es.computeDirect(S);
  if (es.eigenvalues().minCoeff() >= 0) return S;
  return es.eigenvectors() * es.eigenvalues().cwiseMax(0.0).asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

double membrane_psi(const Mat32& F, const MembraneParams& p, Mat32* P, Mat6* dPdF, bool project) {
  const Mat2 E = 0.5 * (F.transpose() * F - Mat2::Identity());
  const double psi = 0.5 * p.stretch * (E(0, 0) * E(0, 0) + E(1, 1) * E(1, 1)) + p.shear * E(0, 1) * E(0, 1);
  // S = dpsi/dE, written symmetrically (shear / 2 on each of E_uv and E_vu)
  auto stress = [&](const Mat2& e) {
    Mat2 s;
    s << p.stretch * e(0, 0), p.shear * e(0, 1), p.shear * e(1, 0), p.stretch * e(1, 1);
    return s;
  };
  const Mat2 S = stress(E);
  if (P) *P = F * S;
  if (dPdF) {
    const Mat2 Sg = project ? clamp_psd(S) : S;
    for (int k = 0; k < 6; ++k) {
      Mat32 dF = Mat32::Zero();
      dF(k % 3, k / 3) = 1.0;
      const Mat2 dE = 0.5 * (dF.transpose() * F + F.transpose() * dF);
      const Mat32 dP = dF * Sg + F * stress(dE);
      dPdF->col(k) = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(dP.data());
    }
  }
  return psi;
}

namespace {

Mat3 cofactor(const Mat3& F) {
  Mat3 c;
  c.col(0) = F.col(1).cross(F.col(2));
  c.col(1) = F.col(2).cross(F.col(0));
  c.col(2) = F.col(0).cross(F.col(1));
  return c;
}

// J (3*FC x 3*NV) maps stacked vertex positions to vec(F): F = sum_a x_a b_a^T.
template <int NV, int FC>
Eigen::Matrix<double, 3 * FC, 3 * NV> dF_dx(const Eigen::Matrix<double, FC, FC>& Dm_inv) {
  Eigen::Matrix<double, FC, NV> b;
  b.template rightCols<NV - 1>() = Dm_inv.transpose();
  b.col(0) = -Dm_inv.transpose().rowwise().sum();
  Eigen::Matrix<double, 3 * FC, 3 * NV> J = Eigen::Matrix<double, 3 * FC, 3 * NV>::Zero();
  for (int a = 0; a < NV; ++a)
    for (int c = 0; c < FC; ++c)
      for (int r = 0; r < 3; ++r) J(c * 3 + r, a * 3 + r) = b(c, a);
  return J;
}

}  // namespace

double neo_hookean_psi(const Mat3& F, const NeoHookeanParams& p, Mat3* P, Mat9* dPdF) {
  const Mat3 C = cofactor(F);
  const double J = F.col(0).dot(C.col(0));
  const double psi = 0.5 * p.mu * (F.squaredNorm() - 3.0) - p.mu * (J - 1.0) + 0.5 * p.lambda * (J - 1.0) * (J - 1.0);
  const double s = p.lambda * (J - 1.0) - p.mu;
  if (P) *P = p.mu * F + s * C;
  if (dPdF) {
    for (int k = 0; k < 9; ++k) {
      Mat3 dF = Mat3::Zero();
      dF(k % 3, k / 3) = 1.0;
      Mat3 dC;
      dC.col(0) = dF.col(1).cross(F.col(2)) + F.col(1).cross(dF.col(2));
      dC.col(1) = dF.col(2).cross(F.col(0)) + F.col(2).cross(dF.col(0));
      dC.col(2) = dF.col(0).cross(F.col(1)) + F.col(0).cross(dF.col(1));
      const Mat3 dP = p.mu * dF + p.lambda * C(k % 3, k / 3) * C + s * dC;
      dPdF->col(k) = Eigen::Map<const Vec9>(dP.data());
    }
  }
  return psi;
}

TriRest triangle_rest(const Vec3& X0, const Vec3& X1, const Vec3& X2) {
  // orthonormal frame in the triangle's plane, first axis along the first edge
  const Vec3 e1 = X1 - X0, e2 = X2 - X0;
  const Vec3 t = e1.normalized();
  const Vec3 n = e1.cross(e2);
  const Vec3 b = n.normalized().cross(t);
  Mat2 Dm;
  Dm << e1.dot(t), e2.dot(t), e1.dot(b), e2.dot(b);
  return {Dm.inverse(), 0.5 * n.norm()};
}

Vec2 rest_direction(const Vec3& X0, const Vec3& X1, const Vec3& X2, const Vec3& d) {
  const Vec3 t = (X1 - X0).normalized(), n = (X1 - X0).cross(X2 - X0).normalized(), b = n.cross(t);
  const Vec2 p(d.dot(t), d.dot(b));
  return p.norm() > 1e-6 * d.norm() ? Vec2(p.normalized()) : Vec2::Zero();
}

Mat32 triangle_F(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Mat2& Dm_inv) {
  Mat32 Dx;
  Dx.col(0) = x1 - x0;
  Dx.col(1) = x2 - x0;
  return Dx * Dm_inv;
}

TetRest tet_rest(const Vec3& X0, const Vec3& X1, const Vec3& X2, const Vec3& X3) {
  Mat3 Dm;
  Dm.col(0) = X1 - X0;
  Dm.col(1) = X2 - X0;
  Dm.col(2) = X3 - X0;
  return {Dm.inverse(), Dm.determinant() / 6.0};
}

Mat3 tet_F(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Vec3& x3, const Mat3& Dm_inv) {
  Mat3 Dx;
  Dx.col(0) = x1 - x0;
  Dx.col(1) = x2 - x0;
  Dx.col(2) = x3 - x0;
  return Dx * Dm_inv;
}

double membrane_energy(const Vec3 x[3], const TriRest& r, const MembraneParams& p, Vec9* g, Mat9* H, bool project,
                       Mat3* dropped) {
  const Mat32 F = triangle_F(x[0], x[1], x[2], r.Dm_inv);
  const Mat2 E = 0.5 * (F.transpose() * F - Mat2::Identity());
  const double psi = 0.5 * p.stretch * (E(0, 0) * E(0, 0) + E(1, 1) * E(1, 1)) + p.shear * E(0, 1) * E(0, 1);
  if (dropped) dropped->setZero();
  if (!g && !H) return r.area * psi;
  Mat2 S;
  S << p.stretch * E(0, 0), p.shear * E(0, 1), p.shear * E(1, 0), p.stretch * E(1, 1);
  // F = sum_a x_a b_a^T: vertex a moves F's columns by b(0, a) and b(1, a)
  Eigen::Matrix<double, 2, 3> b;
  b.rightCols<2>() = r.Dm_inv.transpose();
  b.col(0) = -r.Dm_inv.transpose().rowwise().sum();
  if (g) {
    const Mat32 P = F * S;
    for (int a = 0; a < 3; ++a) g->segment<3>(3 * a) = r.area * (b(0, a) * P.col(0) + b(1, a) * P.col(1));
  }
  if (H) {
    // The same tangent as membrane_psi's dPdF pulled back through F(x), in closed form:
    //   H = area (b^T S b (x) I_3 + k p p^T + k q q^T + mu/2 s s^T),
    // with p_a = b(0,a) f0, q_a = b(1,a) f1, s_a = b(0,a) f1 + b(1,a) f0 (f0, f1: F's columns,
    // k: stretch, mu: shear): the geometric term, then the material term, which has rank 3.
    const Mat2 Sg = project ? clamp_psd(S) : S;
    const Mat3 G = r.area * b.transpose() * Sg * b;
    if (dropped && project) *dropped = r.area * b.transpose() * (S - Sg) * b;
    Vec9 pv, qv, sv;
    for (int a = 0; a < 3; ++a) {
      pv.segment<3>(3 * a) = b(0, a) * F.col(0);
      qv.segment<3>(3 * a) = b(1, a) * F.col(1);
      sv.segment<3>(3 * a) = b(0, a) * F.col(1) + b(1, a) * F.col(0);
    }
    const double k = r.area * p.stretch, mu2 = 0.5 * r.area * p.shear;
    *H = k * (pv * pv.transpose() + qv * qv.transpose()) + mu2 * sv * sv.transpose();
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) H->block<3, 3>(3 * a, 3 * c).diagonal().array() += G(a, c);
  }
  return r.area * psi;
}

double tet_energy(const Vec3 x[4], const TetRest& r, const NeoHookeanParams& p, Vec12* g, Mat12* H) {
  const Mat3 F = tet_F(x[0], x[1], x[2], x[3], r.Dm_inv);
  Mat3 P;
  Mat9 dPdF;
  const double psi = neo_hookean_psi(F, p, g ? &P : nullptr, H ? &dPdF : nullptr);
  const double vol = std::abs(r.volume);
  if (g || H) {
    const auto J = dF_dx<4, 3>(r.Dm_inv);
    if (g) *g = vol * J.transpose() * Eigen::Map<const Vec9>(P.data());
    if (H) *H = vol * J.transpose() * dPdF * J;
  }
  return vol * psi;
}

bool make_hinge(const Vec3& X0, const Vec3& X1, const Vec3& X2, const Vec3& X3, double bend, Hinge& h) {
  // unfold the two rest triangles into one plane: the edge on the first axis,
  // x2 on the positive side and x3 on the negative side of it
  const Vec3 e = X1 - X0;
  const double len = e.norm();
  if (!(len > 0)) return false;
  const Vec3 t = e / len;
  auto unfold = [&](const Vec3& X, double side) {
    const Vec3 d = X - X0;
    const double along = d.dot(t);
    const double h = (d - along * t).norm();
    return Vec2(along, side * h);
  };
  const Vec2 p[4] = {Vec2(0, 0), Vec2(len, 0), unfold(X2, 1.0), unfold(X3, -1.0)};
  const double h2 = p[2].y(), h3 = -p[3].y();
  if (!(h2 > 0) || !(h3 > 0)) return false;
  auto det = [&](int a, int b, int c) {
    const Vec2 u = p[b] - p[a], w = p[c] - p[a];
    return u.x() * w.y() - u.y() * w.x();
  };
  // null vector of [1; u; v] (Cramer): sum K_i = 0 and sum K_i p_i = 0
  Eigen::Vector4d n(det(1, 2, 3), -det(0, 2, 3), det(0, 1, 3), -det(0, 1, 2));
  // rotating the triangle (x0, x1, x2) about the edge by theta moves x2 by h2 theta out of plane
  n /= n[2] * h2;
  h.K = n;
  const double A0 = 0.5 * len * h2, A1 = 0.5 * len * h3;
  // |e|^2 / (A0 + A1) summed over a flat mesh bent to curvature k gives the integral of k^2 (to
  // the mesh's accuracy), so `bend` is the plate's flexural rigidity B: energy density B k^2 / 2.
  h.weight = bend * len * len / (A0 + A1);
  return true;
}

double hinge_energy(const Hinge& h, const Vec3 x[4], Vec12* g, Mat12* H) {
  Vec3 s = Vec3::Zero();
  for (int i = 0; i < 4; ++i) s += h.K[i] * x[i];
  if (g)
    for (int i = 0; i < 4; ++i) g->segment<3>(3 * i) = h.weight * h.K[i] * s;
  if (H)
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) H->block<3, 3>(3 * i, 3 * j) = h.weight * h.K[i] * h.K[j] * Mat3::Identity();
  return 0.5 * h.weight * s.squaredNorm();
}

template <int N>
void project_psd(Eigen::Matrix<double, N, N>& H, Eigen::Matrix<double, N, N>* dropped) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(H);
  const auto& l = es.eigenvalues();
  if (l.minCoeff() >= 0) {
    if (dropped) dropped->setZero();
    return;
  }
  if (dropped) *dropped = es.eigenvectors() * l.cwiseMin(0.0).asDiagonal() * es.eigenvectors().transpose();
  H = es.eigenvectors() * l.cwiseMax(0.0).asDiagonal() * es.eigenvectors().transpose();
}

template void project_psd<9>(Eigen::Matrix<double, 9, 9>&, Eigen::Matrix<double, 9, 9>*);
template void project_psd<12>(Eigen::Matrix<double, 12, 12>&, Eigen::Matrix<double, 12, 12>*);

}  // namespace taut
