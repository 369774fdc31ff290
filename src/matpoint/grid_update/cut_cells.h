#pragma once
/// (2) Colliders in the pressure solve as cut cells [Batty, Bertails & Bridson 2007; Ng, Min &
/// Gibou 2009]: each MAC face gets its open fraction A_f, the part of its area outside every
/// collider (phi > 0, phi the union's signed distance, linear between samples). The pressure
/// solve weighs the face by A_f and the flux through it is A_f u + (1 - A_f) u_solid, so a
/// curved or tilted wall is felt where it lies inside the cell, not at the staircase of the cell
/// centres it covers: cells that hold liquid are pressure unknowns even where a collider covers
/// their centre (grid_update/mac_update.h label_cells), and faces wholly inside a collider
/// (A_f = 0) are walls that carry its velocity.
///
/// A_f from the corner values of phi: in 2D a face is a segment (the fraction where the linear
/// interpolant is positive), in 3D a square cut into 4 triangles around its centre (phi sampled
/// there too), each with the exact fraction of its linear interpolant.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <tbb/parallel_for.h>

#include "matpoint/core/parallel.h"
#include "matpoint/colliders/collider.h"
#include "matpoint/grid/mac_grid.h"

namespace matpoint {

/// Fraction of a segment where the linear interpolant of its end values is positive.
inline double segment_open_fraction(double a, double b) {
    if (a >= 0 && b >= 0) return 1;
    if (a < 0 && b < 0) return 0;
    return std::max(a, b) / (std::abs(a) + std::abs(b));
}

/// Fraction of a triangle where the linear interpolant of its vertex values is positive.
inline double triangle_open_fraction(double a, double b, double c) {
    std::array<double, 3> v{a, b, c};
    std::sort(v.begin(), v.end());  // v[0] <= v[1] <= v[2]
    if (v[0] >= 0) return 1;
    if (v[2] < 0) return 0;
    if (v[1] < 0)  // one positive vertex: its corner triangle
        return v[2] * v[2] / ((v[2] - v[0]) * (v[2] - v[1]));
    return 1 - v[0] * v[0] / ((v[1] - v[0]) * (v[2] - v[0]));  // one negative vertex
}

/// Fraction of a MAC face where the multilinear interpolant of its corner values is positive:
/// corners in face_corner_nodes' order (mac_stencil.h: bit k of the index steps the k-th
/// tangential axis). 2D: the segment's fraction; 3D: the square cut into 4 triangles around its
/// centre, valued at the corners' mean.
template <int dim>
double face_positive_fraction(const std::array<double, std::size_t(1) << (dim - 1)>& v) {
    if constexpr (dim == 2) {
        return segment_open_fraction(v[0], v[1]);
    } else {
        const double c = 0.25 * (v[0] + v[1] + v[2] + v[3]);
        return 0.25 * (triangle_open_fraction(v[0], v[1], c) + triangle_open_fraction(v[1], v[3], c) +
                       triangle_open_fraction(v[3], v[2], c) + triangle_open_fraction(v[2], v[0], c));
    }
}

/// The colliders as seen by the MAC faces at time t.
template <class T, int dim>
struct CutFaces {
    std::array<std::vector<T>, dim> open;      ///< A_f per face (lower face of each cell), in [0, 1]
    std::array<std::vector<T>, dim> velocity;  ///< the nearest collider's velocity component on the face [m/s]
    bool any = false;                          ///< some face has A_f < 1
    /// Per cell: a cut face may lie among the 3^dim cells around it (its centre within
    /// (2 sqrt(dim) + 1) dx of a collider; the signed distance is 1-Lipschitz).
    std::vector<std::uint8_t> near;

    /// The volume flux A_f u + (1 - A_f) u_solid through face (a, i) for fluid velocity u.
    double flux(int a, std::size_t i, double u) const {
        if (!any) return u;
        const double s = double(open[std::size_t(a)][i]);
        return s * u + (1 - s) * double(velocity[std::size_t(a)][i]);
    }
    /// Faces wholly inside a collider, for MacGrid::closed.
    std::array<std::vector<std::uint8_t>, dim> closed() const {
        std::array<std::vector<std::uint8_t>, dim> c;
        for (int a = 0; a < dim && any; ++a) {
            c[std::size_t(a)].resize(open[std::size_t(a)].size());
            for (std::size_t i = 0; i < c[std::size_t(a)].size(); ++i) c[std::size_t(a)][i] = !(open[std::size_t(a)][i] > T(0));
        }
        return c;
    }
};

/// A_f and the collider velocity for every face of mac (all open where no collider is near).
template <class T, int dim>
CutFaces<T, dim> cut_faces(const MacGrid<T, dim>& mac, const std::vector<Collider<dim>>& colliders, double t) {
    CutFaces<T, dim> cut;
    for (int a = 0; a < dim; ++a) cut.open[a].assign(mac.size(), T(1)), cut.velocity[a].assign(mac.size(), T(0));
    if (colliders.empty()) return cut;
    const double dx = double(mac.dx());
    auto phi = [&](const Vec<double, dim>& x) {
        double p = 1e300;
        for (const Collider<dim>& c : colliders) p = std::min(p, c.phi(x, t));
        return p;
    };
    std::vector<std::uint8_t> cut_cell(mac.size(), 0);
    cut.near.assign(mac.size(), 0);
    parallel_ranges(mac.size(), 1024, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const IVec<dim>& g = mac.coords(i);
            const double centre = phi(mac.cell_centre(g).template cast<double>());
            cut.near[i] = centre <= (2 * std::sqrt(double(dim)) + 1) * dx;
            if (centre > std::sqrt(double(dim)) * dx) continue;  // every lower face's corner is outside
            const Vec<double, dim> corner = (mac.domain_min().template cast<double>() + g.template cast<double>() * dx);
            for (int a = 0; a < dim; ++a) {
                const Vec<double, dim> xf = mac.face_centre(g, a).template cast<double>();
                double open;
                if constexpr (dim == 2) {
                    Vec<double, 2> e = Vec<double, 2>::Zero();
                    e[1 - a] = dx;
                    open = segment_open_fraction(phi(corner), phi(corner + e));
                } else {
                    const int b = (a + 1) % 3, c = (a + 2) % 3;
                    Vec<double, 3> eb = Vec<double, 3>::Zero(), ec = Vec<double, 3>::Zero();
                    eb[b] = dx, ec[c] = dx;
                    const double p0 = phi(corner), p1 = phi(corner + eb), p2 = phi(corner + eb + ec), p3 = phi(corner + ec);
                    const double pc = phi(xf);
                    open = 0.25 * (triangle_open_fraction(p0, p1, pc) + triangle_open_fraction(p1, p2, pc) +
                                   triangle_open_fraction(p2, p3, pc) + triangle_open_fraction(p3, p0, pc));
                }
                cut.open[a][i] = T(open);
                if (open < 1) {
                    cut_cell[i] = 1;
                    double best = 1e300;  // the velocity of the collider nearest the face centre
                    for (const Collider<dim>& c : colliders)
                        if (const double p = c.phi(xf, t); p < best) best = p, cut.velocity[a][i] = T(c.velocity_at(xf, t)[a]);
                }
            }
        }
    });
    cut.any = std::any_of(cut_cell.begin(), cut_cell.end(), [](std::uint8_t c) { return c != 0; });
    return cut;
}

/// Open volume fraction of each cell: 1 where no face is cut, else the share of 4^dim sample
/// points (cell-centred sub-cells) outside every collider.
template <class T, int dim>
std::vector<double> open_cell_fractions(const MacGrid<T, dim>& mac, const CutFaces<T, dim>& cut,
                                        const std::vector<Collider<dim>>& colliders, double t) {
    std::vector<double> f(mac.size(), 1.0);
    if (!cut.any) return f;
    const double dx = double(mac.dx());
    parallel_ranges(mac.size(), 1024, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            bool is_cut = false;
            for (int a = 0; a < dim; ++a) {
                const std::int32_t up = mac.neighbour(i, a, 1);
                is_cut = is_cut || cut.open[a][i] < T(1) || (up >= 0 && cut.open[a][std::size_t(up)] < T(1));
            }
            if (!is_cut) continue;
            const Vec<double, dim> lo = mac.domain_min().template cast<double>() + mac.coords(i).template cast<double>() * dx;
            constexpr int n = 4, samples = dim == 2 ? 16 : 64;
            int outside = 0;
            for (int k = 0; k < samples; ++k) {
                Vec<double, dim> x = lo;
                for (int a = 0, q = k; a < dim; ++a, q /= n) x[a] += (q % n + 0.5) * dx / n;
                bool in = false;
                for (const Collider<dim>& c : colliders) in = in || c.phi(x, t) < 0;
                outside += !in;
            }
            f[i] = double(outside) / samples;
        }
    });
    return f;
}

/// Divides the cell densities (grid_update/mac_update.h cell_densities) by the part of each cell
/// centre's quadratic B-spline that lies outside the colliders, W_c = sum_j phi_j prod_a K(j_a - c_a)
/// over the 3^dim cells j around c (phi_j the open fraction, K = 2/3 at offset 0 and 1/6 at +-1,
/// the kernel's integral over a cell): a liquid at rest against a curved wall reads its rest
/// density there, so the ghost-fluid surface stays at the surface instead of sinking where a
/// collider takes part of the kernel (which drove a flow along the wall, measured), the Shepard
/// correction cell_densities makes for the domain walls.
template <class T, int dim>
void divide_by_open_kernel_weight(const MacGrid<T, dim>& mac, const CutFaces<T, dim>& cut,
                                  const std::vector<Collider<dim>>& colliders, double t, std::vector<T>& rho) {
    if (!cut.any) return;
    const std::vector<double> open = open_cell_fractions(mac, cut, colliders, t);
    constexpr std::array<double, 3> K{1.0 / 6, 2.0 / 3, 1.0 / 6};
    std::vector<T> out(rho.size());
    parallel_ranges(mac.size(), 4096, [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            if (!cut.near[i]) {  // every cell around is open: W = 1
                out[i] = rho[i];
                continue;
            }
            double W = 0;
            const int n = dim == 2 ? 9 : 27;
            for (int k = 0; k < n; ++k) {
                IVec<dim> o;
                double w = 1;
                for (int a = 0, q = k; a < dim; ++a, q /= 3) o[a] = q % 3 - 1, w *= K[std::size_t(q % 3)];
                const std::int32_t j = mac.find(mac.coords(i) + o);
                W += w * (j >= 0 ? open[std::size_t(j)] : 1.0);  // inactive: far from any collider
            }
            out[i] = W > 1e-6 ? T(double(rho[i]) / W) : rho[i];
        }
    });
    rho = std::move(out);
}

}  // namespace matpoint
