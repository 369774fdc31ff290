#pragma once
/// checkpoint.h5: the full state of a run after a frame, enough to continue it bit for bit
/// (`matpoint resume DIR`).
///
/// Layout: root attributes `format` = "matpoint-checkpoint-1", `dim`, `scalar` ("double" or
/// "float"), `frame` (the cache frame it belongs to), `step`, and in the simulation's own scalar
/// type (so nothing is rounded) `time` [s], `max_speed` [m/s], `dt_scale`; `energy` (double[5]:
/// active, initial, collider_work, max_kinetic, slack [J]). Datasets, in particle storage order
/// (the order the next sort starts from): x (N x dim), v (N x dim), m (N), F (N x dim x dim, or
/// 0 rows where no material uses F), J (N), C (N x dim x dim), material, body (N, int32), id (N, int64).
///
/// Written whole to checkpoint.h5.tmp, fsync'ed, renamed over checkpoint.h5 and the folder
/// fsync'ed: a crash at any moment leaves the previous checkpoint or the new one, never a mix.
#include <string>

#include "matpoint/step/simulation.h"

namespace matpoint {

/// Throws IoError (the previous checkpoint, if any, stays as it was).
template <class T, int dim>
void write_checkpoint(const std::string& dir, int frame, const SimulationState<T, dim>& s);

/// Reads dir/checkpoint.h5 into s (its frame into `frame`). Throws IoError for a missing,
/// unreadable or mismatched (other dim or scalar type) file.
template <class T, int dim>
void read_checkpoint(const std::string& dir, int& frame, SimulationState<T, dim>& s);

/// dir/checkpoint.h5
std::string checkpoint_path(const std::string& dir);

}  // namespace matpoint
