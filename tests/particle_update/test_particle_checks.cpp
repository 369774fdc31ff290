// The per-step checks of the particle update (particle_update/particle_checks.h and the energy
// budget of step/simulation.h): each failure is provoked on purpose and named; stable runs of
// every transfer stay inside their budget.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "../helpers.h"
#include "matpoint/core/errors.h"

using namespace matpoint;

namespace {

/// The message of the SimulationError that stepping to t_end throws ("" if none).
std::string failure(Simulation<double, 2>& sim, double t_end) {
    try {
        sim.advance_to(t_end);
    } catch (const SimulationError& e) {
        return e.what();
    }
    return "";
}

/// The neo-Hookean jelly without its closing brace: each case appends its own bounds.
const char* jelly_open = R"({"model": "neo_hookean", "density": 1000, "youngs_modulus": 1e5, "poisson_ratio": 0.3)";

}  // namespace

TEST_CASE("checks: J past a material's J_max stops the step and names the bounds", "[particle_update][2d]") {
    Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>::Zero());
    const int mat = sim.add_material(test::material_from<2>(std::string(jelly_open) + R"(, "J_max": 1.05})", "foam"));
    const int body = test::add_body<2>(sim, "ball", mat, test::sphere<2>(Vec<double, 2>(0.5, 0.5), 0.15), 4,
                                       Vec<double, 2>::Zero());
    (void)body;
    // Radial expansion at 5/s: J' = tr(grad v) J = 10 J, so J passes 1.05 within about 5 ms.
    for (std::size_t i = 0; i < sim.particles().size(); ++i) {
        sim.particles().v[i] = 5.0 * (sim.particles().x[i] - Vec<double, 2>(0.5, 0.5));
        sim.particles().C[i] = 5.0 * Mat<double, 2>::Identity();
    }
    sim.refresh_max_speed();
    sim.start();
    const std::string m = failure(sim, 0.1);
    INFO(m);
    CHECK(m.find("(body \"ball\", neo_hookean): J = 1.05") != std::string::npos);
    CHECK(m.find("outside material \"foam\"'s bounds (0, 1.05)") != std::string::npos);
    CHECK(sim.time() < 0.02);
}

TEST_CASE("checks: J bounds in material JSON are validated", "[particle_update][materials]") {
    CHECK_THROWS_WITH(test::material_from<2>(std::string(jelly_open) + R"(, "J_min": -0.1})"),
                      Catch::Contains("/J_min: must be below 1 and at least 0, got -0.1"));
    CHECK_THROWS_WITH(test::material_from<2>(std::string(jelly_open) + R"(, "J_max": 0.9})"),
                      Catch::Contains("/J_max: must be above 1, got 0.9"));
    const auto fc = test::material_from<2>(
        R"({"model": "fixed_corotated", "density": 1000, "youngs_modulus": 1e5, "poisson_ratio": 0.3, "J_min": -0.5})");
    CHECK(fc.J_min == -0.5);  // fixed-corotated is defined through inversion
    CHECK(std::isinf(fc.J_max));
    CHECK(test::material_from<2>(std::string(jelly_open) + "}").J_min == 0.0);
}

TEST_CASE("checks: a particle stepping more than a cell past the walls stops the run", "[particle_update][2d]") {
    SolverSettings s;
    s.fixed_dt = 1e-3;
    Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>::Zero(), s);
    const int mat = sim.add_material(test::material_from<2>(std::string(jelly_open) + "}", "jelly"));
    // 2000 m/s: 2 m, a hundred cells, in one step (a CFL number of 100).
    test::add_body<2>(sim, "bullet", mat, test::box<2>(Vec<double, 2>(0.4, 0.4), Vec<double, 2>(0.5, 0.5)), 4,
                      Vec<double, 2>(2000.0, 0.0));
    sim.start();
    const std::string m = failure(sim, 1.0);
    INFO(m);
    CHECK(m.rfind("step 1, t=0.001 s, particle ", 0) == 0);
    CHECK(m.find("(body \"bullet\", neo_hookean): left the domain by ") != std::string::npos);
    CHECK(m.find("cells in one step (|v| = 2000 m/s)") != std::string::npos);
}

TEST_CASE("checks: energy the step did not account for is caught at the next step", "[particle_update][2d]") {
    Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>(0, -9.81));
    const int mat = sim.add_material(test::material_from<2>(std::string(jelly_open) + "}", "jelly"));
    test::add_body<2>(sim, "block", mat, test::box<2>(Vec<double, 2>(0.3, 0.5), Vec<double, 2>(0.6, 0.7)), 4,
                      Vec<double, 2>::Zero());
    sim.start();
    REQUIRE(failure(sim, 0.1) == "");  // falling: kinetic energy from the potential only
    const double kinetic = sim.totals().kinetic_energy;
    REQUIRE(kinetic > 0);
    const long steps = sim.step_index();
    // Ten times the speed from outside the step, a hundred times the kinetic energy: what a blow-up
    // does between two steps.
    for (auto& v : sim.particles().v) v *= 10.0;
    sim.refresh_max_speed();
    const std::string m = failure(sim, 0.2);
    INFO(m);
    CHECK(m.find("energy grew without a source: kinetic + gravitational ") != std::string::npos);
    CHECK(m.find("(body \"block\", neo_hookean)") != std::string::npos);
    CHECK(sim.step_index() == steps + 1);  // the step after the kick
}

TEST_CASE("checks: colliding disks [Sulsky et al. 1994] stay inside the energy budget for PIC, FLIP 1.0 and APIC",
          "[long][particle_update][2d]") {
    for (const Transfer t : {Transfer::pic, Transfer::flip, Transfer::apic}) {
        SolverSettings s;
        s.transfer = t;
        s.flip_ratio = 1.0;
        Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>::Zero(), s, BoundaryMode::separate);
        const int mat = sim.add_material(test::material_from<2>(
            R"({"model": "neo_hookean", "density": 1000, "youngs_modulus": 1000, "poisson_ratio": 0.3})", "disk"));
        // Closer than in the paper, so that they collide within 0.5 s.
        test::add_body<2>(sim, "a", mat, test::sphere<2>(Vec<double, 2>(0.3, 0.3), 0.15), 4, Vec<double, 2>(0.2, 0.2));
        test::add_body<2>(sim, "b", mat, test::sphere<2>(Vec<double, 2>(0.7, 0.7), 0.15), 4, Vec<double, 2>(-0.2, -0.2));
        INFO(to_string(t));
        sim.start();
        CHECK(failure(sim, 0.8) == "");
        CHECK(sim.energy_budget().active);
        // The budget is the start's kinetic energy: no gravity, no moving colliders.
        CHECK(sim.energy_budget().bound() == Approx(2 * 0.5 * (1000 * M_PI * 0.15 * 0.15) * 0.08).epsilon(0.03));
    }
}
