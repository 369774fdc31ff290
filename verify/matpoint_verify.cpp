// matpoint_verify PROBLEM [--quick]: the verification studies of scripts/verify, each against its
// analytic or published reference. Prints one CSV row per run (no header):
//   problem,method,dx,particles,steps,wall_seconds,error,metric,extra
// error: the problem's headline error (relative, dimensionless); metric: what that error is;
// extra: one more measured figure ("name=value", or empty).
//
// Problems:
//   bar    axial vibration of an elastic strip fixed at x = 0 (nu = 0, so the 2D strip is a 1D bar):
//          first mode v(x, 0) = v0 sin(pi x / 2L); the centre-of-mass velocity is
//          v_com(t) = (2 v0 / pi) cos(omega t), omega = pi c / 2L, c = sqrt(E / rho)
//          [Sulsky, Zhou & Schreyer 1995; Bardenhagen 2002]. error: RMS of v_com - exact over two
//          periods / (2 v0 / pi); extra: period error.
//   disk   rigidly rotating elastic disk (2 rad/s, no gravity): angular momentum after 1 s / start
//          [Jiang et al. 2015, fig. 4]. error: |L/L0 - 1|; extra: kinetic energy ratio.
//   column hydrostatic water column, 0.3 m deep in a 0.2 m wide slip tank, 1 s from a hydrostatic
//          start: volumetric_fluid (pressure kappa (1 - J) on the particles) at two bulk moduli and
//          the projection fluid (the solved cell pressures). error: RMS over the fluid deeper than
//          3 dx of (p - rho g depth) / (rho g H), on layers 2 dx thick for the particle pressures;
//          extra: the particles' own RMS scatter (volumetric), max |v| [m/s] (projection).
//   disks  two elastic disks colliding [Sulsky, Chen & Schreyer 1994]: error: total momentum change
//          / |p| of one disk; extra: kinetic + elastic energy at t = 3 s / start.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include <numbers>

#include "../tests/helpers.h"
#include "matpoint/core/errors.h"
#include "matpoint/grid/mac_grid.h"

using namespace matpoint;

namespace {

struct Method {
    const char* name;
    Transfer transfer;
    double flip;
};
const Method methods[] = {{"pic", Transfer::pic, 0.0},
                          {"flip0.95", Transfer::flip, 0.95},
                          {"flip0.99", Transfer::flip, 0.99},
                          {"apic", Transfer::apic, 0.0}};

void row(const char* problem, const std::string& method, double dx, std::size_t particles, long steps, double wall,
         double error, const char* metric, const std::string& extra) {
    std::printf("%s,%s,%.6g,%zu,%ld,%.4g,%.6g,%s,%s\n", problem, method.c_str(), dx, particles, steps, wall, error, metric,
                extra.c_str());
    std::fflush(stdout);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// A zero-gravity simulation of [lo, hi] with the method's transfer and one neo-Hookean material
/// (density 1000 kg/m^3) of Young's modulus E and Poisson ratio nu; `material` gets its index.
Simulation<double, 2> method_simulation(const Method& m, double dx, BoundaryMode mode, const Vec<double, 2>& lo,
                                        const Vec<double, 2>& hi, double E, double nu, int& material) {
    SolverSettings s;
    s.transfer = m.transfer;
    s.flip_ratio = m.flip;
    Simulation<double, 2> sim = test::box_simulation<2>(dx, Vec<double, 2>::Zero(), s, mode, lo, hi);
    material = sim.add_material(test::material_from<2>(R"({"model": "neo_hookean", "density": 1000, "youngs_modulus": )" +
                                                       std::to_string(E) + R"(, "poisson_ratio": )" + std::to_string(nu) +
                                                       "}"));
    return sim;
}

// ---- bar --------------------------------------------------------------------------------------
void bar(bool quick) {
    const double L = 1.0, h = 0.1, E = 1e4, rho = 1000, v0 = 0.05;
    const double c = std::sqrt(E / rho), omega = std::numbers::pi * c / (2 * L), period = 2 * std::numbers::pi / omega;
    const std::vector<double> dxs = quick ? std::vector<double>{0.05, 0.025} : std::vector<double>{0.05, 0.025, 0.0125, 0.00625};
    for (const Method& m : methods)
        for (double dx : dxs) {
            // Sticky walls: the left one fixes the bar's end; the others are 0.2 m away.
            int mat = 0;
            Simulation<double, 2> sim = method_simulation(m, dx, BoundaryMode::sticky, Vec<double, 2>(0, 0),
                                                          Vec<double, 2>(1.2, 0.5), E, 0.0, mat);
            test::add_body<2>(sim, "bar", mat, test::box<2>(Vec<double, 2>(0, 0.2), Vec<double, 2>(L, 0.2 + h)), 4,
                              Vec<double, 2>::Zero());
            auto& p = sim.particles();
            for (std::size_t i = 0; i < p.size(); ++i)
                p.v[i] = Vec<double, 2>(v0 * std::sin(std::numbers::pi * p.x[i][0] / (2 * L)), 0);
            sim.refresh_max_speed();
            const int samples = 200;
            double e2 = 0;
            std::vector<double> t_cross;
            double prev = 2 * v0 / std::numbers::pi;
            const auto t0 = std::chrono::steady_clock::now();
            for (int k = 1; k <= samples; ++k) {
                const double t = 2 * period * k / samples;
                sim.advance_to(t);
                const auto tot = sim.totals();
                const double v = tot.momentum[0] / tot.mass;
                const double exact = 2 * v0 / std::numbers::pi * std::cos(omega * t);
                e2 += (v - exact) * (v - exact);
                if ((prev > 0) != (v > 0)) {
                    // linear interpolation of the zero crossing between samples
                    const double tp = 2 * period * (k - 1) / samples;
                    t_cross.push_back(tp + (t - tp) * prev / (prev - v));
                }
                prev = v;
            }
            const double wall = seconds_since(t0);
            const double err = std::sqrt(e2 / samples) / (2 * v0 / std::numbers::pi);
            // Crossings are half a period apart: the measured period from the first and last.
            double period_err = std::nan("");
            if (t_cross.size() >= 2)
                period_err = (2 * (t_cross.back() - t_cross.front()) / double(t_cross.size() - 1)) / period - 1;
            row("bar", m.name, dx, p.size(), sim.step_index(), wall, err, "rms_vcom_rel",
                "period_error=" + std::to_string(period_err));
        }
}

// ---- rotating disk ----------------------------------------------------------------------------
void disk(bool quick) {
    const std::vector<double> dxs = quick ? std::vector<double>{0.04, 0.02} : std::vector<double>{0.04, 0.02, 0.01};
    for (const Method& m : methods)
        for (double dx : dxs) {
            int mat = 0;
            Simulation<double, 2> sim = method_simulation(m, dx, BoundaryMode::slip, Vec<double, 2>::Zero(),
                                                          Vec<double, 2>::Ones(), 1e5, 0.3, mat);
            const Vec<double, 2> c(0.5, 0.5);
            test::add_body<2>(sim, "disk", mat, test::sphere<2>(c, 0.2), 4, Vec<double, 2>::Zero());
            auto& p = sim.particles();
            for (std::size_t i = 0; i < p.size(); ++i) p.v[i] = 2.0 * Vec<double, 2>(-(p.x[i] - c)[1], (p.x[i] - c)[0]);
            sim.refresh_max_speed();
            const auto start = sim.totals();
            const auto t0 = std::chrono::steady_clock::now();
            sim.advance_to(1.0);
            const double wall = seconds_since(t0);
            const auto end = sim.totals();
            row("disk", m.name, dx, p.size(), sim.step_index(), wall,
                std::abs(end.angular_momentum[0] / start.angular_momentum[0] - 1), "angular_momentum_loss",
                "energy_ratio=" + std::to_string(end.kinetic_energy / start.kinetic_energy));
        }
}

// ---- colliding disks --------------------------------------------------------------------------
void disks(bool quick) {
    const std::vector<double> dxs = quick ? std::vector<double>{0.04} : std::vector<double>{0.04, 0.02};
    for (const Method& m : methods)
        for (double dx : dxs) {
            int mat = 0;
            Simulation<double, 2> sim = method_simulation(m, dx, BoundaryMode::separate, Vec<double, 2>::Zero(),
                                                          Vec<double, 2>::Ones(), 1000, 0.3, mat);
            test::add_body<2>(sim, "a", mat, test::sphere<2>(Vec<double, 2>(0.2, 0.2), 0.2), 4, Vec<double, 2>(0.1, 0.1));
            test::add_body<2>(sim, "b", mat, test::sphere<2>(Vec<double, 2>(0.8, 0.8), 0.2), 4, Vec<double, 2>(-0.1, -0.1));
            const auto start = sim.totals();
            const double p_one = 0.5 * start.mass * std::sqrt(0.02);
            const auto t0 = std::chrono::steady_clock::now();
            std::string failed;
            try {
                sim.advance_to(3.0);
            } catch (const SimulationError& e) {
                failed = e.what();
            }
            const double wall = seconds_since(t0);
            const auto end = sim.totals();
            const double energy_ratio = end.kinetic_energy / start.kinetic_energy;
            row("disks", m.name, dx, sim.particles().size(), sim.step_index(), wall,
                (end.momentum - start.momentum).norm() / p_one, "momentum_change_rel",
                failed.empty() ? "kinetic_ratio_t3=" + std::to_string(energy_ratio) : "failed");
        }
}

// ---- hydrostatic column -----------------------------------------------------------------------
void column(bool quick) {
    const double H = 0.3, rho = 1000, g = 9.81;
    const std::vector<double> dxs = quick ? std::vector<double>{0.02, 0.01} : std::vector<double>{0.02, 0.01, 0.005};
    struct Fluid {
        const char* name;
        double K;  // 0: projection
    };
    for (const Fluid f : {Fluid{"wc_K2e5", 2e5}, Fluid{"wc_K2e6", 2e6}, Fluid{"projection", 0}})
        for (double dx : dxs) {
            SolverSettings s;
            if (f.K == 0) s.dt_max = 5e-3, s.cfl = 1;
            Simulation<double, 2> sim = test::box_simulation<2>(dx, Vec<double, 2>(0, -g), s, BoundaryMode::slip,
                                                                Vec<double, 2>::Zero(), Vec<double, 2>(0.2, 0.5));
            const std::string model = f.K > 0 ? R"({"model": "volumetric_fluid", "density": 1000, "bulk_modulus": )" +
                                                    std::to_string(f.K) + "}"
                                              : R"({"model": "incompressible_fluid", "density": 1000})";
            const int mat = sim.add_material(test::material_from<2>(model));
            test::add_body<2>(sim, "water", mat, test::box<2>(Vec<double, 2>::Zero(), Vec<double, 2>(0.2, H)), 4,
                              Vec<double, 2>::Zero());
            auto& p = sim.particles();
            if (f.K > 0)
                for (std::size_t i = 0; i < p.size(); ++i) p.J[i] = 1 - rho * g * (H - p.x[i][1]) / f.K;
            const auto t0 = std::chrono::steady_clock::now();
            sim.advance_to(1.0);
            const double wall = seconds_since(t0);
            double e2 = 0, vmax = 0;
            int n = 0;
            for (const auto& v : p.v) vmax = std::max(vmax, v.norm());
            std::string extra = "max_speed=" + std::to_string(vmax);
            if (f.K > 0) {
                // Depth below the compressed column's surface, H - rho g H^2 / 2K; the profile is
                // judged on layers 2 dx thick (particle pressures of a weakly compressible fluid
                // scatter about it: that scatter is reported as the noise).
                const double top = H - rho * g * H * H / (2 * f.K);
                std::vector<double> p_sum(200, 0), d_sum(200, 0);
                std::vector<int> count(200, 0);
                double noise2 = 0;
                int m = 0;
                for (std::size_t i = 0; i < p.size(); ++i) {
                    const double depth = top - p.x[i][1];
                    if (depth < 3 * dx) continue;
                    const double pressure = f.K * (1 - p.J[i]);
                    const std::size_t b = std::min<std::size_t>(199, std::size_t(depth / (2 * dx)));
                    p_sum[b] += pressure, d_sum[b] += depth, ++count[b];
                    const double e = (pressure - rho * g * depth) / (rho * g * H);
                    noise2 += e * e, ++m;
                }
                for (std::size_t b = 0; b < count.size(); ++b) {
                    if (count[b] == 0) continue;
                    const double e = (p_sum[b] - rho * g * d_sum[b]) / count[b] / (rho * g * H);
                    e2 += e * e, ++n;
                }
                extra = "particle_rms=" + std::to_string(std::sqrt(noise2 / std::max(m, 1)));
            } else {
                const MacGrid<double, 2>& mac = sim.mac();
                for (std::size_t i = 0; i < mac.size(); ++i) {
                    if (mac.label[i] != CellLabel::fluid) continue;
                    const double depth = H - mac.cell_centre(mac.coords(i))[1];
                    if (depth < 3 * dx) continue;
                    const double e = (double(mac.pressure[i]) - rho * g * depth) / (rho * g * H);
                    e2 += e * e, ++n;
                }
            }
            row("column", f.name, dx, p.size(), sim.step_index(), wall, std::sqrt(e2 / std::max(n, 1)), "rms_pressure_rel",
                extra);
        }
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) {
        std::fprintf(stderr, "usage: matpoint_verify bar|disk|disks|column|all [--quick]\n");
        return 2;
    }
    const std::string what = argv[1];
    const bool quick = argc > 2 && std::strcmp(argv[2], "--quick") == 0;
    try {
        if (what == "bar" || what == "all") bar(quick);
        if (what == "disk" || what == "all") disk(quick);
        if (what == "disks" || what == "all") disks(quick);
        if (what == "column" || what == "all") column(quick);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "matpoint_verify: %s\n", e.what());
        return 1;
    }
    return 0;
}
