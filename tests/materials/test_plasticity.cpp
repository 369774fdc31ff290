// Checks every plastic model gets for free (materials/plasticity.h), in 2D and 3D, on random trial
// deformations strong enough to yield: the return mapping lands on the yield surface (or leaves a
// state inside it untouched, bit for bit), a second projection changes nothing, the projection
// commutes with rotations (frame indifference: project(R F) = R project(F)), and J_e stays > 0.
// The elastic parts' P = dpsi/dF and frame indifference are test_models.cpp's (every registered
// model). Then the models' own physics: J2 uniaxial tension against its closed form [Simo & Hughes
// 1998, sec. 1.4], snow's hardening [Stomakhin et al. 2013, eq. 3], the Bingham relaxation.
#include <catch2/catch.hpp>

#include <limits>
#include <random>
#include <string_view>

#include "../helpers.h"
#include "matpoint/materials/material.h"

using namespace matpoint;

namespace {

constexpr double mu = 3.0e4, lambda = 7.0e4;

template <class Model>
constexpr bool named(const char* n) {
    return std::string_view(Model::name) == n;
}

/// Parameters under which the random deformations of check_return_mapping yield often.
template <class Model>
Model yielding_model() {
    typename Model::Params p;
    p.mu = mu, p.lambda = lambda;
    if constexpr (named<Model>("drucker_prager")) p.friction_angle = 30, p.cohesion = 500;
    if constexpr (named<Model>("von_mises")) p.yield_stress = 3e3, p.hardening = 1e4;
    if constexpr (named<Model>("herschel_bulkley")) p.yield_stress = 1e3, p.consistency = 10, p.flow_index = 0.5;
    return Model(p);
}

template <class Model, int dim>
void check_return_mapping() {
    const Model model = yielding_model<Model>();
    INFO("model " << Model::name << ", dim " << dim);
    // Herschel-Bulkley relaxes at a rate: a long step takes it to its static yield surface.
    const double dt = named<Model>("herschel_bulkley") ? 1e12 : 1e-3;
    // The yield functions of von Mises and Herschel-Bulkley are stresses [Pa], the others strains.
    const double scale = named<Model>("von_mises") || named<Model>("herschel_bulkley") ? mu : 1.0;
    std::mt19937 rng(7);
    int yielded = 0, inside = 0;
    for (int trial = 0; trial < 200; ++trial) {
        const double amplitude = trial < 20 ? 1e-4 : 0.3;
        const Mat<double, dim> F = test::random_deformation<dim>(rng, amplitude);
        if (F.determinant() < 0.3) continue;
        double state0 = 0;
        if constexpr (keeps_plastic_state<Model>()) state0 = Model::initial_plastic_state;
        Mat<double, dim> Fe = F;
        double state = state0;
        model.project_plastic(Fe, state, dt);
        const double y0 = model.yield_function(F, state0), y1 = model.yield_function(Fe, state);
        CHECK(Fe.determinant() > 0);
        if (y0 <= 0) {
            // Inside (or on) the surface: untouched, bit for bit.
            ++inside;
            CHECK(Fe == F);
            CHECK(state == state0);
            continue;
        }
        ++yielded;
        CHECK(y1 <= 1e-9 * scale);
        CHECK(y1 >= -1e-6 * scale);  // on the surface, not inside it
        // Idempotent: the returned state is a fixed point.
        Mat<double, dim> again = Fe;
        double state2 = state;
        model.project_plastic(again, state2, dt);
        CHECK((again - Fe).norm() < 1e-9);
        CHECK(std::abs(state2 - state) < 1e-9 * (1 + std::abs(state)));
        // Frame indifference of the return mapping.
        const Mat<double, dim> R = test::random_rotation<dim>(rng);
        Mat<double, dim> rotated = R * F;
        double state_r = state0;
        model.project_plastic(rotated, state_r, dt);
        CHECK((rotated - R * Fe).norm() < 1e-9);
        CHECK(std::abs(state_r - state) < 1e-9 * (1 + std::abs(state)));
    }
    // Both branches were exercised.
    CHECK(yielded > 50);
    CHECK(inside >= 20);
}

template <int dim>
void check_all_plastic_models() {
    [&]<template <class, int> class... Ms>(ModelList<Ms...>) {
        (
            [&] {
                if constexpr (PlasticModel<Ms<double, dim>>) check_return_mapping<Ms<double, dim>, dim>();
            }(),
            ...);
    }(AllModels{});
}

/// HenckyElasticity::return_map in 2D (through b = F F^T, or the SVD where b's eigenvalues nearly
/// coincide) against the SVD reference in double: F rebuilt as U diag(exp(eps)) V^T and tau as
/// U diag(tau_i) U^T, for stretches from 30% down to 1e-9 apart, rotated and scaled.
template <class T>
void check_return_map_2d(double tolerance) {
    const HenckyElasticity<T, 2> elastic{T(mu), T(lambda)};
    const HenckyElasticity<double, 2> reference{mu, lambda};
    // Any isotropic return: halve the deviator, add 1% of volume.
    auto ret = [](auto& eps) {
        using S = typename std::decay_t<decltype(eps)>::Scalar;
        const LogStrainSplit<S, 2> e(eps);
        eps = e.with_dev(e.dev * S(0.5)) + std::decay_t<decltype(eps)>::Constant(S(0.005));
        return true;
    };
    std::mt19937 rng(11);
    int apart = 0, close = 0;  // cases through b's projectors and through the SVD
    for (int trial = 0; trial < 400; ++trial) {
        const double amplitude = std::pow(10.0, -double(trial % 10));  // 1 ... 1e-9
        const Mat<double, 2> F = (0.9 * test::random_rotation<2>(rng)) * test::random_deformation<2>(rng, 0.3 * amplitude);
        if (F.determinant() < 0.3) continue;
        const SignedSvd<double, 2> s = signed_svd<double, 2>(F);
        Vec<double, 2> eps = HenckyElasticity<double, 2>::log_strain(s.sigma);
        ret(eps);
        const Mat<double, 2> F_expected = s.with(eps.array().exp().matrix());
        const Mat<double, 2> tau_expected = s.U * reference.principal_tau(eps).asDiagonal() * s.U.transpose();
        Mat<T, 2> Fe = F.cast<T>(), tau;
        elastic.return_map(Fe, &tau, ret);
        INFO("trial " << trial << ", singular values " << s.sigma.transpose());
        CHECK((Fe.template cast<double>() - F_expected).norm() <= tolerance);
        CHECK((tau.template cast<double>() - tau_expected).norm() <= tolerance * (2 * mu + lambda));
        // Which path ran: b's projectors where (l1 - l2) / l1 > sqrt(epsilon of T), else the SVD.
        const double gap = std::abs(1 - (s.sigma[1] / s.sigma[0]) * (s.sigma[1] / s.sigma[0]));
        ++(gap > 1.1 * std::sqrt(std::numeric_limits<T>::epsilon()) ? apart : close);
    }
    CHECK(apart > 100);
    CHECK(close > 50);
}

}  // namespace

TEST_CASE("plasticity: the 2D return mapping through b = F F^T equals the SVD's, for stretches far apart and nearly "
          "equal (double and float)",
          "[materials][2d]") {
    check_return_map_2d<double>(1e-12);
    // float: rounding the input F alone moves the strains by 6e-8
    check_return_map_2d<float>(2e-6);
}

TEST_CASE("plasticity: every plastic model's return mapping lands on its yield surface, is idempotent and leaves "
          "elastic states untouched (2d)",
          "[materials][2d]") {
    check_all_plastic_models<2>();
}

TEST_CASE("plasticity: every plastic model's return mapping lands on its yield surface, is idempotent and leaves "
          "elastic states untouched (3d)",
          "[materials][3d]") {
    check_all_plastic_models<3>();
}

TEST_CASE("plasticity: J2 uniaxial tension follows E to the yield stress, then E H / (E + H), and unloads along E "
          "[Simo & Hughes 1998, sec. 1.4]",
          "[materials][3d]") {
    // A material point pulled along x with stress-free sides: at each stretch the lateral stretch is
    // solved (secant) so that tau_yy = tau_zz = 0 after the return mapping. In Hencky strain the
    // model's uniaxial response is exact: tau = E eps below yield, sigma_y + E_t (eps - sigma_y / E)
    // above it, E_t = E H / (E + H); the test allows 3% (the bound) and finds the lateral
    // solve's tolerance (1 Pa, 1e-8 of the stress).
    const double E = 70e9, nu = 0.33, sy = 276e6, H = 2.83e8;
    VonMises<double, 3>::Params p;
    p.mu = E / (2 * (1 + nu)), p.lambda = E * nu / ((1 + nu) * (1 - 2 * nu)), p.yield_stress = sy, p.hardening = H;
    const VonMises<double, 3> model(p);
    Mat<double, 3> Fe = Mat<double, 3>::Identity();
    double a = 0, stretch = 1, lateral = 1;
    auto load_to = [&](double target) {  // returns tau_xx at axial log strain log(target)
        auto attempt = [&](double lat, Mat<double, 3>& F_out, double& a_out) {
            Mat<double, 3> step = Mat<double, 3>::Identity();
            step(0, 0) = target / stretch, step(1, 1) = step(2, 2) = lat / lateral;
            F_out = step * Fe, a_out = a;
            model.project_plastic(F_out, a_out, 1e-3);
            return model.kirchhoff(F_out, F_out.determinant(), Mat<double, 3>::Zero());
        };
        double l0 = lateral, l1 = lateral * (1 - 1e-4);
        Mat<double, 3> F;
        double an;
        double r0 = attempt(l0, F, an)(1, 1), r1 = attempt(l1, F, an)(1, 1);
        // The sides' stress is a difference of terms of E eps (about 1e8 Pa here): converged at 1 Pa.
        for (int it = 0; it < 50 && std::abs(r1) > 1.0 && r1 != r0; ++it) {
            const double l2 = l1 - r1 * (l1 - l0) / (r1 - r0);
            l0 = l1, r0 = r1, l1 = l2;
            r1 = attempt(l1, F, an)(1, 1);
        }
        const Mat<double, 3> tau = attempt(l1, F, an);
        Fe = F, a = an, stretch = target, lateral = l1;
        return tau(0, 0);
    };
    const double Et = E * H / (E + H), eps_y = sy / E;
    double eps_max = 0, tau_max = 0;
    for (int k = 1; k <= 60; ++k) {  // to 3% log strain, ten times the yield strain
        const double eps = 0.0005 * k;
        const double tau = load_to(std::exp(eps));
        const double expected = eps <= eps_y ? E * eps : sy + Et * (eps - eps_y);
        INFO("eps " << eps);
        CHECK(tau == Approx(expected).epsilon(0.03));
        CHECK(tau == Approx(expected).epsilon(1e-6));
        eps_max = eps, tau_max = tau;
    }
    CHECK(a > 0.02);
    // Unloading: back along E, a permanent strain eps_max - tau_max / E kept at zero stress.
    for (int k = 1; k <= 10; ++k) {
        const double eps = eps_max - 0.1 * k * tau_max / E;
        const double tau = load_to(std::exp(eps));
        CHECK(tau == Approx(tau_max - E * (eps_max - eps)).margin(1e-6 * sy));
    }
    // At zero stress the elastic part is gone and the permanent strain is the plastic one, which
    // in uniaxial tension equals the equivalent plastic strain a.
    CHECK(std::abs(std::log(Fe(0, 0))) < 1e-9);
    CHECK(std::log(stretch) > 0.025);
    CHECK(a == Approx(std::log(stretch)).epsilon(1e-6));
}

TEST_CASE("plasticity: compressed snow keeps J_p < 1 and hardens by exp(xi (1 - J_p)) [Stomakhin et al. 2013, eq. 3]",
          "[materials][2d]") {
    const Snow<double, 2> snow(Snow<double, 2>::Params{mu, lambda});
    // Uniform compression to 0.9 per axis, far past theta_c = 2.5%: the elastic part is clamped
    // to 0.975 per axis, the rest is plastic: J_p = (0.9 / 0.975)^2.
    Mat<double, 2> F = 0.9 * Mat<double, 2>::Identity();
    double Jp = 1;
    snow.project_plastic(F, Jp, 1e-3);
    CHECK((F - 0.975 * Mat<double, 2>::Identity()).norm() < 1e-12);
    CHECK(Jp == Approx(std::pow(0.9 / 0.975, 2)).epsilon(1e-12));
    const double h = std::exp(10 * (1 - Jp));
    CHECK(snow.hardening(Jp) == Approx(h).epsilon(1e-12));
    CHECK(h > 1.5);
    // Stiffer by h: the same elastic strain takes h times the stress.
    const Mat<double, 2> Fs = Mat<double, 2>::Identity() * 0.99;
    CHECK((snow.kirchhoff(Fs, Fs.determinant(), Mat<double, 2>::Zero(), Jp) -
           h * snow.kirchhoff(Fs, Fs.determinant(), Mat<double, 2>::Zero(), 1.0))
              .norm() < 1e-9 * snow.kirchhoff(Fs, Fs.determinant(), Mat<double, 2>::Zero(), 1.0).norm());
    // Unloaded to the identity elastic part, the plastic compression stays: J_p is permanent.
    F = Mat<double, 2>::Identity();
    const double Jp_before = Jp;
    snow.project_plastic(F, Jp, 1e-3);
    CHECK(Jp == Jp_before);
    // Stretched past theta_s: J_p grows, the snow softens.
    F = 1.05 * Mat<double, 2>::Identity();
    Jp = 1;
    snow.project_plastic(F, Jp, 1e-3);
    CHECK(Jp == Approx(std::pow(1.05 / 1.0075, 2)).epsilon(1e-12));
    CHECK(snow.hardening(Jp) < 1);
}

TEST_CASE("plasticity: Bingham relaxation in simple shear matches tau = tau_y + K gamma_dot at steady state",
          "[materials][2d]") {
    // A material point sheared at a constant rate gamma_dot (F <- (I + dt L) F, L = [[0, g], [0, 0]]):
    // once flowing, the shear stress settles at the Bingham law tau_y + K gamma_dot (n = 1), and
    // with n = 0.5 at tau_y + K gamma_dot^0.5 (Herschel-Bulkley), the elastic strain constant.
    for (const double n : {1.0, 0.5}) {
        HerschelBulkley<double, 2>::Params p;
        p.mu = 1e5, p.lambda = 2e5, p.yield_stress = 50, p.consistency = 20, p.flow_index = n;
        const HerschelBulkley<double, 2> model(p);
        const double gamma_dot = 4, dt = 1e-4;
        Mat<double, 2> L = Mat<double, 2>::Zero();
        L(0, 1) = gamma_dot;
        Mat<double, 2> F = Mat<double, 2>::Identity();
        double none = 0, tau_xy = 0;
        for (int k = 0; k < 2000; ++k) {  // 0.2 s: the elastic strain's relaxation time is K / mu = 2e-4 s
            F = (Mat<double, 2>::Identity() + dt * L) * F;
            model.project_plastic(F, none, dt);
            const Mat<double, 2> tau = model.kirchhoff(F, F.determinant(), Mat<double, 2>::Zero());
            tau_xy = tau(0, 1) / F.determinant();
        }
        INFO("n = " << n);
        CHECK(tau_xy == Approx(50 + 20 * std::pow(gamma_dot, n)).epsilon(0.01));
    }
}
