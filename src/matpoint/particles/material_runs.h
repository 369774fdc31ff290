#pragma once
/// Which particles a solver owns, and the runs of equal material that the stages dispatch their
/// model on: one std::visit per run, never one per particle.
#include <cstdint>
#include <variant>
#include <vector>

#include "matpoint/materials/material.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

/// The particles of a solver, by material: owned[k] != 0 where the particles of material k are
/// its own; empty: every particle. Decided once, when the solvers are built from the scene, so
/// that a stage that visits the particles of its solver reads no model and no flag of the other.
struct MaterialMask {
    std::vector<char> owned;
    bool all() const { return owned.empty(); }
    bool contains(std::int32_t material) const { return owned.empty() || owned[std::size_t(material)]; }
};

/// Calls f(model, material, begin, end) for each run of equal material index in [begin, end)
/// whose material the mask holds (runs of the other solver's materials are passed over whole).
template <class T, int dim, class F>
void for_each_material_run(const ParticleSet<T, dim>& p, const std::vector<Material<T, dim>>& materials,
                           const MaterialMask& mask, std::uint32_t begin, std::uint32_t end, F&& f) {
    for (std::uint32_t i = begin; i < end;) {
        const std::int32_t mat = p.material[i];
        std::uint32_t j = i + 1;
        while (j < end && p.material[j] == mat) ++j;
        if (mask.contains(mat))
            std::visit([&](const auto& model) { f(model, materials[mat], i, j); }, materials[mat].model);
        i = j;
    }
}

}  // namespace matpoint
