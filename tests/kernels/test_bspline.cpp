// Kernel identities for B-spline interpolation [Steffen et al. 2008; Jiang et al. 2016, sec. 8]:
// partition of unity sum_i w_ip = 1, sum_i grad w_ip = 0, linear reproduction sum_i w_ip x_i = x_p,
// and for the MLS kernels the inertia D = sum_i w_ip (x_i - x_p)(x_i - x_p)^T = dx^2 / D^-1 I.
#include <catch2/catch.hpp>

#include <random>

#include "matpoint/kernels/bspline.h"

using namespace matpoint;

template <class Kernel, int dim>
void check_kernel() {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(5.0, 9.0);
    for (int trial = 0; trial < 200; ++trial) {
        Vec<double, dim> x;
        for (int a = 0; a < dim; ++a) x[a] = u(rng);
        const Stencil<Kernel, double, dim> s(x);
        double wsum = 0;
        Vec<double, dim> gsum = Vec<double, dim>::Zero(), xsum = Vec<double, dim>::Zero();
        Mat<double, dim> D = Mat<double, dim>::Zero();
        Mat<double, dim> xg = Mat<double, dim>::Zero();  // sum_i x_i grad w_ip^T = I
        for_each_stencil_offset<Kernel::support, dim>([&](const IVec<dim>& o) {
            const double w = s.weight(o);
            REQUIRE(w >= -1e-15);
            wsum += w;
            gsum += s.weight_gradient(o);
            const Vec<double, dim> xi = (s.base + o).template cast<double>();
            xsum += w * xi;
            D += w * s.offset(o) * s.offset(o).transpose();
            xg += xi * s.weight_gradient(o).transpose();
        });
        CHECK(wsum == Approx(1.0).margin(1e-14));
        CHECK(gsum.norm() < 1e-13);
        CHECK((xsum - x).norm() < 1e-12);
        CHECK((xg - Mat<double, dim>::Identity()).norm() < 1e-12);
        if constexpr (Kernel::mls) {
            CHECK((D - Mat<double, dim>::Identity() / Kernel::inertia_inverse).norm() < 1e-13);
        }
    }
}

TEST_CASE("kernels: partition of unity, zero gradient sum, linear reproduction", "[kernels][2d][3d]") {
    SECTION("linear 2d") { check_kernel<LinearKernel, 2>(); }
    SECTION("linear 3d") { check_kernel<LinearKernel, 3>(); }
    SECTION("quadratic 2d") { check_kernel<QuadraticKernel, 2>(); }
    SECTION("quadratic 3d") { check_kernel<QuadraticKernel, 3>(); }
    SECTION("cubic 2d") { check_kernel<CubicKernel, 2>(); }
    SECTION("cubic 3d") { check_kernel<CubicKernel, 3>(); }
}

TEST_CASE("kernels: derivatives match finite differences of the weights", "[kernels]") {
    auto check = [](auto kernel) {
        using K = decltype(kernel);
        std::array<double, K::support> w, dw, wp, wm, tmp;
        for (double x = 3.01; x < 5.0; x += 0.037) {
            const int base = K::weights(x, w, dw);
            const double h = 1e-6;
            // Stay inside one stencil placement for the finite difference.
            if (K::weights(x + h, wp, tmp) != base || K::weights(x - h, wm, tmp) != base) continue;
            for (int i = 0; i < K::support; ++i) CHECK(dw[i] == Approx((wp[i] - wm[i]) / (2 * h)).margin(1e-7));
        }
    };
    check(LinearKernel{});
    check(QuadraticKernel{});
    check(CubicKernel{});
}

TEST_CASE("kernels: the cumulative integral F rises from 0 to 1, is symmetric, and F' is the weight N", "[kernels][2d]") {
    // N(s) is the weight of a node at distance s: K::weights for a point at x = s + node gives
    // it; F'(s) must match it, F(-s) = 1 - F(s) and F(0) = 1/2.
    auto check = [](auto kernel) {
        using K = decltype(kernel);
        const double half = K::support / 2.0;
        CHECK(K::cdf(-half) == 0.0);
        CHECK(K::cdf(half) == 1.0);
        CHECK(K::cdf(0.0) == Approx(0.5).margin(1e-15));
        std::array<double, K::support> w, dw;
        for (double s = -half + 0.013; s < half; s += 0.071) {
            CHECK(K::cdf(-s) == Approx(1.0 - K::cdf(s)).margin(1e-14));
            const double h = 1e-6, x = 10.0 + s;  // a point at x, the node 10 at distance -s
            const int base = K::weights(x, w, dw);
            const double N = w[std::size_t(10 - base)];
            CHECK((K::cdf(s + h) - K::cdf(s - h)) / (2 * h) == Approx(N).margin(1e-7));
        }
    };
    check(LinearKernel{});
    check(QuadraticKernel{});
    check(CubicKernel{});
}
