#pragma once
// Common value types: Eigen matrices with one row per vertex or element (ipc-toolkit style).
#include <Eigen/Dense>

namespace taut {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Mat32 = Eigen::Matrix<double, 3, 2>;

// one row per vertex; row-major so that the data is x0 y0 z0 x1 y1 z1 ... and maps onto a 3n vector
using Points = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Tris = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Tets = Eigen::Matrix<int, Eigen::Dynamic, 4, Eigen::RowMajor>;

inline Eigen::Map<Eigen::VectorXd> flat(Points& p) { return {p.data(), p.size()}; }
inline Eigen::Map<const Eigen::VectorXd> flat(const Points& p) { return {p.data(), p.size()}; }

}  // namespace taut
