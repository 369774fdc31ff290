#include "run_command.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include <tbb/global_control.h>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/io/particle_cache.h"
#include "matpoint/io/stats_writer.h"
#include "matpoint/scene/scene_loader.h"

namespace matpoint::app {

namespace fs = std::filesystem;

namespace {

constexpr const char* usage =
    "usage: matpoint run SCENE.json [--out DIR] [--set /json/pointer=VALUE]... [--threads N] [--quiet]\n"
    "       matpoint validate SCENE.json [--set /json/pointer=VALUE]...\n"
    "       matpoint help | version\n"
    "exit codes: 0 done, 2 bad input, 3 simulation failed, 4 output not writable\n";

template <int dim>
std::vector<double> stats_values(const Simulation<double, dim>& sim, const StepSummary& s, double wall) {
    const Totals<double, dim> t = sim.totals();
    std::vector<double> v = {double(sim.time()), double(s.steps), s.dt_min, s.dt_max, wall,
                             double(sim.particles().size()), t.mass};
    for (int a = 0; a < dim; ++a) v.push_back(t.momentum[a]);
    v.push_back(t.kinetic_energy);
    for (int a = 0; a < t.angular_momentum.size(); ++a) v.push_back(t.angular_momentum[a]);
    return v;
}

template <int dim>
int run_loaded(LoadedScene<dim>& scene, const RunOptions& o, const fs::path& out) {
    Simulation<double, dim>& sim = *scene.sim;
    std::vector<std::string> material_names;
    for (const auto& m : sim.materials()) material_names.push_back(m.name);

    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw IoError(out.string() + ": cannot create output folder: " + ec.message());
    {
        std::ofstream r(out / "scene.resolved.json");
        r << scene.info.resolved.dump(2) << "\n";
        if (!r) throw IoError((out / "scene.resolved.json").string() + ": cannot write");
    }
    ParticleCacheWriter cache(out.string(), dim, sim.dx(), scene.info.resolved.dump(), material_names);
    StatsWriter stats((out / "stats.csv").string(), dim);

    cache.write_frame(0, make_frame_data(sim.particles(), 0.0));
    stats.write_row(0, stats_values(sim, StepSummary{}, 0.0));

    const double frame_dt = 1.0 / scene.info.frame_rate;
    const int frames = std::max(1, int(std::ceil(scene.info.end_time / frame_dt - 1e-9)));
    long total_steps = 0;
    double total_wall = 0;
    if (!o.quiet)
        std::fprintf(stderr, "matpoint: %s, %dD, %zu particles, %d frames to t = %s s\n", scene.info.name.c_str(), dim,
                     sim.particles().size(), frames, format_number(scene.info.end_time).c_str());
    for (int f = 1; f <= frames; ++f) {
        const double t_frame = std::min(scene.info.end_time, f * frame_dt);
        const auto t0 = std::chrono::steady_clock::now();
        StepSummary s;
        try {
            s = sim.advance_to(t_frame);
        } catch (const SimulationError& e) {
            std::fprintf(stderr, "matpoint: simulation failed: %s (frames 0..%d in %s are intact)\n", e.what(), f - 1,
                         out.string().c_str());
            return 3;
        }
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        total_steps += s.steps;
        total_wall += wall;
        cache.write_frame(f, make_frame_data(sim.particles(), double(sim.time())));
        stats.write_row(f, stats_values(sim, s, wall));
        if (!o.quiet)
            std::fprintf(stderr, "  frame %d/%d  t = %.4f s  %ld steps  dt %.3g..%.3g s  %.2f s\n", f, frames,
                         double(sim.time()), s.steps, s.dt_min, s.dt_max, wall);
    }
    const double rate = total_wall > 0 ? double(total_steps) * double(sim.particles().size()) / total_wall : 0;
    std::printf("matpoint: wrote %d frames of %zu particles to %s (particles.h5, particles.xdmf, stats.csv); "
                "%ld steps in %.2f s, %.3g particle-steps/s\n",
                frames + 1, sim.particles().size(), out.string().c_str(), total_steps, total_wall, rate);
    return 0;
}

int parse_run_options(const std::vector<std::string>& args, std::size_t first, RunOptions& o) {
    for (std::size_t i = first; i < args.size(); ++i) {
        const std::string& a = args[i];
        auto value = [&](const char* flag) -> const std::string& {
            if (i + 1 >= args.size()) throw InputError(std::string(flag) + ": missing value");
            return args[++i];
        };
        if (a == "--out") {
            o.out = value("--out");
        } else if (a == "--set") {
            o.overrides.push_back(value("--set"));
        } else if (a.rfind("--set=", 0) == 0) {
            o.overrides.push_back(a.substr(6));
        } else if (a == "--threads") {
            const std::string& v = value("--threads");
            char* end = nullptr;
            const long n = std::strtol(v.c_str(), &end, 10);
            if (!end || *end || n < 1 || n > 4096) throw InputError("--threads: expected a positive integer, got " + v);
            o.threads = int(n);
        } else if (a == "--quiet") {
            o.quiet = true;
        } else if (!a.empty() && a[0] == '-') {
            throw InputError("unknown option " + a);
        } else if (o.scene.empty()) {
            o.scene = a;
        } else {
            throw InputError("unexpected argument " + a);
        }
    }
    if (o.scene.empty()) throw InputError("missing SCENE.json");
    return 0;
}

}  // namespace

int run_scene(const RunOptions& o) {
    std::unique_ptr<tbb::global_control> threads;
    if (o.threads > 0)
        threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, o.threads);
    AnyScene scene = load_scene(o.scene, o.overrides);
    return std::visit(
        [&](auto& s) {
            const fs::path out = o.out.empty() ? fs::path("out") / s.info.name : fs::path(o.out);
            return run_loaded(s, o, out);
        },
        scene);
}

int validate_scene(const RunOptions& o) {
    AnyScene scene = load_scene(o.scene, o.overrides);
    std::visit(
        [&](auto& s) {
            const auto& sim = *s.sim;
            std::printf("%s: valid %dD scene \"%s\": %zu particles, %zu bodies, %zu materials, dx = %s m, first dt = %s s\n",
                        o.scene.c_str(), s.info.dim, s.info.name.c_str(), sim.particles().size(), sim.bodies().size(),
                        sim.materials().size(), format_number(sim.dx()).c_str(),
                        format_number(sim.next_dt(s.info.end_time)).c_str());
            for (const auto& m : sim.materials())
                std::printf("  material %s: %s, density %s kg/m^3, stable dt %s s\n", m.name.c_str(), m.model_name(),
                            format_number(m.density).c_str(),
                            format_number(m.stable_dt(sim.dx(), sim.solver().cfl)).c_str());
        },
        scene);
    return 0;
}

int main_with_args(const std::vector<std::string>& args) {
    try {
        if (args.empty() || args[0] == "help" || args[0] == "--help" || args[0] == "-h") {
            std::fputs(usage, args.empty() ? stderr : stdout);
            return args.empty() ? 2 : 0;
        }
        if (args[0] == "version" || args[0] == "--version") {
            std::printf("matpoint 0.1.0\n");
            return 0;
        }
        RunOptions o;
        if (args[0] == "run") {
            parse_run_options(args, 1, o);
            return run_scene(o);
        }
        if (args[0] == "validate") {
            parse_run_options(args, 1, o);
            return validate_scene(o);
        }
        throw InputError("unknown command \"" + args[0] + "\" (known: run, validate, help, version)");
    } catch (const InputError& e) {
        std::fprintf(stderr, "matpoint: error: %s\n", e.what());
        return 2;
    } catch (const SimulationError& e) {
        std::fprintf(stderr, "matpoint: simulation failed: %s\n", e.what());
        return 3;
    } catch (const IoError& e) {
        std::fprintf(stderr, "matpoint: output error: %s\n", e.what());
        return 4;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "matpoint: internal error: %s\n", e.what());
        return 1;
    }
}

}  // namespace matpoint::app
