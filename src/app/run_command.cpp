#include "run_command.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>

#include <sys/resource.h>
#include <unistd.h>

#include <tbb/global_control.h>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/core/json_reader.h"
#include "matpoint/geometry/mesh.h"
#include "matpoint/io/checkpoint.h"
#include "matpoint/io/particle_cache.h"
#include "matpoint/io/stats_writer.h"
#include "matpoint/scene/scene_loader.h"

namespace matpoint::app {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_interrupted{false};
std::atomic<int> g_signal{0};

extern "C" void on_interrupt(int sig) {
    g_signal.store(sig);
    g_interrupted.store(true);  // lock-free atomics: async-signal-safe
}

/// SIGINT and SIGTERM set g_interrupted while a run writes frames; a second signal acts as
/// usual (SA_RESETHAND), so a stuck run can still be stopped.
struct InterruptGuard {
    struct sigaction old_int {}, old_term {};
    InterruptGuard() {
        g_interrupted.store(false);
        struct sigaction sa {};
        sa.sa_handler = on_interrupt;
        sigemptyset(&sa.sa_mask);
        sa.sa_flags = SA_RESETHAND;
        sigaction(SIGINT, &sa, &old_int);
        sigaction(SIGTERM, &sa, &old_term);
    }
    ~InterruptGuard() {
        sigaction(SIGINT, &old_int, nullptr);
        sigaction(SIGTERM, &old_term, nullptr);
    }
    InterruptGuard(const InterruptGuard&) = delete;
    InterruptGuard& operator=(const InterruptGuard&) = delete;
};


constexpr int max_retries = 4;  ///< --on-instability retry: halvings of dt per frame

constexpr const char* usage =
    "usage: matpoint COMMAND [options]   (matpoint COMMAND --help for each)\n"
    "  run SCENE.json [--out DIR] [--force] [--set /json/pointer=VALUE]... [--threads N] [--quiet]\n"
    "      [--on-instability stop|retry] [--checkpoint-every K] [--strict-solves]\n"
    "  resume DIR [--threads N]          continue a stopped or killed run from its checkpoint\n"
    "  validate SCENE.json [--set ...]   check everything without simulating\n"
    "  bench SCENE.json [--steps N] [--threads N]   throughput and time per stage\n"
    "  info CACHE.h5                     frames, particles, attributes, time span of a cache\n"
    "  materials                         the material library: model, density, wave speed, stable dt\n"
    "  mesh icosphere|torus|capsule|box OUT.obj   write a generated mesh\n"
    "  render DIR --out FOLDER [--frames A:B] [--color-by material|body|speed|J] [--camera ...] [--size WxH]\n"
    "      [--video FILE.mp4]          PNG pictures of a run's cache\n"
    "  export DIR --format ply|vtk|vdb|obj --out FOLDER [--frames A:B]   point clouds, ParaView series,\n"
    "      fluid level sets and surface meshes\n"
    "  version\n"
    "exit codes: 0 done, 1 internal error, 2 bad input, 3 simulation failed, 4 output not writable\n";

constexpr const char* run_help =
    "usage: matpoint run SCENE.json [--out DIR] [--force] [--set /json/pointer=VALUE]... [--threads N] [--quiet]\n"
    "                    [--on-instability stop|retry] [--checkpoint-every K] [--strict-solves]\n"
    "Simulates SCENE and writes DIR/particles.h5, particles.xdmf, stats.csv, scene.resolved.json\n"
    "(DIR defaults to out/<scene name>); a DIR holding an earlier run's output is only overwritten\n"
    "with --force. --set replaces the value at a JSON pointer before validation;\n"
    "VALUE is JSON, or a plain string where it is not valid JSON. --threads limits oneTBB's threads.\n"
    "--quiet: no progress. Exit codes: 0 done, 2 bad input, 3 simulation failed, 4 output not writable,\n"
    "130 interrupted (SIGINT/SIGTERM: the step in progress is finished and written as the last frame).\n"
    "Every step checks v, x, J (against the material's J_min/J_max), domain exits and the energy budget;\n"
    "--on-instability stop (default) exits 3 at the first failure, retry redoes the frame from its start\n"
    "with dt halved (up to 4 times; the smaller dt is kept), then stops. --checkpoint-every K writes\n"
    "DIR/checkpoint.h5 every K frames (default: every frame once the run is estimated to take over a\n"
    "minute; 0: never) for `matpoint resume DIR`. A linear solve (pressure, volume correction,\n"
    "viscosity) that stops at its iteration limit is logged once per frame with its residual and counted\n"
    "in stats.csv (solves_at_limit); --strict-solves makes it a failure (exit 3).\n";
constexpr const char* resume_help =
    "usage: matpoint resume DIR [--threads N] [--quiet] [--on-instability retry] [--checkpoint-every K]\n"
    "                           [--strict-solves]\n"
    "Continues the stopped, interrupted or killed run in DIR from its last checkpoint (DIR/checkpoint.h5,\n"
    "or from the start where none was written), with the scene and options it was started with; frames\n"
    "after the checkpoint are written again. The final frame is bit for bit the uninterrupted run's.\n";
constexpr const char* validate_help =
    "usage: matpoint validate SCENE.json [--set /json/pointer=VALUE]... [--advise ERROR [--results FILE]]\n"
    "Reads and checks the scene as run would, samples the bodies, and prints particles per body,\n"
    "the memory estimate, each material's stable dt, the estimated number of steps and the stages a\n"
    "step runs. Exit 0 or 2.\n"
    "--advise ERROR suggests dx and method for that error from the verification study of the scene's\n"
    "kind (FILE, default docs/verification/results.csv of scripts/verify): fluids use the dam break\n"
    "against Martin & Moyce (RMS surge-front error), solids the axial bar (RMS v_com error), a scene\n"
    "with both the finer of the two. Among the study's runs with error <= ERROR the one with the least\n"
    "wall time gives the method and dx; that dx is scaled by the scene's smallest body extent over the\n"
    "study's (0.1 m in both studies), as the errors depend on dx relative to the body's size.\n";
constexpr const char* bench_help =
    "usage: matpoint bench SCENE.json [--steps N] [--threads N] [--set /json/pointer=VALUE]...\n"
    "Runs N steps (default 100) after 3 warm-up steps and prints particle-steps per second for the\n"
    "whole step, ns per particle for each stage, grid blocks and peak memory per particle.\n";
constexpr const char* info_help =
    "usage: matpoint info CACHE.h5\nPrints the frames, particle count, attributes and time span of a cache.\n";
constexpr const char* materials_help =
    "usage: matpoint materials\nLists materials/*.json (or $MATPOINT_MATERIAL_PATH): model, density, wave speed and\n"
    "the stable explicit step at dx = 0.01 m with cfl 0.4.\n";
constexpr const char* mesh_help =
    "usage: matpoint mesh icosphere|torus|capsule|box OUT.obj\n"
    "Writes a closed triangle mesh of unit size (icosphere radius 0.5, torus radii 0.35/0.15, capsule\n"
    "radius 0.25 and length 1, unit box), centred at the origin; scale it in the scene.\n";

/// Progress on stderr: one self-updating line on a terminal, plain log lines otherwise.
struct Progress {
    bool tty = isatty(fileno(stderr)) != 0;
    /// simulated: frames simulated by this process (a resumed run starts later), for the ETA.
    void frame(int f, int frames, int simulated, double t, const StepSummary& s, double wall, double total_wall) const {
        const double eta = simulated > 0 ? total_wall / simulated * (frames - f) : 0;
        const double rate = wall > 0 ? double(s.steps) / wall : 0;
        if (tty) {
            const int width = 24, done = int(std::lround(double(width) * f / frames));
            std::fprintf(stderr, "\r  [%s%s] frame %d/%d  t = %.4f s  %.0f steps/s  ETA %.0f s   ",
                         std::string(std::size_t(done), '#').c_str(), std::string(std::size_t(width - done), '.').c_str(), f,
                         frames, t, rate, eta);
            if (f == frames) std::fputc('\n', stderr);
        } else {
            std::fprintf(stderr, "  frame %d/%d  t = %.4f s  %ld steps  dt %.3g..%.3g s  %.2f s  ETA %.0f s\n", f, frames, t,
                         s.steps, s.dt_min, s.dt_max, wall, eta);
        }
    }
};

/// The stats.csv row of a frame; ps: the projection's solves over the frame.
template <class T, int dim>
std::vector<double> stats_values(const Simulation<T, dim>& sim, const StepSummary& s, double wall, const ProjectionStats& ps) {
    const Totals<T, dim> t = sim.totals();
    std::vector<double> v = {double(sim.time()), double(s.steps), s.dt_min, s.dt_max, wall,
                             double(sim.particles().size()), t.mass};
    for (int a = 0; a < dim; ++a) v.push_back(t.momentum[a]);
    v.push_back(t.kinetic_energy);
    for (int a = 0; a < t.angular_momentum.size(); ++a) v.push_back(t.angular_momentum[a]);
    v.push_back(ps.pressure_iterations);
    v.push_back(ps.pressure_residual);
    v.push_back(ps.viscosity_iterations);
    v.push_back(sim.projection() ? sim.fluid_volume() : 0.0);
    v.push_back(ps.at_limit);
    return v;
}

/// DIR/run.json: how the run was started (for resume) and whether it finished. Written beside
/// and renamed.
void write_run_record(const fs::path& out, const RunOptions& o, const std::string& scene, bool finished) {
    nlohmann::json j = {{"format", "matpoint-run-1"},
                        {"scene", scene},
                        {"on_instability", o.retry ? "retry" : "stop"},
                        {"checkpoint_every", o.checkpoint_every},
                        {"strict_solves", o.strict_solves},
                        {"finished", finished}};
    const fs::path path = out / "run.json", tmp = out / "run.json.tmp";
    {
        std::ofstream f(tmp);
        f << j.dump(2) << "\n";
        f.flush();
        if (!f) throw IoError(tmp.string() + ": cannot write (disk full?)");
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) throw IoError(path.string() + ": cannot replace: " + ec.message());
}

/// The output of a run: the particle cache and stats.csv, new (with frame 0 written) or, for
/// first > 1, continued after frame first - 1.
struct RunOutput {
    std::unique_ptr<ParticleCacheWriter> cache;
    std::unique_ptr<StatsWriter> stats;
};

template <int dim, class T>
RunOutput open_run_output(const LoadedScene<dim, T>& scene, const fs::path& out, int first) {
    const Simulation<T, dim>& sim = *scene.sim;
    RunOutput o;
    if (first > 1) {
        o.cache = std::make_unique<ParticleCacheWriter>(out.string(), dim, first);
        o.stats = std::make_unique<StatsWriter>((out / "stats.csv").string(), dim, first);
        return o;
    }
    std::vector<std::string> material_names, body_names;
    for (const auto& m : sim.materials()) material_names.push_back(m.name);
    for (const auto& b : sim.bodies()) body_names.push_back(b.name);
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) throw IoError(out.string() + ": cannot create output folder: " + ec.message());
    fs::remove(checkpoint_path(out.string()), ec);  // an earlier run's (--force)
    {
        std::ofstream r(out / "scene.resolved.json");
        r << scene.info.resolved.dump(2) << "\n";
        if (!r) throw IoError((out / "scene.resolved.json").string() + ": cannot write");
    }
    o.cache = std::make_unique<ParticleCacheWriter>(out.string(), dim, double(sim.dx()), scene.info.resolved.dump(),
                                                    material_names, body_names);
    o.stats = std::make_unique<StatsWriter>((out / "stats.csv").string(), dim);
    o.cache->write_frame(0, make_frame_data(sim.particles(), 0.0));
    o.stats->write_row(0, stats_values(sim, StepSummary{}, 0.0, ProjectionStats{}));
    return o;
}

/// Steps to the end of frame f; with --on-instability retry a failed frame starts again from its
/// start with dt halved, up to max_retries times. Returns false (after printing why) when the run
/// has failed.
template <class T, int dim>
bool advance_frame(Simulation<T, dim>& sim, const RunOptions& o, int f, double t_frame, const fs::path& out, bool tty,
                   StepSummary& s) {
    std::optional<SimulationState<T, dim>> start;  // the frame's start state to roll back to
    if (o.retry) start = sim.state();
    for (int attempt = 0;; ++attempt) {
        try {
            s = sim.advance_to(T(t_frame), &g_interrupted);
            return true;
        } catch (const SimulationError& e) {
            if (!o.retry || attempt == max_retries) {
                std::fprintf(stderr, "%smatpoint: simulation failed: %s (frames 0..%d in %s are intact)\n",
                             !o.quiet && tty ? "\n" : "", e.what(), f - 1, out.string().c_str());
                return false;
            }
            sim.restore(*start);
            sim.set_dt_scale(sim.dt_scale() / T(2));
            std::fprintf(stderr, "matpoint: frame %d: %s; retry %d of %d from t = %s s with dt x %s\n", f, e.what(),
                         attempt + 1, max_retries, format_number(double(sim.time())).c_str(),
                         format_number(double(sim.dt_scale())).c_str());
        }
    }
}

/// The closing lines of a completed run: frames, particles, speed, the stages and the active grids.
template <class T, int dim>
void print_run_summary(const Simulation<T, dim>& sim, int frames, const fs::path& out, long total_steps, double total_wall) {
    const double rate = total_wall > 0 ? double(total_steps) * double(sim.particles().size()) / total_wall : 0;
    std::printf("matpoint: wrote %d frames of %zu particles to %s (particles.h5, particles.xdmf, stats.csv); "
                "%ld steps in %.2f s, %.3g particle-steps/s\n",
                frames + 1, sim.particles().size(), out.string().c_str(), total_steps, total_wall, rate);
    std::string active = std::to_string(sim.active_blocks()) + " grid blocks";
    if (sim.sequence() == StepSequence::projection) active = std::to_string(sim.active_cells()) + " MAC cells";
    else if (sim.sequence() == StepSequence::mpm_then_projection) active += ", " + std::to_string(sim.active_cells()) + " MAC cells";
    std::printf("  stages: %s\n  active at the end: %s\n", sim.stages().c_str(), active.c_str());
}

/// Simulates frames first..frames of a loaded scene into `out`; first > 1 continues a run whose
/// state sim already holds (resume).
template <int dim, class T>
int run_loaded(LoadedScene<dim, T>& scene, const RunOptions& o, const fs::path& out, int first) {
    Simulation<T, dim>& sim = *scene.sim;
    sim.set_strict_solves(o.strict_solves);
    RunOutput output = open_run_output(scene, out, first);
    write_run_record(out, o, scene.info.file, false);
    const double frame_dt = 1.0 / scene.info.frame_rate;
    const int frames = std::max(1, int(std::ceil(scene.info.end_time / frame_dt - 1e-9)));
    long total_steps = 0;
    double total_wall = 0;
    bool checkpoints = o.checkpoint_every > 0;
    Progress progress;
    if (!o.quiet)
        std::fprintf(stderr, "matpoint: %s, %dD, %zu particles, %d frames to t = %s s\n", scene.info.name.c_str(), dim,
                     sim.particles().size(), frames, format_number(scene.info.end_time).c_str());
    const InterruptGuard interrupts;  // SIGINT / SIGTERM: finish the step, write it, exit 130
    for (int f = first; f <= frames; ++f) {
        const auto t0 = std::chrono::steady_clock::now();
        StepSummary s;
        if (!advance_frame(sim, o, f, std::min(scene.info.end_time, f * frame_dt), out, progress.tty, s)) return 3;
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        total_steps += s.steps;
        total_wall += wall;
        const ProjectionStats solves = sim.take_projection_stats();
        if (solves.at_limit > 0)  // never silent: once per frame
            std::fprintf(stderr, "%smatpoint: frame %d: %d linear solve%s stopped at the iteration limit; first: %s\n",
                         !o.quiet && progress.tty ? "\n" : "", f, solves.at_limit, solves.at_limit > 1 ? "s" : "",
                         solves.limit_message().c_str());
        output.cache->write_frame(f, make_frame_data(sim.particles(), double(sim.time())));
        output.stats->write_row(f, stats_values(sim, s, wall, solves));
        if (g_interrupted.load()) {
            // The last frame holds the state where the step ended (its time is not a frame time);
            // resume goes back to the last checkpoint, which is at a frame time.
            std::fprintf(stderr, "\nmatpoint: interrupted by %s at step %ld, t = %s s: frames 0..%d in %s are intact\n",
                         g_signal.load() == SIGTERM ? "SIGTERM" : "SIGINT", sim.step_index(),
                         format_number(double(sim.time())).c_str(), f, out.string().c_str());
            return 130;
        }
        // Default: checkpoint every frame once the run is estimated to take more than a minute.
        if (o.checkpoint_every < 0 && !checkpoints) checkpoints = total_wall / (f - first + 1) * frames > 60.0;
        const int every = o.checkpoint_every > 0 ? o.checkpoint_every : 1;
        if (checkpoints && f < frames && f % every == 0) write_checkpoint(out.string(), f, sim.state());
        if (!o.quiet) progress.frame(f, frames, f - first + 1, double(sim.time()), s, wall, total_wall);
    }
    write_run_record(out, o, scene.info.file, true);
    std::error_code ec;
    fs::remove(checkpoint_path(out.string()), ec);  // the run is complete: nothing to resume
    print_run_summary(sim, frames, out, total_steps, total_wall);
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
        } else if (a == "--steps") {
            const std::string& v = value("--steps");
            char* end = nullptr;
            const long n = std::strtol(v.c_str(), &end, 10);
            if (!end || *end || n < 1) throw InputError("--steps: expected a positive integer, got " + v);
            o.steps = int(n);
        } else if (a == "--advise") {
            const std::string& v = value("--advise");
            char* end = nullptr;
            const double e = std::strtod(v.c_str(), &end);
            if (!end || *end || !(e > 0 && e < 10)) throw InputError("--advise: expected a target error in (0, 10), e.g. 0.03, got " + v);
            o.advise = e;
        } else if (a == "--results") {
            o.results = value("--results");
        } else if (a == "--quiet") {
            o.quiet = true;
        } else if (a == "--force") {
            o.force = true;
        } else if (a == "--strict-solves") {
            o.strict_solves = true;
        } else if (a == "--on-instability") {
            const std::string& v = value("--on-instability");
            if (v != "stop" && v != "retry") throw InputError("--on-instability: expected stop or retry, got " + v);
            o.retry = v == "retry";
        } else if (a == "--checkpoint-every") {
            const std::string& v = value("--checkpoint-every");
            char* end = nullptr;
            const long n = std::strtol(v.c_str(), &end, 10);
            if (!end || *end || n < 0 || n > 1000000)
                throw InputError("--checkpoint-every: expected a number of frames >= 0, got " + v);
            o.checkpoint_every = int(n);
        } else if (a == "--help" || a == "-h") {
            o.help = true;
        } else if (!a.empty() && a[0] == '-') {
            throw InputError("unknown option " + a);
        } else if (o.scene.empty()) {
            o.scene = a;
        } else {
            throw InputError("unexpected argument " + a);
        }
    }
    if (o.scene.empty() && !o.help) throw InputError("missing SCENE.json");
    return 0;
}

}  // namespace

std::shared_ptr<void> thread_limit(int threads) {
    if (threads <= 0) return nullptr;
    return std::make_shared<tbb::global_control>(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
}

int run_scene(const RunOptions& o) {
    const auto threads = thread_limit(o.threads);
    AnyScene scene = load_scene(o.scene, o.overrides);
    return std::visit(
        [&](auto& s) {
            const fs::path out = o.out.empty() ? fs::path("out") / s.info.name : fs::path(o.out);
            if (!o.force)
                for (const char* name : {"particles.h5", "particles.xdmf", "stats.csv", "scene.resolved.json", "run.json",
                                         "checkpoint.h5"}) {
                    std::error_code ec;
                    if (fs::exists(out / name, ec))
                        throw InputError(out.string() + ": holds the output of an earlier run (" + name +
                                         "); pass --force to overwrite it, or `matpoint resume " +
                                         out.string() + "` to continue it");
                }
            return run_loaded(s, o, out, 1);
        },
        scene);
}

int resume_run(const std::string& dir, const RunOptions& cli) {
    const fs::path out(dir);
    const fs::path record_path = out / "run.json";
    std::ifstream in(record_path);
    if (!in) throw InputError(dir + ": not a matpoint run folder (no run.json)");
    nlohmann::json record = nlohmann::json::parse(in, nullptr, false);
    if (record.is_discarded() || !record.is_object() || record.value("format", "") != "matpoint-run-1")
        throw InputError(record_path.string() + ": not a matpoint run record");
    // The first run's options, unless given again here (e.g. `--on-instability retry` to get past
    // the blow-up that stopped it).
    RunOptions o = cli;
    o.retry = cli.retry || record.value("on_instability", "stop") == "retry";
    o.strict_solves = cli.strict_solves || record.value("strict_solves", false);
    if (cli.checkpoint_every < 0) o.checkpoint_every = record.value("checkpoint_every", -1);
    if (record.value("finished", false)) {
        std::printf("matpoint: %s: the run is complete; nothing to resume\n", dir.c_str());
        return 0;
    }
    const auto threads = thread_limit(o.threads);
    // The resolved scene holds every default, material and absolute mesh path of the first run.
    AnyScene scene = load_scene((out / "scene.resolved.json").string());
    return std::visit(
        [&](auto& s) {
            auto& sim = *s.sim;
            using Sim = std::decay_t<decltype(sim)>;
            s.info.file = record.value("scene", s.info.file);
            int frame = 0;
            if (fs::exists(checkpoint_path(dir))) {
                SimulationState<typename Sim::scalar, Sim::dimension> state;
                read_checkpoint(dir, frame, state);
                if (state.particles.size() != sim.particles().size())
                    throw IoError(checkpoint_path(dir) + ": holds " + std::to_string(state.particles.size()) +
                                  " particles, the scene " + std::to_string(sim.particles().size()));
                sim.restore(state);
            }
            if (!o.quiet)
                std::fprintf(stderr, "matpoint: resuming %s from frame %d (t = %s s, step %ld)%s\n", dir.c_str(), frame,
                             format_number(double(sim.time())).c_str(), sim.step_index(),
                             frame == 0 ? ": no checkpoint, from the start" : "");
            return run_loaded(s, o, out, frame + 1);
        },
        scene);
}

/// The grids of the first step, built for real (their size, not a guess): one P2G of the MPM
/// bodies, the MAC cells around the projection fluid. Returns bytes and "N blocks M MiB".
template <class T, int dim>
std::pair<double, std::string> first_grid_size(Simulation<T, dim>& sim) {
    double bytes = 0;
    std::string text;
    if (sim.mpm()) {
        sim.transfer_to_grid(0.0);
        bytes = double(sim.grid().node_count()) * double(grid_bytes_per_node<T, dim>());
        text = std::to_string(sim.grid().block_count()) + " blocks " + format_number(bytes / 1048576.0) + " MiB";
    }
    if (sim.projection_solver()) {
        MacGrid<T, dim> mac(sim.domain().min, sim.domain().max, sim.dx());
        std::vector<Vec<T, dim>> xs;
        const MaterialMask& fluid = sim.projection_solver()->materials_owned();
        for (std::size_t i = 0; i < sim.particles().size(); ++i)
            if (fluid.contains(sim.particles().material[i])) xs.push_back(sim.particles().x[i]);
        dispatch_kernel(sim.plan().kernel, [&](auto kernel) { mac.rebuild(xs, decltype(kernel)::support); });
        const double mac_bytes = double(mac.size()) * double(mac_bytes_per_cell<T, dim>());
        bytes += mac_bytes;
        text += (text.empty() ? "" : ", ") + std::to_string(mac.size()) + " MAC cells " + format_number(mac_bytes / 1048576.0) + " MiB";
    }
    return {bytes, text};
}

int validate_scene(const RunOptions& o) {
    AnyScene scene = load_scene(o.scene, o.overrides);
    std::visit(
        [&](auto& s) {
            auto& sim = *s.sim;
            constexpr int dim = std::decay_t<decltype(sim)>::dimension;
            using T = typename std::decay_t<decltype(sim)>::scalar;
            const auto& p = sim.particles();
            std::printf("%s: valid %dD scene \"%s\": %zu particles, %zu bodies, %zu colliders, dx = %s m\n",
                        o.scene.c_str(), dim, s.info.name.c_str(), p.size(), sim.bodies().size(),
                        sim.colliders().size(), format_number(sim.dx()).c_str());
            std::vector<std::size_t> per_body(sim.bodies().size(), 0);
            std::vector<double> mass(sim.bodies().size(), 0);
            for (std::size_t i = 0; i < p.size(); ++i) ++per_body[std::size_t(p.body[i])], mass[std::size_t(p.body[i])] += p.m[i];
            for (std::size_t b = 0; b < per_body.size(); ++b) {
                const auto& m = sim.materials()[std::size_t(sim.bodies()[b].material)];
                std::printf("  body %-12s %9zu particles, %s kg, material %s (%s)\n", sim.bodies()[b].name.c_str(),
                            per_body[b], format_number(mass[b]).c_str(), m.name.c_str(), m.model_name());
            }
            for (const auto& m : sim.materials())
                std::printf("  material %-12s stable dt %s s (wave speed %s m/s)\n", m.name.c_str(),
                            format_number(m.stable_dt(sim.dx(), sim.solver().cfl)).c_str(),
                            format_number(m.wave_speed()).c_str());
            const double particle_bytes = double(p.size()) * double(particle_bytes_per_particle<T, dim>(sim.stores_F(), sim.stores_C()));
            const auto [grid_bytes, grid_text] = first_grid_size(sim);
            const double dt = sim.next_dt(s.info.end_time);
            std::printf("  memory about %s MiB (particles %s MiB = %zu bytes each, grid %s)\n",
                        format_number((particle_bytes + grid_bytes) / 1048576.0).c_str(),
                        format_number(particle_bytes / 1048576.0).c_str(),
                        particle_bytes_per_particle<T, dim>(sim.stores_F(), sim.stores_C()), grid_text.c_str());
            std::printf("  first dt %s s: about %s steps to t = %s s (more if the flow speeds up), %d frames\n",
                        format_number(dt).c_str(), format_number(std::ceil(s.info.end_time / dt)).c_str(),
                        format_number(s.info.end_time).c_str(),
                        int(std::ceil(s.info.end_time * s.info.frame_rate - 1e-9)));
            std::printf("  stages: %s\n", sim.stages().c_str());
            if (o.advise > 0) {
                AdviceRequest q;
                q.target = o.advise;
                q.results = o.results.empty() ? std::string(MATPOINT_VERIFICATION_RESULTS) : o.results;
                q.dx = double(sim.dx());
                q.dim = dim;
                q.particles = p.size();
                // Per body: its model's kind and the smallest side of its particles' bounding box.
                const std::size_t nb = sim.bodies().size();
                std::vector<Vec<double, dim>> lo(nb, Vec<double, dim>::Constant(1e300)), hi(nb, Vec<double, dim>::Constant(-1e300));
                for (std::size_t i = 0; i < p.size(); ++i) {
                    const std::size_t b = std::size_t(p.body[i]);
                    lo[b] = lo[b].cwiseMin(p.x[i].template cast<double>());
                    hi[b] = hi[b].cwiseMax(p.x[i].template cast<double>());
                }
                q.feature = 1e300;
                for (std::size_t b = 0; b < nb; ++b) {
                    const std::string model = sim.materials()[std::size_t(sim.bodies()[b].material)].model_name();
                    const bool fluid = model == "volumetric_fluid" || model == "incompressible_fluid";
                    (fluid ? q.fluid : q.solid) = true;
                    if (hi[b][0] >= lo[b][0]) q.feature = std::min(q.feature, (hi[b] - lo[b]).minCoeff() + q.dx / 2);
                }
                advise(q);
            }
        },
        scene);
    return 0;
}

int bench_scene(const RunOptions& o) {
    const auto threads = thread_limit(o.threads);
    AnyScene scene = load_scene(o.scene, o.overrides);
    std::visit(
        [&](auto& s) {
            auto& sim = *s.sim;
            constexpr int dim = std::decay_t<decltype(sim)>::dimension;
            using T = typename std::decay_t<decltype(sim)>::scalar;
            const T far = T(1e30);
            for (int k = 0; k < 3; ++k) sim.advance_one_step(sim.next_dt(far));  // warm-up: caches, allocations
            sim.reset_stage_times();
            const std::size_t reorders0 = sim.mpm() ? sim.grid().reorder_count() : 0;
            const auto t0 = std::chrono::steady_clock::now();
            for (int k = 0; k < o.steps; ++k) sim.advance_one_step(sim.next_dt(far));
            const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            const double n = double(sim.particles().size());
            const StageTimes& t = sim.stage_times();
            const double per = 1e9 / (n * o.steps);  // s -> ns per particle-step
            struct rusage ru;
            getrusage(RUSAGE_SELF, &ru);
            std::printf("%s: %zu particles, %zu grid blocks, %zu MAC cells, %d steps, %d threads\n", o.scene.c_str(),
                        sim.particles().size(), sim.active_blocks(), sim.active_cells(), o.steps,
                        int(tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
            std::printf("  %.3g particle-steps/s (%.1f ns per particle-step); particles reordered on %zu of %d steps\n",
                        n * o.steps / wall, wall * per, (sim.mpm() ? sim.grid().reorder_count() : 0) - reorders0, o.steps);
            std::printf("  ns per particle: sort %.1f, p2g (with stress) %.1f, grid update %.1f, g2p %.1f, particle update %.1f\n",
                        t.sort * per, t.p2g * per, t.grid * per, t.g2p * per, t.particles * per);
            long pages = 0, resident = 0;
            if (FILE* f = std::fopen("/proc/self/statm", "r")) {
                if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
                std::fclose(f);
            }
            const double rss = double(resident) * double(sysconf(_SC_PAGE_SIZE));
            const std::size_t nodes = sim.mpm() ? sim.grid().node_count() : 0;
            const double grid_bytes = double(nodes * grid_bytes_per_node<T, dim>() + sim.active_cells() * mac_bytes_per_cell<T, dim>());
            std::printf("  memory: particles %zu bytes each, grid %.0f bytes per particle (%zu nodes, %zu MAC cells); process "
                        "resident %.1f MiB (%.0f bytes per particle), peak %.1f MiB\n",
                        particle_bytes_per_particle<T, dim>(sim.stores_F(), sim.stores_C()), grid_bytes / n, nodes,
                        sim.active_cells(),
                        rss / 1048576.0, rss / n, double(ru.ru_maxrss) / 1024.0);
        },
        scene);
    return 0;
}

int cache_info(const std::string& path) {
    const CacheInfo c = read_cache_info(path);
    std::printf("%s: %dD cache, %d frames, %zu particles, t = %s .. %s s, dx = %s m\n", path.c_str(), c.dim, c.frames,
                c.particles, format_number(c.t_first).c_str(), format_number(c.t_last).c_str(),
                format_number(c.dx).c_str());
    std::string names;
    for (const auto& n : c.materials) names += (names.empty() ? "" : ", ") + n;
    std::printf("  materials: %s\n  datasets per frame: %s\n", names.c_str(), c.datasets.c_str());
    return 0;
}

int list_materials() {
    const fs::path dir = material_search_dir();
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.path().extension() == ".json") files.push_back(e.path());
    if (ec) throw InputError(dir.string() + ": cannot list materials: " + ec.message());
    std::sort(files.begin(), files.end());
    std::printf("materials in %s (stable dt at dx = 0.01 m, cfl 0.4):\n", dir.string().c_str());
    std::printf("  %-14s %-20s %10s %12s %12s\n", "name", "model", "density", "wave speed", "stable dt");
    for (const fs::path& f : files) {
        std::ifstream in(f);
        nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
        if (j.is_discarded()) throw InputError(f.string() + ": invalid JSON");
        JsonReader r(j, f.string());
        const Material<double, 3> m = read_material<double, 3>(r, f.stem().string());
        const double dt = m.stable_dt(0.01, 0.4);
        std::printf("  %-14s %-20s %10s %10s m/s %10s s\n", m.name.c_str(), m.model_name(),
                    format_number(m.density).c_str(), format_number(m.wave_speed()).c_str(),
                    format_number(dt).c_str());
    }
    return 0;
}

int write_mesh(const std::string& kind, const std::string& path) {
    TriangleMesh m;
    if (kind == "icosphere")
        m = make_icosphere(0.5, 4);
    else if (kind == "torus")
        m = make_torus(0.35, 0.15, 96, 48);
    else if (kind == "capsule")
        m = make_capsule(0.25, 0.25, 48);
    else if (kind == "box")
        m = make_box_mesh(Vec<double, 3>::Constant(-0.5), Vec<double, 3>::Constant(0.5));
    else
        throw InputError("mesh: unknown kind \"" + kind + "\" (known: icosphere, torus, capsule, box)");
    try {
        write_obj(m, path, "matpoint mesh " + kind + ": " + std::to_string(m.vertices.size()) + " vertices, " +
                               std::to_string(m.faces.size()) + " triangles, closed");
    } catch (const MeshError& e) {
        throw IoError(e.what());
    }
    std::printf("%s: %s, %zu vertices, %zu triangles\n", path.c_str(), kind.c_str(), m.vertices.size(), m.faces.size());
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
        const bool help = args.size() > 1 && (args[1] == "--help" || args[1] == "-h");
        auto show = [](const char* text) {
            std::fputs(text, stdout);
            return 0;
        };
        RunOptions o;
        if (args[0] == "run") {
            if (help) return show(run_help);
            parse_run_options(args, 1, o);
            return run_scene(o);
        }
        if (args[0] == "resume") {
            if (help) return show(resume_help);
            if (args.size() < 2) throw InputError("resume: expected the run's folder DIR");
            parse_run_options(args, 1, o);
            return resume_run(o.scene, o);
        }
        if (args[0] == "validate") {
            if (help) return show(validate_help);
            parse_run_options(args, 1, o);
            return validate_scene(o);
        }
        if (args[0] == "bench") {
            if (help) return show(bench_help);
            parse_run_options(args, 1, o);
            return bench_scene(o);
        }
        if (args[0] == "info") {
            if (help) return show(info_help);
            if (args.size() != 2) throw InputError("info: expected one CACHE.h5");
            return cache_info(args[1]);
        }
        if (args[0] == "materials") {
            if (help) return show(materials_help);
            return list_materials();
        }
        if (args[0] == "mesh") {
            if (help) return show(mesh_help);
            if (args.size() != 3) throw InputError("mesh: expected KIND OUT.obj");
            return write_mesh(args[1], args[2]);
        }
        if (args[0] == "render") {
            if (help) return show(render_help);
            return render_command({args.begin() + 1, args.end()});
        }
        if (args[0] == "export") {
            if (help) return show(export_help);
            return export_command({args.begin() + 1, args.end()});
        }
        throw InputError("unknown command \"" + args[0] +
                         "\" (known: run, resume, validate, bench, info, materials, mesh, render, export, help, version)");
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
