#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include "matpoint/geometry/mesh.h"

namespace matpoint {

TriangleMesh make_icosphere(double radius, int subdivisions) {
    TriangleMesh m;
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    for (const auto& v : std::vector<Vec<double, 3>>{{-1, t, 0}, {1, t, 0},   {-1, -t, 0}, {1, -t, 0},
                                                     {0, -1, t}, {0, 1, t},   {0, -1, -t}, {0, 1, -t},
                                                     {t, 0, -1}, {t, 0, 1},   {-t, 0, -1}, {-t, 0, 1}})
        m.vertices.push_back(v.normalized());
    m.faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
               {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
               {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    for (int s = 0; s < subdivisions; ++s) {
        std::map<std::pair<int, int>, int> mid;
        auto midpoint = [&](int a, int b) {
            const auto key = std::minmax(a, b);
            auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized());
            return mid[key] = int(m.vertices.size()) - 1;
        };
        std::vector<std::array<int, 3>> faces;
        for (const auto& f : m.faces) {
            const int a = midpoint(f[0], f[1]), b = midpoint(f[1], f[2]), c = midpoint(f[2], f[0]);
            faces.push_back({f[0], a, c});
            faces.push_back({f[1], b, a});
            faces.push_back({f[2], c, b});
            faces.push_back({a, b, c});
        }
        m.faces.swap(faces);
    }
    for (auto& v : m.vertices) v *= radius;
    return m;
}

TriangleMesh make_torus(double R, double r, int nu, int nv) {
    TriangleMesh m;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double u = 2 * std::numbers::pi * i / nu, v = 2 * std::numbers::pi * j / nv;
            m.vertices.emplace_back((R + r * std::cos(v)) * std::cos(u), r * std::sin(v), (R + r * std::cos(v)) * std::sin(u));
        }
    auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            m.faces.push_back({id(i, j), id(i, j + 1), id(i + 1, j)});
            m.faces.push_back({id(i + 1, j), id(i, j + 1), id(i + 1, j + 1)});
        }
    return m;
}

TriangleMesh make_capsule(double radius, double half_length, int n) {
    // A UV sphere split at the equator and pulled apart along y by 2 half_length.
    TriangleMesh m;
    const int rings = 2 * (n / 2) + 1;  // odd: rows 0..rings, the equator duplicated as two rows
    m.vertices.emplace_back(0, radius + half_length, 0);
    for (int k = 1; k < rings; ++k) {
        const int kk = k <= rings / 2 ? k : k - 1;  // latitude index, equator used twice
        const double theta = std::numbers::pi * kk / (rings - 1);
        const double y = radius * std::cos(theta) + (k <= rings / 2 ? half_length : -half_length);
        for (int j = 0; j < n; ++j) {
            const double phi = 2 * std::numbers::pi * j / n;
            m.vertices.emplace_back(radius * std::sin(theta) * std::cos(phi), y, radius * std::sin(theta) * std::sin(phi));
        }
    }
    m.vertices.emplace_back(0, -radius - half_length, 0);
    const int last = int(m.vertices.size()) - 1;
    auto ring = [&](int k, int j) { return 1 + (k - 1) * n + (j + n) % n; };
    for (int j = 0; j < n; ++j) m.faces.push_back({0, ring(1, j + 1), ring(1, j)});
    for (int k = 1; k < rings - 1; ++k)
        for (int j = 0; j < n; ++j) {
            m.faces.push_back({ring(k, j), ring(k, j + 1), ring(k + 1, j)});
            m.faces.push_back({ring(k + 1, j), ring(k, j + 1), ring(k + 1, j + 1)});
        }
    for (int j = 0; j < n; ++j) m.faces.push_back({last, ring(rings - 1, j), ring(rings - 1, j + 1)});
    return m;
}

TriangleMesh make_box_mesh(const Vec<double, 3>& lo, const Vec<double, 3>& hi) {
    TriangleMesh m;
    for (int k = 0; k < 8; ++k)
        m.vertices.emplace_back(k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]);
    // Outward-facing quads, two triangles each.
    const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
    for (const auto& q : quads) {
        m.faces.push_back({q[0], q[1], q[2]});
        m.faces.push_back({q[0], q[2], q[3]});
    }
    return m;
}

void write_obj(const TriangleMesh& mesh, const std::string& path, const std::string& comment) {
    const std::string tmp = path + ".tmp";  // written beside, then renamed: never half-written
    {
        std::ofstream out(tmp);
        if (!out) throw MeshError(path + ": cannot write");
        out << "# " << comment << "\n";
        out.precision(9);
        for (const auto& v : mesh.vertices) out << "v " << v[0] << " " << v[1] << " " << v[2] << "\n";
        for (const auto& f : mesh.faces) out << "f " << f[0] + 1 << " " << f[1] + 1 << " " << f[2] + 1 << "\n";
        out.flush();
        if (!out) throw MeshError(path + ": cannot write (disk full?)");
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw MeshError(path + ": cannot replace: " + ec.message());
}

}  // namespace matpoint
