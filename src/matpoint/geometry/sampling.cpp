#include <algorithm>
#include <cmath>
#include <random>
#include <unordered_map>

#include "matpoint/geometry/shapes.h"

namespace matpoint {

namespace {

template <int dim>
std::vector<Vec<double, dim>> lattice(const Vec<double, dim>& lo, const Vec<double, dim>& hi, double s,
                                      bool jitter, std::mt19937_64& rng) {
    IVec<dim> n;
    Vec<double, dim> step;
    for (int a = 0; a < dim; ++a) {
        // A body thinner than half a spacing gets no particles (and the scene an error).
        n[a] = int(std::lround((hi[a] - lo[a]) / s));
        if (n[a] == 0) return {};
        step[a] = (hi[a] - lo[a]) / n[a];
    }
    std::uniform_real_distribution<double> u(-0.5, 0.5);
    std::vector<Vec<double, dim>> out;
    IVec<dim> i = IVec<dim>::Zero();
    while (true) {
        Vec<double, dim> f = i.template cast<double>().array() + 0.5;
        if (jitter)
            for (int a = 0; a < dim; ++a) f[a] += u(rng);
        out.push_back(lo + (f.array() * step.array()).matrix());
        int a = 0;
        while (a < dim && ++i[a] == n[a]) i[a++] = 0;
        if (a == dim) break;
    }
    return out;
}

/// Bridson (2007), "Fast Poisson disk sampling in arbitrary dimensions": background grid of cell
/// r / sqrt(dim), k = 30 candidates in the annulus [r, 2r] per active sample.
template <int dim>
std::vector<Vec<double, dim>> poisson_disk(const Vec<double, dim>& lo, const Vec<double, dim>& hi, double r,
                                           std::mt19937_64& rng) {
    const double cell = r / std::sqrt(double(dim));
    IVec<dim> n;
    for (int a = 0; a < dim; ++a) n[a] = std::max(1, int(std::ceil((hi[a] - lo[a]) / cell)));
    std::vector<std::int64_t> grid;
    std::int64_t total = 1;
    for (int a = 0; a < dim; ++a) total *= n[a];
    grid.assign(std::size_t(total), -1);
    auto cell_of = [&](const Vec<double, dim>& x) {
        IVec<dim> c;
        for (int a = 0; a < dim; ++a) c[a] = std::clamp(int((x[a] - lo[a]) / cell), 0, n[a] - 1);
        return c;
    };
    auto flat = [&](const IVec<dim>& c) {
        std::int64_t k = 0;
        for (int a = dim - 1; a >= 0; --a) k = k * n[a] + c[a];
        return std::size_t(k);
    };
    std::vector<Vec<double, dim>> pts;
    std::vector<std::size_t> active;
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> g(0.0, 1.0);
    auto accept = [&](const Vec<double, dim>& x) {
        grid[flat(cell_of(x))] = std::int64_t(pts.size());
        active.push_back(pts.size());
        pts.push_back(x);
    };
    Vec<double, dim> x0;
    for (int a = 0; a < dim; ++a) x0[a] = lo[a] + u(rng) * (hi[a] - lo[a]);
    accept(x0);
    const int reach = 2;  // cells of size r / sqrt(dim) within distance r: ceil(sqrt(dim)) <= 2
    while (!active.empty()) {
        const std::size_t k = std::size_t(u(rng) * double(active.size())) % active.size();
        const Vec<double, dim> base = pts[active[k]];
        bool found = false;
        for (int attempt = 0; attempt < 30 && !found; ++attempt) {
            Vec<double, dim> d;
            for (int a = 0; a < dim; ++a) d[a] = g(rng);
            // Uniform in the annulus [r, 2r] (by volume).
            const double rr = r * std::pow(1.0 + u(rng) * (std::pow(2.0, dim) - 1.0), 1.0 / dim);
            const Vec<double, dim> x = base + rr * d.normalized();
            if ((x.array() < lo.array()).any() || (x.array() > hi.array()).any()) continue;
            const IVec<dim> c = cell_of(x);
            bool ok = true;
            IVec<dim> o = IVec<dim>::Constant(-reach);
            while (ok) {
                IVec<dim> q = c + o;
                bool in = true;
                for (int a = 0; a < dim; ++a) in = in && q[a] >= 0 && q[a] < n[a];
                if (in) {
                    const std::int64_t j = grid[flat(q)];
                    if (j >= 0 && (pts[std::size_t(j)] - x).squaredNorm() < r * r) ok = false;
                }
                int a = 0;
                while (a < dim && ++o[a] > reach) o[a++] = -reach;
                if (a == dim) break;
            }
            if (ok) {
                accept(x);
                found = true;
            }
        }
        if (!found) {
            active[k] = active.back();
            active.pop_back();
        }
    }
    return pts;
}

}  // namespace

template <int dim>
std::vector<Vec<double, dim>> sample_shape(const Shape<dim>& shape, double dx, double ppc, Sampling sampling,
                                           std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    const Vec<double, dim> lo = shape.bounds_min(), hi = shape.bounds_max();
    const double density = ppc / std::pow(dx, dim);  // particles per m^dim
    std::vector<Vec<double, dim>> candidates;
    if (sampling == Sampling::poisson) {
        const double r = dim == 2 ? std::sqrt(0.62 / density) : std::cbrt(0.58 / density);
        candidates = poisson_disk<dim>(lo, hi, r, rng);
    } else {
        candidates = lattice<dim>(lo, hi, dx * std::pow(ppc, -1.0 / dim), sampling == Sampling::jittered, rng);
    }
    const std::vector<char> in = shape.inside(candidates);
    std::vector<Vec<double, dim>> out;
    for (std::size_t i = 0; i < candidates.size(); ++i)
        if (in[i]) out.push_back(candidates[i]);
    return out;
}

template std::vector<Vec<double, 2>> sample_shape(const Shape<2>&, double, double, Sampling, std::uint64_t);
template std::vector<Vec<double, 3>> sample_shape(const Shape<3>&, double, double, Sampling, std::uint64_t);

}  // namespace matpoint
