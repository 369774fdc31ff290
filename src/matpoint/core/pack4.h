#pragma once
/// Four-lane packs for the transfers' node loops (GCC/Clang vector extensions).
///
/// A grid node's (momentum, mass) in P2G, or its velocity in G2P, fits four lanes for dim <= 3,
/// so that one node update is one vector operation on floats (two on doubles without AVX). Eigen's
/// Vector4 does the same arithmetic, but GCC 12 builds a Vector4 from scalars through the stack,
/// which stalls the next vector load on store forwarding (measured, portable build, 2D float
/// J-only fluid: P2G 35 ns per particle against 29 with Eigen 2-vectors and 26 with these packs,
/// which stay in registers).
#include <array>
#include <cstring>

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
/// against 53 with Eigen's 3-vectors); two 16-byte halves (one SSE2 register each) do not. The
/// halves are vector extensions too, not Eigen 2-vectors: Eigen's constructor from scalars writes
/// them to memory one by one and so stalls the next vector load.
struct Double4 {
    typedef double Half __attribute__((vector_size(16)));
    Half lo, hi;
    Double4() : lo{}, hi{} {}
    Double4(double a, double b, double c, double d) : lo{a, b}, hi{c, d} {}
    Double4(Half l, Half h) : lo(l), hi(h) {}
    double operator[](int k) const { return k < 2 ? lo[k] : hi[k - 2]; }
    Double4& operator+=(const Double4& o) {
        lo += o.lo;
        hi += o.hi;
        return *this;
    }
    friend Double4 operator+(Double4 a, const Double4& b) { return a += b; }
    friend Double4 operator-(const Double4& a) { return Double4(-a.lo, -a.hi); }
    friend Double4 operator*(const Double4& a, const Double4& b) { return Double4(a.lo * b.lo, a.hi * b.hi); }
    friend Double4 operator*(double s, const Double4& a) { return Double4(s * a.lo, s * a.hi); }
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

/// (v, s, 0...): a dim-vector, then a scalar in lane dim (the node mass in P2G).
template <class T, int dim>
inline Pack4<T> pack(const Vec<T, dim>& v, T s) {
    if constexpr (dim == 2)
        return Pack4<T>{v[0], v[1], s, T(0)};
    else
        return Pack4<T>{v[0], v[1], v[2], s};
}

/// (v, 0...): a dim-vector in the first lanes.
template <class T, int dim>
inline Pack4<T> pack(const Vec<T, dim>& v) {
    return pack<T, dim>(v, T(0));
}

/// (M(0, c), .., M(dim - 1, c), 0...): column c of M, read element by element.
template <class T, int dim>
inline Pack4<T> column_pack(const Mat<T, dim>& M, int c) {
    if constexpr (dim == 2)
        return Pack4<T>{M(0, c), M(1, c), T(0), T(0)};
    else
        return Pack4<T>{M(0, c), M(1, c), M(2, c), T(0)};
}

/// (v, v): a 2-vector twice.
template <class T>
inline Pack4<T> pack_twice(const Vec<T, 2>& v) {
    return Pack4<T>{v[0], v[1], v[0], v[1]};
}

/// Writes the four lanes to out[0..3] (Double4's halves are contiguous too).
template <class T>
inline void store(const Pack4<T>& p, T* out) {
    static_assert(sizeof p == 4 * sizeof(T));
    std::memcpy(out, &p, sizeof p);
}

/// Lanes first .. first + dim - 1 as a dim-vector.
template <class T, int dim, int first = 0>
inline Vec<T, dim> unpack(const Pack4<T>& p) {
    Vec<T, dim> v;
    for (int a = 0; a < dim; ++a) v[a] = p[first + a];
    return v;
}

/// A velocity gradient C in packs, as G2P forms it: 2D one pack (C00, C10, C01, C11), 3D one pack
/// per column (C0c, C1c, C2c, 0). C(r, k) reads an entry from registers: the particle update
/// fused into G2P takes C this way, not back from the particle array just written (which would
/// wait on store forwarding).
template <class T, int dim>
struct GradientPacks {
    std::array<Pack4<T>, dim == 2 ? 1 : 3> col;
    T operator()(int r, int k) const { return dim == 2 ? col[0][2 * k + r] : col[std::size_t(k)][r]; }
};

}  // namespace matpoint
