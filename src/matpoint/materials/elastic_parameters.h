#pragma once
/// Lame parameters from a material's JSON: `youngs_modulus` E [Pa] + `poisson_ratio` nu [-], or
/// `mu` + `lambda` [Pa]. mu = E / (2 (1 + nu)), lambda = E nu / ((1 + nu)(1 - 2 nu)); 2D scenes use
/// the same (plane-strain) values.
#include <cmath>

#include "matpoint/core/json_reader.h"

namespace matpoint {

struct LameParameters {
    double mu = 0;
    double lambda = 0;
};

inline LameParameters read_lame_parameters(JsonReader& r) {
    const bool young = r.has("youngs_modulus") || r.has("poisson_ratio");
    const bool lame = r.has("mu") || r.has("lambda");
    if (young && lame) r.fail("give either youngs_modulus + poisson_ratio or mu + lambda, not both");
    LameParameters p;
    if (lame) {
        p.mu = r.positive("mu");
        p.lambda = r.number("lambda");
        if (p.lambda <= -2.0 / 3.0 * p.mu) r.fail("lambda", "bulk modulus lambda + 2 mu / 3 must be positive");
        return p;
    }
    if (!young) r.fail("missing elastic parameters: youngs_modulus + poisson_ratio, or mu + lambda");
    const double E = r.positive("youngs_modulus");
    const double nu = r.number("poisson_ratio");
    if (!(nu > -1.0 && nu < 0.5)) r.fail("poisson_ratio", "must lie in (-1, 0.5), got " + std::to_string(nu));
    p.mu = E / (2.0 * (1.0 + nu));
    p.lambda = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    return p;
}

}  // namespace matpoint
