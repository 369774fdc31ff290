#pragma once
/// (2) The coupled pressure projection of a liquid and MPM solids: one symmetric positive definite
/// solve for the pressure that makes the combined velocity field divergence-free, in the
/// variational form of Batty, Bertails & Bridson 2007 (face area shares of solid and fluid)
/// extended to deformable solids through the interpolation between solid grid nodes and MAC faces,
/// as in Robinson-Mosher, Shinar, Gretarsson, Su & Fedkiw 2008.
///
/// The unknowns are q = dt p / (rho_f dx) on the fluid cells (pressure_projection.h). A face f of
/// area dx^(d-1), normal e_a, splits into a fluid share A_f and a solid share A_s = 1 - A_f. The
/// solid's normal velocity on it is the mean of its 2^(d-1) corner nodes weighted by the body's
/// mass, (J v)_f = sum_n m_n v_n,a / S_f, S_f = sum_n m_n (the MPM nodes are the MAC cell corners).
/// Minimising the kinetic energy of fluid faces (mass rho_f dx^d A_f) and solid nodes (M_n) under
/// the constraint, per fluid cell, that the volume flux sum_faces +-(A_f u_f + A_s (J v)_f)
/// vanish, gives the impulses
///   fluid face:  u_f -= q_hi - q_lo                      (the plain projection),
///   solid node:  v_n,a -= rho_f dx^d sum_{f ∋ n, axis a} A_s,f (q_hi - q_lo)_f (m_n / S_f) / M_n,a,
/// and, eliminating the velocities, the system L q = b with
///   L = G^T A_f G + rho_f dx^d G^T A_s J M^-1 J^T A_s G,   b_i = -sum_faces +-(A_f u*_f + A_s (J v*)_f),
/// G the cell-to-face difference, M the node masses (the body's, plus the liquid they carry along
/// the axis). Both terms are symmetric positive semidefinite, and L is definite on every group of
/// fluid cells that touches air or a free solid. The pressure force on the solid is the force the
/// fluid feels with the sign turned, face by face (J^T's weights sum to one), so the solve keeps
/// the momentum of fluid faces and nodes (to round-off; only the pressure at air and at fixed
/// walls changes it). The liquid faces weigh rho_f dx^d A_f by default (`solver.coupled_face_mass`
/// `volume`): the particles' total then drifts where a face's P2G mass m_f differs from it (a blob
/// pushed by a block inside it, no gravity: -1% in 0.5 s, measured). With `particles` a face weighs
/// its P2G mass m_f, w_f = m_f / (rho_f dx^d): the link becomes A_f^2 / w_f and the velocity change
/// (A_f / w_f)(q_hi - q_lo), so that each face takes the impulse rho_f dx^d A_f (q_hi - q_lo) on its
/// open area and the particles' and nodes' momentum is kept to round-off (1e-15, measured); the
/// mass fractions at the surface stand in for the ghost fluid's theta. But the particles' spacing
/// noise in m_f is not a gradient that a pressure can hold: still water is stirred at 4-9 mm/s
/// (1-2 mm/s with volume weights, measured around a submerged neutral block), so it stays an
/// option.
/// Nodes held by a domain wall or a collider take no impulse (M^-1 = 0 there: the wall takes it).
/// On a free-surface face the fluid term uses the ghost-fluid distance theta and the solid term
/// theta = 1, which keeps L symmetric.
///
/// Solved by PCG, preconditioned (multigrid or MIC(0)) on the fluid term plus the solid term's
/// diagonal face by face.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "matpoint/core/pcg.h"
#include "matpoint/grid/mac_grid.h"
#include "matpoint/grid_update/mac_update.h"
#include "matpoint/grid_update/pressure_projection.h"

namespace matpoint {

/// The faces of a MAC grid with a solid share, and the MPM nodes at their corners.
template <int dim>
struct SolidFaces {
    static constexpr int corners = 1 << (dim - 1);
    struct Face {
        std::int32_t cell = -1;  ///< the MAC cell whose lower face (along axis) it is
        int axis = 0;
        double share = 0;        ///< A_s in (0, 1]
        double mass = 0;         ///< S_f: the body's mass at its corner nodes [kg]
        std::array<std::int32_t, corners> node{};  ///< local node index, -1: no node with mass
    };
    std::vector<Face> faces;
    std::vector<double> body_mass;  ///< m_n: the body's mass at the node [kg] (J's weights)
    /// M_n,a [kg]: the body's mass, plus the liquid on the faces of axis a that the node carries (a
    /// face wholly the solid's moves the liquid beside it at the body's normal velocity: its
    /// liquid mass and momentum join the corner nodes in J's shares, two_way_coupling.h).
    std::vector<Vec<double, dim>> node_mass;
    std::vector<char> node_free;              ///< takes the pressure impulse (not held by a wall, collider or fixed body)
    /// Held nodes: the momentum of the liquid they carry [kg m/s] (it stops on the holder), and
    /// after the solve the pressure impulse they take instead of passing it on [N s]. Their sum
    /// over a fixed body's nodes, over dt, is the liquid's force on it.
    std::vector<Vec<double, dim>> carried, held_impulse;
    std::vector<Vec<double, dim>> velocity;   ///< node velocities v* before the solve, then after [m/s]
    std::vector<std::int64_t> node_index;     ///< the node's storage index in the MPM grid
    double rho_dx_d = 0;                      ///< rho_f dx^d [kg]

    /// (J v)_f: the solid's normal velocity on face f.
    double face_velocity(const Face& f, const std::vector<Vec<double, dim>>& v) const {
        double s = 0;
        for (std::int32_t n : f.node)
            if (n >= 0) s += body_mass[std::size_t(n)] * v[std::size_t(n)][f.axis];
        return s / f.mass;
    }

    /// The node velocity changes dv for the face differences dq_f = (q_hi - q_lo)_f.
    void node_impulses(const std::vector<double>& dq, std::vector<Vec<double, dim>>& dv) const {
        dv.assign(node_mass.size(), Vec<double, dim>::Zero());
        for_each_impulse(dq, true, [&](std::size_t n, int a, double J) { dv[n][a] -= J / node_mass[n][a]; });
    }

    /// The pressure impulses on the held nodes for the face differences dq (zero on free nodes).
    std::vector<Vec<double, dim>> held_impulses(const std::vector<double>& dq) const {
        std::vector<Vec<double, dim>> J(node_mass.size(), Vec<double, dim>::Zero());
        for_each_impulse(dq, false, [&](std::size_t n, int a, double j) { J[n][a] -= j; });
        return J;
    }

    /// rho_f dx^d A_s^2 (J M^-1 J^T)_ff for one face: its own term of L's diagonal.
    double diagonal(const Face& f) const {
        double k = 0;
        for (std::int32_t n : f.node)
            if (n >= 0 && node_free[std::size_t(n)])
                k += body_mass[std::size_t(n)] * body_mass[std::size_t(n)] / node_mass[std::size_t(n)][f.axis];
        return rho_dx_d * f.share * f.share * k / (f.mass * f.mass);
    }

    /// fn(node, axis, J) for each face corner node that is free (free = true) or held: J the
    /// share m_n / S_f of the face's pressure impulse rho_f dx^d A_s dq_f [N s] (signed as dq).
    template <class Fn>
    void for_each_impulse(const std::vector<double>& dq, bool free, Fn&& fn) const {
        for (std::size_t k = 0; k < faces.size(); ++k) {
            const Face& f = faces[k];
            const double g = rho_dx_d * f.share * dq[k] / f.mass;
            for (std::int32_t n : f.node)
                if (n >= 0 && bool(node_free[std::size_t(n)]) == free) fn(std::size_t(n), f.axis, g * body_mass[std::size_t(n)]);
        }
    }
};

/// The liquid's mass fraction of each fluid face's cell volume, w_f = m_f / (rho_f dx^d W_f): m_f
/// the face's P2G mass, W_f the part of the kernel inside the domain (a Shepard correction for
/// the walls, as the cell densities have). 1 on a face in liquid at rest density; 0 on other faces.
template <class Kernel, class T, int dim>
std::array<std::vector<double>, std::size_t(dim)> face_mass_fractions(const MacGrid<T, dim>& mac, T rho) {
    std::array<std::vector<double>, std::size_t(dim)> w;
    const double cell_mass = double(rho) * std::pow(double(mac.dx()), dim);
    for (int a = 0; a < dim; ++a) {
        w[a].assign(mac.size(), 0.0);
        parallel_ranges(mac.size(), 8192, [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                if (mac.kind[a][i] != FaceKind::fluid) continue;
                w[a][i] = double(mac.weight[a][i]) / (cell_mass * kernel_part_inside<Kernel>(mac, i, a));
            }
        });
    }
    return w;
}

/// The liquid's side of the coupled solve per face, from its fluid share A_f and mass fraction
/// w_f (clamped to at least min_fraction): the matrix link A_f^2 / w_f and the velocity change
/// per pressure difference A_f / w_f. A face of liquid mass m_f then takes the impulse
/// rho_f dx^d A_f (q_hi - q_lo) that the pressure puts on its open area, whatever the particles'
/// spacing: the solve keeps the particles' momentum, not a grid volume's.
template <class T, int dim>
struct FluidFaces {
    static constexpr double min_fraction = 0.05;
    std::array<std::vector<T>, std::size_t(dim)> link, scale;

    FluidFaces(const std::array<std::vector<T>, std::size_t(dim)>& share,
               const std::array<std::vector<double>, std::size_t(dim)>& fraction) {
        for (int a = 0; a < dim; ++a) {
            link[a].assign(share[a].size(), T(0));
            scale[a].assign(share[a].size(), T(0));
            for (std::size_t i = 0; i < share[a].size(); ++i) {
                const double w = std::max(min_fraction, fraction[a][i]), A = double(share[a][i]);
                link[a][i] = T(A * A / w);
                scale[a][i] = T(A / w);
            }
        }
    }
};

/// The coupled system on the fluid cells of P (poisson_system with the fluid shares).
template <class T, int dim>
class CoupledSystem {
public:
    CoupledSystem(const MacGrid<T, dim>& mac, const PoissonSystem& P, const SolidFaces<dim>& solid)
        : m_mac(mac), m_P(P), m_solid(solid) {
        m_lo.resize(solid.faces.size());
        m_hi.resize(solid.faces.size());
        for (std::size_t k = 0; k < solid.faces.size(); ++k) {
            const auto& f = solid.faces[k];
            const std::int32_t lo = mac.neighbour(std::size_t(f.cell), f.axis, 0);
            m_hi[k] = P.unknown[std::size_t(f.cell)];
            m_lo[k] = lo >= 0 ? P.unknown[std::size_t(lo)] : -1;
        }
    }

    /// Face differences (q_hi - q_lo) of the solid faces, q = 0 off the unknowns.
    std::vector<double> differences(const std::vector<double>& q) const {
        std::vector<double> dq(m_solid.faces.size());
        for (std::size_t k = 0; k < dq.size(); ++k)
            dq[k] = (m_hi[k] >= 0 ? q[std::size_t(m_hi[k])] : 0.0) - (m_lo[k] >= 0 ? q[std::size_t(m_lo[k])] : 0.0);
        return dq;
    }

    /// y = L x.
    void multiply(const std::vector<double>& x, std::vector<double>& y) const {
        m_P.multiply(x, y);
        std::vector<Vec<double, dim>> dv;
        m_solid.node_impulses(differences(x), dv);
        for (std::size_t k = 0; k < m_solid.faces.size(); ++k) {
            const auto& f = m_solid.faces[k];
            const double flux = f.share * m_solid.face_velocity(f, dv);  // A_s (J dv)_f
            if (m_lo[k] >= 0) y[std::size_t(m_lo[k])] += flux;           // the upper face of lo
            if (m_hi[k] >= 0) y[std::size_t(m_hi[k])] -= flux;
        }
    }

    /// The preconditioner's matrix: the fluid term plus each solid face's own diagonal term.
    PoissonSystem preconditioner_system() const {
        PoissonSystem M = m_P;
        for (std::size_t k = 0; k < m_solid.faces.size(); ++k) {
            const double d = m_solid.diagonal(m_solid.faces[k]);
            if (m_lo[k] >= 0) M.diag[std::size_t(m_lo[k])] += d;
            if (m_hi[k] >= 0) M.diag[std::size_t(m_hi[k])] += d;
        }
        return M;
    }

    /// b_i = -sum_faces +-(A_f u_f + A_s (J v*)_f) over the fluid cells; share: A_f per face.
    std::vector<double> right_hand_side(const std::array<std::vector<T>, dim>& share) const {
        const std::size_t n = m_P.cell.size();
        std::vector<double> b(n, 0.0);
        for (std::size_t k = 0; k < n; ++k) {
            const std::size_t i = std::size_t(m_P.cell[k]);
            double flux = 0;  // out of the cell
            for (int a = 0; a < dim; ++a) {
                const std::int32_t up = m_mac.neighbour(i, a, 1);
                const double s_up = up >= 0 ? double(share[a][std::size_t(up)]) : 1.0;
                const double u_up = up >= 0 ? double(m_mac.u[a][std::size_t(up)]) : 0.0;
                flux += s_up * u_up - double(share[a][i]) * double(m_mac.u[a][i]);
            }
            b[k] = -flux;
        }
        for (std::size_t k = 0; k < m_solid.faces.size(); ++k) {
            const auto& f = m_solid.faces[k];
            const double flux = f.share * m_solid.face_velocity(f, m_solid.velocity);
            if (m_lo[k] >= 0) b[std::size_t(m_lo[k])] -= flux;
            if (m_hi[k] >= 0) b[std::size_t(m_hi[k])] += flux;
        }
        return b;
    }

private:
    const MacGrid<T, dim>& m_mac;
    const PoissonSystem& m_P;
    const SolidFaces<dim>& m_solid;
    std::vector<std::int32_t> m_lo, m_hi;  ///< unknowns on either side of each solid face (-1: none)
};

/// Projects the fluid faces and the solid nodes together: afterwards the volume flux of every
/// fluid cell vanishes to the tolerance. share: A_f per face (0 on the faces next to a cell the
/// solid fills). The liquid faces weigh rho_f dx^d A_f where fluid is null: then P is
/// poisson_system(mac, surface, &share, &open), with the ghost-fluid surface. They weigh their P2G
/// masses where fluid is given: then P is poisson_system(mac, {}, &fluid->link, &open), and the
/// mass fractions take the ghost fluid's part at the surface (surface unused). Writes
/// mac.u on the fluid faces, mac.pressure [Pa], solid.velocity (the nodes after the impulses),
/// and on the faces wholly the solid's its normal velocity.
template <class T, int dim>
SolveReport project_coupled(MacGrid<T, dim>& mac, const PoissonSystem& P, const std::array<std::vector<T>, std::size_t(dim)>& share,
                            const FluidFaces<T, dim>* fluid, const std::vector<T>& surface, SolidFaces<dim>& solid, T rho,
                            T dt, double tolerance, int max_iterations,
                            PressurePreconditioner kind = PressurePreconditioner::multigrid) {
    const CoupledSystem<T, dim> L(mac, P, solid);
    std::vector<double> b = L.right_hand_side(share);
    P.make_compatible(b);
    double scale = max_fluid_face_speed(mac);
    for (const auto& f : solid.faces) scale = std::max(scale, std::abs(solid.face_velocity(f, solid.velocity)));
    const PoissonSystem M = L.preconditioner_system();
    const PoissonPreconditioner precon(mac, M, kind);
    std::vector<double> q;
    PoissonPreconditioner::Workspace w = precon.workspace();
    const SolveReport rep = pcg([&](const std::vector<double>& s, std::vector<double>& y) { L.multiply(s, y); },
                                [&](const std::vector<double>& r, std::vector<double>& z) { precon.apply(r, z, w); },
                                b, q, tolerance, scale, max_iterations);
    const auto du = pressure_face_change(mac, P, q, fluid ? std::vector<T>{} : surface);
    for (int a = 0; a < dim; ++a)
        for (std::size_t i = 0; i < mac.size(); ++i) mac.u[a][i] += (fluid ? fluid->scale[a][i] : T(1)) * du[a][i];
    std::vector<Vec<double, dim>> dv;
    const std::vector<double> dq = L.differences(q);
    solid.node_impulses(dq, dv);
    for (std::size_t n = 0; n < dv.size(); ++n) solid.velocity[n] += dv[n];
    solid.held_impulse = solid.held_impulses(dq);
    for (const auto& f : solid.faces)
        if (mac.kind[f.axis][std::size_t(f.cell)] != FaceKind::fluid)
            mac.u[f.axis][std::size_t(f.cell)] = T(solid.face_velocity(f, solid.velocity));
    const double to_pressure = double(rho) * double(mac.dx()) / double(dt);
    for (std::size_t i = 0; i < mac.size(); ++i) {
        const std::int32_t k = P.unknown[i];
        mac.pressure[i] = k >= 0 ? T(q[std::size_t(k)] * to_pressure) : T(0);
    }
    return rep;
}

}  // namespace matpoint
