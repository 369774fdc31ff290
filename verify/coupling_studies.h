// The two-way coupling studies of matpoint_verify (included inside its namespace, after row(),
// info_of() and seconds_since()):
//   added_mass  a disk (radius 0.05 m, density ratio 3 or 0.1, E = 10 MPa: stiff, so that it barely
//          breathes under the suddenly applied hydrostatic pressure) released from rest in a 1 x 0.9 m
//          water tank, 0.4 m under the surface: its starting acceleration against potential flow,
//          a = g (rho_s - rho_f) / (rho_s + C_a rho_f), C_a = 1 for a circular cylinder
//          [Lamb 1932, art. 68; Brennen 1982]. Measured as the body's mean velocity at t = 0.02 s
//          over t. error: |a / a_exact - 1|; extra: a / a_exact at 0.01 and 0.02 s.
//   floating  a 0.2 m soft block of density ratio 0.5 placed at its floating depth in a 1 m tank of
//          water 0.5 m deep: draft / height averaged over 0.5-1 s against the ratio (Archimedes).
//          error: |draft / height / ratio - 1|.
//   gate  scenes/elastic_gate_2d.json (dam break against a rubber gate clamped at its top, Antoci,
//          Gallati & Sibilla 2007) to t = 0.4 s: the displacement of the gate's free end (the mean of
//          its particles within dx/2 of the lower edge) every 10 ms. No tabulated reference is at
//          hand (../shared/reference has none): error NaN; extra: ux@T / uy@T [m] at T ms, and the
//          largest horizontal displacement with its time.
// Added mass at dx = 0.02, 0.01, 0.005, floating at 0.04, 0.02, 0.01, the gate at 2 mm and 1 mm (the
// scene's); --quick: the two coarsest (the gate at 2 mm only).

nlohmann::json coupled_tank(double dx, double width, double depth, double height, const nlohmann::json& body_shape,
                            double body_density, double E) {
    return {{"dim", 2},
            {"domain", {{"min", {0, 0}}, {"max", {width, height}}, {"boundary", "slip"}}},
            {"dx", dx},
            {"gravity", {0, -9.81}},
            {"end_time", 1.0},
            {"solver", {{"cfl", 0.5}, {"dt_max", 1e-3}}},
            {"bodies",
             {{{"name", "water"},
               {"material", {{"model", "incompressible_fluid"}, {"density", 1000}}},
               {"particles_per_cell", 4},
               {"shape", {{"type", "box"}, {"min", {0, 0}}, {"max", {width, depth}}}}},
              {{"name", "body"},
               {"material", {{"model", "neo_hookean"}, {"density", body_density}, {"youngs_modulus", E}, {"poisson_ratio", 0.3}}},
               {"particles_per_cell", 4},
               {"shape", body_shape}}}}};
}

/// The mean vertical velocity of body 1.
double body_velocity(const Simulation<double, 2>& sim) {
    double mv = 0, m = 0;
    for (std::size_t i = 0; i < sim.particles().size(); ++i)
        if (sim.particles().body[i] == 1) mv += sim.particles().m[i] * sim.particles().v[i][1], m += sim.particles().m[i];
    return mv / m;
}

void added_mass(bool quick) {
    const std::vector<double> dxs = quick ? std::vector<double>{0.02, 0.01} : std::vector<double>{0.02, 0.01, 0.005};
    for (double ratio : {3.0, 0.1})
        for (double dx : dxs) {
            const nlohmann::json disk = {{"type", "sphere"}, {"center", {0.5, 0.45}}, {"radius", 0.05}};
            AnyScene any = load_study(coupled_tank(dx, 1.0, 0.9, 1.0, disk, 1000 * ratio, 1e7), "added_mass.json");
            Simulation<double, 2>& sim = *std::get<LoadedScene<2>>(any).sim;
            const double exact = -9.81 * (ratio - 1) / (ratio + 1);  // upward positive
            const auto t0 = std::chrono::steady_clock::now();
            sim.advance_to(0.01);
            const double early = body_velocity(sim) / 0.01 / exact;
            sim.advance_to(0.02);
            const double late = body_velocity(sim) / 0.02 / exact;
            row("added_mass", ratio > 1 ? "heavy3" : "light0.1", dx, info_of(sim), sim.step_index(), seconds_since(t0),
                std::abs(late - 1), "accel_rel", "ratio_0.01s=" + std::to_string(early) + ";ratio_0.02s=" + std::to_string(late));
        }
}

void floating(bool quick) {
    const std::vector<double> dxs = quick ? std::vector<double>{0.04, 0.02} : std::vector<double>{0.04, 0.02, 0.01};
    const double ratio = 0.5, H = 0.2, bottom = 0.5 - ratio * H;
    for (double dx : dxs) {
        const nlohmann::json block = {{"type", "box"}, {"min", {0.4, bottom}}, {"max", {0.6, bottom + H}}};
        nlohmann::json scene = coupled_tank(dx, 1.0, 0.5, 0.8, block, 1000 * ratio, 2e5);
        scene["solver"]["dt_max"] = 1e-2;
        AnyScene any = load_study(scene, "floating.json");
        Simulation<double, 2>& sim = *std::get<LoadedScene<2>>(any).sim;
        const auto t0 = std::chrono::steady_clock::now();
        sim.advance_to(0.5);
        double sum = 0;
        for (int k = 1; k <= 5; ++k) sim.advance_to(0.5 + 0.1 * k), sum += test::draft_over_height(sim, dx, H);
        const double draft = sum / 5;
        row("floating", "apic", dx, info_of(sim), sim.step_index(), seconds_since(t0), std::abs(draft / ratio - 1),
            "draft_rel", "draft_over_height=" + std::to_string(draft));
    }
}

void gate(bool quick) {
    const std::vector<double> dxs = quick ? std::vector<double>{0.002} : std::vector<double>{0.002, 0.001};
    for (double dx : dxs) {
        std::vector<std::string> overrides = {"/dx=" + std::to_string(dx)};
        if (affine_float) overrides.push_back("/solver/affine_precision=float");
        AnyScene any = load_scene(std::string(MATPOINT_SOURCE_DIR) + "/scenes/elastic_gate_2d.json", overrides);
        Simulation<double, 2>& sim = *std::get<LoadedScene<2>>(any).sim;
        const auto& p = sim.particles();
        std::vector<std::int64_t> tip;  // ids of the gate's particles at its free end
        double bottom = 1e9;
        for (std::size_t i = 0; i < p.size(); ++i)
            if (p.body[i] == 1) bottom = std::min(bottom, p.x[i][1]);
        Vec<double, 2> start = Vec<double, 2>::Zero();
        for (std::size_t i = 0; i < p.size(); ++i)
            if (p.body[i] == 1 && p.x[i][1] < bottom + dx / 2) tip.push_back(p.id[i]), start += p.x[i];
        start /= double(tip.size());
        std::sort(tip.begin(), tip.end());
        const auto t0 = std::chrono::steady_clock::now();
        std::string series;
        double max_ux = 0, t_max = 0;
        for (int k = 1; k <= 40; ++k) {
            sim.advance_to(0.01 * k);
            Vec<double, 2> x = Vec<double, 2>::Zero();
            for (std::size_t i = 0; i < p.size(); ++i)
                if (std::binary_search(tip.begin(), tip.end(), p.id[i])) x += p.x[i];
            const Vec<double, 2> u = x / double(tip.size()) - start;
            if (u[0] > max_ux) max_ux = u[0], t_max = 0.01 * k;
            series += ";ux@" + std::to_string(10 * k) + "=" + std::to_string(u[0]) + ";uy@" + std::to_string(10 * k) + "=" +
                      std::to_string(u[1]);
        }
        row("gate", "apic", dx, info_of(sim), sim.step_index(), seconds_since(t0), std::nan(""), "no_reference",
            "max_ux=" + std::to_string(max_ux) + ";t_max=" + std::to_string(t_max) + series);
    }
}
