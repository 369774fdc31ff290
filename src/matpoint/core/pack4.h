#pragma once
/// Four-lane packs for the transfers' node loops (GCC/Clang vector extensions).
///
/// A grid node's (mass, momentum) in P2G, or its velocity in G2P, fits four lanes for dim <= 3,
/// so that one node update is one vector operation on floats (two on doubles without AVX). Eigen's
/// Vector4 does the same arithmetic, but GCC builds a Vector4 from scalars through the stack,
/// which stalls the next vector load on store forwarding (measured: 2D float P2G 35 ns per
/// particle against 29 with plain 2-vectors); these packs stay in registers.
#include <type_traits>

#include "matpoint/core/types.h"

namespace matpoint {

namespace detail {
template <class T>
struct Pack4Of;
template <>
struct Pack4Of<float> {
    typedef float type __attribute__((vector_size(16)));
};
/// Without AVX, GCC lowers a 32-byte vector through memory (3D double G2P: 180 ns per particle
/// against 53 with Eigen's 3-vectors); two Eigen 2-vectors (one SSE2 register each, which Eigen
/// builds from scalars in registers) do not.
struct Double4 {
    Eigen::Vector2d lo, hi;
    Double4() : lo(0, 0), hi(0, 0) {}
    Double4(double a, double b, double c, double d) : lo(a, b), hi(c, d) {}
    Double4(const Eigen::Vector2d& l, const Eigen::Vector2d& h) : lo(l), hi(h) {}
    double operator[](int k) const { return k < 2 ? lo[k] : hi[k - 2]; }
    Double4& operator+=(const Double4& o) {
        lo += o.lo;
        hi += o.hi;
        return *this;
    }
    friend Double4 operator+(Double4 a, const Double4& b) { return a += b; }
    friend Double4 operator*(const Double4& a, const Double4& b) {
        Double4 r;
        r.lo = a.lo.cwiseProduct(b.lo);
        r.hi = a.hi.cwiseProduct(b.hi);
        return r;
    }
    friend Double4 operator*(double s, const Double4& a) {
        Double4 r;
        r.lo = s * a.lo;
        r.hi = s * a.hi;
        return r;
    }
};
#if defined(__AVX__)
template <>
struct Pack4Of<double> {
    typedef double type __attribute__((vector_size(32)));
};
#else
template <>
struct Pack4Of<double> {
    using type = Double4;
};
#endif
}  // namespace detail

/// Four lanes of T; scalars broadcast in arithmetic (s * p), lanes read as p[k].
template <class T>
using Pack4 = typename detail::Pack4Of<T>::type;

namespace detail {
template <class T>
constexpr bool split_pack = std::is_same_v<Pack4<T>, Double4>;
}  // namespace detail

/// (v, s, 0...): a dim-vector, then a scalar in lane dim (the node mass in P2G). The vector comes
/// first so that a 2D double pack's low half is the Eigen vector itself, without a shuffle.
template <class T, int dim>
inline Pack4<T> pack(const Vec<T, dim>& v, T s) {
    if constexpr (detail::split_pack<T>) {
        if constexpr (dim == 2)
            return detail::Double4(v, Eigen::Vector2d(s, 0));
        else
            return detail::Double4(v.template head<2>(), Eigen::Vector2d(v[2], s));
    } else if constexpr (dim == 2) {
        return Pack4<T>{v[0], v[1], s, T(0)};
    } else {
        return Pack4<T>{v[0], v[1], v[2], s};
    }
}

/// (v, 0...): a dim-vector in the first lanes.
template <class T, int dim>
inline Pack4<T> pack(const Vec<T, dim>& v) {
    return pack<T, dim>(v, T(0));
}

/// (v, v): a 2-vector twice.
template <class T>
inline Pack4<T> pack_twice(const Vec<T, 2>& v) {
    if constexpr (detail::split_pack<T>)
        return detail::Double4(v, v);
    else
        return Pack4<T>{v[0], v[1], v[0], v[1]};
}

/// Lanes first .. first + dim - 1 as a dim-vector.
template <class T, int dim, int first = 0>
inline Vec<T, dim> unpack(const Pack4<T>& p) {
    if constexpr (detail::split_pack<T> && dim == 2 && first == 0) {
        return p.lo;
    } else if constexpr (detail::split_pack<T> && dim == 2 && first == 2) {
        return p.hi;
    } else {
        Vec<T, dim> v;
        for (int a = 0; a < dim; ++a) v[a] = p[first + a];
        return v;
    }
}

}  // namespace matpoint
