#pragma once
/// Compressible Neo-Hookean solid [Bonet & Wood 2008, eq. 6.28]:
///   psi = mu/2 (tr(F^T F) - dim) - mu log J + lambda/2 (log J)^2                   [J/m^3]
///   P   = mu (F - F^-T) + lambda log(J) F^-T                                        [Pa]
///   tau = P F^T = mu (F F^T - I) + lambda log(J) I                                  [Pa]
/// Undefined for J <= 0: the particle update stops the run there (requires_positive_J).
#include <cmath>

#include "matpoint/core/json_reader.h"
#include "matpoint/core/lanes.h"
#include "matpoint/core/types.h"
#include "matpoint/materials/elastic_parameters.h"

namespace matpoint {

template <class T, int dim>
struct NeoHookean {
    static constexpr const char* name = "neo_hookean";
    static constexpr bool uses_F = true;
    static constexpr bool requires_positive_J = true;

    using Params = LameParameters;
    static Params read(JsonReader& r) { return read_lame_parameters(r); }

    T mu = T(0), lambda = T(0);
    NeoHookean() = default;
    explicit NeoHookean(const Params& p) : mu(T(p.mu)), lambda(T(p.lambda)) {}

    T psi(const Mat<T, dim>& F) const {
        const T logJ = std::log(F.determinant());
        return T(0.5) * mu * ((F.transpose() * F).trace() - T(dim)) - mu * logJ + T(0.5) * lambda * logJ * logJ;
    }
    Mat<T, dim> first_piola(const Mat<T, dim>& F) const {
        const Mat<T, dim> FinvT = F.inverse().transpose();
        return mu * (F - FinvT) + lambda * std::log(F.determinant()) * FinvT;
    }
    /// tau(F, J, grad v); J = det F.
    Mat<T, dim> kirchhoff(const Mat<T, dim>& F, T J, const Mat<T, dim>&) const {
        Mat<T, dim> tau = mu * (F * F.transpose());
        tau.diagonal().array() += lambda * std::log(J) - mu;
        return tau;
    }
    /// kirchhoff() for a batch of particles (core/lanes.h): the same sums lane by lane, log J by
    /// lanes_log (within 2 ulp of std::log).
    [[gnu::always_inline]] LaneMat<T, dim> kirchhoff_lanes(const LaneMat<T, dim>& F, Lanes<T> J, const LaneMat<T, dim>&) const {
        LaneMat<T, dim> tau;
        for (int r = 0; r < dim; ++r)
            for (int c = r; c < dim; ++c) {
                Lanes<T> sum = F(r, 0) * F(c, 0);
                for (int k = 1; k < dim; ++k) sum += F(r, k) * F(c, k);
                tau(r, c) = tau(c, r) = mu * sum;
            }
        const Lanes<T> diagonal = lambda * lanes_log<T>(J) - mu;
        for (int r = 0; r < dim; ++r) tau(r, r) += diagonal;
        return tau;
    }
    /// Small-strain limit: linear elasticity with these Lame parameters.
    T small_strain_lambda() const { return lambda; }
    T small_strain_mu() const { return mu; }
    /// Sound (P-wave) speed at rest [m/s].
    T wave_speed(T density) const { return std::sqrt((lambda + T(2) * mu) / density); }
    T kinematic_viscosity(T) const { return T(0); }
};

}  // namespace matpoint
