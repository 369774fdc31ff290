#pragma once
/// Stencils on the lattices of the MAC grid (grid/mac_grid.h), shared by the MAC transfers, the
/// cell densities and the advection: the a-face lattice of velocity component a, and the lattice
/// of the cell centres.
#include <array>
#include <cstdint>
#include <utility>

#include <tbb/parallel_for.h>

#include "matpoint/grid/mac_grid.h"
#include "matpoint/kernels/bspline.h"

namespace matpoint {

/// Position of x in the lattice of a-faces, in cells: face g of that lattice sits at integer g.
template <class T, int dim>
Vec<T, dim> face_lattice_position(const MacGrid<T, dim>& mac, const Vec<T, dim>& x, int a) {
    Vec<T, dim> q = (x - mac.domain_min()) / mac.dx() - Vec<T, dim>::Constant(T(0.5));
    q[a] += T(0.5);
    return q;
}

/// Position of x in the lattice of the cell centres (cell g's centre at integer g).
template <class T, int dim>
Vec<T, dim> cell_lattice_position(const MacGrid<T, dim>& mac, const Vec<T, dim>& x) {
    return (x - mac.domain_min()) / mac.dx() - Vec<T, dim>::Constant(T(0.5));
}

/// Calls f(cell index, w, (x_i - x_p)/dx, offset o, stencil) for the stencil nodes of a point at
/// q in a lattice of the MAC grid whose node g is stored with cell g (the a-faces, or the cell
/// centres). One binary search finds the stencil's first cell, the neighbour table the others
/// (cells that are not active are skipped; rebuild's reach makes them not occur).
template <class Kernel, class T, int dim, class F>
void for_each_lattice_node(const MacGrid<T, dim>& mac, const Vec<T, dim>& q, F&& f) {
    constexpr int S = Kernel::support;
    const Stencil<Kernel, T, dim> s(q);
    auto step = [&](std::int32_t c, int axis) { return c >= 0 ? mac.neighbour(std::size_t(c), axis, 1) : -1; };
    auto visit = [&](std::int32_t c, const IVec<dim>& o) {
        if (c >= 0) f(std::size_t(c), s.weight(o), s.offset(o), o, s);
    };
    std::int32_t ck = mac.find(s.base);
    if constexpr (dim == 2) {
        for (int j = 0; j < S; ++j, ck = step(ck, 1)) {
            std::int32_t c = ck;
            for (int i = 0; i < S; ++i, c = step(c, 0)) visit(c, IVec<2>(i, j));
        }
    } else {
        for (int k = 0; k < S; ++k, ck = step(ck, 2)) {
            std::int32_t cj = ck;
            for (int j = 0; j < S; ++j, cj = step(cj, 1)) {
                std::int32_t c = cj;
                for (int i = 0; i < S; ++i, c = step(c, 0)) visit(c, IVec<3>(i, j, k));
            }
        }
    }
}

/// The stencil nodes of velocity component a of a particle at x (see for_each_lattice_node).
template <class Kernel, class T, int dim, class F>
void for_each_face_node(const MacGrid<T, dim>& mac, const Vec<T, dim>& x, int a, F&& f) {
    for_each_lattice_node<Kernel>(mac, face_lattice_position(mac, x, a), std::forward<F>(f));
}

/// The cells around block b of a MAC grid (grid/mac_grid.h): the 8^dim cells from the block's
/// first cell - 2 per axis (x fastest), -1 where inactive. Every stencil of support <= 4 of a point
/// in the block's cells lies inside it, so the transfers of a block's particles find their cells
/// by arithmetic, with no look-up.
template <int dim>
struct MacWindow {
    static constexpr int width = 8, margin = 2;
    IVec<dim> origin;  ///< cell coordinates of window cell 0
    std::array<std::int32_t, dim == 2 ? 64 : 512> cell;

    template <class T>
    MacWindow(const MacGrid<T, dim>& mac, std::size_t b) : origin(mac.block_origin(b) - IVec<dim>::Constant(margin)) {
        constexpr int B = MacGrid<T, dim>::block_width;
        for (int k = 0; k < int(cell.size()); ++k) {
            int block = 0, local = 0, scale = 1, lscale = 1;
            for (int a = 0, r = k; a < dim; ++a, r /= width) {
                const int c = r % width - margin + B;  // 0 .. 3 B - 1: in blocks -1, 0, +1
                block += (c / B) * scale, local += (c % B) * lscale;
                scale *= 3, lscale *= B;
            }
            const std::int32_t nb = mac.block_neighbour(b, block);
            cell[std::size_t(k)] = nb < 0 ? -1 : nb * MacGrid<T, dim>::cells_per_block + local;
        }
    }
};

/// The 2^(dim-1) corners of the lower face of cell i along axis a as collocated-grid node
/// coordinates, node = cell corner + `padding` (MAC cell g's lower corner is the MPM node
/// g + SparseGrid::padding), in the order of c over {0, 1}^dim without bit a.
template <class T, int dim>
std::array<IVec<dim>, std::size_t(1) << (dim - 1)> face_corner_nodes(const MacGrid<T, dim>& mac, std::size_t i, int a,
                                                                      int padding) {
    std::array<IVec<dim>, std::size_t(1) << (dim - 1)> nodes;
    const IVec<dim> g = mac.coords(i) + IVec<dim>::Constant(padding);
    std::size_t k = 0;
    for (int c = 0; c < (1 << dim); ++c) {
        if ((c >> a) & 1) continue;
        IVec<dim> node = g;
        for (int b = 0; b < dim; ++b)
            if ((c >> b) & 1) node[b] += 1;
        nodes[k++] = node;
    }
    return nodes;
}

/// Window index of the first node of a stencil of `support` nodes per axis starting at lattice
/// node `base`, or -1 where the stencil leaves the window (the callers then use the look-up). The
/// node at offset o is at that index + o_0 + W (o_1 + W o_2).
template <int dim>
int window_start(const MacWindow<dim>& window, const IVec<dim>& base, int support) {
    constexpr int W = MacWindow<dim>::width;
    const IVec<dim> rel = base - window.origin;
    if ((rel.array() < 0).any() || (rel.array() > W - support).any()) return -1;
    return dim == 2 ? rel[0] + W * rel[1] : rel[0] + W * (rel[1] + W * rel[dim - 1]);
}

/// The per-axis weights of a point in the MAC grid's two lattices along each axis b: the cell
/// centres (lattice 0, as cell_lattice_position) and the b-faces (lattice 1, half a cell further,
/// as face_lattice_position). Velocity component a's stencil takes lattice 1 along a and lattice 0
/// along the other axes, so the dim components of a particle cost 2 dim one-axis evaluations, not
/// dim^2; the cell centres' stencil is lattice 0 on every axis.
template <class Kernel, class T, int dim>
struct MacStencils {
    static constexpr int S = Kernel::support;
    std::array<std::array<int, dim>, 2> base;
    std::array<std::array<std::array<T, S>, dim>, 2> w;
    std::array<std::array<T, dim>, 2> frac;  ///< x - x_base in cells

    MacStencils(const MacGrid<T, dim>& mac, const Vec<T, dim>& x) {
        const T inv_dx = T(1) / mac.dx();  // one division per point (face_lattice_position divides: round-off apart)
        for (int b = 0; b < dim; ++b) {
            const T qc = (x[b] - mac.domain_min()[b]) * inv_dx - T(0.5);
            for (int l = 0; l < 2; ++l) {
                const T q = l ? qc + T(0.5) : qc;
                std::array<T, S> dw;
                base[l][b] = Kernel::weights(q, w[l][b], dw);
                frac[l][b] = q - T(base[l][b]);
            }
        }
    }
    /// The lattice of component a (a = dim: the cell centres) along axis b.
    static int lattice(int a, int b) { return a == b ? 1 : 0; }
    /// Component a's one-axis weights along b, and the fraction.
    const std::array<T, S>& weights(int a, int b) const { return w[std::size_t(lattice(a, b))][std::size_t(b)]; }
    T fraction(int a, int b) const { return frac[std::size_t(lattice(a, b))][std::size_t(b)]; }
    /// Window index of component a's first stencil node (the free window_start), -1 outside the window.
    int window_start(const MacWindow<dim>& window, int a) const {
        IVec<dim> first;
        for (int b = 0; b < dim; ++b) first[b] = base[std::size_t(lattice(a, b))][std::size_t(b)];
        return matpoint::window_start(window, first, S);
    }
};

/// A dense copy of a face field (one value per component and window cell, 0 where the cell is not
/// active) over one block's window: the transfers of the block's particles read it, or add into
/// it, by arithmetic on the window index, with no index load and no branch per node. fields: the
/// components (1 for a cell field such as the densities, held as a one-element array).
template <class T, int dim, int fields = dim>
struct WindowFaces {
    static constexpr int cells = dim == 2 ? 64 : 512;
    std::array<std::array<T, cells>, fields> v;

    void zero() {
        for (auto& c : v) c.fill(T(0));
    }
    /// v = the field's values at the window's cells (0 where not active).
    template <class Faces>
    void load(const MacWindow<dim>& window, const Faces& u) {
        for (int a = 0; a < fields; ++a)
            for (int k = 0; k < cells; ++k) {
                const std::int32_t c = window.cell[std::size_t(k)];
                v[std::size_t(a)][std::size_t(k)] = c >= 0 ? u[a][std::size_t(c)] : T(0);
            }
    }
    /// Adds v into the field at the window's active cells (what fell on inactive ones is dropped,
    /// as the look-up drops it).
    template <class Faces>
    void add_to(const MacWindow<dim>& window, Faces& u) const {
        for (int a = 0; a < fields; ++a)
            for (int k = 0; k < cells; ++k) {
                const std::int32_t c = window.cell[std::size_t(k)];
                if (c >= 0) u[a][std::size_t(c)] += v[std::size_t(a)][std::size_t(k)];
            }
    }
};

/// for_each_lattice_node through a block's window: the same nodes in the same order, found by
/// arithmetic (falls back to the look-up where the stencil leaves the window).
template <class Kernel, class T, int dim, class F>
void for_each_window_node(const MacGrid<T, dim>& mac, const MacWindow<dim>& window, const Vec<T, dim>& q, F&& f) {
    constexpr int S = Kernel::support, W = MacWindow<dim>::width;
    const Stencil<Kernel, T, dim> s(q);
    const int start = window_start(window, s.base, S);
    if (start < 0) return for_each_lattice_node<Kernel>(mac, q, std::forward<F>(f));
    auto visit = [&](int k, const IVec<dim>& o) {
        const std::int32_t c = window.cell[std::size_t(k)];
        if (c >= 0) f(std::size_t(c), s.weight(o), s.offset(o), o, s);
    };
    if constexpr (dim == 2) {
        for (int j = 0; j < S; ++j)
            for (int i = 0; i < S; ++i) visit(start + i + j * W, IVec<2>(i, j));
    } else {
        for (int k = 0; k < S; ++k)
            for (int j = 0; j < S; ++j)
                for (int i = 0; i < S; ++i) visit(start + i + (j + k * W) * W, IVec<3>(i, j, k));
    }
}

/// Calls f(block index, window, first, last) for every block of mac that holds positions, in
/// parallel: first, last the block's positions (indices into rebuild's x).
template <class T, int dim, class F>
void for_each_position_block(const MacGrid<T, dim>& mac, F&& f) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mac.block_count(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
            const auto [first, last] = mac.block_positions(b);
            if (first == last) continue;
            const MacWindow<dim> window(mac, b);
            f(b, window, first, last);
        }
    });
}

/// The same, colour by colour (MacGrid::colour): blocks run in parallel only when their
/// windows do not overlap, so f may scatter into its window's cells without races, and the sum
/// on every cell comes in the same order for any thread count.
template <class T, int dim, class F>
void for_each_position_block_coloured(const MacGrid<T, dim>& mac, F&& f) {
    for (int c = 0; c < MacGrid<T, dim>::colours; ++c) {
        const std::vector<std::uint32_t>& blocks = mac.colour(c);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const std::size_t b = blocks[k];
                const auto [first, last] = mac.block_positions(b);
                const MacWindow<dim> window(mac, b);
                f(b, window, first, last);
            }
        });
    }
}

}  // namespace matpoint
