#pragma once
/// What the tools that read a particle cache (render, export) need to know about its scene, from
/// the cache's root attributes and its resolved scene JSON: domain, up direction, frame rate, and
/// per material its model and density (the reference volume of a particle is m / density).
#include <array>
#include <string>
#include <vector>

namespace matpoint {

struct CacheMaterial {
    std::string name, model;
    double density = 0;  ///< [kg/m^dim]; 0 where the scene does not say
    bool fluid() const { return model == "volumetric_fluid" || model == "incompressible_fluid"; }
};

struct CacheScene {
    std::string path;  ///< the particles.h5 file
    int dim = 3;
    int frames = 0;
    double dx = 0;          ///< [m]
    double frame_rate = 30; ///< [1/s]
    std::array<double, 3> lo{0, 0, 0}, hi{1, 1, 1};  ///< domain box [m] (z = 0 in 2D)
    std::array<double, 3> up{0, 1, 0};               ///< unit vector against gravity (+y without gravity)
    std::vector<CacheMaterial> materials;            ///< indexed by the material dataset
    std::vector<std::string> bodies;                 ///< indexed by the body dataset
};

/// Reads the cache DIR/particles.h5 (or the .h5 file itself). Throws IoError where it is missing,
/// unreadable or holds no frame.
CacheScene read_cache_scene(const std::string& dir_or_file);

/// Frame indices of `spec` among `frames` frames: "A:B" (inclusive, either side may be left out),
/// "A:B:S" (every S-th from A, S >= 1), "A", or "" (all); negative values count from the end (-1 is the last frame). Throws InputError
/// naming the option and the valid range.
std::vector<int> select_frames(const std::string& spec, int frames, const char* option = "--frames");

}  // namespace matpoint
