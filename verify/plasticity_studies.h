// The plastic models' verification studies (issue 17), included by matpoint_verify.cpp inside its
// anonymous namespace (row, info_of, seconds_since, methods come from there):
//   collapse  granular column collapse of materials/sand.json (Drucker-Prager, 33 degrees) on a
//          rough floor against a smooth wall, aspect ratios a = H0 / L0 of 0.5, 1, 2, 4, 8, at 10,
//          20 and 40 cells across the column's smaller side, to rest, against the quasi-2D
//          experiments' laws as consolidated by Lagree, Staron & Popinet (2011, JFM 686, eqs.
//          3.1-3.2): run-out (L_inf - L0) / L0 = 1.2 a (a < 2.8) or 1.9 a^(2/3) for sand, rice
//          and sugar [Lube et al. 2005], 1.8 a (a < 3) or 2.3 a^(2/3) for glass beads [Lajeunesse
//          et al. 2005]; final height H_inf / L0 = a below a = 1.15 (the top does not move) and
//          about a^0.4 above it [Lube et al. 2005]. error: run-out against Lube's sand law
//          (relative); extra: run-out, H_inf / H0, both laws, settle time.
//   bingham  Bingham plug flow in a vertical channel (tests/plastic_helpers.h, theta = 60
//          degrees) at R / 5, R / 10, R / 20: error: plug speed against the analytic one
//          [Bird, Dai & Yarusso 1983] (relative); extra: the rest case's (20 degrees) drop.
// (tests/plastic_helpers.h is included at the top of matpoint_verify.cpp.)

/// Lube et al. 2005's and Lajeunesse et al. 2005's run-out laws (see the header comment).
double lube_runout(double a) { return a < 2.8 ? 1.2 * a : 1.9 * std::pow(a, 2.0 / 3.0); }
double lajeunesse_runout(double a) { return a < 3 ? 1.8 * a : 2.3 * std::pow(a, 2.0 / 3.0); }

void collapse(bool quick) {
    const std::vector<double> ratios = quick ? std::vector<double>{0.5, 2} : std::vector<double>{0.5, 1, 2, 4, 8};
    const std::vector<int> resolutions = quick ? std::vector<int>{10, 20} : std::vector<int>{10, 20, 40};
    for (double a : ratios)
        for (int cells : resolutions) {
            const double side = 0.1, L0 = a < 1 ? side / a : side, H0 = a * L0, dx = side / cells;
            auto scene = load_study(test::column_collapse(a, L0, dx), MATPOINT_SOURCE_DIR "/scenes/verify.json");
            Simulation<double, 2>& sim = *std::get<LoadedScene<2, double>>(scene).sim;
            const auto t0 = std::chrono::steady_clock::now();
            // To rest: every particle slower than 1 cm/s (checked every 0.1 s), at most 3 s.
            double t = 0;
            test::Deposit d;
            do {
                t += 0.1;
                sim.advance_to(t);
                d = test::deposit_of(sim, L0, H0, dx, 4);
            } while (d.max_speed > 0.01 && t < 3);
            char extra[256];
            std::snprintf(extra, sizeof extra, "runout=%.4f;height=%.4f;lube=%.4f;lajeunesse=%.4f;settled_s=%.1f", d.runout,
                          d.height, lube_runout(a), lajeunesse_runout(a), t);
            char method[32];
            std::snprintf(method, sizeof method, "a=%g", a);
            row("collapse", method, dx, info_of(sim), sim.step_index(), seconds_since(t0),
                std::abs(d.runout / lube_runout(a) - 1), "runout_rel_lube", extra);
        }
}

void bingham(bool quick) {
    const double rho = 1000, g = 9.81, tau_y = 100, K = 20, R = 0.02;
    const std::vector<int> resolutions = quick ? std::vector<int>{5, 10} : std::vector<int>{5, 10, 20};
    for (int cells : resolutions) {
        const double dx = R / cells;
        double drop_at_rest = 0;
        for (double theta : {20.0, 60.0}) {
            auto scene = load_study(test::bingham_channel(theta, dx), MATPOINT_SOURCE_DIR "/scenes/verify.json");
            Simulation<double, 2>& sim = *std::get<LoadedScene<2, double>>(scene).sim;
            const std::vector<Vec<double, 2>> x0 = test::positions_by_id(sim);
            const auto t0 = std::chrono::steady_clock::now();
            sim.advance_to(0.25);
            const test::Slice centre = test::slice_at(sim, x0, 0, dx);
            if (theta < 30) {
                drop_at_rest = centre.drop;
                continue;
            }
            const double G = rho * g * std::sin(theta * std::numbers::pi / 180), r_p = tau_y / G;
            const double u_p = G * (R * R - r_p * r_p) / (2 * K) - tau_y * (R - r_p) / K;
            char extra[160];
            std::snprintf(extra, sizeof extra, "plug_speed=%.5f;analytic=%.5f;rest_drop_mm=%.4f", centre.speed, u_p,
                          1000 * drop_at_rest);
            row("bingham", "apic", dx, info_of(sim), sim.step_index(), seconds_since(t0), std::abs(centre.speed / u_p - 1),
                "plug_speed_rel", extra);
        }
    }
}
