// The sparse MAC grid (grid/mac_grid.h) and its stencils (grid/mac_stencil.h) on small cases
// checked by hand: which cells a particle activates, face neighbours, the face kinds from the cell
// labels, and that the face-lattice weights of a particle sum to one (partition of unity).
#include <catch2/catch.hpp>

#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid/mac_stencil.h"

using namespace matpoint;

TEST_CASE("MAC grid: cells near the particles, their neighbours and face kinds", "[grid][2d]") {
    const double dx = 0.1;
    MacGrid<double, 2> mac(Vec<double, 2>::Zero(), Vec<double, 2>(0.4, 0.3), dx);
    CHECK(mac.domain_cells() == IVec<2>(4, 3));
    // One particle in cell (0, 0), reach 1: the 3 x 3 cells around it, five of them outside the
    // domain (solid walls).
    mac.rebuild({Vec<double, 2>(0.05, 0.05)}, 1);
    REQUIRE(mac.size() == 9);
    int solid = 0;
    for (std::size_t i = 0; i < mac.size(); ++i) solid += mac.label[i] == CellLabel::solid;
    CHECK(solid == 5);
    const std::int32_t c = mac.find(IVec<2>(0, 0));
    REQUIRE(c >= 0);
    CHECK(mac.find(IVec<2>(3, 2)) == -1);  // not active
    CHECK(mac.coords(std::size_t(mac.neighbour(std::size_t(c), 0, 1))) == IVec<2>(1, 0));
    CHECK(mac.coords(std::size_t(mac.neighbour(std::size_t(c), 1, 0))) == IVec<2>(0, -1));
    CHECK(mac.neighbour(std::size_t(mac.find(IVec<2>(1, 1))), 0, 1) == -1);  // (2, 1) is not active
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
