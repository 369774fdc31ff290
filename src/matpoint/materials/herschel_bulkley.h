#pragma once
/// Mud, toothpaste, foam: Herschel-Bulkley elasto-viscoplasticity [Yue et al. 2015, sec. 3], here
/// on St. Venant-Kirchhoff-Hencky elasticity (materials/stvk_hencky.h) instead of the paper's
/// neo-Hookean split, so that the flow rule acts on the Kirchhoff deviator s = 2 mu dev(eps)
/// exactly. In simple shear the material flows as
///   tau_xy = tau_y + K gamma_dot^n            (n = 1: Bingham with plastic viscosity K)
/// once the shear stress passes the yield stress tau_y, and is an elastic solid below it. Tensor
/// form: |s| = sqrt(2) (tau_y + K (sqrt(2) |D_p|)^n), D_p the plastic rate of deformation, which
/// the return mapping integrates implicitly over the step (no viscous limit on dt):
///   |s|_new = |s|_trial - 2 mu dt |D_p|(|s|_new),   dev(eps) <- dev(eps) |s|_new / |s|_trial,
/// solved for |s|_new in [sqrt(2) tau_y, |s|_trial] (in closed form for n = 1, else by Halley's
/// method, relaxed_norm). The volume (tr eps) stays elastic. No per-particle state: the
/// elastic F_e is all the flow remembers.
#include <algorithm>
#include <cmath>
#include <limits>

#include "matpoint/core/format.h"
#include "matpoint/core/json_reader.h"
#include "matpoint/core/svd.h"
#include "matpoint/core/types.h"
#include "matpoint/materials/elastic_parameters.h"
#include "matpoint/materials/plasticity.h"
#include "matpoint/materials/stvk_hencky.h"

namespace matpoint {

template <class T, int dim>
struct HerschelBulkley {
    static constexpr const char* name = "herschel_bulkley";
    static constexpr bool uses_F = true;
    static constexpr bool requires_positive_J = true;
    static constexpr const char* plastic_state = nullptr;
    static constexpr bool keeps_stress = true;

    struct Params {
        double mu = 0, lambda = 0;
        double yield_stress = 0;  ///< tau_y, in shear [Pa]
        double consistency = 0;   ///< K [Pa s^n]
        double flow_index = 1;    ///< n [-]
    };
    static Params read(JsonReader& r) {
        Params p;
        const LameParameters l = read_lame_parameters(r);
        p.mu = l.mu, p.lambda = l.lambda;
        p.yield_stress = r.positive("yield_stress", true);
        p.consistency = r.positive("consistency");
        p.flow_index = r.positive_or("flow_index", 1.0);
        if (p.flow_index < 0.1 || p.flow_index > 3)
            r.fail("flow_index", "must lie in [0.1, 3], got " + format_number(p.flow_index));
        return p;
    }

    HenckyElasticity<T, dim> elastic;
    T yield_stress = T(0), consistency = T(1), flow_index = T(1);
    HerschelBulkley() = default;
    explicit HerschelBulkley(const Params& p)
        : elastic{T(p.mu), T(p.lambda)},
          yield_stress(T(p.yield_stress)),
          consistency(T(p.consistency)),
          flow_index(T(p.flow_index)) {}

    T psi(const Mat<T, dim>& F) const { return elastic.psi(F); }
    Mat<T, dim> first_piola(const Mat<T, dim>& F) const { return elastic.first_piola(F); }
    Mat<T, dim> kirchhoff(const Mat<T, dim>& F, T, const Mat<T, dim>&) const { return elastic.kirchhoff(F); }

    /// |s|_new of the header for a trial norm s_trial > sqrt(2) tau_y. In y = sqrt(2) |D_p| >= 0:
    ///   h(y) = a y^n + b y - c = 0,  a = sqrt(2) K, b = k / sqrt(2), c = s_trial - sqrt(2) tau_y,
    /// k = 2 mu dt; h increases in y, and |s|_new = s_trial - k y / sqrt(2). n = 1 in closed form;
    /// else Halley's method (cubic convergence: 2-4 steps, one pow each) inside the bracket
    /// [0, y0], y0 = the smaller of the two one-term roots (an upper bound), bisecting where a step
    /// would leave it. Stops once a step moves y by under sqrt(epsilon) y: the error left is of
    /// the order of that step cubed.
    T relaxed_norm(T s_trial, T dt) const {
        const T r2 = T(std::sqrt(2.0));
        const T c = s_trial - r2 * yield_stress, k = T(2) * elastic.mu * dt;
        const T a = r2 * consistency, b = k / r2, n = flow_index;
        if (n == T(1)) return s_trial - k * c / (r2 * (a + b));
        T lo = T(0), hi = std::min(c / b, std::pow(c / a, T(1) / n));
        T y = hi;
        const T tolerance = std::sqrt(std::numeric_limits<T>::epsilon());
        for (int it = 0; it < 60; ++it) {
            const T ayn = a * std::pow(y, n);
            const T h = ayn + b * y - c;
            if (h == T(0)) break;  // the root itself (a step from it would bisect away)
            if (h > T(0)) hi = y;
            else lo = y;
            const T d1 = n * ayn / y + b, d2 = n * (n - T(1)) * ayn / (y * y);
            T next = y - T(2) * h * d1 / (T(2) * d1 * d1 - h * d2);
            if (!(next > lo && next < hi)) next = T(0.5) * (lo + hi);
            const bool done = std::abs(next - y) <= tolerance * y;
            y = next;
            if (done) break;
        }
        return s_trial - k * y / r2;
    }

    /// |s| - sqrt(2) tau_y [Pa] at F_e: <= 0 where the material is an elastic solid (the static
    /// yield surface; a flowing state lies above it by its viscous stress).
    T yield_function(const Mat<T, dim>& F, T) const {
        const LogStrainSplit<T, dim> e(HenckyElasticity<T, dim>::log_strain(signed_svd<T, dim>(F).sigma));
        return T(2) * elastic.mu * e.dev.norm() - T(std::sqrt(2.0)) * yield_stress;
    }

    /// The relaxation of the header (materials/plasticity.h); tau: the stress of the result.
    void project_plastic(Mat<T, dim>& F, T&, T dt, Mat<T, dim>* tau = nullptr) const {
        elastic.return_map(F, tau, [&](Vec<T, dim>& eps) {
            const LogStrainSplit<T, dim> e(eps);
            const T s_trial = T(2) * elastic.mu * e.dev.norm();
            if (!(s_trial > T(std::sqrt(2.0)) * yield_stress)) return false;
            eps = e.with_dev(e.dev * (relaxed_norm(s_trial, dt) / s_trial));
            return true;
        });
    }

    T small_strain_lambda() const { return elastic.lambda; }
    T small_strain_mu() const { return elastic.mu; }
    T wave_speed(T density) const { return elastic.wave_speed(density); }
    T kinematic_viscosity(T) const { return T(0); }
};

}  // namespace matpoint
