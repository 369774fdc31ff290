// Colliders as cut cells (grid_update/cut_cells.h): the open fractions of segments and triangles
// checked by hand, the faces of a grid cut by a box collider at a third of a cell, and still water
// against a curved wall (a circle collider cutting the tank's corner) staying still, the check
// issue 16 names (Batty, Bertails & Bridson 2007; Ng, Min & Gibou 2009).
#include <catch2/catch.hpp>

#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>

#include "matpoint/grid_update/cut_cells.h"
#include "matpoint/grid_update/mac_update.h"
#include "matpoint/scene/scene_loader.h"

using namespace matpoint;
using nlohmann::json;

TEST_CASE("cut cells: open fractions of segments and triangles", "[grid_update][projection]") {
    CHECK(segment_open_fraction(1, 2) == 1);
    CHECK(segment_open_fraction(-1, -2) == 0);
    CHECK(segment_open_fraction(1, -1) == Approx(0.5));
    CHECK(segment_open_fraction(-1, 3) == Approx(0.75));
    CHECK(triangle_open_fraction(1, 2, 3) == 1);
    CHECK(triangle_open_fraction(-1, -2, -3) == 0);
    CHECK(triangle_open_fraction(1, -1, -1) == Approx(0.25));  // the corner triangle at the positive vertex
    CHECK(triangle_open_fraction(-1, 1, 1) == Approx(0.75));
    CHECK(triangle_open_fraction(-1, 1, 3) == Approx(1 - 1.0 / (2 * 4)));
}

TEST_CASE("cut cells: a box collider ending a third of the way into a column of cells", "[grid_update][projection][2d][3d]") {
    auto check = [](auto dim_tag) {
        constexpr int dim = decltype(dim_tag)::value;
        const double dx = 0.1;
        MacGrid<double, dim> mac(Vec<double, dim>::Zero(), Vec<double, dim>::Ones(), dx);
        std::vector<Vec<double, dim>> x;
        for (int k = 0; k < 10; ++k) x.push_back(Vec<double, dim>::Constant(0.05 + 0.1 * k));
        mac.rebuild(x, 3);
        Shape<dim> box;
        box.type = ShapeType::box;
        box.min = Vec<double, dim>::Constant(-1);
        box.max = Vec<double, dim>::Constant(2);
        box.max[0] = 0.33;  // x < 0.33 is solid
        const std::vector<Collider<dim>> colliders{Collider<dim>(box, BoundaryMode::slip, 0, Vec<double, dim>::Zero(),
                                                                 AngularVec<double, dim>::Zero(), dx)};
        const CutFaces<double, dim> cut = cut_faces(mac, colliders, 0.0);
        CHECK(cut.any);
        bool ok = true;
        for (std::size_t i = 0; i < mac.size(); ++i) {
            const IVec<dim>& g = mac.coords(i);
            if (!mac.in_domain(g)) continue;
            // Faces normal to x at x = g0 dx: closed below 0.33, open above.
            const double want0 = g[0] * dx < 0.33 ? 0.0 : 1.0;
            // Faces normal to y (and z) span x in [g0 dx, (g0 + 1) dx]: the part beyond 0.33.
            const double want1 = std::clamp(((g[0] + 1) * dx - 0.33) / dx, 0.0, 1.0);
            ok = ok && std::abs(cut.open[0][i] - want0) < 1e-9;
            for (int a = 1; a < dim; ++a) ok = ok && std::abs(cut.open[a][i] - want1) < 1e-9;
        }
        CHECK(ok);
    };
    check(std::integral_constant<int, 2>{});
    check(std::integral_constant<int, 3>{});
}

TEST_CASE("cut cells: still water against a curved wall stays still for 2 s", "[projection][2d]") {
    // A tank 1 m wide, water 0.4 m deep, a circle collider (r = 0.45 m, centred on the lower right
    // corner) as the curved wall; the water is written as the full box (the loader drops its
    // samples inside the collider). With the collider as a staircase of cell centres, the liquid
    // at the contact line read light and the ghost-fluid surface sank there: a flow along the
    // wall, mean speed 2.4e-3 m/s and up to 0.085 m/s (measured); as cut cells, with the densities
    // corrected for the kernel's part inside the collider, 7e-4 and 6e-3 after the start (a flat
    // tank: 3e-4 and 5e-3). Limits: mean below 1e-3 sqrt(g H), max below 5e-3 sqrt(g H) for t >= 0.5 s.
    const json scene = {
        {"dim", 2},
        {"domain", {{"min", {0, 0}}, {"max", {1.0, 0.6}}, {"boundary", "slip"}}},
        {"dx", 0.02},
        {"gravity", {0, -9.81}},
        {"end_time", 2.0},
        {"solver", {{"fluid", "projection"}, {"transfer", "apic"}, {"cfl", 1.0}, {"dt_max", 1e-2}}},
        {"colliders", {{{"shape", {{"type", "sphere"}, {"center", {1.0, 0.0}}, {"radius", 0.45}}}, {"mode", "slip"}}}},
        {"bodies",
         {{{"name", "water"},
           {"material", "water"},
           {"particles_per_cell", 4},
           {"shape", {{"type", "box"}, {"min", {0, 0}}, {"max", {1.0, 0.4}}}}}}}};
    AnyScene any = load_scene_json(scene, "curved_wall.json");
    Simulation<double, 2>& sim = *std::get<LoadedScene<2>>(any).sim;
    const double u_ref = std::sqrt(9.81 * 0.4);
    double mean_sum = 0, max_speed = 0;
    int frames = 0;
    for (int k = 0; k <= 15; ++k) {
        sim.advance_to(0.5 + 0.1 * k);
        double sum = 0;
        for (std::size_t i = 0; i < sim.particles().size(); ++i) {
            const double s = sim.particles().v[i].norm();
            sum += s, max_speed = std::max(max_speed, s);
        }
        mean_sum += sum / double(sim.particles().size()), ++frames;
    }
    const double mean = mean_sum / frames;
    std::cout << "curved wall: mean speed " << mean << " m/s, max " << max_speed << " m/s over t = 0.5 .. 2 s\n";
    CHECK(mean < 1e-3 * u_ref);
    CHECK(max_speed < 5e-3 * u_ref);
}
