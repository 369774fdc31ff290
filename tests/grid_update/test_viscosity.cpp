// The implicit viscosity solve against the decay of one Fourier mode [Bridson 2015, ch. 10]:
// u_x = sin(pi x) cos(pi y) in the unit box, slip walls (u.n = 0, zero shear), is an eigenvector
// of the discrete face Laplacian with eigenvalue -lambda_h, lambda_h = 8 / dx^2 sin^2(pi dx / 2);
// backward Euler divides it by 1 + dt nu lambda_h. Against the continuous exp(-2 pi^2 nu dt):
// O(dx^2) from lambda_h and O(dt^2) from the time step.
#include <catch2/catch.hpp>

#include <cmath>

#include "matpoint/grid_update/mac_update.h"
#include "matpoint/grid_update/viscosity.h"

using namespace matpoint;

TEST_CASE("viscosity: one Fourier mode decays by the backward-Euler factor of its discrete eigenvalue",
          "[grid_update][projection][2d]") {
    const int n = 16;
    const double dx = 1.0 / n, nu = 0.1, dt = 0.01, pi = 3.14159265358979323846;
    MacGrid<double, 2> mac(Vec<double, 2>::Zero(), Vec<double, 2>::Ones(), dx);
    std::vector<Vec<double, 2>> x;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) x.push_back(mac.cell_centre(IVec<2>(i, j)));
    mac.rebuild(x, 1);
    label_cells(mac, std::vector<Collider<2>>{}, 0.0);  // every domain cell fluid
    auto mode = [&](const IVec<2>& g) { return std::sin(pi * g[0] * dx) * std::cos(pi * (g[1] + 0.5) * dx); };
    for (std::size_t i = 0; i < mac.size(); ++i) {
        mac.u[0][i] = mac.kind[0][i] == FaceKind::fluid ? mode(mac.coords(i)) : 0.0;
        mac.u[1][i] = 0.0;
    }
    const SolveReport r = apply_viscosity(mac, nu, dt, false, 1e-12);
    REQUIRE(r.converged);
    const double lambda = 8 / (dx * dx) * std::pow(std::sin(pi * dx / 2), 2);
    const double factor = 1 / (1 + dt * nu * lambda);
    double worst = 0;
    int faces = 0;
    for (std::size_t i = 0; i < mac.size(); ++i) {
        if (mac.kind[0][i] != FaceKind::fluid) continue;
        worst = std::max(worst, std::abs(mac.u[0][i] - factor * mode(mac.coords(i))));
        ++faces;
    }
    INFO(faces << " faces, " << r.iterations << " iterations, factor " << factor);
    CHECK(faces == (n - 1) * n);
    CHECK(worst < 1e-10);
    CHECK(std::abs(factor - std::exp(-2 * pi * pi * nu * dt)) < 1e-3);
    // The other component stays at rest.
    for (std::size_t i = 0; i < mac.size(); ++i) CHECK(mac.u[1][i] == 0.0);
}
