#pragma once
// Plastic-flow scenes and their measurements, shared by tests/step/test_plastic_flows.cpp and the
// verification driver (verify/plasticity_studies.h): the granular column collapse and its deposit,
// the Bingham channel and its velocity profile; the bar between grips of the J2 tension test.
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <vector>
#include <nlohmann/json.hpp>

#include "matpoint/step/simulation.h"

namespace matpoint::test {

using nlohmann::json;

/// Column of width L0 and height a L0 against a smooth wall (x-) on a rough floor (y-, sticky).
inline json column_collapse(double a, double L0, double dx) {
    const double H0 = a * L0;
    return {{"dim", 2},
            {"domain", {{"min", {0, 0}}, {"max", {L0 * (2.5 + 2.5 * a), H0 * 1.2}}, {"boundary", {{"y-", "sticky"}, {"default", "slip"}}}}},
            {"dx", dx},
            {"gravity", {0, -9.81}},
            {"end_time", 1.0},
            {"solver", {{"cfl", 0.5}, {"dt_max", 1e-3}}},
            {"bodies",
             {{{"name", "sand"},
               {"material", "sand"},
               {"particles_per_cell", 4},
               {"sampling", "jittered"},
               {"shape", {{"type", "box"}, {"min", {0, 0}}, {"max", {L0, H0}}}}}}}};
}

struct Deposit {
    double runout = 0;  ///< (L_inf - L0) / L0
    double height = 0;  ///< H_inf / H0 at the wall
    double max_speed = 0;
};

/// The deposit's front: the end of the last column of cells dx wide whose particles make a layer at
/// least `min_thickness` thick (n particles of area dx^2 / ppc: n dx / ppc), the same thickness at
/// every resolution (the experiments' front ignores single grains ahead of it); its height at the
/// wall: the top particle in the first cell column plus half a particle spacing. 2D.
inline Deposit deposit_of(const Simulation<double, 2>& sim, double L0, double H0, double dx, int ppc,
                          double min_thickness = 0.0025) {
    std::map<long, int> per_column;
    Deposit d;
    double top = 0;
    const auto& p = sim.particles();
    for (std::size_t i = 0; i < p.size(); ++i) {
        ++per_column[long(std::floor(p.x[i][0] / dx))];
        if (p.x[i][0] < dx) top = std::max(top, p.x[i][1]);
        d.max_speed = std::max(d.max_speed, p.v[i].norm());
    }
    long front = 0;
    for (const auto& [column, n] : per_column)
        if (double(n) * dx / double(ppc) >= min_thickness * (1 - 1e-9)) front = std::max(front, column);
    d.runout = ((double(front) + 1) * dx - L0) / L0;
    d.height = (top + 0.5 * dx / std::sqrt(double(ppc))) / H0;
    return d;
}

/// A vertical channel 2 R wide between sticky walls (x- and x+) holding a Bingham column of height
/// 0.36 m, gravity g at angle theta from the horizontal (its component along the channel drives the
/// flow, the one across it only loads the walls).
inline json bingham_channel(double theta_degrees, double dx) {
    const double th = theta_degrees * std::numbers::pi / 180;
    return {{"dim", 2},
            {"domain", {{"min", {0, 0}}, {"max", {0.04, 0.4}}, {"boundary", {{"x-", "sticky"}, {"x+", "sticky"}, {"default", "slip"}}}}},
            {"dx", dx},
            {"gravity", {9.81 * std::cos(th), -9.81 * std::sin(th)}},
            {"end_time", 0.25},
            {"solver", {{"cfl", 0.5}, {"dt_max", 1e-3}}},
            {"bodies",
             {{{"name", "mud"},
               {"material",
                {{"model", "herschel_bulkley"}, {"density", 1000}, {"youngs_modulus", 2e4}, {"poisson_ratio", 0.3},
                 {"yield_stress", 100}, {"consistency", 20}, {"flow_index", 1}}},
               {"particles_per_cell", 4},
               {"shape", {{"type", "box"}, {"min", {0, 0.02}}, {"max", {0.04, 0.38}}}}}}}};
}

/// The particles' positions now, indexed by id (the storage order changes with every sort).
template <int dim>
std::vector<Vec<double, dim>> positions_by_id(const Simulation<double, dim>& sim) {
    const auto& p = sim.particles();
    std::vector<Vec<double, dim>> x(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) x[std::size_t(p.id[i])] = p.x[i];
    return x;
}

/// Mean downward velocity and displacement of the particles within dx/2 of distance r from the
/// channel's centre line, in the column's middle (0.16 m < y0 < 0.24 m, away from its ends).
struct Slice {
    double speed = 0, drop = 0;
};
inline Slice slice_at(const Simulation<double, 2>& sim, const std::vector<Vec<double, 2>>& x0, double r, double dx) {
    const auto& p = sim.particles();
    Slice s;
    int n = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec<double, 2>& y0 = x0[std::size_t(p.id[i])];
        if (y0[1] < 0.16 || y0[1] > 0.24 || std::abs(std::abs(p.x[i][0] - 0.02) - r) > dx / 2) continue;
        s.speed -= p.v[i][1], s.drop += y0[1] - p.x[i][1], ++n;
    }
    s.speed /= n, s.drop /= n;
    return s;
}


/// A bar of `material` (L x W x W, centred at x = x_c, y = z = 0.02 + W / 2) between two grips G long
/// (body 0 at x_c - L/2, 2 at x_c + L/2; the bar is body 1): elastic blocks 1e9 Pa stiff and 8e9
/// kg/m^3 dense, which a soft bar's pull barely slows. 3D, no gravity, 8 particles per cell.
inline json pulled_bar(const json& material, double dx, double L, double W, double G, double x_c) {
    const json grip = {{"model", "stvk_hencky"}, {"density", 8e9}, {"youngs_modulus", 1e9}, {"poisson_ratio", 0.3}};
    auto body = [&](const char* name, const json& m, double x0, double x1) {
        return json{{"name", name},
                    {"material", m},
                    {"particles_per_cell", 8},
                    {"shape", {{"type", "box"}, {"min", {x0, 0.02, 0.02}}, {"max", {x1, 0.02 + W, 0.02 + W}}}}};
    };
    return {{"dim", 3},
            {"domain", {{"min", {0, 0, 0}}, {"max", {2 * x_c, 0.04 + W, 0.04 + W}}}},
            {"dx", dx},
            {"gravity", {0, 0, 0}},
            {"end_time", 1.0},
            {"bodies",
             {body("grip-", grip, x_c - L / 2 - G, x_c - L / 2), body("bar", material, x_c - L / 2, x_c + L / 2),
              body("grip+", grip, x_c + L / 2, x_c + L / 2 + G)}}};
}

}  // namespace matpoint::test
