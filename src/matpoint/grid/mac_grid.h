#pragma once
/// Sparse staggered (MAC) grid for the projection fluids [Harlow & Welch 1965; Bridson 2015, ch. 2].
///
/// Cell g (a dim-vector of integers) spans domain.min + [g, g + 1] dx; the domain's cells are
/// 0 .. N_a - 1 per axis and every cell outside them is solid (the walls). Cell g stores its
/// pressure, its label (fluid / air / solid) and, per axis a, the velocity component u_a on its
/// lower face, at domain.min + (g + 1/2 - e_a/2) dx. Only the cells within `reach` cells of a
/// particle exist: the arrays are proportional to the fluid, never to the domain. Cells are kept
/// sorted by Morton key, with a table of their 2 dim face neighbours.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "matpoint/core/types.h"
#include "matpoint/grid/morton.h"

namespace matpoint {

enum class CellLabel : std::uint8_t { air, fluid, solid };

/// How a face of the MAC grid is treated, from the labels of its two cells.
enum class FaceKind : std::uint8_t {
    fluid,     ///< no solid cell, at least one fluid cell: a velocity unknown
    wall,      ///< exactly one solid cell: u = u_solid . n (the boundary condition)
    inside,    ///< two solid cells: inside a wall (tangential to it), extrapolated
    air,       ///< two air cells (or air and an inactive cell): extrapolated
};

template <class T, int dim>
class MacGrid {
public:
    /// Cells kept below the domain's lower corner (keys need non-negative coordinates).
    static constexpr int padding = 8;

    MacGrid() = default;
    MacGrid(const Vec<T, dim>& domain_min, const Vec<T, dim>& domain_max, T dx) : m_min(domain_min), m_dx(dx) {
        for (int a = 0; a < dim; ++a)
            m_cells[a] = std::max(1, int(std::lround((domain_max[a] - domain_min[a]) / dx)));
    }

    T dx() const { return m_dx; }
    const Vec<T, dim>& domain_min() const { return m_min; }
    /// Domain cells per axis.
    const IVec<dim>& domain_cells() const { return m_cells; }

    /// Cell of position x (clamped to the domain's cells).
    IVec<dim> cell_of(const Vec<T, dim>& x) const {
        IVec<dim> g;
        for (int a = 0; a < dim; ++a) {
            const T q = (x[a] - m_min[a]) / m_dx;
            g[a] = std::clamp(int(std::floor(q)), 0, m_cells[a] - 1);
        }
        return g;
    }
    bool in_domain(const IVec<dim>& g) const {
        for (int a = 0; a < dim; ++a)
            if (g[a] < 0 || g[a] >= m_cells[a]) return false;
        return true;
    }
    Vec<T, dim> cell_centre(const IVec<dim>& g) const {
        return m_min + (g.template cast<T>() + Vec<T, dim>::Constant(T(0.5))) * m_dx;
    }
    /// Centre of the lower face of cell g along axis a.
    Vec<T, dim> face_centre(const IVec<dim>& g, int a) const {
        Vec<T, dim> c = cell_centre(g);
        c[a] -= T(0.5) * m_dx;
        return c;
    }

    /// Activates every cell within `reach` cells (per axis) of the cell of some position in x,
    /// builds the neighbour table and resets all cell and face data.
    void rebuild(const std::vector<Vec<T, dim>>& x, int reach) {
        std::vector<std::uint64_t> seeds;
        seeds.reserve(x.size());
        std::uint64_t last = ~0ull;
        for (const auto& p : x) {
            const std::uint64_t k = key(cell_of(p));
            if (k != last) seeds.push_back(k), last = k;
        }
        std::sort(seeds.begin(), seeds.end());
        seeds.erase(std::unique(seeds.begin(), seeds.end()), seeds.end());
        m_particle_cell_keys = seeds;

        m_keys.clear();
        const int span = 2 * reach + 1;
        int total = 1;
        for (int a = 0; a < dim; ++a) total *= span;
        m_keys.reserve(seeds.size() * std::size_t(total) / 4 + 16);
        for (std::uint64_t s : seeds) {
            const IVec<dim> g = decode(s);
            for (int k = 0; k < total; ++k) {
                IVec<dim> o;
                int r = k;
                for (int a = 0; a < dim; ++a) o[a] = r % span - reach, r /= span;
                m_keys.push_back(key(g + o));
            }
        }
        std::sort(m_keys.begin(), m_keys.end());
        m_keys.erase(std::unique(m_keys.begin(), m_keys.end()), m_keys.end());

        const std::size_t n = m_keys.size();
        m_coords.resize(n);
        for (std::size_t i = 0; i < n; ++i) m_coords[i] = decode(m_keys[i]);
        m_neighbours.resize(n * 2 * dim);
        for (std::size_t i = 0; i < n; ++i)
            for (int a = 0; a < dim; ++a)
                for (int s = 0; s < 2; ++s) {
                    IVec<dim> g = m_coords[i];
                    g[a] += s ? 1 : -1;
                    m_neighbours[(i * dim + a) * 2 + s] = find(g);
                }
        label.assign(n, CellLabel::air);
        for (std::size_t i = 0; i < n; ++i)
            if (!in_domain(m_coords[i])) label[i] = CellLabel::solid;
        pressure.assign(n, T(0));
        for (int a = 0; a < dim; ++a) {
            u[a].assign(n, T(0));
            u_old[a].assign(n, T(0));
            weight[a].assign(n, T(0));
            kind[a].assign(n, FaceKind::air);
        }
    }

    std::size_t size() const { return m_keys.size(); }
    const IVec<dim>& coords(std::size_t i) const { return m_coords[i]; }
    /// Index of cell g, or -1 when it is not active.
    std::int32_t find(const IVec<dim>& g) const {
        for (int a = 0; a < dim; ++a)
            if (g[a] + padding < 0) return -1;
        const std::uint64_t k = key(g);
        const auto it = std::lower_bound(m_keys.begin(), m_keys.end(), k);
        return it != m_keys.end() && *it == k ? std::int32_t(it - m_keys.begin()) : -1;
    }
    /// Neighbour of cell i along axis a: side 0 is g - e_a, side 1 is g + e_a; -1 when inactive.
    std::int32_t neighbour(std::size_t i, int a, int side) const { return m_neighbours[(i * dim + a) * 2 + side]; }
    /// Keys of the cells that hold a particle (sorted), and the key of cell i: label_cells
    /// marks fluid cells by looking these up.
    const std::vector<std::uint64_t>& particle_cell_keys() const { return m_particle_cell_keys; }
    std::uint64_t key_of(std::size_t i) const { return m_keys[i]; }

    /// Label of cell index j, where -1 (inactive) counts as solid outside the domain, air inside.
    CellLabel label_or_default(std::int32_t j, const IVec<dim>& g) const {
        if (j >= 0) return label[std::size_t(j)];
        return in_domain(g) ? CellLabel::air : CellLabel::solid;
    }

    /// Sets kind[a] for every face from the cell labels.
    void classify_faces() {
        for (std::size_t i = 0; i < size(); ++i)
            for (int a = 0; a < dim; ++a) {
                IVec<dim> g = m_coords[i];
                g[a] -= 1;
                const CellLabel lo = label_or_default(neighbour(i, a, 0), g), hi = label[i];
                const int solids = (lo == CellLabel::solid) + (hi == CellLabel::solid);
                FaceKind k;
                if (solids == 2)
                    k = FaceKind::inside;
                else if (solids == 1)
                    k = FaceKind::wall;
                else if (lo == CellLabel::fluid || hi == CellLabel::fluid)
                    k = FaceKind::fluid;
                else
                    k = FaceKind::air;
                kind[a][i] = k;
            }
    }

    // ---- data (one entry per active cell) ---------------------------------------------------
    std::vector<CellLabel> label;
    std::vector<T> pressure;                         ///< [Pa]
    std::array<std::vector<T>, dim> u;               ///< lower-face velocity component a [m/s]
    std::array<std::vector<T>, dim> u_old;           ///< u after P2G, before forces (FLIP)
    std::array<std::vector<T>, dim> weight;          ///< transferred mass on the face [kg]
    std::array<std::vector<FaceKind>, dim> kind;

private:
    std::uint64_t key(const IVec<dim>& g) const {
        return morton_encode<dim>((g + IVec<dim>::Constant(padding)).eval());
    }
    IVec<dim> decode(std::uint64_t k) const {
        IVec<dim> g = IVec<dim>::Zero();
        for (int bit = 0; bit < (dim == 2 ? 31 : 21); ++bit)
            for (int a = 0; a < dim; ++a)
                if ((k >> (bit * dim + a)) & 1ull) g[a] |= 1 << bit;
        return g - IVec<dim>::Constant(padding);
    }

    Vec<T, dim> m_min = Vec<T, dim>::Zero();
    T m_dx = T(1);
    IVec<dim> m_cells = IVec<dim>::Ones();
    std::vector<std::uint64_t> m_keys, m_particle_cell_keys;
    std::vector<IVec<dim>> m_coords;
    std::vector<std::int32_t> m_neighbours;
};

}  // namespace matpoint
