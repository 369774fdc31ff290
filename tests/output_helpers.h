#pragma once
// Small particle caches written directly (no simulation) for the render and export tests.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "matpoint/io/particle_cache.h"

namespace matpoint::test {

/// Adds the centres of the cells of a lattice of spacing h over [lo, hi] for which inside(x) holds,
/// each with mass density h^dim, velocity v(x), the given material and body.
template <int dim>
void add_lattice(ParticleSet<double, dim>& p, const Vec<double, dim>& lo, const Vec<double, dim>& hi, double h,
                 double density, int material, int body, const std::function<bool(const Vec<double, dim>&)>& inside,
                 const std::function<Vec<double, dim>(const Vec<double, dim>&)>& v = {}) {
    IVec<dim> n;
    for (int a = 0; a < dim; ++a) n[a] = int(std::lround((hi[a] - lo[a]) / h));
    IVec<dim> k = IVec<dim>::Zero();
    while (true) {
        Vec<double, dim> x;
        for (int a = 0; a < dim; ++a) x[a] = lo[a] + (k[a] + 0.5) * h;
        if (inside(x)) p.push_back(x, v ? v(x) : Vec<double, dim>::Zero(), density * std::pow(h, dim), 1.0, material, body);
        int a = 0;
        while (a < dim && ++k[a] == n[a]) k[a++] = 0;
        if (a == dim) break;
    }
}

/// Writes dir/particles.h5 with the frames given (one ParticleSet each, times 0, 0.1, ...).
template <int dim>
std::string write_cache(const std::filesystem::path& dir, const std::vector<ParticleSet<double, dim>>& frames,
                        const std::string& scene_json, const std::vector<std::string>& materials,
                        const std::vector<std::string>& bodies, double dx = 0.02) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    ParticleCacheWriter w(dir.string(), dim, dx, scene_json, materials, bodies);
    for (std::size_t k = 0; k < frames.size(); ++k) w.write_frame(int(k), make_frame_data(frames[k], 0.1 * double(k)));
    return w.path();
}

}  // namespace matpoint::test
