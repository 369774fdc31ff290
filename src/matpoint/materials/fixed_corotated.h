#pragma once
/// Fixed-corotated elasticity [Stomakhin et al. 2012]:
///   psi = mu ||F - R||_F^2 + lambda/2 (J - 1)^2,  F = R S (polar, det R = +1)      [J/m^3]
///   P   = 2 mu (F - R) + lambda (J - 1) J F^-T                                      [Pa]
///   tau = P F^T = 2 mu (F - R) F^T + lambda (J - 1) J I                             [Pa]
/// Well defined for inverted elements (J <= 0): R stays a rotation.
#include <cmath>

#include "matpoint/core/json_reader.h"
#include "matpoint/core/lanes.h"
#include "matpoint/core/polar.h"
#include "matpoint/core/types.h"
#include "matpoint/materials/elastic_parameters.h"

namespace matpoint {

template <class T, int dim>
struct FixedCorotated {
    static constexpr const char* name = "fixed_corotated";
    static constexpr bool uses_F = true;
    static constexpr bool requires_positive_J = false;

    using Params = LameParameters;
    static Params read(JsonReader& r) { return read_lame_parameters(r); }

    T mu = T(0), lambda = T(0);
    FixedCorotated() = default;
    explicit FixedCorotated(const Params& p) : mu(T(p.mu)), lambda(T(p.lambda)) {}

    T psi(const Mat<T, dim>& F) const {
        const T J = F.determinant();
        return mu * (F - closest_rotation<T, dim>(F)).squaredNorm() + T(0.5) * lambda * (J - T(1)) * (J - T(1));
    }
    Mat<T, dim> first_piola(const Mat<T, dim>& F) const {
        const T J = F.determinant();
        // J F^-T is the cofactor matrix: defined also for singular F.
        const Mat<T, dim> cof = cofactor(F);
        return T(2) * mu * (F - closest_rotation<T, dim>(F)) + lambda * (J - T(1)) * cof;
    }
    Mat<T, dim> kirchhoff(const Mat<T, dim>& F, T J, const Mat<T, dim>&) const {
        Mat<T, dim> tau = T(2) * mu * (F - closest_rotation<T, dim>(F)) * F.transpose();
        tau.diagonal().array() += lambda * (J - T(1)) * J;
        return tau;
    }
    /// kirchhoff() for a batch of particles (core/lanes.h): the rotation of every lane at once,
    /// 2D in closed form (closest_rotation's), 3D by the polar iteration of closest_rotation_lanes.
    [[gnu::always_inline]] LaneMat<T, dim> kirchhoff_lanes(const LaneMat<T, dim>& F, Lanes<T> J, const LaneMat<T, dim>&) const {
        LaneMat<T, dim> R;
        if constexpr (dim == 2) {
            const Lanes<T> x = F(0, 0) + F(1, 1), y = F(1, 0) - F(0, 1);
            const Lanes<T> r2 = x * x + y * y;
            const LaneMask<T> zero = r2 == T(0);
            const Lanes<T> inv_r = T(1) / lanes_sqrt<T>(zero ? broadcast<T>(T(1)) : r2);
            const Lanes<T> c = zero ? broadcast<T>(T(1)) : x * inv_r, s = zero ? Lanes<T>{} : y * inv_r;
            R(0, 0) = c, R(0, 1) = -s, R(1, 0) = s, R(1, 1) = c;
        } else {
            R = closest_rotation_lanes<T>(F);
        }
        LaneMat<T, dim> D;  // 2 mu (F - R)
        for (int r = 0; r < dim; ++r)
            for (int c = 0; c < dim; ++c) D(r, c) = T(2) * mu * (F(r, c) - R(r, c));
        LaneMat<T, dim> tau;
        for (int r = 0; r < dim; ++r)
            for (int k = 0; k < dim; ++k) {
                Lanes<T> t = D(r, 0) * F(k, 0);
                for (int c = 1; c < dim; ++c) t += D(r, c) * F(k, c);
                tau(r, k) = t;
            }
        const Lanes<T> diagonal = lambda * (J - T(1)) * J;
        for (int a = 0; a < dim; ++a) tau(a, a) += diagonal;
        return tau;
    }
    T small_strain_lambda() const { return lambda; }
    T small_strain_mu() const { return mu; }
    T wave_speed(T density) const { return std::sqrt((lambda + T(2) * mu) / density); }
    T kinematic_viscosity(T) const { return T(0); }

    /// cof(F) = J F^-T.
    static Mat<T, dim> cofactor(const Mat<T, dim>& F) {
        Mat<T, dim> c;
        if constexpr (dim == 2) {
            c << F(1, 1), -F(1, 0), -F(0, 1), F(0, 0);
        } else {
            c.col(0) = F.col(1).cross(F.col(2));
            c.col(1) = F.col(2).cross(F.col(0));
            c.col(2) = F.col(0).cross(F.col(1));
        }
        return c;
    }
};

}  // namespace matpoint
