#include "matpoint/io/cache_scene.h"

#include <hdf5.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "matpoint/core/errors.h"
#include "matpoint/io/hdf5_util.h"
#include "matpoint/io/particle_cache.h"

namespace matpoint {

using namespace h5;

namespace {

/// Reads `key` of j as `n` numbers into out; leaves out alone where it is absent or malformed
/// (the cache was written by matpoint from a validated scene, so this is only a fallback).
void read_vec(const nlohmann::json& j, const char* key, int n, std::array<double, 3>& out) {
    if (!j.is_object() || !j.contains(key) || !j[key].is_array() || int(j[key].size()) != n) return;
    for (int a = 0; a < n; ++a)
        if (j[key][std::size_t(a)].is_number()) out[std::size_t(a)] = j[key][std::size_t(a)].get<double>();
}

}  // namespace

CacheScene read_cache_scene(const std::string& dir_or_file) {
    CacheScene s;
    s.path = std::filesystem::is_directory(dir_or_file) ? (std::filesystem::path(dir_or_file) / "particles.h5").string()
                                                        : dir_or_file;
    if (!std::filesystem::exists(s.path)) throw IoError(s.path + ": no particle cache (run `matpoint run` first)");
    s.frames = frame_count(s.path);
    if (s.frames == 0) throw IoError(s.path + ": holds no complete frame");
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    H5Handle file(H5Fopen(s.path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (file < 0) throw IoError(s.path + ": cannot open");
    s.dim = read_scalar_attribute<int>(file, "dim", H5T_NATIVE_INT, s.path);
    if (s.dim != 2 && s.dim != 3) throw IoError(s.path + ": dim = " + std::to_string(s.dim) + " (expected 2 or 3)");
    s.dx = read_scalar_attribute<double>(file, "dx", H5T_NATIVE_DOUBLE, s.path);
    const std::vector<std::string> names = read_string_array_attribute(file, "materials", s.path);
    s.bodies = read_string_array_attribute(file, "bodies", s.path);
    for (const auto& n : names) s.materials.push_back({n, "", 0});

    const std::string text = H5Aexists(file, "scene") > 0 ? read_string_attribute(file, "scene", s.path) : "";
    const nlohmann::json scene = nlohmann::json::parse(text, nullptr, false);
    if (scene.is_object()) {
        if (scene.contains("frame_rate") && scene["frame_rate"].is_number())
            s.frame_rate = scene["frame_rate"].get<double>();
        if (scene.contains("domain")) {
            read_vec(scene["domain"], "min", s.dim, s.lo);
            read_vec(scene["domain"], "max", s.dim, s.hi);
        }
        std::array<double, 3> g{0, 0, 0};
        read_vec(scene, "gravity", s.dim, g);
        const double gn = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        if (gn > 0) s.up = {-g[0] / gn, -g[1] / gn, -g[2] / gn};
        // Model and density per material name, from the bodies' resolved materials.
        if (scene.contains("bodies") && scene["bodies"].is_array())
            for (const auto& b : scene["bodies"]) {
                if (!b.is_object() || !b.contains("material") || !b["material"].is_object()) continue;
                const auto& m = b["material"];
                const std::string name = m.value("name", std::string());
                for (CacheMaterial& cm : s.materials)
                    if (cm.name == name) {
                        cm.model = m.value("model", std::string());
                        if (m.contains("density") && m["density"].is_number()) cm.density = m["density"].get<double>();
                    }
            }
    }
    if (s.dim == 2) s.lo[2] = s.hi[2] = 0;
    return s;
}

std::vector<int> select_frames(const std::string& spec, int frames, const char* option) {
    auto bad = [&]() {
        return InputError(std::string(option) + ": expected A:B, A:B:STRIDE, A, or -1 for the last frame (the cache holds frames 0.." +
                          std::to_string(frames - 1) + "), got \"" + spec + "\"");
    };
    auto parse = [&](const std::string& t, int fallback) {
        if (t.empty()) return fallback;
        char* end = nullptr;
        const long v = std::strtol(t.c_str(), &end, 10);
        if (!end || *end) throw bad();
        const long k = v < 0 ? frames + v : v;
        if (k < 0 || k >= frames) throw bad();
        return int(k);
    };
    int a = 0, b = frames - 1;
    long stride = 1;
    const std::size_t colon = spec.find(':');
    if (colon == std::string::npos) {
        if (!spec.empty()) a = b = parse(spec, 0);
    } else {
        const std::size_t second = spec.find(':', colon + 1);
        a = parse(spec.substr(0, colon), 0);
        b = parse(spec.substr(colon + 1, second == std::string::npos ? std::string::npos : second - colon - 1), frames - 1);
        if (second != std::string::npos) {
            // A:B:S, the stride S >= 1 (B is the last frame drawn only where S divides B - A).
            const std::string s = spec.substr(second + 1);
            char* end = nullptr;
            stride = std::strtol(s.c_str(), &end, 10);
            if (s.empty() || !end || *end || stride < 1) throw bad();
        }
    }
    if (a > b) throw bad();
    std::vector<int> out;
    for (long k = a; k <= b; k += stride) out.push_back(int(k));
    return out;
}

}  // namespace matpoint
