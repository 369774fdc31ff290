#pragma once
/// Fixed-size vector and matrix types used throughout matpoint, templated on scalar T and dimension dim.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cstdint>

namespace matpoint {

template <class T, int dim>
using Vec = Eigen::Matrix<T, dim, 1>;

template <class T, int dim>
using Mat = Eigen::Matrix<T, dim, dim>;

template <int dim>
using IVec = Eigen::Matrix<int, dim, 1>;

/// Angular momentum has one component in 2D (about z) and three in 3D.
template <class T, int dim>
using AngularVec = Eigen::Matrix<T, dim == 2 ? 1 : 3, 1>;

/// x cross v: scalar (as a 1-vector) in 2D, vector in 3D.
template <class T, int dim>
AngularVec<T, dim> cross(const Vec<T, dim>& a, const Vec<T, dim>& b) {
    if constexpr (dim == 2) {
        return AngularVec<T, dim>(a[0] * b[1] - a[1] * b[0]);
    } else {
        return a.cross(b);
    }
}

/// Axial vector of the skew part: for the 2x2 matrix B, B_yx - B_xy; in 3D the vector with
/// eps_abc B_cb (so that sum_i w d x (C d) = axial(C D^T) for APIC spin).
template <class T, int dim>
AngularVec<T, dim> axial(const Mat<T, dim>& B) {
    if constexpr (dim == 2) {
        return AngularVec<T, dim>(B(1, 0) - B(0, 1));
    } else {
        return AngularVec<T, dim>(B(2, 1) - B(1, 2), B(0, 2) - B(2, 0), B(1, 0) - B(0, 1));
    }
}

}  // namespace matpoint
