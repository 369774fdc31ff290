#pragma once
/// What a solver's step works on: the one particle set of the simulation (in storage order, each
/// solver touching the particles of its own materials), the materials, the colliders, the time at
/// the start of the step, and the stage timers.
#include <algorithm>
#include <vector>

#include "matpoint/colliders/collider.h"
#include "matpoint/core/stage_times.h"
#include "matpoint/materials/material.h"
#include "matpoint/particle_update/particle_checks.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

template <class T, int dim>
struct StepContext {
    ParticleSet<T, dim>& particles;
    const std::vector<Material<T, dim>>& materials;
    const std::vector<Collider<dim>>& colliders;
    T time;  ///< [s] at the start of the step
    StageTimes& times;
};

/// Adds the checks of a second solver's particles to `into` (the first failure stays first).
inline void merge_checks(ParticleCheck& into, const ParticleCheck& other) {
    if (into.failed < 0) into.failed = other.failed, into.what = other.what;
    into.kinetic += other.kinetic, into.potential += other.potential;
    into.collider_work += other.collider_work;
    into.max_speed = std::max(into.max_speed, other.max_speed);
}

}  // namespace matpoint
