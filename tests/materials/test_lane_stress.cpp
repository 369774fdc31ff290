// The batched Kirchhoff stress (materials/lane_stress.h: a model's kirchhoff_lanes, or its
// per-particle kirchhoff lane by lane) against the per-particle kirchhoff() of every registered
// model without plastic state (those are batched per particle in P2G), 2D and 3D, double and
// float (STYLE rule 15). F: random deformations, near-singular ones (J ~ 1e-6) and inverted ones
// (J < 0). The stress is a sum of terms of size (mu + lambda) |F|^2 and lambda |log J| that cancel
// near the rest state, so the difference is measured against the largest of |tau| and mu + lambda:
// 1e-12 of it in double, 1e-5 in float. Where the reference is not finite (Neo-Hookean of an
// inverted F: log J of J < 0) the batch must not be finite either.
#include <catch2/catch.hpp>

#include <random>

#include "../helpers.h"
#include "matpoint/materials/lane_stress.h"
#include "matpoint/materials/material.h"

using namespace matpoint;

namespace {

template <class P>
double params_scale(const P& p) {
    if constexpr (requires { p.kappa; })
        return p.kappa;
    else
        return p.mu + p.lambda;
}

template <class Model, class T, int dim>
void check_batched_stress() {
    if constexpr (!keeps_plastic_state<Model>()) {
        typename Model::Params params;
        if constexpr (requires { params.kappa; }) {
            params.kappa = 2.0e5;
            params.viscosity = 3.0;  // the viscous part reads C
        } else {
            params.mu = 3.0e4;
            params.lambda = 7.0e4;
        }
        const Model model(params);
        INFO("model " << Model::name << ", dim " << dim << ", " << (sizeof(T) == 8 ? "double" : "float"));
        constexpr int L = lane_count<T>;
        const double tol = sizeof(T) == 8 ? 1e-12 : 1e-5;
        std::mt19937 rng(17);
        double worst = 0;
        for (int trial = 0; trial < 300; ++trial) {
            Mat<T, dim> F[L], C[L];
            for (int k = 0; k < L; ++k) {
                Mat<double, dim> f = test::random_deformation<dim>(rng, 0.4);
                if ((trial + k) % 5 == 1) f.col(0) *= 1e-6 / std::abs(f.determinant());  // near-singular
                if ((trial + k) % 5 == 2) f.col(1) *= -1.0;                                // inverted
                F[k] = f.template cast<T>();
                C[k] = (test::random_deformation<dim>(rng, 5.0) - 5.0 * Mat<double, dim>::Identity()).template cast<T>();
                if (!Model::uses_F) F[k].setIdentity();  // fluids read J only
            }
            auto at = [](int k) { return std::size_t(k); };
            const LaneMat<T, dim> Fl = load_lanes<T, dim>(F, at), Cl = load_lanes<T, dim>(C, at);
            T J[L];
            for (int k = 0; k < L; ++k) J[k] = Model::uses_F ? F[k].determinant() : T(0.5 + 0.1 * (k % 8));
            const LaneMat<T, dim> batch = kirchhoff_lanes<T, dim>(model, Fl, load_lanes<T>(J, at), Cl);
            for (int k = 0; k < L; ++k) {
                const Mat<T, dim> ref = model.kirchhoff(F[k], J[k], C[k]), got = lane(batch, k);
                if (!ref.allFinite()) {
                    CHECK(!got.allFinite());
                    continue;
                }
                const double scale = std::max(double(ref.cwiseAbs().maxCoeff()), double(params_scale(params)));
                worst = std::max(worst, double((got - ref).cwiseAbs().maxCoeff()) / scale);
            }
        }
        INFO("worst relative difference " << worst);
        CHECK(worst <= tol);
    }
}

template <class T, int dim>
void check_all() {
    [&]<template <class, int> class... Ms>(ModelList<Ms...>) { (check_batched_stress<Ms<T, dim>, T, dim>(), ...); }(AllModels{});
}

}  // namespace

TEST_CASE("lane stress: every model's batched Kirchhoff stress equals the per-particle one", "[materials][2d][3d]") {
    check_all<double, 2>();
    check_all<double, 3>();
    check_all<float, 2>();
    check_all<float, 3>();
}
