#pragma once
/// Polar decomposition F = R S with R a proper rotation (det R = +1), robust for inverted F.
#include <Eigen/SVD>
#include <cmath>
#include <limits>

#include "matpoint/core/lanes.h"
#include "matpoint/core/types.h"

namespace matpoint {

/// Rotation closest to F in the Frobenius norm among proper rotations.
/// 2D: closed form R = rot(theta), theta = atan2(F10 - F01, F00 + F11), exact for every F (also det F <= 0).
/// 3D: SVD F = U Sigma V^T with the sign of the smallest singular value flipped when needed so that
///     det U = det V = 1 [Irving et al. 2004; Stomakhin et al. 2012], R = U V^T.
template <class T, int dim>
Mat<T, dim> closest_rotation(const Mat<T, dim>& F) {
    if constexpr (dim == 2) {
        const T x = F(0, 0) + F(1, 1);
        const T y = F(1, 0) - F(0, 1);
        // sqrt, not hypot: F's entries are far from overflow, and hypot costs several times more.
        const T r2 = x * x + y * y;
        Mat<T, 2> R;
        if (r2 == T(0)) {
            R.setIdentity();
            return R;
        }
        const T inv_r = T(1) / std::sqrt(r2);
        const T c = x * inv_r, s = y * inv_r;
        R << c, -s, s, c;
        return R;
    } else {
        Eigen::JacobiSVD<Mat<T, 3>> svd(F, Eigen::ComputeFullU | Eigen::ComputeFullV);
        Mat<T, 3> U = svd.matrixU();
        Mat<T, 3> V = svd.matrixV();
        if (U.determinant() < 0) U.col(2) *= T(-1);
        if (V.determinant() < 0) V.col(2) *= T(-1);
        return U * V.transpose();
    }
}

/// closest_rotation for a batch of 3 x 3 matrices (core/lanes.h). Where det F > 0 the closest
/// rotation is F's orthogonal polar factor, found by Newton's iteration X <- (g X + X^-T / g) / 2
/// with Frobenius-norm scaling g = (|X^-1| / |X|)^(1/2) [Higham 1986], every lane at once: until
/// every lane's step is below 1e-4 of |X| (at most 40 iterations), then two unscaled ones (the
/// convergence is quadratic: 1e-8, then below round-off). Where det F <= 0 (inverted or
/// flat) or F is not finite, the polar factor is not the closest rotation (or there is none):
/// those lanes, rare in a simulation, take the scalar closest_rotation (signed SVD).
template <class T>
[[gnu::always_inline]] inline LaneMat<T, 3> closest_rotation_lanes(const LaneMat<T, 3>& F) {
    auto cofactor = [](const LaneMat<T, 3>& X) __attribute__((always_inline)) {
        LaneMat<T, 3> c;  // column j = column j+1 x column j+2 of X: c = det(X) X^-T
        for (int j = 0; j < 3; ++j) {
            const int a = (j + 1) % 3, b = (j + 2) % 3;
            for (int r = 0; r < 3; ++r) {
                const int r1 = (r + 1) % 3, r2 = (r + 2) % 3;
                c(r, j) = X(r1, a) * X(r2, b) - X(r2, a) * X(r1, b);
            }
        }
        return c;
    };
    auto norm2 = [](const LaneMat<T, 3>& X) __attribute__((always_inline)) {
        Lanes<T> s{};
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) s += X(r, c) * X(r, c);
        return s;
    };
    const LaneMat<T, 3> cof0 = cofactor(F);
    const Lanes<T> det0 = F(0, 0) * cof0(0, 0) + F(1, 0) * cof0(1, 0) + F(2, 0) * cof0(2, 0);
    const LaneMask<T> newton = (det0 > T(0)) & (norm2(F) < std::numeric_limits<T>::infinity());
    LaneMat<T, 3> X;  // the identity (a fixed point) where the lane is left to the scalar path
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) X(r, c) = newton ? F(r, c) : broadcast<T>(r == c ? T(1) : T(0));
    const T tolerance = T(1e-8);  // squared: steps below 1e-4 of |X|
    int extra = 0;
    for (int k = 0; k < 40 && extra < 2; ++k) {
        const LaneMat<T, 3> cof = cofactor(X);
        const Lanes<T> det = X(0, 0) * cof(0, 0) + X(1, 0) * cof(1, 0) + X(2, 0) * cof(2, 0);
        const Lanes<T> inv_det = T(1) / det;
        const Lanes<T> nx = norm2(X), ny = norm2(cof) * inv_det * inv_det;
        // Scaled until the lanes converge, unscaled for the last two steps (g -> 1 anyway).
        const Lanes<T> g = extra > 0 ? broadcast<T>(T(1)) : lanes_sqrt<T>(lanes_sqrt<T>(ny / nx));
        const Lanes<T> a = T(0.5) * g, b = T(0.5) * inv_det / g;
        Lanes<T> step{};
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) {
                const Lanes<T> next = a * X(r, c) + b * cof(r, c);
                const Lanes<T> d = next - X(r, c);
                step += d * d;
                X(r, c) = next;
            }
        bool converged = true;
        const LaneMask<T> small = step <= tolerance * nx;
        for (int l = 0; l < lane_count<T>; ++l) converged = converged && small[l] != 0;
        if (converged || extra > 0) ++extra;
    }
    for (int l = 0; l < lane_count<T>; ++l) {
        if (newton[l]) continue;
        const Mat<T, 3> R = closest_rotation<T, 3>(lane(F, l));
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) X(r, c)[l] = R(r, c);
    }
    return X;
}

}  // namespace matpoint
