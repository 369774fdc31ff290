// The sparse MAC grid (grid/mac_grid.h) and its stencils (grid/mac_stencil.h) on small cases
// checked by hand: which cells a particle activates, face neighbours, the face kinds from the cell
// labels, the block bins and colours, and that the face-lattice weights of a particle sum to one
// (partition of unity).
#include <algorithm>
#include <random>

#include <catch2/catch.hpp>

#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/mac_stencil.h"

using namespace matpoint;

TEST_CASE("MAC grid: cells near the particles, their neighbours and face kinds", "[grid][2d]") {
    const double dx = 0.1;
    MacGrid<double, 2> mac(Vec<double, 2>::Zero(), Vec<double, 2>(0.4, 0.3), dx);
    CHECK(mac.domain_cells() == IVec<2>(4, 3));
    // One particle in cell (0, 0), reach 1: the blocks (4 x 4 cells) that hold the 3 x 3 cells
    // around it, (-1..2) x (-1..2) of which five are outside the domain (solid walls).
    mac.rebuild({Vec<double, 2>(0.05, 0.05)}, 1);
    REQUIRE(mac.size() % MacGrid<double, 2>::cells_per_block == 0);
    for (int i = -1; i <= 1; ++i)
        for (int j = -1; j <= 1; ++j) {
            const std::int32_t k = mac.find(IVec<2>(i, j));
            REQUIRE(k >= 0);
            CHECK(mac.coords(std::size_t(k)) == IVec<2>(i, j));
            CHECK(mac.label[std::size_t(k)] == (i < 0 || j < 0 ? CellLabel::solid : CellLabel::air));
            CHECK(mac.holds_particle(std::size_t(k)) == (i == 0 && j == 0));
        }
    // Every active cell's face neighbours are its coordinates +- e_a where active.
    for (std::size_t i = 0; i < mac.size(); ++i)
        for (int a = 0; a < 2; ++a)
            for (int s = 0; s < 2; ++s) {
                IVec<2> g = mac.coords(i);
                g[a] += s ? 1 : -1;
                CHECK(mac.neighbour(i, a, s) == mac.find(g));
            }
    const std::int32_t c = mac.find(IVec<2>(0, 0));
    CHECK(mac.find(IVec<2>(40, 2)) == -1);  // not active
    CHECK(mac.coords(std::size_t(mac.neighbour(std::size_t(c), 0, 1))) == IVec<2>(1, 0));
    CHECK(mac.coords(std::size_t(mac.neighbour(std::size_t(c), 1, 0))) == IVec<2>(0, -1));
    // The position's block bin holds it, and its block has a colour.
    std::size_t binned = 0;
    for (std::size_t b = 0; b < mac.block_count(); ++b) {
        const auto [first, last] = mac.block_positions(b);
        binned += std::size_t(last - first);
    }
    CHECK(binned == 1);
    std::size_t coloured = 0;
    for (int k = 0; k < MacGrid<double, 2>::colours; ++k) coloured += mac.colour(k).size();
    CHECK(coloured == 1);
    // Cell (0, 0) fluid: its lower faces touch the walls, its upper ones air.
    mac.label[std::size_t(c)] = CellLabel::fluid;
    mac.classify_faces();
    CHECK(mac.kind[0][std::size_t(c)] == FaceKind::wall);
    CHECK(mac.kind[1][std::size_t(c)] == FaceKind::wall);
    CHECK(mac.kind[0][std::size_t(mac.find(IVec<2>(1, 0)))] == FaceKind::fluid);
    CHECK(mac.kind[1][std::size_t(mac.find(IVec<2>(0, 1)))] == FaceKind::fluid);
    CHECK(mac.kind[0][std::size_t(mac.find(IVec<2>(1, 1)))] == FaceKind::air);
    CHECK(mac.kind[0][std::size_t(mac.find(IVec<2>(0, -1)))] == FaceKind::inside);  // two solid cells
    CHECK(mac.label_or_default(-1, IVec<2>(2, 1)) == CellLabel::air);
    CHECK(mac.label_or_default(-1, IVec<2>(-1, 1)) == CellLabel::solid);
    // The face lattice of component a: face g at domain.min + (g + 1/2 - e_a/2) dx.
    const Vec<double, 2> q = face_lattice_position(mac, Vec<double, 2>(0.1, 0.15), 0);
    CHECK((q - Vec<double, 2>(1.0, 1.0)).norm() < 1e-12);
    CHECK((mac.face_centre(IVec<2>(1, 1), 0) - Vec<double, 2>(0.1, 0.15)).norm() < 1e-12);
}

TEST_CASE("MAC stencils: the weights of a particle on each face lattice sum to one", "[grid][2d][3d]") {
    auto check = [](auto dim_tag) {
        constexpr int dim = decltype(dim_tag)::value;
        MacGrid<double, dim> mac(Vec<double, dim>::Zero(), Vec<double, dim>::Ones(), 0.1);
        const Vec<double, dim> x = Vec<double, dim>::Constant(0.437);
        mac.rebuild({x}, QuadraticKernel::support);
        for (int a = 0; a < dim; ++a) {
            double sum = 0;
            Vec<double, dim> first = Vec<double, dim>::Zero();
            for_each_face_node<QuadraticKernel>(mac, x, a, [&](std::size_t, double w, const Vec<double, dim>& offset,
                                                               const IVec<dim>&, const auto&) {
                sum += w;
                first += w * offset;
            });
            INFO("dim " << dim << " axis " << a);
            CHECK(sum == Approx(1.0).epsilon(1e-14));
            CHECK(first.norm() < 1e-13);  // and the first moment vanishes: sum w (x_f - x_p) = 0
        }
    };
    check(std::integral_constant<int, 2>{});
    check(std::integral_constant<int, 3>{});
}

TEST_CASE("MAC grid: random positions activate their reach, fill their bins once, and colour apart",
          "[grid][2d][3d]") {
    auto check = [](auto dim_tag) {
        constexpr int dim = decltype(dim_tag)::value;
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        MacGrid<double, dim> mac(Vec<double, dim>::Zero(), Vec<double, dim>::Ones(), 1.0 / 32);
        std::vector<Vec<double, dim>> x(dim == 2 ? 500 : 800);
        for (auto& p : x)
            for (int a = 0; a < dim; ++a) p[a] = a == 0 ? 0.6 * u(rng) : u(rng);
        const int reach = 3;
        mac.rebuild(x, reach);
        // Every cell within reach of a position is active.
        bool active = true;
        for (const auto& p : x) {
            const IVec<dim> g = mac.cell_of(p);
            for (int k = 0; k < (dim == 2 ? 49 : 343); ++k) {
                IVec<dim> o;
                for (int a = 0, r = k; a < dim; ++a, r /= 7) o[a] = r % 7 - reach;
                active = active && mac.find(g + o) >= 0;
            }
        }
        CHECK(active);
        // Each position is in exactly one bin, the bin of its cell's block, in increasing order.
        std::vector<int> seen(x.size(), 0);
        bool own_block = true, ordered = true;
        for (std::size_t b = 0; b < mac.block_count(); ++b) {
            const auto [first, last] = mac.block_positions(b);
            for (const std::uint32_t* k = first; k != last; ++k) {
                ++seen[*k];
                own_block = own_block && std::size_t(mac.find(mac.cell_of(x[*k]))) / MacGrid<double, dim>::cells_per_block == b;
                if (k != first) ordered = ordered && *(k - 1) < *k;
            }
        }
        CHECK(own_block);
        CHECK(ordered);
        CHECK(std::all_of(seen.begin(), seen.end(), [](int s) { return s == 1; }));
        // Blocks of one colour are at least 3 blocks apart along some axis.
        bool apart = true;
        for (int c = 0; c < MacGrid<double, dim>::colours; ++c) {
            const auto& blocks = mac.colour(c);
            for (std::size_t i = 0; i < blocks.size(); ++i)
                for (std::size_t j = i + 1; j < blocks.size(); ++j) {
                    const IVec<dim> d = (mac.block_origin(blocks[i]) - mac.block_origin(blocks[j])).cwiseAbs();
                    apart = apart && d.maxCoeff() >= 3 * MacGrid<double, dim>::block_width;
                }
        }
        CHECK(apart);
    };
    check(std::integral_constant<int, 2>{});
    check(std::integral_constant<int, 3>{});
}
