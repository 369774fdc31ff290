#pragma once
/// Sparse staggered (MAC) grid for the projection fluids [Harlow & Welch 1965; Bridson 2015, ch. 2].
///
/// Cell g (a dim-vector of integers) spans domain.min + [g, g + 1] dx; the domain's cells are
/// 0 .. N_a - 1 per axis and every cell outside them is solid (the walls). Cell g stores its
/// pressure, its label (fluid / air / solid) and, per axis a, the velocity component u_a on its
/// lower face, at domain.min + (g + 1/2 - e_a/2) dx. Cells exist in blocks of 4^dim: the blocks
/// that hold a cell within `reach` cells of a particle, so the arrays are proportional to the
/// fluid, never to the domain. Blocks are kept sorted by Morton key and found through a hash
/// table; each cell has a table of its 2 dim face neighbours, each block one of its 3^dim
/// neighbours, and the particles are binned by block (a stable counting sort) for the coloured
/// scatter (p2g/particles_to_mac.h).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <numeric>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/core/parallel.h"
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
    static constexpr int block_width = 4;
    static constexpr int cells_per_block = dim == 2 ? 16 : 64;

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

    /// Activates the blocks that hold every cell within `reach` cells (per axis) of the cell of some
    /// position in x, builds the neighbour tables and the positions' block bins, and resets all
    /// cell and face data. Deterministic: the result depends on x alone, never on the threads.
    void rebuild(const std::vector<Vec<T, dim>>& x, int reach) {
        // Each position's block key and cell within its block (neighbours mostly share a block:
        // its key is encoded once per run).
        std::vector<std::uint64_t> keys(x.size());
        std::vector<std::uint8_t> local(x.size());
        parallel_ranges(x.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
            IVec<dim> last = IVec<dim>::Constant(-1);
            std::uint64_t key = 0;
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const IVec<dim> g = cell_of(x[i]), block = block_of(g);
                if (block != last) last = block, key = morton_encode<dim>(block);
                keys[i] = key;
                local[i] = std::uint8_t(local_index(g));
            }
        });
        // The blocks that hold a position: most held one at the last rebuild (found in its table,
        // already in order), the few others are sorted and merged in (a sort of every
        // position's key was 3% of the 2D step, measured).
        std::vector<char> again(m_block_keys.size(), 0);
        std::vector<std::uint64_t> fresh, seeds;
        std::uint64_t previous = ~0ull;
        for (std::uint64_t k : keys) {
            if (k == previous) continue;
            previous = k;
            const std::int32_t b = m_table.find(k);
            if (b >= 0)
                again[std::size_t(b)] = 1;
            else
                fresh.push_back(k);
        }
        std::sort(fresh.begin(), fresh.end());
        fresh.erase(std::unique(fresh.begin(), fresh.end()), fresh.end());
        for (std::size_t b = 0; b < m_block_keys.size(); ++b)
            if (again[b]) seeds.push_back(m_block_keys[b]);
        const std::size_t kept = seeds.size();
        seeds.insert(seeds.end(), fresh.begin(), fresh.end());
        std::inplace_merge(seeds.begin(), seeds.begin() + std::ptrdiff_t(kept), seeds.end());
        const BlockTable seed_table(seeds);
        std::vector<std::uint64_t> occupied(seeds.size(), 0);  // bit l: local cell l holds a position
        std::vector<std::int32_t> seed_of(x.size());
        std::uint64_t last = ~0ull;
        std::int32_t s = -1;
        for (std::size_t i = 0; i < x.size(); ++i) {
            if (keys[i] != last) last = keys[i], s = seed_table.find(last);
            seed_of[i] = s;
            occupied[std::size_t(s)] |= 1ull << local[i];
        }
        activate_blocks(seeds, occupied, reach);
        bin_positions(seeds, seed_of);
        build_cells();
    }

    std::size_t size() const { return m_coords.size(); }
    const IVec<dim>& coords(std::size_t i) const { return m_coords[i]; }
    /// Index of cell g, or -1 when it is not active (a hash look-up of its block).
    std::int32_t find(const IVec<dim>& g) const {
        for (int a = 0; a < dim; ++a)
            if (g[a] + padding < 0 || std::int64_t(g[a] + padding) >= max_cell) return -1;
        const std::int32_t b = m_table.find(block_key(g));
        return b < 0 ? -1 : b * cells_per_block + std::int32_t(local_index(g));
    }
    /// Neighbour of cell i along axis a: side 0 is g - e_a, side 1 is g + e_a; -1 when inactive.
    std::int32_t neighbour(std::size_t i, int a, int side) const { return m_neighbours[(i * dim + a) * 2 + side]; }
    /// Whether a position given to rebuild lies in cell i (label_cells makes those cells fluid).
    bool holds_particle(std::size_t i) const { return (m_occupied[i / cells_per_block] >> (i % cells_per_block)) & 1ull; }

    /// Active blocks: block b holds the cells b cells_per_block .. (b + 1) cells_per_block - 1.
    std::size_t block_count() const { return m_block_coords.size(); }
    /// First cell of block b: the others follow with x fastest (g = first + local).
    const IVec<dim>& block_origin(std::size_t b) const { return m_block_coords[b]; }
    /// Active block at offset o in {-1, 0, 1}^dim from block b (k = sum_a (o_a + 1) 3^a), or -1.
    std::int32_t block_neighbour(std::size_t b, int k) const {
        return m_block_neighbours[b * std::size_t(colours) + std::size_t(k)];
    }
    /// Indices into rebuild's x of the positions in block b, in increasing order.
    std::pair<const std::uint32_t*, const std::uint32_t*> block_positions(std::size_t b) const {
        return {m_bin_items.data() + m_bin_start[b], m_bin_items.data() + m_bin_start[b + 1]};
    }
    /// Every position, block after block (the concatenation of block_positions): the order in
    /// which the blocks' transfers visit them.
    const std::vector<std::uint32_t>& bin_order() const { return m_bin_items; }
    /// How many runs of consecutive indices bin_order has: one per occupied block when the
    /// positions are stored in bin order, up to one per position when they are scattered.
    std::size_t bin_runs() const {
        std::size_t runs = 0;
        for (std::size_t k = 0; k < m_bin_items.size(); ++k) runs += k == 0 || m_bin_items[k] != m_bin_items[k - 1] + 1;
        return runs;
    }
    /// The caller stored the positions in bin order (new position k = old bin_order()[k]): the
    /// bins now list 0 .. n - 1.
    void positions_now_in_bin_order() { std::iota(m_bin_items.begin(), m_bin_items.end(), 0u); }
    /// 3^dim colours (block coordinates mod 3): two blocks of one colour lie 3 blocks apart along
    /// some axis, so the +-1 block neighbourhoods their positions' stencils reach never overlap.
    static constexpr int colours = dim == 2 ? 9 : 27;
    /// The blocks of colour c that hold a position, in increasing order.
    const std::vector<std::uint32_t>& colour(int c) const { return m_colours[std::size_t(c)]; }

    /// Label of cell index j, where -1 (inactive) counts as solid outside the domain, air inside.
    CellLabel label_or_default(std::int32_t j, const IVec<dim>& g) const {
        if (j >= 0) return label[std::size_t(j)];
        return in_domain(g) ? CellLabel::air : CellLabel::solid;
    }

    /// Sets kind[a] for every face from the cell labels.
    void classify_faces() {
        parallel_ranges(size(), 8192, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) classify_faces_of(i);
        });
    }

    // ---- data (one entry per active cell) ---------------------------------------------------
    std::vector<CellLabel> label;
    std::vector<T> pressure;                         ///< [Pa]
    std::array<std::vector<T>, dim> u;               ///< lower-face velocity component a [m/s]
    std::array<std::vector<T>, dim> u_old;           ///< u after P2G, before forces (FLIP)
    std::array<std::vector<T>, dim> weight;          ///< transferred mass on the face [kg]
    std::array<std::vector<FaceKind>, dim> kind;
    /// Faces wholly inside a collider (grid_update/cut_cells.h), walls whatever their cells'
    /// labels; empty: none. Cleared by rebuild.
    std::array<std::vector<std::uint8_t>, dim> closed;

private:
    /// Block keys (sorted, unique) to their index: open addressing, linear probing.
    class BlockTable {
    public:
        explicit BlockTable(const std::vector<std::uint64_t>& keys) {
            std::size_t capacity = 16;
            while (capacity < 2 * keys.size()) capacity *= 2;
            m_mask = capacity - 1;
            m_slots.assign(capacity, Slot{~0ull, -1});
            for (std::size_t i = 0; i < keys.size(); ++i) {
                std::size_t h = hash(keys[i]);
                while (m_slots[h].index >= 0) h = (h + 1) & m_mask;
                m_slots[h] = Slot{keys[i], std::int32_t(i)};
            }
        }
        BlockTable() : m_slots(1, Slot{~0ull, -1}) {}
        std::int32_t find(std::uint64_t key) const {
            for (std::size_t h = hash(key);; h = (h + 1) & m_mask) {
                if (m_slots[h].key == key) return m_slots[h].index;
                if (m_slots[h].index < 0) return -1;
            }
        }

    private:
        struct Slot {
            std::uint64_t key;
            std::int32_t index;
        };
        std::size_t hash(std::uint64_t k) const { return std::size_t((k * 0x9E3779B97F4A7C15ull) >> 32) & m_mask; }
        std::vector<Slot> m_slots;
        std::size_t m_mask = 0;
    };

    static constexpr std::int64_t max_cell = morton_max_coordinate<dim>() * block_width;

    /// The face kinds of cell i's lower faces from the labels.
    void classify_faces_of(std::size_t i) {
        for (int a = 0; a < dim; ++a) {
            IVec<dim> g = m_coords[i];
            g[a] -= 1;
            const CellLabel lo = label_or_default(neighbour(i, a, 0), g), hi = label[i];
            const int solids = (lo == CellLabel::solid) + (hi == CellLabel::solid);
            FaceKind k;
            if (solids == 2)
                k = FaceKind::inside;
            else if (solids == 1 || (!closed[a].empty() && closed[a][i]))
                k = FaceKind::wall;
            else if (lo == CellLabel::fluid || hi == CellLabel::fluid)
                k = FaceKind::fluid;
            else
                k = FaceKind::air;
            kind[a][i] = k;
        }
    }

    /// Block coordinates of cell g (g + padding = 4 block + local) and their Morton key.
    static IVec<dim> block_of(const IVec<dim>& g) {
        IVec<dim> b;
        for (int a = 0; a < dim; ++a) b[a] = (g[a] + padding) >> 2;
        return b;
    }
    static std::uint64_t block_key(const IVec<dim>& g) { return morton_encode<dim>(block_of(g)); }
    static int local_index(const IVec<dim>& g) {
        int l = 0;
        for (int a = dim - 1; a >= 0; --a) l = l * block_width + ((g[a] + padding) & (block_width - 1));
        return l;
    }
    static IVec<dim> decode(std::uint64_t k) {
        IVec<dim> b = IVec<dim>::Zero();
        for (int bit = 0; bit < (dim == 2 ? 31 : 21); ++bit)
            for (int a = 0; a < dim; ++a)
                if ((k >> (bit * dim + a)) & 1ull) b[a] |= 1 << bit;
        return b;
    }

    /// The active blocks: those holding a cell within reach of an occupied cell of a seed block.
    void activate_blocks(const std::vector<std::uint64_t>& seeds, const std::vector<std::uint64_t>& occupied, int reach) {
        std::vector<std::uint64_t> keys;
        keys.reserve(seeds.size() * std::size_t(colours));
        for (std::size_t s = 0; s < seeds.size(); ++s) {
            IVec<dim> lo = IVec<dim>::Constant(block_width), hi = IVec<dim>::Constant(-1);
            for (int l = 0; l < cells_per_block; ++l) {
                if (!((occupied[s] >> l) & 1ull)) continue;
                for (int a = 0, r = l; a < dim; ++a, r /= block_width)
                    lo[a] = std::min(lo[a], r % block_width), hi[a] = std::max(hi[a], r % block_width);
            }
            const IVec<dim> b = decode(seeds[s]);
            IVec<dim> first, count;
            int total = 1;
            for (int a = 0; a < dim; ++a) {
                first[a] = (block_width * b[a] + lo[a] - reach) >> 2;
                count[a] = ((block_width * b[a] + hi[a] + reach) >> 2) - first[a] + 1;
                total *= count[a];
            }
            for (int k = 0; k < total; ++k) {
                IVec<dim> c;
                int r = k;
                for (int a = 0; a < dim; ++a) c[a] = first[a] + r % count[a], r /= count[a];
                keys.push_back(morton_encode<dim>(c));
            }
        }
        std::sort(keys.begin(), keys.end());
        keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
        m_table = BlockTable(keys);
        m_block_keys = keys;
        const std::size_t nb = keys.size();
        m_block_coords.resize(nb);
        m_occupied.assign(nb, 0);
        for (std::size_t b = 0; b < nb; ++b)
            m_block_coords[b] = decode(keys[b]) * block_width - IVec<dim>::Constant(padding);
        for (std::size_t s = 0; s < seeds.size(); ++s) m_occupied[std::size_t(m_table.find(seeds[s]))] = occupied[s];
        m_block_neighbours.assign(nb * std::size_t(colours), -1);
        parallel_ranges(nb, 256, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t b = r.begin(); b != r.end(); ++b) {
                const IVec<dim> c = decode(keys[b]);
                for (int k = 0; k < colours; ++k) {
                    IVec<dim> o = c;
                    for (int a = 0, q = k; a < dim; ++a, q /= 3) o[a] += q % 3 - 1;
                    if ((o.array() >= 0).all()) m_block_neighbours[b * std::size_t(colours) + std::size_t(k)] = m_table.find(morton_encode<dim>(o));
                }
            }
        });
    }

    /// Stable counting sort of the positions by block; the seed blocks by colour.
    void bin_positions(const std::vector<std::uint64_t>& seeds, const std::vector<std::int32_t>& seed_of) {
        std::vector<std::int32_t> block_of_seed(seeds.size());
        for (std::size_t s = 0; s < seeds.size(); ++s) block_of_seed[s] = m_table.find(seeds[s]);
        m_bin_start.assign(block_count() + 1, 0);
        for (std::int32_t s : seed_of) ++m_bin_start[std::size_t(block_of_seed[std::size_t(s)]) + 1];
        for (std::size_t b = 0; b < block_count(); ++b) m_bin_start[b + 1] += m_bin_start[b];
        m_bin_items.resize(seed_of.size());
        std::vector<std::uint32_t> next(m_bin_start.begin(), m_bin_start.end() - 1);
        for (std::size_t i = 0; i < seed_of.size(); ++i)
            m_bin_items[next[std::size_t(block_of_seed[std::size_t(seed_of[i])])]++] = std::uint32_t(i);
        for (auto& c : m_colours) c.clear();
        for (std::int32_t b : block_of_seed) {
            const IVec<dim> c = block_of(m_block_coords[std::size_t(b)]);
            int colour = 0;
            for (int a = dim - 1; a >= 0; --a) colour = colour * 3 + c[a] % 3;
            m_colours[std::size_t(colour)].push_back(std::uint32_t(b));
        }
    }

    /// Cell coordinates, the face-neighbour table (through the block neighbours) and fresh data.
    void build_cells() {
        const std::size_t n = block_count() * std::size_t(cells_per_block);
        m_coords.resize(n);
        m_neighbours.resize(n * 2 * dim);
        parallel_ranges(block_count(), 64, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t b = r.begin(); b != r.end(); ++b)
                for (int l = 0; l < cells_per_block; ++l) {
                    const std::size_t i = b * cells_per_block + std::size_t(l);
                    IVec<dim> local;
                    for (int a = 0, q = l; a < dim; ++a, q /= block_width) local[a] = q % block_width;
                    m_coords[i] = m_block_coords[b] + local;
                    for (int a = 0; a < dim; ++a)
                        for (int s = 0; s < 2; ++s) {
                            IVec<dim> o = IVec<dim>::Ones(), h = local;  // block offset + 1, local cell there
                            h[a] += s ? 1 : -1;
                            if (h[a] < 0) h[a] += block_width, o[a] = 0;
                            if (h[a] >= block_width) h[a] -= block_width, o[a] = 2;
                            int k = 0, lh = 0;
                            for (int c = dim - 1; c >= 0; --c) k = k * 3 + o[c], lh = lh * block_width + h[c];
                            const std::int32_t nb = block_neighbour(b, k);
                            m_neighbours[(i * dim + std::size_t(a)) * 2 + std::size_t(s)] = nb < 0 ? -1 : nb * cells_per_block + lh;
                        }
                }
        });
        label.assign(n, CellLabel::air);
        for (std::size_t i = 0; i < n; ++i)
            if (!in_domain(m_coords[i])) label[i] = CellLabel::solid;
        pressure.assign(n, T(0));
        for (int a = 0; a < dim; ++a) {
            u[a].assign(n, T(0));
            u_old[a].assign(n, T(0));
            weight[a].assign(n, T(0));
            kind[a].assign(n, FaceKind::air);
            closed[a].clear();
        }
    }

    Vec<T, dim> m_min = Vec<T, dim>::Zero();
    T m_dx = T(1);
    IVec<dim> m_cells = IVec<dim>::Ones();
    BlockTable m_table;
    std::vector<std::uint64_t> m_block_keys;       ///< Morton keys of the blocks (sorted)
    std::vector<IVec<dim>> m_block_coords;         ///< first cell of each block
    std::vector<std::uint64_t> m_occupied;         ///< per block: bit l, local cell l holds a position
    std::vector<std::int32_t> m_block_neighbours;  ///< 3^dim per block
    std::vector<std::uint32_t> m_bin_start, m_bin_items;
    std::array<std::vector<std::uint32_t>, std::size_t(dim == 2 ? 9 : 27)> m_colours;
    std::vector<IVec<dim>> m_coords;
    std::vector<std::int32_t> m_neighbours;
};

}  // namespace matpoint
