#pragma once
/// The Kirchhoff stress of a batch of particles (core/lanes.h) for any registered model: the
/// model's own `kirchhoff_lanes(F, J, C)` where it has one (neo_hookean, fixed_corotated),
/// else its per-particle kirchhoff() lane by lane. The per-particle form is the reference that
/// tests/materials/test_lane_stress.cpp holds every batched one to.
#include <concepts>

#include "matpoint/core/lanes.h"
#include "matpoint/core/types.h"

namespace matpoint {

template <class Model, class T, int dim>
concept LaneBatchedModel = requires(const Model& m, const LaneMat<T, dim>& F, Lanes<T> J) {
    { m.kirchhoff_lanes(F, J, F) } -> std::same_as<LaneMat<T, dim>>;
};

/// tau of lanes F, J, C; Model::kirchhoff(F, J, C) per lane where the model has no batched form.
template <class T, int dim, class Model>
[[gnu::always_inline]] inline LaneMat<T, dim> kirchhoff_lanes(const Model& model, const LaneMat<T, dim>& F, Lanes<T> J,
                                                              const LaneMat<T, dim>& C) {
    if constexpr (LaneBatchedModel<Model, T, dim>) {
        return model.kirchhoff_lanes(F, J, C);
    } else {
        Mat<T, dim> tau[lane_count<T>];
        for (int k = 0; k < lane_count<T>; ++k) tau[k] = model.kirchhoff(lane(F, k), J[k], lane(C, k));
        return load_lanes<T, dim>(tau, [](int k) { return k; });
    }
}

}  // namespace matpoint
