#pragma once
/// Block-sparse collocated grid: nodes exist only in 4^dim-node blocks around particles.
///
/// Node g (a dim-vector of non-negative integers) sits at origin + g dx. Block b holds the nodes
/// 4 b .. 4 b + 3 per axis; blocks are keyed by the Morton code of b and stored sorted by key, so
/// memory and work scale with the occupied blocks, never with the domain volume.
///
/// A particle belongs to the block of its kernel stencil's first node; with a stencil of at most
/// 4 nodes it touches only its block and the 2^dim - 1 blocks after it (+1 per axis). Particle
/// blocks whose coordinates have the same parity (one of 2^dim colours) therefore never share a
/// node, which makes a parallel scatter race-free and, processing each block's particles in order,
/// bitwise deterministic for any thread count [Gao et al. 2018, as in Ziran].
#include <algorithm>
#include <cstdint>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/core/lanes.h"
#include "matpoint/core/types.h"
#include "matpoint/grid/morton.h"
#include "matpoint/kernels/bspline.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// The dense window of a particle block: the block_width + support - 1 nodes per axis, 4 b ..
/// 4 b + W - 1, that the stencils of its particles can reach (x fastest). Transfers gather node
/// data into it, or accumulate into it and add it to the grid once per block, so that the
/// per-node loop of a particle is plain strided arithmetic with no block lookup.
template <class Kernel>
constexpr int window_width() {
    return 4 + Kernel::support - 1;
}
template <class Kernel, int dim>
constexpr int window_size() {
    return dim == 2 ? window_width<Kernel>() * window_width<Kernel>()
                    : window_width<Kernel>() * window_width<Kernel>() * window_width<Kernel>();
}

template <class T, int dim>
class SparseGrid {
public:
    static constexpr int block_width = 4;
    static constexpr int block_shift = 2;
    static constexpr int nodes_per_block = dim == 2 ? 16 : 64;
    static constexpr int neighbours = 1 << dim;
    /// Layers of nodes kept below the domain's lower corner so that every stencil index is >= 0.
    static constexpr int padding = block_width;

    /// Particles of one block: the range [begin, end) of the (sorted) particle arrays.
    struct ParticleBlock {
        std::uint32_t begin, end;
        std::int32_t block;  ///< index into the active blocks
    };

    SparseGrid() = default;
    SparseGrid(const Vec<T, dim>& domain_min, T dx)
        : m_origin(domain_min - Vec<T, dim>::Constant(T(padding) * dx)), m_dx(dx), m_inv_dx(T(1) / dx) {}

    T dx() const { return m_dx; }
    T inv_dx() const { return m_inv_dx; }
    const Vec<T, dim>& origin() const { return m_origin; }

    /// Position in grid units (x - origin) / dx, each component rounded (core/lanes.h rounded): the
    /// sort's block and the transfers' stencils floor the same value, so that every particle's
    /// stencil lies in its block's window. (Contracted into the stencil's x - 1/2, a position within
    /// an ulp of a half cell got a stencil a node below its block's window: the window index -1.)
    Vec<T, dim> to_grid(const Vec<T, dim>& x) const {
        Vec<T, dim> xg;
        for (int a = 0; a < dim; ++a) xg[a] = rounded((x[a] - m_origin[a]) * m_inv_dx);
        return xg;
    }
    /// to_grid for a batch of positions (the same operations and rounding, lane by lane).
    LaneVec<T, dim> to_grid(const LaneVec<T, dim>& x) const {
        LaneVec<T, dim> xg;
        for (int a = 0; a < dim; ++a) xg[a] = rounded((x[a] - m_origin[a]) * m_inv_dx);
        return xg;
    }
    Vec<T, dim> node_position(const IVec<dim>& g) const { return m_origin + g.template cast<T>() * m_dx; }

    /// Sorts the particles by block (Morton order of the block of their stencil's first node),
    /// activates the blocks their stencils touch and clears the node data.
    ///
    /// Once the particles are sorted into blocks, a rebuild looks for the particles that left
    /// their block. Most steps find none: the blocks, their neighbours and colours stay, and only
    /// the node data is cleared. Otherwise the re-sort's work and scratch memory go with those
    /// movers and the blocks, not with every particle (resort_movers). Only the first sort, and
    /// one after the particle count changed, keys every particle (sort_all: 12 bytes each while
    /// it runs, released after).
    template <class Kernel>
    void rebuild(ParticleSet<T, dim>& p, Kernel, bool keep_old_velocity) {
        if (!m_particle_blocks.empty() && m_particle_blocks.back().end == p.size()) {
            find_movers(p, Kernel{});
            if (m_movers.empty()) {
                clear_nodes(keep_old_velocity);
                return;
            }
            resort_movers(p);
        } else {
            sort_all(p, Kernel{});
        }
        find_particle_blocks(p, Kernel{});
        activate_blocks();
        clear_nodes(keep_old_velocity);
    }
    /// Bytes the sort keeps between rebuilds, in all (the movers of the last re-sort and the
    /// per-block tables; no array per particle).
    std::size_t sort_scratch_bytes() const {
        return m_movers.capacity() * sizeof(Mover) + (m_aside.capacity() + m_dest.capacity()) * sizeof(std::uint32_t) +
               m_slides.capacity() * sizeof(typename ParticleSet<T, dim>::Slide) +
               (m_count.capacity() + m_mover_offset.capacity() + m_block_slot.capacity()) * sizeof(std::uint32_t) +
               m_run_keys.capacity() * sizeof(std::uint64_t);
    }

    /// Block coordinates of the particle at x for Kernel.
    template <class Kernel>
    IVec<dim> particle_block(const Vec<T, dim>& x, Kernel) const {
        const Vec<T, dim> xg = to_grid(x);
        IVec<dim> b;
        for (int a = 0; a < dim; ++a) b[a] = Kernel::base(xg[a]) >> block_shift;
        return b;
    }

    /// Distributed runs (distributed/decomposition.h): the blocks that hold nodes owned here which
    /// only other ranks' particles reach. They are active beside the particle blocks' neighbours
    /// until the next call (keys sorted, unique); a change clears the node data.
    void set_remote_blocks(const std::vector<std::uint64_t>& keys, bool keep_old_velocity) {
        if (keys == m_remote_keys) return;
        m_remote_keys = keys;
        activate_blocks();
        clear_nodes(keep_old_velocity);
    }
    /// Index of the active block of Morton key `key`, or -1.
    std::int32_t block_index(std::uint64_t key) const {
        const std::int32_t k = find_block(key);
        return std::size_t(k) < m_keys.size() && m_keys[std::size_t(k)] == key ? k : -1;
    }
    std::uint64_t block_key(std::size_t b) const { return m_keys[b]; }
    /// Calls f(window index, node index inside the block) for the nodes of a particle block's
    /// window (window_width<Kernel>) that lie in its neighbour block k (bit a of k: +1 along axis a).
    template <class Kernel, class F>
    static void for_each_window_part(int k, F&& f) {
        constexpr int W = window_width<Kernel>();
        auto in_part = [&](int u, int axis) { return (u >= block_width) == bool((k >> axis) & 1); };
        if constexpr (dim == 2) {
            for (int v = 0; v < W; ++v)
                for (int u = 0; u < W; ++u)
                    if (in_part(u, 0) && in_part(v, 1)) f(v * W + u, (u & 3) + block_width * (v & 3));
        } else {
            for (int t = 0; t < W; ++t)
                for (int v = 0; v < W; ++v)
                    for (int u = 0; u < W; ++u)
                        if (in_part(u, 0) && in_part(v, 1) && in_part(t, 2))
                            f((t * W + v) * W + u, (u & 3) + block_width * ((v & 3) + block_width * (t & 3)));
        }
    }

    std::size_t block_count() const { return m_keys.size(); }
    /// How many rebuilds had to reorder the particles (some particle changed block).
    std::size_t reorder_count() const { return m_reorders; }
    /// How many times the active blocks were set up (a rebuild where some particle changed block,
    /// or new remote blocks).
    std::size_t activation_count() const { return m_activations; }
    std::size_t node_count() const { return m_mass.size(); }
    const std::vector<ParticleBlock>& particle_blocks() const { return m_particle_blocks; }
    const std::vector<std::uint32_t>& colour(int c) const { return m_colours[c]; }
    const IVec<dim>& block_coords(std::size_t b) const { return m_block_coords[b]; }
    const IVec<dim>& particle_block_coords(std::size_t pb) const { return m_particle_block_coords[pb]; }
    /// Active block index of neighbour k (bit a of k: +1 along axis a) of particle block pb.
    std::int32_t neighbour(std::size_t pb, int k) const { return m_neighbour_table[pb * neighbours + k]; }

    /// Calls f(window index, node storage index) for every node of particle block pb's window.
    template <class Kernel, class F>
    void for_each_window_node(std::size_t pb, F&& f) const {
        constexpr int W = window_width<Kernel>();
        const std::int32_t* nb = &m_neighbour_table[pb * neighbours];
        auto part = [](int u, int axis, int stride, int& bit, int& local) {
            bit |= (u >= block_width) << axis;
            local += (u & (block_width - 1)) * stride;
        };
        if constexpr (dim == 2) {
            for (int v = 0; v < W; ++v)
                for (int u = 0; u < W; ++u) {
                    int bit = 0, local = 0;
                    part(u, 0, 1, bit, local);
                    part(v, 1, block_width, bit, local);
                    f(v * W + u, std::size_t(nb[bit]) * nodes_per_block + std::size_t(local));
                }
        } else {
            for (int t = 0; t < W; ++t)
                for (int v = 0; v < W; ++v)
                    for (int u = 0; u < W; ++u) {
                        int bit = 0, local = 0;
                        part(u, 0, 1, bit, local);
                        part(v, 1, block_width, bit, local);
                        part(t, 2, block_width * block_width, bit, local);
                        f((t * W + v) * W + u, std::size_t(nb[bit]) * nodes_per_block + std::size_t(local));
                    }
        }
    }

    /// Index, in particle block pb's window, of the first node of stencil s (window_width<Kernel>
    /// apart along y, its square along z).
    template <class Kernel>
    int window_index(std::size_t pb, const Stencil<Kernel, T, dim>& s) const {
        constexpr int W = window_width<Kernel>();
        const IVec<dim>& b = m_particle_block_coords[pb];
        int base = 0;
        for (int a = dim - 1; a >= 0; --a) base = base * W + (s.base[a] - (b[a] << block_shift));
        return base;
    }

    /// window_index for each lane of a batch's stencils (core/lanes.h).
    template <class Kernel>
    LaneMask<T> window_index(std::size_t pb, const StencilLanes<Kernel, T, dim>& s) const {
        constexpr int W = window_width<Kernel>();
        const IVec<dim>& b = m_particle_block_coords[pb];
        LaneMask<T> base{};
        for (int a = dim - 1; a >= 0; --a) base = base * W + (s.base[a] - (b[a] << block_shift));
        return base;
    }

    /// Visits the support^dim nodes of stencil s of a particle of particle block pb in the
    /// block's window: f(window index, w_ip, (x_i - x_p) / dx, stencil offset o).
    template <class Kernel, class F>
    void for_each_window_stencil_node(std::size_t pb, const Stencil<Kernel, T, dim>& s, F&& f) const {
        constexpr int S = Kernel::support;
        constexpr int W = window_width<Kernel>();
        const int base = window_index(pb, s);
        T d[dim][S];
        for (int a = 0; a < dim; ++a)
            for (int i = 0; i < S; ++i) d[a][i] = T(i) - s.frac[a];
        if constexpr (dim == 2) {
            for (int j = 0; j < S; ++j)
                for (int i = 0; i < S; ++i)
                    f(base + j * W + i, s.w[0][i] * s.w[1][j], Vec<T, 2>(d[0][i], d[1][j]), IVec<2>(i, j));
        } else {
            for (int k = 0; k < S; ++k)
                for (int j = 0; j < S; ++j) {
                    const T wjk = s.w[1][j] * s.w[2][k];
                    for (int i = 0; i < S; ++i)
                        f(base + (k * W + j) * W + i, s.w[0][i] * wjk, Vec<T, 3>(d[0][i], d[1][j], d[2][k]),
                          IVec<3>(i, j, k));
                }
        }
    }

    /// Storage index of global node g, or -1 where its block is not active.
    std::int64_t node_index(const IVec<dim>& g) const {
        IVec<dim> b;
        int local = 0;
        for (int a = dim - 1; a >= 0; --a) {
            if (g[a] < 0) return -1;
            b[a] = g[a] >> block_shift;
            local = local * block_width + (g[a] & (block_width - 1));
        }
        const std::uint64_t key = morton_encode<dim>(b);
        const std::int32_t k = find_block(key);
        if (std::size_t(k) >= m_keys.size() || m_keys[std::size_t(k)] != key) return -1;
        return std::int64_t(k) * nodes_per_block + local;
    }
    /// Velocity of global node g (zero where the node is not active).
    Vec<T, dim> node_velocity(const IVec<dim>& g) const {
        const std::int64_t i = node_index(g);
        return i < 0 ? Vec<T, dim>::Zero() : m_velocity[std::size_t(i)];
    }

    /// Global node coordinates of storage index i.
    IVec<dim> node_coords(std::size_t i) const {
        const std::size_t b = i / nodes_per_block;
        int local = int(i % nodes_per_block);
        IVec<dim> g;
        for (int a = 0; a < dim; ++a) {
            g[a] = (m_block_coords[b][a] << block_shift) + local % block_width;
            local /= block_width;
        }
        return g;
    }

    /// A second set of node arrays of this grid's layout (the P2G of the next step, made in the
    /// pass fused with this step's G2P: solvers/g2p2g.h): zeroed for node_count() nodes.
    struct NodeArrays {
        std::vector<T> mass;
        std::vector<Vec<T, dim>> velocity, old_velocity;
    };
    void clear_spare(NodeArrays& a, bool keep_old_velocity) const {
        a.mass.assign(node_count(), T(0));
        a.velocity.assign(node_count(), Vec<T, dim>::Zero());
        a.old_velocity.assign(keep_old_velocity ? node_count() : 0, Vec<T, dim>::Zero());
    }
    /// Takes a's node data (the same blocks: nothing rebuilt), leaving this step's in a.
    void swap_nodes(NodeArrays& a) {
        m_mass.swap(a.mass);
        m_velocity.swap(a.velocity);
        m_old_velocity.swap(a.old_velocity);
    }

    /// Node data: mass [kg]; velocity [m/s] (momentum [kg m/s] during P2G); velocity before
    /// forces (for FLIP), only kept when asked for.
    std::vector<T>& mass() { return m_mass; }
    const std::vector<T>& mass() const { return m_mass; }
    std::vector<Vec<T, dim>>& velocity() { return m_velocity; }
    const std::vector<Vec<T, dim>>& velocity() const { return m_velocity; }
    std::vector<Vec<T, dim>>& old_velocity() { return m_old_velocity; }
    const std::vector<Vec<T, dim>>& old_velocity() const { return m_old_velocity; }

private:
    /// A particle that left the particle block it was sorted into: its index, the key of its
    /// block now and that key's slot among the re-sort's run keys.
    struct Mover {
        std::uint32_t index, slot;
        std::uint64_t key;
    };

    /// The first sort, or one after the particle count changed: a stable counting sort of every
    /// particle by its block's key. The keys of the runs (few: particles created together lie
    /// together) are sorted and made unique, each particle finds its slot by binary search, and a
    /// prefix sum places it. O(N) and deterministic. Leaves m_count[s] = the end of slot s.
    template <class Kernel>
    void sort_all(ParticleSet<T, dim>& p, Kernel) {
        const std::size_t n = p.size();
        std::vector<std::uint64_t> keys(n);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const auto& r) {
            // Neighbours in storage share their block almost always: encode only on a change.
            IVec<dim> last = IVec<dim>::Constant(-1);
            std::uint64_t key = 0;
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                const IVec<dim> b = particle_block(p.x[i], Kernel{});
                if (b != last) key = morton_encode<dim>(b), last = b;
                keys[i] = key;
            }
        });
        m_count.clear();
        if (std::is_sorted(keys.begin(), keys.end())) {
            for (std::size_t i = 1; i <= n; ++i)
                if (i == n || keys[i] != keys[i - 1]) m_count.push_back(std::uint32_t(i));
            return;
        }
        m_run_keys.clear();
        for (std::size_t i = 0; i < n; ++i)
            if (i == 0 || keys[i] != keys[i - 1]) m_run_keys.push_back(keys[i]);
        std::sort(m_run_keys.begin(), m_run_keys.end());
        m_run_keys.erase(std::unique(m_run_keys.begin(), m_run_keys.end()), m_run_keys.end());
        m_run_keys.shrink_to_fit();  // an unsorted set's runs may be nearly one per particle
        std::vector<std::uint32_t> slot(n);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const auto& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) slot[i] = slot_of(keys[i]);
        });
        keys = {};
        m_count.assign(m_run_keys.size() + 1, 0);
        for (std::size_t i = 0; i < n; ++i) ++m_count[slot[i] + 1];
        for (std::size_t b = 1; b < m_count.size(); ++b) m_count[b] += m_count[b - 1];
        std::vector<std::uint32_t> perm(n);  // the old index of each place, for permute()
        for (std::size_t i = 0; i < n; ++i) perm[m_count[slot[i]]++] = std::uint32_t(i);
        m_count.pop_back();
        slot = {};
        p.permute(perm);
        ++m_reorders;
    }
    std::uint32_t slot_of(std::uint64_t key) const {
        return std::uint32_t(std::lower_bound(m_run_keys.begin(), m_run_keys.end(), key) - m_run_keys.begin());
    }

    /// m_movers: the particles (in storage order) whose block is not the particle block they
    /// were sorted into, with their block's key now. Two passes over the blocks: count, then
    /// (only where a block has movers) list. Checking a particle against its block's coordinates
    /// costs a third of encoding and comparing its Morton key.
    template <class Kernel>
    void find_movers(const ParticleSet<T, dim>& p, Kernel) {
        const std::size_t nb = m_particle_blocks.size();
        m_mover_offset.assign(nb + 1, 0);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb), [&](const auto& r) {
            for (std::size_t pb = r.begin(); pb != r.end(); ++pb) {
                const IVec<dim>& b = m_particle_block_coords[pb];
                std::uint32_t count = 0;
                for (std::uint32_t i = m_particle_blocks[pb].begin; i < m_particle_blocks[pb].end; ++i)
                    count += particle_block(p.x[i], Kernel{}) != b;
                m_mover_offset[pb + 1] = count;
            }
        });
        for (std::size_t pb = 0; pb < nb; ++pb) m_mover_offset[pb + 1] += m_mover_offset[pb];
        m_movers.resize(m_mover_offset[nb]);
        if (m_movers.empty()) return;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb), [&](const auto& r) {
            for (std::size_t pb = r.begin(); pb != r.end(); ++pb) {
                std::uint32_t k = m_mover_offset[pb];
                if (k == m_mover_offset[pb + 1]) continue;
                for (std::uint32_t i = m_particle_blocks[pb].begin; i < m_particle_blocks[pb].end; ++i) {
                    const IVec<dim> b = particle_block(p.x[i], Kernel{});
                    if (b != m_particle_block_coords[pb]) m_movers[k++] = {i, 0, morton_encode<dim>(b)};
                }
            }
        });
    }

    /// The stable re-sort by block when only m_movers left their blocks (the same order as
    /// sort_all's): the slots are the blocks that keep a particle and the movers' new blocks; the
    /// particles that stayed are placed run by run, keeping their order, and the movers one by
    /// one, in storage order (ParticleSet::permute_sliding). O(blocks + movers) besides the copy.
    /// Leaves m_count[s] = the end of slot s.
    void resort_movers(ParticleSet<T, dim>& p) {
        const std::size_t nb = m_particle_blocks.size();
        auto stays = [&](std::size_t pb) {
            return m_particle_blocks[pb].end - m_particle_blocks[pb].begin - (m_mover_offset[pb + 1] - m_mover_offset[pb]);
        };
        m_run_keys.clear();
        for (std::size_t pb = 0; pb < nb; ++pb)
            if (stays(pb) > 0) m_run_keys.push_back(morton_encode<dim>(m_particle_block_coords[pb]));
        for (const Mover& q : m_movers) m_run_keys.push_back(q.key);
        std::sort(m_run_keys.begin(), m_run_keys.end());
        m_run_keys.erase(std::unique(m_run_keys.begin(), m_run_keys.end()), m_run_keys.end());
        m_count.assign(m_run_keys.size() + 1, 0);
        m_block_slot.resize(nb);
        for (std::size_t pb = 0; pb < nb; ++pb)
            if (stays(pb) > 0) m_count[(m_block_slot[pb] = slot_of(morton_encode<dim>(m_particle_block_coords[pb]))) + 1] += stays(pb);
        for (Mover& q : m_movers) ++m_count[(q.slot = slot_of(q.key)) + 1];
        for (std::size_t s = 1; s < m_count.size(); ++s) m_count[s] += m_count[s - 1];
        m_slides.clear(), m_aside.clear(), m_dest.clear();
        bool reordered = false;
        std::size_t k = 0;  // the next mover
        for (std::size_t pb = 0; pb < nb; ++pb) {
            const std::uint32_t end = m_particle_blocks[pb].end;
            for (std::uint32_t i = m_particle_blocks[pb].begin; i < end;) {
                const std::uint32_t stop = k < m_movers.size() && m_movers[k].index < end ? m_movers[k].index : end;
                if (stop > i) {  // [i, stop) stayed: one run
                    const std::uint32_t to = m_count[m_block_slot[pb]];
                    m_count[m_block_slot[pb]] += stop - i;
                    auto& run = m_slides;  // extends the last run where it continues it at both ends
                    if (!run.empty() && run.back().begin + run.back().size == i && run.back().to + run.back().size == to)
                        run.back().size += stop - i;
                    else
                        run.push_back({i, stop - i, to});
                    reordered |= to != i;
                    i = stop;
                }
                if (i < end) {  // i is mover k
                    m_aside.push_back(i);
                    m_dest.push_back(m_count[m_movers[k++].slot]++);
                    reordered |= m_dest.back() != i;
                    ++i;
                }
            }
        }
        m_count.pop_back();
        if (!reordered) return;
        p.permute_sliding(m_slides, m_aside, m_dest);
        ++m_reorders;
    }

    /// The particle blocks, in Morton order, from the sort's block ends m_count.
    template <class Kernel>
    void find_particle_blocks(const ParticleSet<T, dim>& p, Kernel) {
        m_particle_blocks.clear();
        m_particle_block_coords.clear();
        std::uint32_t begin = 0;
        for (std::uint32_t end : m_count) {
            m_particle_blocks.push_back({begin, end, -1});
            m_particle_block_coords.push_back(particle_block(p.x[begin], Kernel{}));
            begin = end;
        }
    }

    /// Active blocks: every particle block and its +1 neighbours, sorted by Morton key; the
    /// neighbour table and the 2^dim colours by block-coordinate parity.
    void activate_blocks() {
        ++m_activations;
        std::vector<std::uint64_t>& keys = m_keys;
        keys.clear();
        keys.reserve(m_particle_blocks.size() * neighbours);
        for (const IVec<dim>& b : m_particle_block_coords)
            for (int k = 0; k < neighbours; ++k) keys.push_back(morton_encode<dim>(b + neighbour_offset(k)));
        keys.insert(keys.end(), m_remote_keys.begin(), m_remote_keys.end());
        std::sort(keys.begin(), keys.end());
        keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
        m_block_coords.resize(keys.size());
        for (std::uint64_t key : m_remote_keys) m_block_coords[std::size_t(find_block(key))] = morton_decode<dim>(key);
        for (const IVec<dim>& b : m_particle_block_coords)
            for (int k = 0; k < neighbours; ++k) {
                const IVec<dim> c = b + neighbour_offset(k);
                m_block_coords[find_block(morton_encode<dim>(c))] = c;
            }
        m_neighbour_table.resize(m_particle_blocks.size() * neighbours);
        for (std::size_t pb = 0; pb < m_particle_blocks.size(); ++pb) {
            const IVec<dim>& b = m_particle_block_coords[pb];
            for (int k = 0; k < neighbours; ++k)
                m_neighbour_table[pb * neighbours + k] = find_block(morton_encode<dim>(b + neighbour_offset(k)));
            m_particle_blocks[pb].block = m_neighbour_table[pb * neighbours];
        }
        for (auto& c : m_colours) c.clear();
        for (std::size_t pb = 0; pb < m_particle_blocks.size(); ++pb) {
            int colour = 0;
            for (int a = 0; a < dim; ++a) colour |= (m_particle_block_coords[pb][a] & 1) << a;
            m_colours[colour].push_back(std::uint32_t(pb));
        }
    }

    void clear_nodes(bool keep_old_velocity) {
        const std::size_t nodes = m_keys.size() * nodes_per_block;
        m_mass.assign(nodes, T(0));
        m_velocity.assign(nodes, Vec<T, dim>::Zero());
        if (keep_old_velocity)
            m_old_velocity.assign(nodes, Vec<T, dim>::Zero());
        else
            m_old_velocity.clear();
    }

    static IVec<dim> neighbour_offset(int k) {
        IVec<dim> o;
        for (int a = 0; a < dim; ++a) o[a] = (k >> a) & 1;
        return o;
    }
    std::int32_t find_block(std::uint64_t key) const {
        return std::int32_t(std::lower_bound(m_keys.begin(), m_keys.end(), key) - m_keys.begin());
    }

    Vec<T, dim> m_origin = Vec<T, dim>::Zero();
    T m_dx = T(1), m_inv_dx = T(1);

    // The sort (rebuild): run keys, per slot the end of its particles, the movers and their
    // destinations, the runs that stayed; per particle block its movers' offset and its slot.
    std::vector<std::uint64_t> m_run_keys;
    std::vector<std::uint32_t> m_count, m_aside, m_dest, m_mover_offset, m_block_slot;
    std::vector<Mover> m_movers;
    std::vector<typename ParticleSet<T, dim>::Slide> m_slides;
    std::size_t m_reorders = 0, m_activations = 0;
    std::vector<ParticleBlock> m_particle_blocks;
    std::vector<IVec<dim>> m_particle_block_coords;
    std::vector<std::int32_t> m_neighbour_table;
    std::vector<std::uint32_t> m_colours[neighbours];
    std::vector<std::uint64_t> m_keys;
    std::vector<std::uint64_t> m_remote_keys;  ///< set_remote_blocks()
    std::vector<IVec<dim>> m_block_coords;
    std::vector<T> m_mass;
    std::vector<Vec<T, dim>> m_velocity;
    std::vector<Vec<T, dim>> m_old_velocity;
};

}  // namespace matpoint
