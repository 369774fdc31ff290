#pragma once
/// JSON scene -> Simulation. The scene contract (keys, defaults, units) is documented in README.md.
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "matpoint/step/simulation.h"

namespace matpoint {

/// Scene-level settings that are not part of the simulation state.
struct SceneInfo {
    std::string file;         ///< path as given
    std::string name;         ///< file stem, or the scene's "name"
    int dim = 2;
    double end_time = 1.0;    ///< [s]
    double frame_rate = 30;   ///< frames per second of output
    nlohmann::json resolved;  ///< the scene after --set, with defaults and materials filled in
};

/// T: the scalar of the simulation, double unless `"solver": {"precision": "float"}`.
template <int dim, class T = double>
struct LoadedScene {
    SceneInfo info;
    std::unique_ptr<Simulation<T, dim>> sim;
};

using AnyScene = std::variant<LoadedScene<2>, LoadedScene<3>, LoadedScene<2, float>, LoadedScene<3, float>>;

/// Applies "--set" overrides "/json/pointer=VALUE" (VALUE as JSON, else as a plain string).
void apply_overrides(nlohmann::json& scene, const std::vector<std::string>& overrides, const std::string& file);

/// Reads and validates a scene file. Throws InputError with "file: /pointer: message".
AnyScene load_scene(const std::string& path, const std::vector<std::string>& overrides = {});

/// Builds a scene from JSON already in memory (file names messages and resolves materials).
AnyScene load_scene_json(nlohmann::json scene, const std::string& file);

/// Directory searched last for named materials: $MATPOINT_MATERIAL_PATH, else the project's materials/.
std::string material_search_dir();

}  // namespace matpoint
