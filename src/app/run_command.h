#pragma once
/// The `matpoint` subcommands (command_line.cpp: options and dispatch; run_command.cpp: run and
/// resume; scene_commands.cpp: validate, bench, info, materials, mesh; output_commands.cpp: render
/// and export; advise.cpp). Each returns the process exit code:
/// 0 done, 2 bad input, 3 the simulation failed, 4 output could not be written.
#include <memory>
#include <string>
#include <vector>

#include "matpoint/core/errors.h"
#include "matpoint/distributed/communicator.h"
#include "matpoint/scene/scene_loader.h"

namespace matpoint::app {

struct RunOptions {
    std::string scene;  ///< the scene file (with scene_data: the name its messages use)
    /// The scene itself, where it is not read from a file (the Python module's dicts; null: read `scene`).
    nlohmann::json scene_data;
    /// Where a failed run (exit 3) leaves the reason it printed (the Python module raises it), if not null.
    std::string* failure = nullptr;
    std::string out;  ///< empty: out/<scene name>
    std::vector<std::string> overrides;
    int threads = 0;  ///< 0: all cores
    bool quiet = false;
    bool force = false;  ///< run: overwrite the output of an earlier run in DIR
    bool retry = false;
    bool strict_solves = false;  ///< --strict-solves: a linear solve stopped at its iteration limit fails the run (exit 3)  ///< --on-instability retry: redo a failed frame with dt halved, up to 4 times
    int checkpoint_every = -1;  ///< frames between checkpoints; 0 never; -1 every frame once a run is estimated > 60 s
    bool help = false;
    int steps = 100;  ///< bench
    double advise = 0;    ///< validate --advise ERROR: > 0 asks for dx and method
    std::string results;  ///< validate --results FILE (default: the source tree's docs/verification/results.csv)
};

/// What validate --advise knows of the scene (advise.cpp).
struct AdviceRequest {
    double target = 0;
    std::string results;
    bool fluid = false, solid = false;  ///< the scene has fluid / solid bodies
    double feature = 0;                 ///< smallest body extent [m]
    double dx = 0;
    int dim = 2;
    std::size_t particles = 0;
};
/// Prints dx and method reaching `target` on the verification study of the scene's kind.
void advise(const AdviceRequest& q);

/// Refuses (InputError naming `file` and the body) a scene the job cannot run on its ranks: under
/// mpirun, the bodies the distributed step does not cover yet (Simulation::distribution_refusal).
void check_distributable(const AnyScene& scene, const std::string& file);

/// --threads N: limits oneTBB's parallelism while the returned handle lives (N <= 0: all cores).
std::shared_ptr<void> thread_limit(int threads);

/// Runs f on rank 0 alone (all of it in a single process) and tells every rank how it went: rank 0
/// rethrows what f threw (main says why, once), the other ranks return its exit code; 0: done.
template <class F>
inline int on_root(Communicator& comm, F&& f) {
    if (!comm.distributed()) {
        f();
        return 0;
    }
    if (!comm.root()) return comm.broadcast(0);
    try {
        f();
    } catch (const InputError&) {
        comm.broadcast(2);
        throw;
    } catch (const SimulationError&) {
        comm.broadcast(3);
        throw;
    } catch (const IoError&) {
        comm.broadcast(4);
        throw;
    } catch (...) {
        comm.broadcast(1);
        throw;
    }
    comm.broadcast(0);
    return 0;
}

int run_scene(const RunOptions& o);
/// `matpoint resume DIR`: continues the run in DIR from its checkpoint (or from the start).
int resume_run(const std::string& dir, const RunOptions& o);
int validate_scene(const RunOptions& o);
int cache_info(const std::string& path);
int bench_scene(const RunOptions& o);
int list_materials();
int write_mesh(const std::string& kind, const std::string& path);
/// `matpoint render DIR ...` and `matpoint export DIR ...` (output_commands.cpp); args after the command.
int render_command(const std::vector<std::string>& args);
int export_command(const std::vector<std::string>& args);
extern const char* const render_help;
extern const char* const export_help;
/// Parses argv (after the program name) and runs the subcommand.
int main_with_args(const std::vector<std::string>& args);

}  // namespace matpoint::app
