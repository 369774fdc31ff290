// The block-sparse grid's sort (grid/sparse_grid.h): particles grouped by block in Morton order,
// stably (particles of one block keep their order), each block's window and colour, and a rebuild
// after no particle changed block keeping the blocks as they were.
#include <catch2/catch.hpp>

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
