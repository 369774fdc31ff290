// The lane functions of core/lanes.h against their <cmath> counterparts (STYLE rule 15), in
// double and float: lanes_log within 2 ulp of std::log over 600 decades of normal and subnormal
// arguments and at the special values; lanes_sqrt equal to std::sqrt (both correctly rounded);
// the batched B-spline stencils (kernels/bspline.h StencilLanes) equal to the per-particle ones.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

#include "matpoint/core/lanes.h"
#include "matpoint/kernels/bspline.h"

using namespace matpoint;

namespace {

/// |a - b| in units of the last place of b.
template <class T>
double ulps(T a, T b) {
    const T spacing = std::nextafter(std::abs(b), std::numeric_limits<T>::infinity()) - std::abs(b);
    return double(std::abs(a - b) / spacing);
}

template <class T>
void check_log() {
    constexpr int L = lane_count<T>;
    std::mt19937 rng(5);
    // log-uniform over the normal range, some subnormals, and values near 1 (cancellation in m - 1)
    const double lo = std::log(double(std::numeric_limits<T>::min())), hi = std::log(double(std::numeric_limits<T>::max()));
    std::uniform_real_distribution<double> expo(lo, hi), near1(-1e-3, 1e-3), unit(0.0, 1.0);
    double worst = 0;
    for (int trial = 0; trial < 20000; ++trial) {
        Lanes<T> x = lanes_from<T>([&](int k) {
            switch ((trial + k) % 4) {
                case 0: return T(1 + near1(rng));
                case 1: return T(unit(rng) * double(std::numeric_limits<T>::min()));  // subnormal
                default: return T(std::exp(expo(rng)));
            }
        });
        const Lanes<T> y = lanes_log<T>(x);
        for (int k = 0; k < L; ++k) {
            if (x[k] == T(0)) continue;
            worst = std::max(worst, ulps(y[k], std::log(x[k])));
        }
    }
    INFO("worst ulps " << worst);
    CHECK(worst <= 2.0);
    const T inf = std::numeric_limits<T>::infinity();
    const Lanes<T> special = lanes_from<T>([&](int k) { return std::array<T, 4>{T(0), T(-1), inf, T(1)}[std::size_t(k % 4)]; });
    const Lanes<T> y = lanes_log<T>(special);
    for (int k = 0; k < L; ++k) {
        const T ref = std::log(special[k]);
        if (std::isnan(ref))
            CHECK(std::isnan(y[k]));
        else
            CHECK(y[k] == ref);
    }
}

template <class T>
void check_sqrt() {
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(0.0, 1e6);
    for (int trial = 0; trial < 1000; ++trial) {
        const Lanes<T> x = lanes_from<T>([&](int) { return T(u(rng)); });
        const Lanes<T> y = lanes_sqrt<T>(x);
        for (int k = 0; k < lane_count<T>; ++k) CHECK(y[k] == std::sqrt(x[k]));
    }
}

template <class Kernel, class T, int dim>
void check_stencils() {
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-40.0, 40.0);
    for (int trial = 0; trial < 200; ++trial) {
        LaneVec<T, dim> x;
        Vec<T, dim> xs[lane_count<T>];
        for (int a = 0; a < dim; ++a) x[a] = lanes_from<T>([&](int k) { return xs[k][a] = T(u(rng)); });
        const StencilLanes<Kernel, T, dim> batch(x);
        for (int k = 0; k < lane_count<T>; ++k) {
            const Stencil<Kernel, T, dim> one(xs[k]), lane = batch.stencil(k);
            CHECK(one.base == lane.base);
            for (int a = 0; a < dim; ++a) {
                CHECK(one.frac[a] == lane.frac[a]);  // x - base: one rounding in both
                for (int c = 0; c < Kernel::support; ++c) {
                    CHECK(std::abs(one.w[a][c] - lane.w[a][c]) <= 4 * std::numeric_limits<T>::epsilon());
                    CHECK(std::abs(one.dw[a][c] - lane.dw[a][c]) <= 4 * std::numeric_limits<T>::epsilon());
                }
            }
        }
    }
}

}  // namespace

TEST_CASE("lanes: log within 2 ulp of std::log, exact special values", "[core][2d]") {
    check_log<double>();
    check_log<float>();
}

TEST_CASE("lanes: sqrt equals std::sqrt", "[core][2d]") {
    check_sqrt<double>();
    check_sqrt<float>();
}

TEST_CASE("lanes: batched B-spline stencils equal the per-particle ones", "[core][kernels][2d][3d]") {
    check_stencils<QuadraticKernel, double, 2>();
    check_stencils<QuadraticKernel, double, 3>();
    check_stencils<CubicKernel, double, 3>();
    check_stencils<QuadraticKernel, float, 2>();
    check_stencils<CubicKernel, float, 2>();
}
