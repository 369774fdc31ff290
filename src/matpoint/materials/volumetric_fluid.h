#pragma once
/// Weakly compressible fluid (equation of state on J only) with optional Newtonian viscosity:
///   psi = kappa/2 (J - 1)^2                                                         [J/m^3]
///   P   = kappa (J - 1) J F^-T,  pressure p = -kappa (J - 1)                        [Pa]
///   tau = J sigma = kappa (J - 1) J I + J 2 mu_v dev(D),  D = (grad v + grad v^T)/2 [Pa]
/// The particle keeps J only (uses_F = false): J <- (1 + dt tr grad v) J.
/// Parameters: `bulk_modulus` kappa [Pa], `viscosity` mu_v [Pa s] (default 0).
#include <cmath>

#include "matpoint/core/json_reader.h"
#include "matpoint/core/types.h"

namespace matpoint {

template <class T, int dim>
struct VolumetricFluid {
    static constexpr const char* name = "volumetric_fluid";
    static constexpr bool uses_F = false;
    static constexpr bool requires_positive_J = true;

    struct Params {
        double kappa = 0, viscosity = 0;
    };
    static Params read(JsonReader& r) {
        Params p;
        p.kappa = r.positive("bulk_modulus");
        p.viscosity = r.positive_or("viscosity", 0.0, true);
        return p;
    }

    T kappa = T(0), viscosity = T(0);
    VolumetricFluid() = default;
    explicit VolumetricFluid(const Params& p) : kappa(T(p.kappa)), viscosity(T(p.viscosity)) {}

    T psi(const Mat<T, dim>& F) const {
        const T J = F.determinant();
        return T(0.5) * kappa * (J - T(1)) * (J - T(1));
    }
    Mat<T, dim> first_piola(const Mat<T, dim>& F) const {
        const T J = F.determinant();
        return kappa * (J - T(1)) * J * F.inverse().transpose();
    }
    /// F is not used (identity for fluid particles); C = grad v [1/s].
    Mat<T, dim> kirchhoff(const Mat<T, dim>&, T J, const Mat<T, dim>& C) const {
        Mat<T, dim> tau = Mat<T, dim>::Zero();
        if (viscosity > T(0)) {
            const Mat<T, dim> D = T(0.5) * (C + C.transpose());
            tau = (T(2) * viscosity * J) * D;
            tau.diagonal().array() -= (T(2) * viscosity * J / T(dim)) * D.trace();
        }
        tau.diagonal().array() += kappa * (J - T(1)) * J;
        return tau;
    }
    /// Pressure p = -kappa (J - 1) [Pa].
    T pressure(T J) const { return -kappa * (J - T(1)); }
    T small_strain_lambda() const { return kappa; }
    T small_strain_mu() const { return T(0); }
    T wave_speed(T density) const { return std::sqrt(kappa / density); }
    T kinematic_viscosity(T density) const { return viscosity / density; }
};

}  // namespace matpoint
