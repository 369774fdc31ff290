#pragma once
/// B-spline interpolation kernels for MPM transfers.
///
/// Positions are given in grid units (x / dx, relative to the grid origin). For one axis a kernel
/// returns the first node `base` of its stencil and, for the `support` nodes base .. base+support-1,
/// the weights N(x - i) and derivatives dN/dx (per grid unit; divide by dx for SI).
///
/// The tensor-product weight of node i is w_ip = prod_a N(x_a - i_a). Transfers use a "gradient
/// weight" g_ip per node: for quadratic and cubic B-splines the MLS/APIC form
/// g_ip = D^-1 w_ip (x_i - x_p) with D = dx^2/4 I (quadratic) or dx^2/3 I (cubic)
/// [Jiang et al. 2015; Hu et al. 2018]; for the linear kernel, whose D_p is singular on nodes, the
/// plain gradient g_ip = grad w_ip. Both give C_p = sum_i v_i g_ip^T and f_i = -V0 tau_p g_ip.
#include <array>
#include <cmath>

#include "matpoint/core/lanes.h"
#include "matpoint/core/settings.h"
#include "matpoint/core/types.h"

namespace matpoint {

/// floor(x) as an int, without the library call that std::floor compiles to on baseline x86-64
/// (no SSE4.1 rounding instruction): truncate, then step down for negative non-integers.
template <class T>
inline int floor_to_int(T x) {
    const int i = static_cast<int>(x);
    return i - (x < T(i));
}

/// floor_to_int for every lane (as integers of T's width).
template <class T>
[[gnu::always_inline]] inline LaneMask<T> floor_to_int(Lanes<T> x) {
    const LaneMask<T> i = __builtin_convertvector(x, LaneMask<T>);
    return i + (x < __builtin_convertvector(i, Lanes<T>));  // the mask is -1 where true
}

/// Multi-linear (tent) kernel, support 2.
struct LinearKernel {
    static constexpr int support = 2;
    static constexpr bool mls = false;
    static constexpr const char* name = "linear";
    /// D_p is not constant for this kernel: unused (mls == false).
    static constexpr double inertia_inverse = 0.0;

    /// First node of the stencil of x (grid units).
    template <class T>
    static int base(T x) {
        return floor_to_int(x);
    }
    template <class T>
    static int weights(T x, std::array<T, 2>& w, std::array<T, 2>& dw) {
        const int base = LinearKernel::base(x);
        const T fx = x - T(base);
        w = {T(1) - fx, fx};
        dw = {T(-1), T(1)};
        return base;
    }
    /// F(s) = the integral of N from -infinity to s [cells].
    static double cdf(double s) {
        if (s > 0) return 1.0 - cdf(-s);
        return s <= -1 ? 0.0 : 0.5 * (1 + s) * (1 + s);
    }
};

/// Quadratic B-spline, support 3, C^1. D^-1 = 4 / dx^2.
struct QuadraticKernel {
    static constexpr int support = 3;
    static constexpr bool mls = true;
    static constexpr const char* name = "quadratic";
    static constexpr double inertia_inverse = 4.0;

    template <class T>
    static int base(T x) {
        return floor_to_int(x - T(0.5));
    }
    template <class T>
    static int weights(T x, std::array<T, 3>& w, std::array<T, 3>& dw) {
        const int base = QuadraticKernel::base(x);
        const T fx = x - T(base);  // in [0.5, 1.5)
        const T a = T(1.5) - fx, b = fx - T(1), c = fx - T(0.5);
        w = {T(0.5) * a * a, T(0.75) - b * b, T(0.5) * c * c};
        dw = {-a, T(-2) * b, c};
        return base;
    }
    /// weights() for a batch of particles (core/lanes.h), the same operations lane by lane.
    template <class T>
    [[gnu::always_inline]] static LaneMask<T> weights(Lanes<T> x, std::array<Lanes<T>, 3>& w, std::array<Lanes<T>, 3>& dw) {
        const LaneMask<T> base = floor_to_int<T>(x - T(0.5));
        const Lanes<T> fx = x - __builtin_convertvector(base, Lanes<T>);
        const Lanes<T> a = T(1.5) - fx, b = fx - T(1), c = fx - T(0.5);
        w = {T(0.5) * a * a, T(0.75) - b * b, T(0.5) * c * c};
        dw = {-a, T(-2) * b, c};
        return base;
    }
    /// F(s) = the integral of N from -infinity to s [cells].
    static double cdf(double s) {
        if (s > 0) return 1.0 - cdf(-s);
        if (s <= -1.5) return 0.0;
        if (s <= -0.5) return (1.5 + s) * (1.5 + s) * (1.5 + s) / 6.0;
        return 1.0 / 6.0 + 0.75 * (s + 0.5) - (s * s * s + 0.125) / 3.0;
    }
};

/// Cubic B-spline, support 4, C^2. D^-1 = 3 / dx^2.
struct CubicKernel {
    static constexpr int support = 4;
    static constexpr bool mls = true;
    static constexpr const char* name = "cubic";
    static constexpr double inertia_inverse = 3.0;

    template <class T>
    static int base(T x) {
        return floor_to_int(x - T(1));
    }
    template <class T>
    static int weights(T x, std::array<T, 4>& w, std::array<T, 4>& dw) {
        const int base = CubicKernel::base(x);
        const T fx = x - T(base);  // in [1, 2): distances to the nodes fx, fx-1, fx-2, fx-3
        const T d0 = fx, d1 = fx - T(1), d2 = T(2) - fx, d3 = T(3) - fx;  // |x - x_i|
        const T e0 = T(2) - d0, e3 = T(2) - d3;
        w = {e0 * e0 * e0 / T(6), T(0.5) * d1 * d1 * d1 - d1 * d1 + T(2) / T(3),
             T(0.5) * d2 * d2 * d2 - d2 * d2 + T(2) / T(3), e3 * e3 * e3 / T(6)};
        // dN/dx with x - x_i = +d0, +d1, -d2, -d3
        dw = {T(-0.5) * e0 * e0, T(1.5) * d1 * d1 - T(2) * d1, T(-1.5) * d2 * d2 + T(2) * d2,
              T(0.5) * e3 * e3};
        return base;
    }
    /// weights() for a batch of particles (core/lanes.h), the same operations lane by lane.
    template <class T>
    [[gnu::always_inline]] static LaneMask<T> weights(Lanes<T> x, std::array<Lanes<T>, 4>& w, std::array<Lanes<T>, 4>& dw) {
        const LaneMask<T> base = floor_to_int<T>(x - T(1));
        const Lanes<T> fx = x - __builtin_convertvector(base, Lanes<T>);
        const Lanes<T> d0 = fx, d1 = fx - T(1), d2 = T(2) - fx, d3 = T(3) - fx;
        const Lanes<T> e0 = T(2) - d0, e3 = T(2) - d3;
        w = {e0 * e0 * e0 / T(6), T(0.5) * d1 * d1 * d1 - d1 * d1 + T(2) / T(3),
             T(0.5) * d2 * d2 * d2 - d2 * d2 + T(2) / T(3), e3 * e3 * e3 / T(6)};
        dw = {T(-0.5) * e0 * e0, T(1.5) * d1 * d1 - T(2) * d1, T(-1.5) * d2 * d2 + T(2) * d2, T(0.5) * e3 * e3};
        return base;
    }
    /// F(s) = the integral of N from -infinity to s [cells].
    static double cdf(double s) {
        if (s > 0) return 1.0 - cdf(-s);
        if (s <= -2) return 0.0;
        if (s <= -1) return (2 + s) * (2 + s) * (2 + s) * (2 + s) / 24.0;
        return 1.0 / 24.0 + 2.0 / 3.0 * (s + 1) - (s * s * s + 1) / 3.0 - (s * s * s * s - 1) / 8.0;
    }
};

/// Per-particle stencil: base node, per-axis weights and derivatives, computed once and reused by
/// every transfer of the particle.
template <class Kernel, class T, int dim>
struct Stencil {
    static constexpr int S = Kernel::support;
    IVec<dim> base;
    std::array<std::array<T, S>, dim> w;
    std::array<std::array<T, S>, dim> dw;
    Vec<T, dim> frac;  ///< x_p - x_base in grid units

    Stencil() = default;
    /// xg: particle position in grid units.
    explicit Stencil(const Vec<T, dim>& xg) {
        for (int a = 0; a < dim; ++a) {
            base[a] = Kernel::weights(xg[a], w[a], dw[a]);
            frac[a] = xg[a] - T(base[a]);
        }
    }

    /// Weight of stencil offset o (each component in 0..S-1).
    T weight(const IVec<dim>& o) const {
        T r = w[0][o[0]];
        for (int a = 1; a < dim; ++a) r *= w[a][o[a]];
        return r;
    }

    /// grad w_ip in grid units (multiply by 1/dx for SI).
    Vec<T, dim> weight_gradient(const IVec<dim>& o) const {
        Vec<T, dim> g;
        for (int a = 0; a < dim; ++a) {
            T r = dw[a][o[a]];
            for (int b = 0; b < dim; ++b)
                if (b != a) r *= w[b][o[b]];
            g[a] = r;
        }
        return g;
    }

    /// The transfers' gradient weight g_ip (see above) times dx, for stencil offset o: for the
    /// B-splines D^-1 w_ip (x_i - x_p) dx = inertia_inverse w_ip (x_i - x_p) / dx, for the linear
    /// kernel grad w_ip in grid units. C_p = sum_i v_i g^T / dx, f_i = -V0 tau g / dx.
    Vec<T, dim> gradient_weight(const IVec<dim>& o) const {
        if constexpr (Kernel::mls)
            return (T(Kernel::inertia_inverse) * weight(o)) * offset(o);
        else
            return weight_gradient(o);
    }

    /// (x_i - x_p) / dx for stencil offset o.
    Vec<T, dim> offset(const IVec<dim>& o) const { return o.template cast<T>() - frac; }
};

/// The stencils of a batch of particles (core/lanes.h): Stencil's members with a lane per
/// particle, computed by the same operations; stencil(k) is particle k's Stencil. The B-spline
/// transfers compute their stencils this way, a batch at a time.
template <class Kernel, class T, int dim>
struct StencilLanes {
    static constexpr int S = Kernel::support;
    std::array<LaneMask<T>, dim> base;
    std::array<std::array<Lanes<T>, S>, dim> w;
    std::array<std::array<Lanes<T>, S>, dim> dw;
    std::array<Lanes<T>, dim> frac;

    /// xg: the batch's positions in grid units.
    [[gnu::always_inline]] explicit StencilLanes(const LaneVec<T, dim>& xg) {
        for (int a = 0; a < dim; ++a) {
            base[a] = Kernel::template weights<T>(xg[a], w[a], dw[a]);
            frac[a] = xg[a] - __builtin_convertvector(base[a], Lanes<T>);
        }
    }

    /// Particle k's stencil.
    [[gnu::always_inline]] Stencil<Kernel, T, dim> stencil(int k) const {
        Stencil<Kernel, T, dim> s;
        for (int a = 0; a < dim; ++a) {
            s.base[a] = int(base[a][k]);
            for (int c = 0; c < S; ++c) {
                s.w[a][c] = w[a][c][k];
                s.dw[a][c] = dw[a][c][k];
            }
            s.frac[a] = frac[a][k];
        }
        return s;
    }
};

/// Visit every offset of a support^dim stencil (compile-time dimension, small loops unrolled).
template <int S, int dim, class F>
inline void for_each_stencil_offset(F&& f) {
    IVec<dim> o;
    if constexpr (dim == 2) {
        for (int i = 0; i < S; ++i)
            for (int j = 0; j < S; ++j) {
                o << i, j;
                f(o);
            }
    } else {
        for (int i = 0; i < S; ++i)
            for (int j = 0; j < S; ++j)
                for (int k = 0; k < S; ++k) {
                    o << i, j, k;
                    f(o);
                }
    }
}

/// Calls f(KernelStruct{}) for the run-time kernel choice; dispatch once per stage, not per particle.
template <class F>
decltype(auto) dispatch_kernel(KernelType k, F&& f) {
    switch (k) {
        case KernelType::linear: return f(LinearKernel{});
        case KernelType::cubic: return f(CubicKernel{});
        case KernelType::quadratic: break;
    }
    return f(QuadraticKernel{});
}

}  // namespace matpoint
