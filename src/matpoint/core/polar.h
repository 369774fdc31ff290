#pragma once
/// Polar decomposition F = R S with R a proper rotation (det R = +1), robust for inverted F.
#include <Eigen/SVD>
#include <cmath>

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

}  // namespace matpoint
