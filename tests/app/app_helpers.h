#pragma once
// Running the matpoint executable from the tests (shared by the tests/app files).
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace matpoint::test {

/// Runs `matpoint ARGS` through the shell; returns its exit code, stderr into *err, stdout into *out.
inline int run_matpoint(const std::string& args, std::string* err = nullptr, std::string* out = nullptr) {
    // One log per call and process: ctest runs the cases in parallel.
    static int calls = 0;
    const std::filesystem::path log = std::filesystem::temp_directory_path() /
                                      ("matpoint_test_stderr_" + std::to_string(getpid()) + "_" + std::to_string(++calls) + ".txt");
    const std::string out_log = log.string() + ".out";
    const std::string cmd = std::string(MATPOINT_BINARY) + " " + args + " 2> " + log.string() + " > " + out_log;
    const int status = std::system(cmd.c_str());
    auto slurp = [](const std::string& path) {
        std::ifstream in(path);
        std::stringstream s;
        s << in.rdbuf();
        return s.str();
    };
    if (err) *err = slurp(log.string());
    if (out) *out = slurp(out_log);
    std::filesystem::remove(out_log);
    return WEXITSTATUS(status);
}

inline std::filesystem::path write_scene(const std::string& name, const std::string& text) {
    const std::filesystem::path p = std::filesystem::temp_directory_path() / name;
    std::ofstream(p) << text;
    return p;
}

inline std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

/// A small 2D scene: a water box and a jelly disc, three frames (t = 0, 0.05, 0.1 s).
inline const char* small_scene = R"({
  "dim": 2, "domain": {"min": [0, 0], "max": [0.5, 0.5]}, "dx": 0.025, "gravity": [0, -9.81],
  "end_time": 0.1, "frame_rate": 20,
  "bodies": [{"name": "water", "material": "water_fast", "shape": {"type": "box", "min": [0, 0], "max": [0.2, 0.2]}},
             {"name": "jelly", "material": "jelly", "shape": {"type": "sphere", "center": [0.35, 0.3], "radius": 0.06}}]
})";

}  // namespace matpoint::test
