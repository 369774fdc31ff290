#pragma once
/// St. Venant-Kirchhoff elasticity in Hencky (logarithmic) strain [Klar et al. 2016, sec. 4.1]:
/// with F = U diag(sigma) V^T (core/svd.h) and eps = log(sigma) the principal Hencky strains,
///   psi = mu |eps|^2 + lambda/2 (tr eps)^2                                          [J/m^3]
///   tau = U diag(2 mu eps + lambda tr(eps) 1) U^T                                    [Pa]
///   P   = U diag((2 mu eps + lambda tr(eps) 1) / sigma) V^T = tau F^-T              [Pa]
/// Isotropic, exact linear elasticity in the principal log strains (the stress of a uniaxial test
/// is E times the log strain), which makes the yield surfaces of the plastic models that build on
/// it (Drucker-Prager, von Mises, Herschel-Bulkley) simple sets in eps: HenckyElasticity below is
/// their shared elastic part. Defined for J > 0 only.
#include <cmath>
#include <limits>

#include "matpoint/core/json_reader.h"
#include "matpoint/core/svd.h"
#include "matpoint/core/types.h"
#include "matpoint/materials/elastic_parameters.h"

namespace matpoint {

/// The Hencky elasticity on principal values: the piece the plastic models share.
template <class T, int dim>
struct HenckyElasticity {
    T mu = T(0), lambda = T(0);

    /// Principal Kirchhoff stresses [Pa] of the principal log strains eps.
    Vec<T, dim> principal_tau(const Vec<T, dim>& eps) const {
        return T(2) * mu * eps + Vec<T, dim>::Constant(lambda * eps.sum());
    }
    T psi(const Mat<T, dim>& F) const {
        const Vec<T, dim> eps = log_strain(signed_svd<T, dim>(F).sigma);
        return mu * eps.squaredNorm() + T(0.5) * lambda * eps.sum() * eps.sum();
    }
    Mat<T, dim> first_piola(const Mat<T, dim>& F) const {
        const SignedSvd<T, dim> s = signed_svd<T, dim>(F);
        return s.with(principal_tau(log_strain(s.sigma)).cwiseQuotient(s.sigma));
    }
    Mat<T, dim> kirchhoff(const Mat<T, dim>& F) const {
        const SignedSvd<T, dim> s = signed_svd<T, dim>(F);
        return s.U * principal_tau(log_strain(s.sigma)).asDiagonal() * s.U.transpose();
    }
    /// The return mapping's frame for the plastic models on this elasticity: eps, the principal log
    /// strains of the trial F, go to `ret(eps)`, which moves them onto the yield surface and says
    /// whether it did; F is then rebuilt as U diag(exp(eps)) V^T. With `tau` (models that keep
    /// the stress, materials/plasticity.h) the Kirchhoff stress of the returned F_e is written
    /// there from the same decomposition, U diag(2 mu eps + lambda tr eps) U^T: the next P2G
    /// reads it instead of decomposing F_e again.
    /// In 2D without a decomposition where it is well conditioned (return_map_2d).
    template <class Return>
    void return_map(Mat<T, dim>& F, Mat<T, dim>* tau, Return&& ret) const {
        if constexpr (dim == 2)
            if (return_map_2d(F, tau, ret)) return;
        const SignedSvd<T, dim> s = signed_svd<T, dim>(F);
        Vec<T, dim> eps = log_strain(s.sigma);
        if (ret(eps)) F = s.with(eps.array().exp().matrix());
        if (tau) *tau = s.U * principal_tau(eps).asDiagonal() * s.U.transpose();
    }
    /// return_map in 2D through b = F F^T = l1 P1 + l2 P2 (l = sigma^2, P the eigenprojectors):
    ///   l1 = m + h, m = tr b / 2, h = sqrt(((b00 - b11) / 2)^2 + b01^2); l2 = J^2 / l1 (no cancellation)
    ///   eps1 = log(l1) / 2, eps2 = log J - eps1                                 (two logs, one sqrt)
    ///   f1 P1 + f2 P2 = f2 I + (f1 - f2) / (l1 - l2) (b - l2 I)                  (isotropic functions)
    /// F_e = G F with G that function of exp(eps_returned - eps_trial), and tau that of the
    /// principal stresses (G F = U diag(g sigma) V^T: the same U and V); no rotation is formed and
    /// F_e needs no V (2D sand: particle update 141 -> 111 ns per particle). The rounding error of
    /// (f1 - f2) / (l1 - l2) times b - l2 I is about epsilon |f'| l1 while (l1 - l2) / l1 >
    /// sqrt(epsilon); closer eigenvalues, and J <= 0, return false: the signed SVD (core/svd.h)
    /// handles them.
    template <class Return>
    bool return_map_2d(Mat<T, 2>& F, Mat<T, 2>* tau, Return& ret) const {
        const T J = F.determinant();
        const T p = F.row(0).squaredNorm(), r = F.row(1).squaredNorm(), q = F.row(0).dot(F.row(1));
        const T m = T(0.5) * (p + r), h = std::sqrt(T(0.25) * (p - r) * (p - r) + q * q);
        const T l1 = m + h;
        if (!(J > T(0)) || !(T(2) * h > std::sqrt(std::numeric_limits<T>::epsilon()) * l1)) return false;
        const T l2 = J * J / l1, inv_gap = T(1) / (l1 - l2);
        auto of_b = [&](T f1, T f2) {
            const T k = (f1 - f2) * inv_gap;
            Mat<T, 2> M;
            M << k * (p - l2) + f2, k * q, k * q, k * (r - l2) + f2;
            return M;
        };
        Vec<T, 2> eps;
        eps[0] = T(0.5) * std::log(l1);
        eps[1] = std::log(J) - eps[0];
        const Vec<T, 2> trial = eps;
        if (ret(eps)) {
            // g = exp(eps - trial); g2 = exp(d0 + d1) / g1, in series where the return kept the
            // volume (d0 + d1 = 0 up to round-off: von Mises, Herschel-Bulkley, the cone's side):
            // one exp instead of two (error s^4 / 24 < 1e-20 for |s| < 1e-5).
            const T d0 = eps[0] - trial[0], s = d0 + (eps[1] - trial[1]);
            const T g1 = std::exp(d0);
            const T es = std::abs(s) < T(1e-5) ? T(1) + s * (T(1) + s * (T(0.5) + s * T(1.0 / 6.0))) : std::exp(s);
            F = of_b(g1, es / g1) * F;
        }
        if (tau) {
            const Vec<T, 2> t = principal_tau(eps);
            *tau = of_b(t[0], t[1]);
        }
        return true;
    }
    /// eps = log(sigma); sigma <= 0 (an inverted F, which the J check stops first) reads as a
    /// tiny stretch, so that the stress stays finite until the check reports it.
    static Vec<T, dim> log_strain(const Vec<T, dim>& sigma) {
        Vec<T, dim> e;
        for (int a = 0; a < dim; ++a) e[a] = std::log(std::max(sigma[a], T(1e-12)));
        return e;
    }
    T wave_speed(T density) const { return std::sqrt((lambda + T(2) * mu) / density); }
};

template <class T, int dim>
struct StVkHencky {
    static constexpr const char* name = "stvk_hencky";
    static constexpr bool uses_F = true;
    static constexpr bool requires_positive_J = true;

    using Params = LameParameters;
    static Params read(JsonReader& r) { return read_lame_parameters(r); }

    HenckyElasticity<T, dim> elastic;
    StVkHencky() = default;
    explicit StVkHencky(const Params& p) : elastic{T(p.mu), T(p.lambda)} {}

    T psi(const Mat<T, dim>& F) const { return elastic.psi(F); }
    Mat<T, dim> first_piola(const Mat<T, dim>& F) const { return elastic.first_piola(F); }
    Mat<T, dim> kirchhoff(const Mat<T, dim>& F, T, const Mat<T, dim>&) const { return elastic.kirchhoff(F); }
    T small_strain_lambda() const { return elastic.lambda; }
    T small_strain_mu() const { return elastic.mu; }
    T wave_speed(T density) const { return elastic.wave_speed(density); }
    T kinematic_viscosity(T) const { return T(0); }
};

}  // namespace matpoint
