// Where methods fail, each provoked on purpose in a small 2D scene and measured (the fast versions
// of the failure studies; the explicit step beyond the sound-speed limit is
// tests/app/test_run_command.cpp "on instability: ...").
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <string>

#include "../helpers.h"
#include "matpoint/core/errors.h"

using namespace matpoint;

namespace {

/// Grid-scale roughness of a particle field f: RMS over particles of f_p minus the mean of f over
/// the particles within 1.5 dx of p (a box filter one kernel wide), so smooth fields score ~0 and
/// cell-to-cell oscillation scores its amplitude.
template <class F>
double roughness(const Simulation<double, 2>& sim, F f) {
    const auto& p = sim.particles();
    const double h = 1.5 * sim.dx();
    std::map<std::pair<long, long>, std::vector<std::size_t>> cells;  // buckets of size h
    auto key = [&](const Vec<double, 2>& x) { return std::make_pair(long(std::floor(x[0] / h)), long(std::floor(x[1] / h))); };
    for (std::size_t i = 0; i < p.size(); ++i) cells[key(p.x[i])].push_back(i);
    double sum2 = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const auto [cx, cy] = key(p.x[i]);
        double s = 0;
        int n = 0;
        for (long a = cx - 1; a <= cx + 1; ++a)
            for (long b = cy - 1; b <= cy + 1; ++b) {
                auto it = cells.find({a, b});
                if (it == cells.end()) continue;
                for (std::size_t j : it->second)
                    if ((p.x[j] - p.x[i]).norm() <= h) s += f(j), ++n;
            }
        const double d = f(i) - s / n;
        sum2 += d * d;
    }
    return std::sqrt(sum2 / double(p.size()));
}

using test::jelly;

}  // namespace

TEST_CASE("failure modes: the linear kernel's cell-crossing noise against the quadratic B-spline "
          "[Bardenhagen & Kober 2004; Steffen et al. 2008]",
          "[failure][2d]") {
    // A jelly block dropped 0.15 m onto the floor: its particles cross many cells. The linear hat's
    // gradient jumps at cell faces, so the force a particle gets changes abruptly as it crosses one,
    // which shows as grid-scale oscillation of J; the quadratic B-spline's gradient is continuous.
    auto drop = [](KernelType k) {
        SolverSettings s;
        s.kernel = k;
        Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>(0, -9.81), s);
        const int mat = sim.add_material(test::material_from<2>(jelly));
        test::add_body<2>(sim, "block", mat, test::box<2>(Vec<double, 2>(0.3, 0.15), Vec<double, 2>(0.7, 0.35)), 4,
                          Vec<double, 2>::Zero());
        std::string failed;
        sim.start();
        try {
            sim.advance_to(0.4);  // falls 0.15 m (0.17 s), then bounces on the floor
        } catch (const SimulationError& e) {
            failed = e.what();
        }
        return std::make_pair(roughness(sim, [&](std::size_t i) { return sim.particles().J[i]; }), failed);
    };
    const auto [linear, linear_failed] = drop(KernelType::linear);
    const auto [quadratic, quadratic_failed] = drop(KernelType::quadratic);
    INFO("grid-scale RMS of J after the impact: linear " << linear << ", quadratic " << quadratic
                                                         << (linear_failed.empty() ? "" : "; linear failed: " + linear_failed));
    // Measured: the linear kernel's J oscillation grows until a particle inverts at the impact
    // (step 274, t = 0.189 s, J = -0.14), while the quadratic B-spline's J field stays smooth
    // (grid-scale RMS of J 0.008; the linear one 0.10 when it stops).
    CHECK(quadratic_failed.empty());
    CHECK(quadratic < 0.02);
    CHECK(linear_failed.find("(body \"block\", neo_hookean): J = ") != std::string::npos);
    CHECK(linear > 3 * quadratic);  // at the step it stopped
}

TEST_CASE("failure modes: FLIP 1.0 keeps energy but grows velocity noise, PIC dissipates, APIC does neither "
          "[long][Jiang et al. 2015]",
          "[failure][2d]") {
    // A rigidly spinning elastic disk (2 rad/s, no gravity): the exact motion keeps its kinetic
    // energy and its velocity field stays omega x r. Noise: the RMS of v - omega x r after fitting
    // omega (the disk's angular velocity from its angular momentum), relative to omega R.
    struct Result {
        double energy, noise;
    };
    auto spin = [](Transfer t, double flip) {
        SolverSettings s;
        s.transfer = t;
        s.flip_ratio = flip;
        Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>::Zero(), s);
        const int mat = sim.add_material(test::material_from<2>(jelly));
        const Vec<double, 2> c(0.5, 0.5);
        test::add_body<2>(sim, "disk", mat, test::sphere<2>(c, 0.2), 4, Vec<double, 2>::Zero());
        auto& p = sim.particles();
        for (std::size_t i = 0; i < p.size(); ++i) p.v[i] = 2.0 * Vec<double, 2>(-(p.x[i] - c)[1], (p.x[i] - c)[0]);
        sim.refresh_max_speed();
        const double E0 = sim.totals().kinetic_energy;
        sim.start();
        sim.advance_to(1.0);
        double I = 0, L = 0, M = 0;
        Vec<double, 2> com = Vec<double, 2>::Zero();
        for (std::size_t i = 0; i < p.size(); ++i) com += p.m[i] * p.x[i], M += p.m[i];
        com /= M;
        for (std::size_t i = 0; i < p.size(); ++i) {
            const Vec<double, 2> r = p.x[i] - com;
            I += p.m[i] * r.squaredNorm();
            L += p.m[i] * (r[0] * p.v[i][1] - r[1] * p.v[i][0]);
        }
        const double omega = L / I;
        double e2 = 0;
        for (std::size_t i = 0; i < p.size(); ++i) {
            const Vec<double, 2> r = p.x[i] - com;
            e2 += p.m[i] * (p.v[i] - omega * Vec<double, 2>(-r[1], r[0])).squaredNorm();
        }
        return Result{sim.totals().kinetic_energy / E0, std::sqrt(e2 / M) / (2.0 * 0.2)};
    };
    const Result pic = spin(Transfer::pic, 0), flip = spin(Transfer::flip, 1.0), apic = spin(Transfer::apic, 0);
    INFO("after 1 s: kinetic energy / start PIC " << pic.energy << ", FLIP 1.0 " << flip.energy << ", APIC "
                                                  << apic.energy);
    INFO("velocity noise / (omega R): PIC " << pic.noise << ", FLIP 1.0 " << flip.noise << ", APIC " << apic.noise);
    CHECK(pic.energy < 0.8);     // PIC: the rotation decays
    CHECK(flip.energy > 0.95);   // FLIP: energy kept...
    CHECK(flip.noise > 3 * apic.noise);  // ...as noise
    CHECK(apic.energy > 0.95);
}

TEST_CASE("failure modes: extreme compression inverts particles, neo-Hookean stops at J <= 0, fixed-corotated "
          "passes through [Stomakhin et al. 2012]",
          "[failure][2d]") {
    // A block thrown at the sticky floor at 30 m/s with a fixed step of 8e-4 s: its bottom layer moves
    // 1.2 cells into the floor in the first step, dt tr(grad v) < -1, and J <- (1 + dt tr C) J
    // turns negative (at 3e-4 s, cfl 0.45, J only approaches 0: 1.3e-3 for neo-Hookean, 8e-4 for
    // fixed-corotated, neither inverts). Neo-Hookean's log J is undefined there; fixed-corotated's
    // psi is defined for any F and pushes the particles back out.
    auto slam = [](const char* model) {
        SolverSettings s;
        s.fixed_dt = 8e-4;
        Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>(0, -9.81), s, BoundaryMode::sticky);
        const int mat = sim.add_material(test::material_from<2>(
            std::string(R"({"model": ")") + model + R"(", "density": 1000, "youngs_modulus": 1e4, "poisson_ratio": 0.3})"));
        test::add_body<2>(sim, "cube", mat, test::box<2>(Vec<double, 2>(0.3, 0.0), Vec<double, 2>(0.6, 0.3)), 4,
                          Vec<double, 2>(0, -30.0));
        double J_min = 1;
        std::string failed;
        sim.start();
        try {
            for (int k = 0; k < 100; ++k) {
                sim.advance_one_step(8e-4);
                for (double J : sim.particles().J) J_min = std::min(J_min, J);
            }
        } catch (const SimulationError& e) {
            failed = e.what();
        }
        return std::make_pair(J_min, failed);
    };
    const auto [nh_J, nh_failed] = slam("neo_hookean");
    const auto [fc_J, fc_failed] = slam("fixed_corotated");
    INFO("neo-Hookean: " << nh_failed);
    INFO("fixed-corotated: min J " << fc_J << (fc_failed.empty() ? "" : ", failed: " + fc_failed));
    CHECK(nh_failed.find("(body \"cube\", neo_hookean): J = ") != std::string::npos);
    CHECK(nh_failed.rfind("step 1,", 0) == 0);  // at the first step
    CHECK(fc_failed.empty());                    // defined for J <= 0: runs on
    CHECK(fc_J < 0);                             // and did invert
}

TEST_CASE("failure modes: a weakly compressible fluid with a small bulk modulus compresses by rho g h / K and "
          "runs sqrt(K) faster [Monaghan 1994]",
          "[long][failure][2d]") {
    // A 0.4 m water column released at rest, for two bulk moduli: the mean bottom compression
    // 1 - J against rho g h / K, and the number of steps (dt ~ dx sqrt(rho / K)).
    struct Result {
        double compression;
        long steps;
    };
    auto column = [](double K) {
        SolverSettings s;
        s.cfl = 0.4;
        Simulation<double, 2> sim = test::box_simulation<2>(0.02, Vec<double, 2>(0, -9.81), s);
        const int mat = sim.add_material(test::material_from<2>(
            R"({"model": "volumetric_fluid", "density": 1000, "bulk_modulus": )" + std::to_string(K) + "}"));
        test::add_body<2>(sim, "water", mat, test::box<2>(Vec<double, 2>(0.0, 0.0), Vec<double, 2>(1.0, 0.4)), 4,
                          Vec<double, 2>::Zero());
        // Released at J = 1 the column rings about its static state (acoustic period 4 h / c:
        // 0.11 s and 0.036 s): average the bottom layer's compression over 0.1 .. 0.3 s.
        sim.start();
        sim.advance_to(0.1);
        double c = 0;
        int n = 0;
        for (int k = 1; k <= 40; ++k) {
            sim.advance_to(0.1 + 0.2 * k / 40);
            for (std::size_t i = 0; i < sim.particles().size(); ++i)
                if (sim.particles().x[i][1] < 0.05) c += 1 - sim.particles().J[i], ++n;
        }
        return Result{c / n, sim.step_index()};
    };
    const Result soft = column(2e5), stiff = column(2e6);
    // Bottom layer: mean depth 0.375 m (five particle rows in 0 .. 0.05 m); the ringing is not a
    // whole number of periods and decays, hence 15%.
    const double expected_soft = 1000 * 9.81 * 0.375 / 2e5, expected_stiff = 1000 * 9.81 * 0.375 / 2e6;
    INFO("bottom compression: K = 2e5 " << soft.compression << " (rho g h / K = " << expected_soft << "), K = 2e6 "
                                        << stiff.compression << " (" << expected_stiff << ")");
    INFO("steps to 0.3 s: " << soft.steps << " vs " << stiff.steps);
    CHECK(soft.compression == Approx(expected_soft).epsilon(0.15));
    CHECK(stiff.compression == Approx(expected_stiff).epsilon(0.15));
    CHECK(double(stiff.steps) / double(soft.steps) == Approx(std::sqrt(10.0)).epsilon(0.1));
}
