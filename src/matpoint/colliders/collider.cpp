#include "matpoint/colliders/collider.h"

#include <tbb/parallel_for.h>

namespace matpoint {

template <int dim>
Collider<dim>::Collider(Shape<dim> shape, BoundaryMode mode, double friction, const Vec<double, dim>& velocity,
                        const AngularVec<double, dim>& angular_velocity, double dx)
    : m_shape(std::move(shape)), m_mode(mode), m_friction(friction), m_velocity(velocity), m_omega(angular_velocity),
      m_h(dx) {
    m_c0 = m_shape.bounds_center();
    m_radius = 0.5 * (m_shape.bounds_max() - m_shape.bounds_min()).norm();
    if (m_shape.type == ShapeType::mesh) {
        // Sample phi at spacing dx over the bounds padded by 3 dx (the kernel's reach).
        const Vec<double, dim> lo = m_shape.bounds_min().array() - 3 * dx;
        const Vec<double, dim> hi = m_shape.bounds_max().array() + 3 * dx;
        m_sdf_origin = lo;
        std::size_t total = 1;
        for (int a = 0; a < dim; ++a) {
            m_sdf_n[a] = int(std::ceil((hi[a] - lo[a]) / dx)) + 1;
            total *= std::size_t(m_sdf_n[a]);
        }
        m_sdf.resize(total);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, total, 512), [&](const auto& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                std::size_t rest = k;
                Vec<double, dim> y;
                for (int a = 0; a < dim; ++a) {
                    y[a] = lo[a] + dx * double(rest % std::size_t(m_sdf_n[a]));
                    rest /= std::size_t(m_sdf_n[a]);
                }
                m_sdf[k] = float(m_shape.signed_distance(y));
            }
        });
        m_radius += 3 * dx;
    }
}

template <int dim>
Mat<double, dim> Collider<dim>::rotation(double t) const {
    if constexpr (dim == 2) {
        const double a = m_omega[0] * t;
        Mat<double, 2> R;
        R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
        return R;
    } else {
        const double w = m_omega.norm();
        if (w == 0) return Mat<double, 3>::Identity();
        return Eigen::AngleAxisd(w * t, m_omega / w).toRotationMatrix();
    }
}

template <int dim>
Vec<double, dim> Collider<dim>::velocity_at(const Vec<double, dim>& x, double t) const {
    const Vec<double, dim> r = x - centre(t);
    if constexpr (dim == 2) {
        return m_velocity + m_omega[0] * Vec<double, 2>(-r[1], r[0]);
    } else {
        return m_velocity + m_omega.cross(r);
    }
}

template <int dim>
double Collider<dim>::local_phi(const Vec<double, dim>& y, Vec<double, dim>* grad) const {
    if (m_shape.type != ShapeType::mesh) {
        const double p = m_shape.signed_distance(y);
        if (grad) {
            // Central differences of the analytic distance.
            const double h = 1e-4 * m_h;
            for (int a = 0; a < dim; ++a) {
                Vec<double, dim> e = Vec<double, dim>::Zero();
                e[a] = h;
                (*grad)[a] = (m_shape.signed_distance(y + e) - m_shape.signed_distance(y - e)) / (2 * h);
            }
        }
        return p;
    }
    // Trilinear interpolation of the samples (and the gradient of the interpolant).
    Vec<double, dim> g = (y - m_sdf_origin) / m_h;
    IVec<dim> i;
    Vec<double, dim> f;
    for (int a = 0; a < dim; ++a) {
        if (!(g[a] >= 0) || g[a] > m_sdf_n[a] - 1) {
            if (grad) grad->setZero();
            return 1e30;  // outside the sampled region: far from the obstacle
        }
        i[a] = std::min(int(g[a]), m_sdf_n[a] - 2);
        f[a] = g[a] - i[a];
    }
    double value = 0;
    Vec<double, dim> dv = Vec<double, dim>::Zero();
    for (int c = 0; c < (1 << dim); ++c) {
        std::size_t k = 0, stride = 1;
        double w = 1;
        Vec<double, dim> dw = Vec<double, dim>::Ones();
        for (int a = 0; a < dim; ++a) {
            const int bit = (c >> a) & 1;
            k += std::size_t(i[a] + bit) * stride;
            stride *= std::size_t(m_sdf_n[a]);
            const double wa = bit ? f[a] : 1 - f[a];
            for (int b = 0; b < dim; ++b) dw[b] *= (b == a) ? (bit ? 1.0 : -1.0) : 1.0;
            w *= wa;
            for (int b = 0; b < dim; ++b)
                if (b != a) dw[b] *= wa;
        }
        value += w * m_sdf[k];
        dv += dw * double(m_sdf[k]);
    }
    if (grad) *grad = dv / m_h;
    return value;
}

template <int dim>
double Collider<dim>::phi(const Vec<double, dim>& x, double t, Vec<double, dim>* normal) const {
    const Vec<double, dim> y = to_local(x, t);
    if (!normal) return local_phi(y, nullptr);
    Vec<double, dim> g;
    const double p = local_phi(y, &g);
    const double len = g.norm();
    *normal = len > 0 ? Vec<double, dim>(rotation(t) * (g / len)) : Vec<double, dim>::Zero();
    return p;
}

template <int dim>
bool Collider<dim>::crosses(const Vec<double, dim>& x0, double t0, const Vec<double, dim>& x1, double t1,
                            Vec<double, dim>& n) const {
    if constexpr (dim == 3) {
        if (m_shape.type != ShapeType::mesh) return false;
        const Vec<double, 3> y0 = to_local(x0, t0), y1 = to_local(x1, t1);
        Vec<double, 3> nl;
        if (!m_shape.mesh->segment_hit(y0, y1, nl)) return false;
        if (nl.dot(y1 - y0) > 0) nl = -nl;  // face x0's side
        n = rotation(t1) * nl.normalized();
        return true;
    } else {
        return false;
    }
}

template class Collider<2>;
template class Collider<3>;

}  // namespace matpoint
