#pragma once
/// What a pass over the particles found: the result of every solver's step, which Simulation
/// checks (particle_update/particle_checks.h makes it).
#include <algorithm>
#include <cstdint>
#include <string>

namespace matpoint {

/// The checks of a whole pass: the first failure (message in `what`), the energy sums and max |v_p|.
struct ParticleCheck {
    std::int64_t failed = -1;
    std::string what;
    double kinetic = 0, potential = 0, collider_work = 0;
    double max_speed = 0;
};

/// Adds the checks of a second solver's particles to `into` (the first failure stays first).
inline void merge_checks(ParticleCheck& into, const ParticleCheck& other) {
    if (into.failed < 0) into.failed = other.failed, into.what = other.what;
    into.kinetic += other.kinetic, into.potential += other.potential;
    into.collider_work += other.collider_work;
    into.max_speed = std::max(into.max_speed, other.max_speed);
}

}  // namespace matpoint
