// Test runner: Catch2 with an extra --threads N option (oneTBB parallelism for the whole run).
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include <memory>

#include <tbb/global_control.h>

int main(int argc, char* argv[]) {
    Catch::Session session;
    int threads = 0;
    using namespace Catch::clara;
    session.cli(session.cli() | Opt(threads, "threads")["--threads"]("number of oneTBB threads (default: all cores)"));
    if (const int rc = session.applyCommandLine(argc, argv)) return rc;
    std::unique_ptr<tbb::global_control> control;
    if (threads > 0)
        control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
    return session.run();
}
