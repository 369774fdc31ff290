#pragma once
/// Lanes: one value of several particles side by side (GCC/Clang vector extensions), so that the
/// per-particle arithmetic of the transfers and the constitutive models (stencil weights, stress,
/// affine matrices) runs once for a batch of particles of one block.
///
/// A batch is as wide as one vector register of the build: 32 bytes with AVX (4 doubles or 8
/// floats), 16 bytes otherwise (the portable SSE2 build: 2 doubles or 4 floats). AVX-512 builds
/// keep 32 bytes (each particle of a batch goes on into the four-lane node packs of core/pack4.h);
/// 64-byte batches of 8 doubles are untried.
///
/// Scalars broadcast in arithmetic (2 * x), comparisons give integer masks (-1 where true), and
/// `mask ? a : b` selects lane by lane. The scalar code stays the reference: every lane function
/// here is tested against its <cmath> counterpart (tests/core/test_lanes.cpp).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>

#include "matpoint/core/types.h"

namespace matpoint {

#if defined(__AVX__)
inline constexpr int lane_bytes = 32;
#else
inline constexpr int lane_bytes = 16;
#endif

namespace detail {
template <class T>
struct LanesOf;
template <>
struct LanesOf<double> {
    typedef double type __attribute__((vector_size(lane_bytes)));
    typedef std::int64_t mask __attribute__((vector_size(lane_bytes)));
    typedef std::int64_t bits;
};
template <>
struct LanesOf<float> {
    typedef float type __attribute__((vector_size(lane_bytes)));
    typedef std::int32_t mask __attribute__((vector_size(lane_bytes)));
    typedef std::int32_t bits;
};
}  // namespace detail

/// One T per particle of a batch.
template <class T>
using Lanes = typename detail::LanesOf<T>::type;
/// The comparison result of two Lanes<T> (and integers of T's width).
template <class T>
using LaneMask = typename detail::LanesOf<T>::mask;
/// Particles per batch.
template <class T>
inline constexpr int lane_count = lane_bytes / int(sizeof(T));

/// (f(0), f(1), ..., f(L - 1)): built from scalars in registers, as an initializer (element by
/// element stores to memory would stall the first vector load of the result).
template <class T, class F>
[[gnu::always_inline]] inline Lanes<T> lanes_from(F&& f) {
    return [&]<int... k>(std::integer_sequence<int, k...>) __attribute__((always_inline)) { return Lanes<T>{f(k)...}; }(
        std::make_integer_sequence<int, lane_count<T>>{});
}

/// v as computed and rounded: the compiler cannot see through the empty asm, so no multiply-add
/// contraction (GCC contracts a * b + c into one FMA by default, -ffp-contract=fast) fuses the
/// operations that made v with those that read it. Where one quantity is computed at several
/// places (a particle's position in grid units: its block in the sort, its stencil in P2G and G2P,
/// scalar or in lanes), the places must agree to the bit, so it is rounded once, here. Free: v
/// stays in its register. A scalar or Lanes<T>.
template <class V>
[[gnu::always_inline]] inline V rounded(V v) {
#if defined(__x86_64__) || defined(__i386__)
    asm("" : "+x"(v));
#else
    asm("" : "+m"(v));
#endif
    return v;
}

/// Every lane s.
template <class T>
[[gnu::always_inline]] inline Lanes<T> broadcast(T s) {
    return Lanes<T>{} + s;
}

/// A dim x dim matrix per lane: m[r][c] holds entry (r, c) of every particle of the batch.
template <class T, int dim>
struct LaneMat {
    Lanes<T> m[dim][dim];
    Lanes<T>& operator()(int r, int c) { return m[r][c]; }
    const Lanes<T>& operator()(int r, int c) const { return m[r][c]; }
};
/// A dim-vector per lane.
template <class T, int dim>
struct LaneVec {
    Lanes<T> v[dim];
    Lanes<T>& operator[](int a) { return v[a]; }
    const Lanes<T>& operator[](int a) const { return v[a]; }
};

/// The matrices M[at(0)], .., M[at(L - 1)] as lanes.
template <class T, int dim, class At>
[[gnu::always_inline]] inline LaneMat<T, dim> load_lanes(const Mat<T, dim>* M, At&& at) {
    LaneMat<T, dim> r;
    for (int a = 0; a < dim; ++a)
        for (int b = 0; b < dim; ++b) r.m[a][b] = lanes_from<T>([&](int k) { return M[at(k)](a, b); });
    return r;
}
/// The matrices M[at(0)], .., M[at(L - 1)] of scalar type S as lanes of T.
template <class T, class S, int dim, class At>
[[gnu::always_inline]] inline LaneMat<T, dim> load_lanes_as(const Mat<S, dim>* M, At&& at) {
    LaneMat<T, dim> r;
    for (int a = 0; a < dim; ++a)
        for (int b = 0; b < dim; ++b) r.m[a][b] = lanes_from<T>([&](int k) { return T(M[at(k)](a, b)); });
    return r;
}
/// The vectors V[at(0)], .., V[at(L - 1)] as lanes.
template <class T, int dim, class At>
[[gnu::always_inline]] inline LaneVec<T, dim> load_lanes(const Vec<T, dim>* V, At&& at) {
    LaneVec<T, dim> r;
    for (int a = 0; a < dim; ++a) r.v[a] = lanes_from<T>([&](int k) { return V[at(k)][a]; });
    return r;
}
/// The scalars s[at(0)], .., s[at(L - 1)] as lanes.
template <class T, class At>
[[gnu::always_inline]] inline Lanes<T> load_lanes(const T* s, At&& at) {
    return lanes_from<T>([&](int k) { return s[at(k)]; });
}

/// Lane k of M as an Eigen matrix.
template <class T, int dim>
inline Mat<T, dim> lane(const LaneMat<T, dim>& M, int k) {
    Mat<T, dim> r;
    for (int a = 0; a < dim; ++a)
        for (int b = 0; b < dim; ++b) r(a, b) = M.m[a][b][k];
    return r;
}

/// sqrt per lane (the SSE2/AVX instruction; the same correctly rounded result as std::sqrt).
template <class T>
[[gnu::always_inline]] inline Lanes<T> lanes_sqrt(Lanes<T> x) {
    if constexpr (std::is_same_v<T, double>) {
#if defined(__AVX__)
        return __builtin_ia32_sqrtpd256(x);
#elif defined(__SSE2__)
        return __builtin_ia32_sqrtpd(x);
#endif
    } else {
#if defined(__AVX__)
        return __builtin_ia32_sqrtps256(x);
#elif defined(__SSE2__)
        return __builtin_ia32_sqrtps(x);
#endif
    }
#if !defined(__SSE2__)
    return lanes_from<T>([&](int k) { return std::sqrt(x[k]); });
#endif
}

/// Natural logarithm per lane, within 2 ulp of std::log for normal positive x (tested); -inf at
/// 0, NaN below 0 or for NaN, +inf at +inf. x = 2^e m with m in [sqrt(1/2), sqrt(2)), then
/// log x = e log 2 + log m, log m = 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.1716, by the odd
/// series 2 (s + s^3/3 + s^5/5 + ...) [Abramowitz & Stegun 4.1.28] to s^23 (double) or s^11
/// (float): the first omitted term is below 2^-60 (resp. 2^-34) of the sum. log 2 is split into a
/// high part exact in e log2_hi and a low part [Cody & Waite 1980]. Subnormal x are scaled by
/// 2^(digits) first.
template <class T>
inline Lanes<T> lanes_log(Lanes<T> x) {
    using Bits = typename detail::LanesOf<T>::bits;
    using M = LaneMask<T>;
    constexpr int mant = std::numeric_limits<T>::digits - 1;  // stored mantissa bits
    constexpr Bits bias = std::numeric_limits<T>::max_exponent - 1;
    const M subnormal = x < std::numeric_limits<T>::min();
    const Lanes<T> scaled = subnormal ? x * T(Bits(1) << (mant + 1)) : x;
    M bits;
    std::memcpy(&bits, &scaled, sizeof bits);
    M e = ((bits >> mant) & (M{} + ((Bits(1) << (sizeof(T) * 8 - 1 - mant)) - 1))) - bias;
    const M mantissa_bits = (bits & (M{} + ((Bits(1) << mant) - 1))) | (M{} + (bias << mant));  // m in [1, 2)
    Lanes<T> m;
    std::memcpy(&m, &mantissa_bits, sizeof m);
    const M big = m > T(1.4142135623730951);
    m = big ? m * T(0.5) : m;
    e = e - big - (subnormal & (M{} + (mant + 1)));  // big is -1 where true
    // log m = 2 atanh(s) = 2 s + s R, R = 2 (s^2/3 + s^4/5 + ...), rearranged with f = m - 1 (exact)
    // and 2 s = f - s f as f - (f^2/2 - s (f^2/2 + R)), so that the leading term f carries no
    // rounding [the arrangement of fdlibm's e_log.c]
    const Lanes<T> f = m - T(1), s = f / (T(2) + f), s2 = s * s, hfsq = T(0.5) * f * f;
    constexpr int terms = std::is_same_v<T, double> ? 11 : 5;  // to s^23 resp. s^11
    Lanes<T> poly = broadcast<T>(T(2) / T(2 * terms + 1));
    for (int n = terms - 1; n >= 1; --n) poly = poly * s2 + T(2) / T(2 * n + 1);
    const Lanes<T> R = s2 * poly;
    const Lanes<T> ef = __builtin_convertvector(e, Lanes<T>);
    // log 2 = log2_hi + log2_lo, log2_hi with its low mantissa bits zero (e * log2_hi exact)
    constexpr T log2_hi = std::is_same_v<T, double> ? T(6.93147180369123816490e-01) : T(0.693145751953125);
    constexpr T log2_lo = std::is_same_v<T, double> ? T(1.90821492927058770002e-10) : T(1.428606765330187045e-06);
    Lanes<T> r = ef * log2_hi + (f - (hfsq - (s * (hfsq + R) + ef * log2_lo)));
    const T inf = std::numeric_limits<T>::infinity(), nan = std::numeric_limits<T>::quiet_NaN();
    r = x == T(0) ? broadcast<T>(-inf) : r;
    r = x == inf ? broadcast<T>(inf) : r;
    r = (x < T(0)) | (x != x) ? broadcast<T>(nan) : r;
    return r;
}

}  // namespace matpoint
