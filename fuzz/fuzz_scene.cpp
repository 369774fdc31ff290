// libFuzzer target: scene and material JSON, parsed, validated and (when small) stepped twice.
// The only acceptable outcome for bad input is an InputError (a one-line message for the user) or,
// from the steps, a SimulationError; anything else (another exception, a sanitizer report, a
// hang) is a defect. Seeds: scenes/*.json and materials/*.json (scripts/fuzz).
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "matpoint/core/errors.h"
#include "matpoint/core/json_reader.h"
#include "matpoint/materials/material.h"
#include "matpoint/scene/scene_loader.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    // Keep each input small: bounded particles (the loader refuses more, with an InputError).
    setenv("MATPOINT_MAX_PARTICLES", "20000", 1);
    setenv("MATPOINT_MATERIAL_PATH", MATPOINT_SOURCE_DIR "/materials", 0);
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
    if (j.is_discarded()) return 0;  // the loader's own parse error path is covered by the tests
    try {
        if (j.is_object() && j.contains("model")) {  // a material file
            matpoint::JsonReader r(j, "fuzz_material.json");
            (void)matpoint::read_material<double, 3>(r, "fuzz");
            return 0;
        }
        matpoint::AnyScene scene = matpoint::load_scene_json(j, MATPOINT_SOURCE_DIR "/scenes/fuzz.json");
        std::visit(
            [](auto& s) {
                auto& sim = *s.sim;
                if (sim.particles().size() > 2000) return;
                using T = typename std::decay_t<decltype(sim)>::scalar;
                try {
                    for (int k = 0; k < 2; ++k) sim.advance_one_step(sim.next_dt(T(s.info.end_time)));
                } catch (const matpoint::SimulationError&) {
                }
            },
            scene);
    } catch (const matpoint::InputError&) {
    }
    return 0;
}
