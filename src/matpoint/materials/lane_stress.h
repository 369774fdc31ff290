#pragma once
/// The Kirchhoff stress of a batch of particles (core/lanes.h) for any registered model: the
/// model's own `kirchhoff_lanes(F, J, C)` where it has one (neo_hookean, fixed_corotated in 2D),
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
        constexpr int L = lane_count<T>;
        Mat<T, dim> tau[L];
        for (int k = 0; k < L; ++k) tau[k] = model.kirchhoff(lane(F, k), J[k], lane(C, k));
        LaneMat<T, dim> r;
        for (int a = 0; a < dim; ++a)
            for (int b = 0; b < dim; ++b) r(a, b) = lanes_from<T>([&](int k) { return tau[k](a, b); });
        return r;
    }
}

}  // namespace matpoint
