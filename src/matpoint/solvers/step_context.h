#pragma once
/// What a solver's step works on: the one particle set of the simulation (in storage order, each
/// solver touching the particles of its own materials), the materials, the colliders, the time at
/// the start of the step, and the stage timers.
#include <vector>

#include "matpoint/colliders/collider.h"
#include "matpoint/core/stage_times.h"
#include "matpoint/materials/material.h"
#include "matpoint/particles/particle_check.h"
#include "matpoint/particles/particle_set.h"

namespace matpoint {

template <class T, int dim>
struct StepContext {
    ParticleSet<T, dim>& particles;
    const std::vector<Material<T, dim>>& materials;
    const std::vector<Collider<dim>>& colliders;
    T time;  ///< [s] at the start of the step
    StageTimes& times;
    /// The next step's dt where it is known before this step ends (a fixed dt inside one
    /// advance_to), else 0: the MPM solver then makes the next step's P2G in this step's G2P pass.
    T next_dt = T(0);
};

}  // namespace matpoint
