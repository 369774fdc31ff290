// The block-sparse grid's sort (grid/sparse_grid.h): particles grouped by block in Morton order,
// stably (particles of one block keep their order), each block's window and colour, and a rebuild
// after no particle changed block keeping the blocks as they were.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include "matpoint/grid/sparse_grid.h"

using namespace matpoint;

TEST_CASE("sparse grid: a stable sort by block, neighbours and colours", "[grid][2d]") {
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    ParticleSet<double, 2> p;
    for (int k = 0; k < 500; ++k) p.push_back(Vec<double, 2>(u(rng), u(rng)), Vec<double, 2>::Zero(), 1, 1, 0, 0);
    SparseGrid<double, 2> grid(Vec<double, 2>::Zero(), 0.05);
    grid.rebuild(p, QuadraticKernel{}, false);
    CHECK(grid.reorder_count() == 1);
    const auto& blocks = grid.particle_blocks();
    REQUIRE(!blocks.empty());
    CHECK(blocks.back().end == p.size());
    std::uint64_t last_key = 0;
    for (std::size_t pb = 0; pb < blocks.size(); ++pb) {
        const IVec<2> b = grid.particle_block_coords(pb);
        const std::uint64_t key = morton_encode<2>(b);
        if (pb > 0) CHECK(key > last_key);  // Morton order
        last_key = key;
        for (std::uint32_t i = blocks[pb].begin; i < blocks[pb].end; ++i) {
            CHECK(grid.particle_block(p.x[i], QuadraticKernel{}) == b);
            if (i > blocks[pb].begin) CHECK(p.id[i] > p.id[i - 1]);  // stable: ids were in order
        }
        // The block's own active block comes first among its 2^dim neighbours.
        CHECK(grid.block_coords(std::size_t(grid.neighbour(pb, 0))) == b);
        CHECK(grid.block_coords(std::size_t(grid.neighbour(pb, 3))) == IVec<2>(b[0] + 1, b[1] + 1));
    }
    // Colours: blocks of one colour share no node (their coordinates differ by 2 or more on some axis).
    for (int c = 0; c < 4; ++c)
        for (std::uint32_t a : grid.colour(c))
            for (std::uint32_t b : grid.colour(c))
                if (a != b)
                    CHECK((grid.particle_block_coords(a) - grid.particle_block_coords(b)).cwiseAbs().maxCoeff() >= 2);
    // Nothing moved: the blocks stay, no reorder.
    grid.rebuild(p, QuadraticKernel{}, false);
    CHECK(grid.reorder_count() == 1);
    CHECK(grid.node_count() == grid.block_count() * SparseGrid<double, 2>::nodes_per_block);
}

// The re-sort after some particles changed block (ParticleSet::permute_sliding: the others slide
// in runs, the movers are set aside) gives exactly the stable sort by block of the old order:
// checked against std::stable_sort by Morton key on every attribute, with movers in both
// directions along the curve, including across its top-level halves.
TEST_CASE("sparse grid: the re-sort after particles change block equals a stable sort of the old order", "[grid][3d]") {
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    ParticleSet<double, 3> p;
    for (int k = 0; k < 3000; ++k) {
        p.push_back(Vec<double, 3>(u(rng), u(rng), u(rng)), Vec<double, 3>(u(rng), 0, 0), 1 + u(rng), 1, 0, 0);
        p.F.back() = Mat<double, 3>::Random();
        p.C.back() = Mat<double, 3>::Random();
    }
    SparseGrid<double, 3> grid(Vec<double, 3>::Zero(), 0.02);
    grid.rebuild(p, QuadraticKernel{}, false);
    for (int round = 0; round < 3; ++round) {
        // move one particle in ten, some far (across the domain), some to a neighbour block
        for (std::size_t i = 0; i < p.size(); i += 10)
            p.x[i] = i % 20 == 0 ? Vec<double, 3>(u(rng), u(rng), u(rng)) : Vec<double, 3>(p.x[i] + Vec<double, 3>::Constant(0.05));
        for (auto& x : p.x) x = x.cwiseMin(0.999);
        std::vector<std::size_t> order(p.size());
        std::iota(order.begin(), order.end(), std::size_t(0));
        auto key = [&](std::size_t i) { return morton_encode<3>(grid.particle_block(p.x[i], QuadraticKernel{})); };
        std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key(a) < key(b); });
        const ParticleSet<double, 3> before = p;
        const std::size_t reorders = grid.reorder_count();
        grid.rebuild(p, QuadraticKernel{}, false);
        CHECK(grid.reorder_count() == reorders + 1);
        bool same = true;
        for (std::size_t k = 0; k < p.size(); ++k) {
            const std::size_t i = order[k];
            same = same && p.x[k] == before.x[i] && p.v[k] == before.v[i] && p.m[k] == before.m[i] && p.F[k] == before.F[i] &&
                   p.C[k] == before.C[i] && p.J[k] == before.J[i] && p.id[k] == before.id[i] &&
                   p.material[k] == before.material[i] && p.body[k] == before.body[i];
        }
        CHECK(same);
    }
}

// A re-sort after a few particles moved: one block emptied entirely, a mover into a block no
// particle held, the order a stable sort's, and the scratch the sort keeps between steps in
// proportion to the movers and the blocks (SparseGrid::rebuild), not to the particles.
TEST_CASE("sparse grid: a re-sort empties and creates blocks, and keeps no array per particle", "[grid][2d]") {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(0.0, 0.5);
    ParticleSet<double, 2> p;
    for (int k = 0; k < 20000; ++k) p.push_back(Vec<double, 2>(u(rng), u(rng)), Vec<double, 2>::Zero(), 1, 1, 0, 0);
    SparseGrid<double, 2> grid(Vec<double, 2>::Zero(), 0.01);
    grid.rebuild(p, QuadraticKernel{}, false);
    const auto blocks_before = grid.particle_blocks();
    // Every particle of the 3rd block to (0.9, 0.9), where no block was, and 7 others one block on.
    const auto emptied = blocks_before[2];
    const IVec<2> emptied_coords = grid.particle_block_coords(2);
    for (std::uint32_t i = emptied.begin; i < emptied.end; ++i) p.x[i] = Vec<double, 2>(0.9, 0.9);
    for (std::size_t i = 100; i < 20000; i += 2800)
        if (i < emptied.begin || i >= emptied.end) p.x[i] += Vec<double, 2>(0.04, 0);
    std::vector<std::size_t> order(p.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    auto key = [&](std::size_t i) { return morton_encode<2>(grid.particle_block(p.x[i], QuadraticKernel{})); };
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key(a) < key(b); });
    std::size_t distinct = 1;  // the blocks the particles are in now
    for (std::size_t k = 1; k < p.size(); ++k) distinct += key(order[k]) != key(order[k - 1]);
    const ParticleSet<double, 2> before = p;
    grid.rebuild(p, QuadraticKernel{}, false);
    bool same = true;
    for (std::size_t k = 0; k < p.size(); ++k) same = same && p.x[k] == before.x[order[k]] && p.id[k] == before.id[order[k]];
    CHECK(same);
    const auto& blocks = grid.particle_blocks();
    CHECK(blocks.size() == distinct);
    bool emptied_gone = true, new_there = false;
    for (std::size_t pb = 0; pb < blocks.size(); ++pb) {
        emptied_gone = emptied_gone && grid.particle_block_coords(pb) != emptied_coords;
        new_there = new_there || grid.particle_block_coords(pb) == grid.particle_block(Vec<double, 2>(0.9, 0.9), QuadraticKernel{});
    }
    CHECK(emptied_gone);
    CHECK(new_there);
    CHECK(blocks.back().end == p.size());
    for (std::size_t pb = 0; pb < blocks.size(); ++pb) {
        CHECK(blocks[pb].end > blocks[pb].begin);
        if (pb > 0) CHECK(morton_encode<2>(grid.particle_block_coords(pb)) > morton_encode<2>(grid.particle_block_coords(pb - 1)));
        for (std::uint32_t i = blocks[pb].begin; i < blocks[pb].end; ++i)
            same = same && grid.particle_block(p.x[i], QuadraticKernel{}) == grid.particle_block_coords(pb);
    }
    CHECK(same);
    // The movers (a block's worth and 7) and a few tables per block: well under a byte per particle
    // (the keyed sort held 12 bytes per particle while it ran; before, 13 stayed between steps).
    CHECK(grid.sort_scratch_bytes() < p.size() / 2);
}

// Every particle's stencil lies inside its block's window and starts at the node that the rounded
// position in grid units gives, scalar and in lanes alike, for positions within a few ulps of a
// half cell (where the quadratic stencil's first node changes). The sort floors x - 1/2 of the
// position in grid units for the block, P2G and G2P for their stencils; where a multiply-add was
// contracted at one place and not at another, they disagreed next to half cells, and a stencil
// began one node below its block's window: the gathers read outside it (found on 2 ranks of
// scenes/colliding_disks_2d.json, where a wall leaves particles at y = 0x1.70a3d70a3d708p-4 with
// the grid origin at -0.08, dx 0.02).
template <class T, int dim>
void check_stencils_in_windows() {
    using Kernel = QuadraticKernel;
    constexpr int W = window_width<Kernel>(), S = Kernel::support, L = lane_count<T>;
    const T dx = T(0.02);
    SparseGrid<T, dim> grid(Vec<T, dim>::Zero(), dx);  // origin -0.08: 4 cells of padding
    std::vector<T> coords = {T(0x1.70a3d70a3d708p-4)};
    for (int k = 0; k < 40; ++k) {
        const T half = grid.origin()[0] + (T(k) + T(0.5)) * dx;  // a half cell, as computed
        T below = half, above = half;
        coords.push_back(half);
        for (int u = 0; u < 3; ++u) {
            below = std::nextafter(below, T(-1));
            above = std::nextafter(above, T(2));
            coords.push_back(below);
            coords.push_back(above);
        }
    }
    // The first stencil node of coordinate c along axis a: the rounded product, then floor(. - 1/2)
    // (volatile: the product is stored, so it cannot be fused with the subtraction).
    auto first_node = [&](T c, int a) {
        volatile T xg = (c - grid.origin()[a]) * grid.inv_dx();
        return int(std::floor(xg - T(0.5)));
    };
    std::mt19937 rng(6);
    std::uniform_int_distribution<std::size_t> pick(0, coords.size() - 1);
    ParticleSet<T, dim> p;
    for (int k = 0; k < 4000; ++k) {
        Vec<T, dim> x;
        for (int a = 0; a < dim; ++a) x[a] = coords[pick(rng)];
        p.push_back(x, Vec<T, dim>::Zero(), 1, 1, 0, 0);
    }
    grid.rebuild(p, Kernel{}, false);
    const auto& blocks = grid.particle_blocks();
    std::size_t outside = 0, wrong_block = 0, wrong_scalar = 0, wrong_lanes = 0;
    for (std::size_t pb = 0; pb < blocks.size(); ++pb) {
        const IVec<dim> b = grid.particle_block_coords(pb);
        for (std::uint32_t g = blocks[pb].begin; g < blocks[pb].end; g += L) {
            const int n = int(std::min<std::uint32_t>(L, blocks[pb].end - g));
            auto at = [&](int k) { return std::size_t(g) + std::size_t(k < n ? k : n - 1); };
            const StencilLanes<Kernel, T, dim> lanes(grid.to_grid(load_lanes<T, dim>(p.x.data(), at)));
            for (int k = 0; k < n; ++k) {
                const Stencil<Kernel, T, dim> s(grid.to_grid(p.x[at(k)]));
                for (int a = 0; a < dim; ++a) {
                    const int expected = first_node(p.x[at(k)][a], a);
                    const int first = b[a] << SparseGrid<T, dim>::block_shift;  // the window's first node
                    wrong_block += (expected >> SparseGrid<T, dim>::block_shift) != b[a];
                    wrong_scalar += s.base[a] != expected;
                    wrong_lanes += int(lanes.base[a][k]) != expected;
                    for (const int base : {s.base[a], int(lanes.base[a][k])}) outside += base < first || base > first + W - S;
                }
            }
        }
    }
    CHECK(wrong_block == 0);
    CHECK(wrong_scalar == 0);
    CHECK(wrong_lanes == 0);
    CHECK(outside == 0);
}

TEST_CASE("sparse grid: every stencil lies in its block's window, next to half cells too", "[grid][2d]") {
    check_stencils_in_windows<double, 2>();
    check_stencils_in_windows<float, 2>();
}

TEST_CASE("sparse grid: every stencil lies in its block's window, next to half cells too (3D)", "[grid][3d]") {
    check_stencils_in_windows<double, 3>();
    check_stencils_in_windows<float, 3>();
}
