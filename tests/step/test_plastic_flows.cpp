// The plastic models in whole runs (materials/plasticity.h and its models): a granular column
// collapse against the quasi-2D experiments' scaling laws [Lube et al. 2005; Lajeunesse et al.
// 2005, as consolidated by Lagree, Staron & Popinet 2011, JFM 686, eq. 3.1], a Bingham material in
// a channel against its analytic plug flow [Bird, Dai & Yarusso 1983], snow that packs on impact
// and stays packed [Stomakhin et al. 2013], a mud heap against the yield-stress shallow-layer theory
// [Coussot, Proust & Ancey 1996], the kept stress against its reference path, kirchhoff(F_e), and a
// J2 bar pulled and released by its grips against the uniaxial closed form [Simo & Hughes 1998].
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <vector>
#include <nlohmann/json.hpp>

#include "matpoint/scene/scene_loader.h"
#include "../plastic_helpers.h"

using namespace matpoint;
using namespace matpoint::test;
using nlohmann::json;

TEST_CASE("plastic flows: a sand column collapses to the run-out of the quasi-2D experiments, a low one keeps its "
          "top [Lube et al. 2005; Lajeunesse et al. 2005]",
          "[step][2d][long]") {
    // (L_inf - L0) / L0 = lambda1 a below a0 ~ 2-3: lambda1 = 1.2 for sand, rice and sugar (Lube),
    // 1.8 for glass beads (Lajeunesse). For a < 1.15 the top of the column does not move (Lube):
    // H_inf = H0. Measured (dx = 5 mm; 2.5 mm in brackets): a = 0.5 runs out 0.725 (1.45 a), inside
    // the experiments' band [1.2 a, 1.8 a], its top stays (1.006 H0); a = 2 runs out 3.7 (3.6), above
    // Lube's sand (2.4) and at Lajeunesse's beads (3.6): a rate-independent friction continuum
    // over-spreads tall columns, as Lagree et al.'s continuum mu(I) solution does (2.2 a = 4.4), so
    // the tall column's band runs from the experiments' 1.2 a to that continuum's 2.2 a.
    const double dx = 0.005;
    for (const double a : {0.5, 2.0}) {
        const double L0 = a < 1 ? 0.2 : 0.1;  // 20 cells across the column's smaller side
        auto scene = load_scene_json(column_collapse(a, L0, dx), MATPOINT_SOURCE_DIR "/scenes/test.json");
        Simulation<double, 2>& sim = *std::get<LoadedScene<2, double>>(scene).sim;
        sim.advance_to(0.7);  // at rest from about 0.6 s (measured)
        const Deposit d = deposit_of(sim, L0, a * L0, dx, 4);
        INFO("a = " << a << ": run-out " << d.runout << ", height " << d.height << ", max speed " << d.max_speed);
        CHECK(d.max_speed < 0.05);  // at rest
        CHECK(d.runout >= 1.2 * a);
        CHECK(d.runout <= (a < 1 ? 1.8 : 2.2) * a);
        if (a < 1) CHECK(d.height == Approx(1.0).margin(dx / (a * L0)));
        if (a > 1) CHECK(d.height < 0.8);  // a tall column's top falls
    }
}

TEST_CASE("plastic flows: a Bingham layer rests below its critical angle and flows above it as the analytic plug flow "
          "[Bird, Dai & Yarusso 1983]",
          "[step][2d][long]") {
    // Each half of the channel is a layer of depth R = 0.02 m on a slope of angle theta with the
    // centre line as its free surface. Shear stress rho g sin(theta) r at distance r from the centre:
    // no flow where tau_y > rho g sin(theta) R (theta < 30.6 degrees here), else a rigid plug for
    // r < r_p = tau_y / (rho g sin theta) moving at
    //   u_p = rho g sin(theta) (R^2 - r_p^2) / (2 K) - tau_y (R - r_p) / K.
    // Measured at dx = R / 10: 20 degrees rests (the middle sags 0.1 mm elastically and stops);
    // 60 degrees flows with the plug at 1.156 of u_p: the sticky wall's nodes hold the liquid a
    // fraction of a cell beyond the wall (the plug speed grows 3.5 m/s per m of R), 1.10 at R / 20
    // (scripts/verify bingham).
    const double dx = 0.002, rho = 1000, g = 9.81, tau_y = 100, K = 20, R = 0.02;
    for (const double theta : {20.0, 60.0}) {
        auto scene = load_scene_json(bingham_channel(theta, dx), MATPOINT_SOURCE_DIR "/scenes/test.json");
        Simulation<double, 2>& sim = *std::get<LoadedScene<2, double>>(scene).sim;
        const std::vector<Vec<double, 2>> x0 = positions_by_id(sim);
        sim.advance_to(0.15);
        const Slice early = slice_at(sim, x0, 0, dx);
        sim.advance_to(0.25);
        const Slice centre = slice_at(sim, x0, 0, dx), inner = slice_at(sim, x0, 0.008, dx), shear = slice_at(sim, x0, 0.016, dx);
        const double G = rho * g * std::sin(theta * std::numbers::pi / 180), r_p = tau_y / G;
        INFO("theta " << theta << ": centre speed " << centre.speed << " m/s, drop " << centre.drop << " m");
        if (G * R < tau_y) {
            CHECK(centre.drop < 3e-4);                     // the elastic sag only
            CHECK(std::abs(centre.drop - early.drop) < 1e-4);  // no flow between 0.15 and 0.25 s
        } else {
            const double u_p = G * (R * R - r_p * r_p) / (2 * K) - tau_y * (R - r_p) / K;
            CHECK(centre.speed == Approx(u_p).epsilon(0.2));
            CHECK(centre.drop - early.drop == Approx(0.1 * u_p).epsilon(0.2));  // steady
            CHECK(inner.speed == Approx(centre.speed).epsilon(0.03));  // r = 8 mm < r_p = 11.8 mm: the plug is rigid
            CHECK(shear.speed < 0.85 * centre.speed);                  // r = 16 mm: sheared, slower
        }
    }
}

TEST_CASE("plastic flows: a snowball packs where it hits a wall and stays packed; elastic snow bounces "
          "[Stomakhin et al. 2013]",
          "[step][2d]") {
    auto run = [](const char* material) {
        const json scene = {
            {"dim", 2},
            {"domain", {{"min", {0, 0}}, {"max", {0.4, 0.3}}, {"boundary", "slip"}}},
            {"dx", 0.005},
            {"gravity", {0, 0}},
            {"end_time", 0.1},
            {"solver", {{"cfl", 0.5}, {"dt_max", 1e-3}}},
            {"bodies",
             {{{"name", "ball"},
               {"material", material},
               {"particles_per_cell", 4},
               {"velocity", {5, 0}},
               {"shape", {{"type", "sphere"}, {"center", {0.3, 0.15}}, {"radius", 0.05}}}}}}};
        auto loaded = load_scene_json(scene, MATPOINT_SOURCE_DIR "/scenes/test.json");
        Simulation<double, 2>& sim = *std::get<LoadedScene<2, double>>(loaded).sim;
        sim.advance_to(0.03);  // the impact is over by 0.015 s
        const auto& p = sim.particles();
        double vx = 0;  // the ball's mean velocity after the impact (the elastic one meets the far wall at 0.09 s)
        for (std::size_t i = 0; i < p.size(); ++i) vx += p.v[i][0] / double(p.size());
        std::vector<char> packed(p.size(), 0);  // by id: J_p < 0.9 after the impact
        for (std::size_t i = 0; i < p.plastic.size(); ++i) packed[std::size_t(p.id[i])] = p.plastic[i] < 0.9;
        sim.advance_to(0.1);
        double packed_then = 0, still_packed = 0;
        for (std::size_t i = 0; i < p.plastic.size(); ++i) {
            packed_then += packed[std::size_t(p.id[i])];
            still_packed += packed[std::size_t(p.id[i])] && p.plastic[i] < 0.9;
        }
        return std::array<double, 3>{vx, packed_then, still_packed};
    };
    const auto snow = run("snow"), elastic = run("snow_elastic");
    INFO("snow: mean vx " << snow[0] << " m/s, packed (J_p < 0.9) " << snow[1] << ", still packed " << snow[2]
                           << "; elastic: " << elastic[0]);
    CHECK(elastic[0] < -3.0);            // the elastic ball flies back (5 m/s in)
    CHECK(std::abs(snow[0]) < 0.5);      // snow stays at the wall
    CHECK(snow[1] > 0.3 * 1264);         // more than a third packed on impact (measured 694 of 1264)...
    CHECK(snow[2] == snow[1]);           // ...and every one of them stays packed (J_p grows only by stretching past theta_s)
}

TEST_CASE("plastic flows: a mud block slumps to the yield-stress heap of the shallow-layer theory "
          "[Coussot, Proust & Ancey 1996]",
          "[step][2d][long]") {
    // At rest on a rough floor a thin heap of a yield-stress material has, at distance s from its
    // front, h(s) = sqrt(2 tau_y s / (rho g)) (the base shear rho g h dh/dx equals tau_y): a heap of
    // area A and half width l has A = (4/3) l h_max, h_max = sqrt(2 tau_y l / (rho g)). For the
    // 0.1 x 0.1 m block of materials/mud.json (tau_y = 100 Pa, 1800 kg/m^3): l = 0.1706 m,
    // h_max = 0.0440 m. Measured at dx = 5 mm: l = 0.1714 m, h_max = 0.0428 m (the top particle
    // plus half a spacing); at 2.5 mm 0.1734 and 0.0418. The theory is the thin-layer limit
    // (h / l = 0.26 here): 5% on the half width, 10% on the height.
    auto scene = load_scene(MATPOINT_SOURCE_DIR "/scenes/mud_slump_2d.json", {"/dx=0.005", "/end_time=1"});
    Simulation<double, 2>& sim = *std::get<LoadedScene<2, double>>(scene).sim;
    sim.advance_to(1.0);
    const auto& p = sim.particles();
    double lo = 1e9, hi = -1e9, top = 0, speed = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        lo = std::min(lo, p.x[i][0]), hi = std::max(hi, p.x[i][0]), top = std::max(top, p.x[i][1]);
        speed = std::max(speed, p.v[i].norm());
    }
    const double tau_y = 100, rho = 1800, g = 9.81, A = 0.01;
    const double l = std::cbrt(std::pow(0.75 * A, 2) * rho * g / (2 * tau_y)), h_max = 0.75 * A / l;
    INFO("half width " << 0.5 * (hi - lo) << " (theory " << l << "), height " << top << " (theory " << h_max << "), max speed " << speed);
    CHECK(speed < 0.01);  // at rest
    CHECK(0.5 * (hi - lo) == Approx(l).epsilon(0.05));
    CHECK(top + 0.5 * 0.005 / 2 == Approx(h_max).epsilon(0.1));
}

TEST_CASE("plastic flows: the stress a return mapping keeps for P2G is kirchhoff(F_e), its reference path",
          "[step][2d][3d]") {
    // STYLE rule 15: the kept stress (ParticleSet::tau, materials/plasticity.h) against the model's
    // kirchhoff(F_e) on every particle after a collapse has yielded most of them, for each model
    // that keeps it, 2D and 3D; 1e-10 of the largest stress (the two decompositions differ by
    // round-off only).
    auto check = [](auto& sim) {
        const auto& p = sim.particles();
        REQUIRE(p.tau.size() == p.size());
        double worst = 0, largest = 0;
        for (std::size_t i = 0; i < p.size(); ++i)
            std::visit(
                [&](const auto& model) {
                    using Model = std::decay_t<decltype(model)>;
                    if constexpr (keeps_stress<Model>()) {
                        const auto ref = model.kirchhoff(p.F[i], p.J[i], std::decay_t<decltype(p.F[i])>::Zero());
                        worst = std::max(worst, (p.tau[i] - ref).norm());
                        largest = std::max(largest, ref.norm());
                    }
                },
                sim.materials()[std::size_t(p.material[i])].model);
        INFO("largest stress " << largest << " Pa, largest difference " << worst << " Pa");
        CHECK(largest > 100);
        CHECK(worst <= 1e-10 * largest);
    };
    for (const char* material : {"sand", "plasticine", "mud"}) {
        INFO(material);
        json scene2 = column_collapse(2, 0.05, 0.005);
        scene2["bodies"][0]["material"] = material;
        auto s2 = load_scene_json(scene2, MATPOINT_SOURCE_DIR "/scenes/test.json");
        Simulation<double, 2>& sim2 = *std::get<LoadedScene<2, double>>(s2).sim;
        sim2.advance_to(0.1);
        check(sim2);
    }
    json scene3 = {{"dim", 3},
                   {"domain", {{"min", {0, 0, 0}}, {"max", {0.2, 0.1, 0.1}}, {"boundary", {{"y-", "sticky"}, {"default", "slip"}}}}},
                   {"dx", 0.01},
                   {"gravity", {0, -9.81, 0}},
                   {"end_time", 0.1},
                   {"bodies",
                    {{{"name", "sand"},
                      {"material", "sand"},
                      {"shape", {{"type", "box"}, {"min", {0, 0, 0.02}}, {"max", {0.04, 0.08, 0.08}}}}}}}};
    auto s3 = load_scene_json(scene3, MATPOINT_SOURCE_DIR "/scenes/test.json");
    Simulation<double, 3>& sim3 = *std::get<LoadedScene<3, double>>(s3).sim;
    sim3.advance_to(0.1);
    check(sim3);
}

TEST_CASE("plastic flows: a J2 bar pulled by its grips follows E to the yield stress, then E H / (E + H), and unloads "
          "along E keeping its permanent strain [Simo & Hughes 1998, sec. 1.4]",
          "[step][3d][long]") {
    // The whole MPM step, not one material point (test_plasticity.cpp has that): a 0.1 x 0.02 x 0.02 m
    // von Mises bar (E = 1 MPa, nu = 0.3, sigma_y = 30 kPa, H = 200 kPa) glued (one grid) to two
    // grips 0.01 m long that move apart at -+V: elastic blocks 1e9 Pa stiff and 8e9 kg/m^3 dense,
    // so that the bar's largest pull (17 N for 0.4 s) slows them by under 1% (a testing machine's
    // crosshead: the ends move as prescribed, and the simulator accounts for every joule). The sides
    // are free. The bar starts in the uniform stretching flow v = 2 V (x - x_c) / L, so no wave
    // starts at the grips, and is unloaded by the same run with every velocity reversed (kinetic
    // energy unchanged). Gauge: the middle half, its length from the mean positions of the particle
    // layers at its ends, its stress the mean kept tau_xx (Kirchhoff: the Hencky closed form is
    // tau = E eps, then sigma_y + E_t (eps - sigma_y / E), E_t = E H / (E + H)). Loaded to log strain
    // 0.1 in 0.4 s (150 wave transits of the bar: quasi-static), unloaded to zero stress. Bound: the
    // issue's 3%.
    const double E = 1e6, nu = 0.3, sy = 3e4, H = 2e5, rho = 1000;
    const double dx = 0.005, L = 0.1, W = 0.02, G = 0.01, x_c = 0.1, t_load = 0.4;
    const double V = 0.5 * L * (std::exp(0.1) - 1) / t_load;  // each grip's speed: the bar to log strain 0.1
    const json bar = {{"model", "von_mises"}, {"density", rho},     {"youngs_modulus", E},
                      {"poisson_ratio", nu},  {"yield_stress", sy}, {"hardening_modulus", H}};
    const json scene = pulled_bar(bar, dx, L, W, G, x_c);
    auto loaded = load_scene_json(scene, MATPOINT_SOURCE_DIR "/scenes/test.json");
    Simulation<double, 3>& sim = *std::get<LoadedScene<3, double>>(loaded).sim;
    // The start: grips at -+V, the bar in the stretching flow between them.
    SimulationState<double, 3> state = sim.state();
    auto& p0 = state.particles;
    std::map<std::int64_t, int> gauge;  // id -> -1 (layer at x_c - L/4), +1 (at x_c + L/4), 0 (between)
    for (std::size_t i = 0; i < p0.size(); ++i) {
        const double x = p0.x[i][0];
        const bool in_bar = p0.body[i] == 1;
        p0.v[i] = Vec<double, 3>(in_bar ? 2 * V / L * (x - x_c) : (x < x_c ? -V : V), 0, 0);
        p0.C[i].setZero(), p0.C[i](0, 0) = in_bar ? 2 * V / L : 0;
        state.energy.initial += 0.5 * p0.m[i] * p0.v[i].squaredNorm();  // the kinetic energy given at the start
        if (in_bar && std::abs(x - x_c) <= L / 4 + dx / 2)
            gauge[p0.id[i]] = std::abs(x - x_c) > L / 4 - dx / 2 ? (x > x_c ? 1 : -1) : 0;
    }
    state.energy.max_kinetic = state.energy.initial;
    sim.restore(state);
    const auto& p = sim.particles();
    auto measure = [&] {  // (log strain, mean tau_xx) of the gauge
        double sum[3] = {0, 0, 0}, count[3] = {0, 0, 0}, tau = 0, n = 0;
        for (std::size_t i = 0; i < p.size(); ++i) {
            const auto g = gauge.find(p.id[i]);
            if (g == gauge.end()) continue;
            sum[g->second + 1] += p.x[i][0], count[g->second + 1] += 1;
            tau += p.tau[i](0, 0), n += 1;
        }
        return std::array<double, 2>{std::log((sum[2] / count[2] - sum[0] / count[0]) / (L / 2)), tau / n};
    };
    const double Et = E * H / (E + H), eps_y = sy / E;
    double worst_loading = 0, worst_unloading = 0, worst_at = 0;
    std::array<double, 2> last{0, 0};
    int samples = 0;
    while (sim.time() < t_load) {
        sim.advance_one_step(sim.next_dt(t_load));
        const auto [eps, tau] = last = measure();
        if (eps < 0.3 * eps_y || std::abs(eps - eps_y) < 0.1 * eps_y) continue;  // the kink: its rounding
        const double expected = eps <= eps_y ? E * eps : sy + Et * (eps - eps_y);
        if (std::abs(tau - expected) > worst_loading * expected) worst_loading = std::abs(tau - expected) / expected, worst_at = eps;
        ++samples;
    }
    const std::array<double, 2> peak = last;
    state = sim.state();  // unloading: every velocity reversed
    for (std::size_t i = 0; i < state.particles.size(); ++i) state.particles.v[i] *= -1, state.particles.C[i] *= -1;
    sim.restore(state);
    while (last[1] > 0 && sim.time() < 1.0) {
        sim.advance_one_step(sim.next_dt(1.0));
        const auto [eps, tau] = last = measure();
        if (tau > 0) worst_unloading = std::max(worst_unloading, std::abs(tau - (peak[1] - E * (peak[0] - eps))) / peak[1]);
    }
    const double permanent = peak[0] - peak[1] / E;
    INFO("peak: log strain " << peak[0] << ", tau " << peak[1] << " Pa (closed form " << sy + Et * (peak[0] - eps_y)
                             << "); worst loading error " << worst_loading << " (at strain " << worst_at << "), unloading " << worst_unloading
                             << " of the peak; at zero stress: strain " << last[0] << ", closed form " << permanent
                             << "; " << samples << " loading samples");
    CHECK(samples > 100);
    CHECK(peak[0] > 3 * eps_y);  // the gauge's own strain: 0.11 (the ends, held at the grips, neck less)
    CHECK(worst_loading < 0.03);
    CHECK(worst_unloading < 0.03);
    CHECK(last[1] <= 0);
    CHECK(last[0] == Approx(permanent).epsilon(0.03));
    CHECK(permanent > 0.5 * peak[0]);  // the plastic part stays: more than half of the peak strain
}
