#include <string>
#include <vector>

#include "run_command.h"

int main(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    return matpoint::app::main_with_args(args);
}
