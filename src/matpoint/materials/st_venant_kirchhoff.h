#pragma once
/// St. Venant-Kirchhoff solid: linear elasticity in the Green strain E = (F^T F - I) / 2
/// [Bonet & Wood 2008, sec. 6.4.1]:
///   psi = mu E:E + lambda/2 (tr E)^2                                                [J/m^3]
///   P   = F (2 mu E + lambda tr(E) I)                                               [Pa]
///   tau = P F^T                                                                     [Pa]
/// Fine for small strains and large rotations; it softens and can invert under strong
/// compression (the energy stays finite at J = 0), so stiff impacts want neo_hookean.
/// This file is the worked example of docs/extending.md: one header plus one entry in AllModels.
#include "matpoint/core/json_reader.h"
#include "matpoint/core/types.h"
#include "matpoint/materials/elastic_parameters.h"

namespace matpoint {

template <class T, int dim>
struct StVenantKirchhoff {
    static constexpr const char* name = "st_venant_kirchhoff";
    static constexpr bool uses_F = true;
    static constexpr bool requires_positive_J = false;

    using Params = LameParameters;
    static Params read(JsonReader& r) { return read_lame_parameters(r); }

    T mu = T(0), lambda = T(0);
    StVenantKirchhoff() = default;
    explicit StVenantKirchhoff(const Params& p) : mu(T(p.mu)), lambda(T(p.lambda)) {}

    static Mat<T, dim> green_strain(const Mat<T, dim>& F) {
        return T(0.5) * (F.transpose() * F - Mat<T, dim>::Identity());
    }
    T psi(const Mat<T, dim>& F) const {
        const Mat<T, dim> E = green_strain(F);
        return mu * E.squaredNorm() + T(0.5) * lambda * E.trace() * E.trace();
    }
    Mat<T, dim> first_piola(const Mat<T, dim>& F) const {
        const Mat<T, dim> E = green_strain(F);
        Mat<T, dim> S = T(2) * mu * E;
        S.diagonal().array() += lambda * E.trace();
        return F * S;
    }
    Mat<T, dim> kirchhoff(const Mat<T, dim>& F, T, const Mat<T, dim>&) const { return first_piola(F) * F.transpose(); }
    T small_strain_lambda() const { return lambda; }
    T small_strain_mu() const { return mu; }
    T wave_speed(T density) const { return std::sqrt((lambda + T(2) * mu) / density); }
    T kinematic_viscosity(T) const { return T(0); }
};

}  // namespace matpoint
