// The particle set's bookkeeping (particles/): runs of equal material and the mask that gives each
// solver its own particles; the in-place permutation and dropping C to its trace.
#include <catch2/catch.hpp>

#include "../helpers.h"
#include "matpoint/particles/material_runs.h"

using namespace matpoint;

TEST_CASE("particles: material runs visit each run once, and only the masked materials", "[particles][2d]") {
    std::vector<Material<double, 2>> materials = {
        test::material_from<2>(R"({"model": "neo_hookean", "density": 1000, "youngs_modulus": 1e5, "poisson_ratio": 0.3})"),
        test::material_from<2>(R"({"model": "incompressible_fluid", "density": 1000})"),
        test::material_from<2>(R"({"model": "volumetric_fluid", "density": 1000, "bulk_modulus": 1e5})")};
    CHECK(materials[1].projection());
    CHECK(std::string(materials[1].model_name()) == "incompressible_fluid");
    CHECK(std::isinf(materials[1].stable_dt(0.01, 0.4)));
    ParticleSet<double, 2> p;
    for (int mat : {0, 0, 1, 0, 2, 2, 1})
        p.push_back(Vec<double, 2>::Zero(), Vec<double, 2>::Zero(), 1, 1, mat, 0);
    auto runs = [&](const MaterialMask& mask) {
        std::vector<std::array<std::uint32_t, 3>> out;
        for_each_material_run(p, materials, mask, 0, std::uint32_t(p.size()),
                              [&](const auto&, const Material<double, 2>& m, std::uint32_t a, std::uint32_t b) {
                                  out.push_back({std::uint32_t(&m - materials.data()), a, b});
                              });
        return out;
    };
    using Runs = std::vector<std::array<std::uint32_t, 3>>;
    CHECK(runs(MaterialMask{}) == Runs{{0, 0, 2}, {1, 2, 3}, {0, 3, 4}, {2, 4, 6}, {1, 6, 7}});
    // The MPM solver's mask: not the incompressible fluid.
    const MaterialMask mpm{{1, 0, 1}};
    CHECK(runs(mpm) == Runs{{0, 0, 2}, {0, 3, 4}, {2, 4, 6}});
    CHECK(mpm.contains(0));
    CHECK(!mpm.contains(1));
    CHECK(MaterialMask{}.contains(1));
}

TEST_CASE("particles: permute moves every attribute, drop_C keeps the trace", "[particles][2d]") {
    ParticleSet<double, 2> p;
    for (int k = 0; k < 5; ++k) {
        p.push_back(Vec<double, 2>(k, 0), Vec<double, 2>(0, k), 1.0 + k, 1, k % 2, k);
        p.C[std::size_t(k)] << k, 1, 2, 10 * k;
    }
    p.permute({4, 2, 0, 1, 3});
    CHECK(p.id == std::vector<std::int64_t>{4, 2, 0, 1, 3});
    for (std::size_t i = 0; i < p.size(); ++i) {
        const double k = double(p.id[i]);
        CHECK(p.x[i][0] == k);
        CHECK(p.v[i][1] == k);
        CHECK(p.m[i] == 1 + k);
        CHECK(p.body[i] == int(k));
        CHECK(p.C[i](1, 1) == 10 * k);
    }
    p.drop_C();
    CHECK(!p.stores_C());
    CHECK(p.C.empty());
    for (std::size_t i = 0; i < p.size(); ++i) CHECK(p.divergence(i) == 11 * double(p.id[i]));
}
