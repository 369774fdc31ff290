#include <csignal>
#include <string>
#include <vector>

#include "run_command.h"

int main(int argc, char** argv) {
    // Past a file-size limit, writes must fail (EFBIG) and be reported, not kill the process.
    std::signal(SIGXFSZ, SIG_IGN);
    std::vector<std::string> args(argv + 1, argv + argc);
    return matpoint::app::main_with_args(args);
}
