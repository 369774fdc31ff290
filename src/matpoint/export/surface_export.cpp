// Fluid surfaces through OpenVDB: volume fraction -> narrow-band level set (.vdb) -> mesh (.obj).
#include <openvdb/openvdb.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/LevelSetFilter.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <tbb/parallel_for.h>

#include <cmath>
#include <filesystem>
#include <mutex>

#include "matpoint/core/errors.h"
#include "matpoint/core/format.h"
#include "matpoint/export/exports.h"

namespace matpoint {

namespace {

void init_openvdb() {
    static std::once_flag once;
    std::call_once(once, [] { openvdb::initialize(); });
}

/// Cubic B-spline kernel of support 2h, normalised in 3D: W(q) = 1/(pi h^3) {1 - 3/2 q^2 + 3/4 q^3
/// for q < 1; 1/4 (2 - q)^3 for q < 2} [Monaghan 1992, eq. 2.6].
double cubic_kernel(double q) {
    if (q >= 2) return 0;
    if (q < 1) return 1 - 1.5 * q * q + 0.75 * q * q * q;
    const double t = 2 - q;
    return 0.25 * t * t * t;
}

TriangleMesh mesh_of(const openvdb::FloatGrid& grid) {
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(grid, points, triangles, quads, 0.0, 0.0);
    TriangleMesh m;
    m.vertices.reserve(points.size());
    for (const auto& p : points) m.vertices.emplace_back(p[0], p[1], p[2]);
    // volumeToMesh winds its polygons clockwise seen from outside a level set (negative inside):
    // reversed here so that the normals face out.
    for (const auto& t : triangles) m.faces.push_back({int(t[0]), int(t[2]), int(t[1])});
    for (const auto& q : quads) {
        m.faces.push_back({int(q[0]), int(q[2]), int(q[1])});
        m.faces.push_back({int(q[0]), int(q[3]), int(q[2])});
    }
    return m;
}

}  // namespace

std::vector<std::size_t> surface_particles(const FrameData& f, const CacheScene& scene, bool all_particles) {
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < f.n; ++i) {
        const int m = f.material[i];
        if (all_particles || (m >= 0 && std::size_t(m) < scene.materials.size() && scene.materials[std::size_t(m)].fluid()))
            rows.push_back(i);
    }
    return rows;
}

/// The volume fraction phi = sum V_p W(|x - x_p| / h) / (pi h^3) of the particles `rows` on a
/// grid of voxel vs, splatted in fixed chunks of particles (each into its own grid, in parallel),
/// then summed in chunk order: the same sums in the same order for any thread count.
openvdb::FloatGrid::Ptr volume_fraction(const FrameData& f, const std::vector<std::size_t>& rows,
                                        const std::vector<double>& volume, double h, double vs,
                                        const openvdb::math::Transform::Ptr& transform) {
    constexpr std::size_t chunk = 8192;
    const std::size_t chunks = (rows.size() + chunk - 1) / chunk;
    std::vector<openvdb::FloatGrid::Ptr> parts(chunks);
    const double norm = 1 / (M_PI * h * h * h);
    const int reach = int(std::ceil(2 * h / vs));
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
        auto grid = openvdb::FloatGrid::create(0.0f);
        grid->setTransform(transform);
        auto acc = grid->getAccessor();
        for (std::size_t k = c * chunk; k < std::min(rows.size(), (c + 1) * chunk); ++k) {
            const std::size_t i = rows[k];
            const openvdb::Vec3d x(f.position[3 * i], f.position[3 * i + 1], f.position[3 * i + 2]);
            if (!x.isFinite()) continue;
            const openvdb::Vec3d ix = x / vs;
            const openvdb::Coord c0(int(std::floor(ix[0])), int(std::floor(ix[1])), int(std::floor(ix[2])));
            const double w0 = volume[k] * norm;
            for (int a = -reach; a <= reach + 1; ++a)
                for (int b = -reach; b <= reach + 1; ++b)
                    for (int d = -reach; d <= reach + 1; ++d) {
                        const openvdb::Coord ijk = c0.offsetBy(a, b, d);
                        const double q = (openvdb::Vec3d(ijk[0], ijk[1], ijk[2]) - ix).length() * vs / h;
                        if (q >= 2) continue;
                        const float w = float(w0 * cubic_kernel(q));
                        acc.modifyValue(ijk, [w](float& v) { v += w; });
                    }
        }
        parts[c] = grid;
    });
    openvdb::FloatGrid::Ptr fraction = openvdb::FloatGrid::create(0.0f);
    fraction->setTransform(transform);
    for (auto& p : parts) openvdb::tools::compSum(*fraction, *p);
    return fraction;
}

/// Writes the level set to vdb_path and its mesh to obj_path (either may be empty: not written).
void write_surface_files(const openvdb::FloatGrid::Ptr& surface, const FrameData& f, std::size_t particles, double vs,
                         const std::string& vdb_path, const std::string& obj_path) {
    if (!vdb_path.empty()) {
        const std::string tmp = vdb_path + ".tmp";
        try {
            openvdb::io::File file(tmp);
            file.write({surface});
            file.close();
        } catch (const openvdb::Exception& e) {
            throw IoError(vdb_path + ": cannot write: " + e.what());
        }
        std::error_code ec;
        std::filesystem::rename(tmp, vdb_path, ec);
        if (ec) throw IoError(vdb_path + ": cannot replace: " + ec.message());
    }
    if (!obj_path.empty()) {
        const TriangleMesh m = surface->activeVoxelCount() > 0 ? mesh_of(*surface) : TriangleMesh{};
        try {
            write_obj(m, obj_path,
                      "matpoint fluid surface, t = " + format_number(f.time) + " s, " + std::to_string(particles) +
                          " particles, voxel " + format_number(vs) + " m");
        } catch (const MeshError& e) {
            throw IoError(e.what());
        }
    }
}

SurfaceSummary write_surface(const FrameData& f, const CacheScene& scene, const SurfaceSettings& s,
                             const std::string& vdb_path, const std::string& obj_path) {
    if (f.dim != 3)
        throw InputError(scene.path + ": a " + std::to_string(f.dim) +
                         "D cache has no surface to export (vdb and obj need a 3D cache; use ply or vtk)");
    if (!(s.voxel > 0.05 && s.voxel <= 2)) throw InputError("--voxel: expected a fraction of the spacing in (0.05, 2]");
    init_openvdb();
    const std::vector<std::size_t> rows = surface_particles(f, scene, s.all_particles);
    SurfaceSummary summary;
    summary.particles = rows.size();

    // Particle volumes and the spacing h (the mean of V^(1/3)).
    std::vector<double> volume(rows.size());
    double spacing_sum = 0;
    for (std::size_t k = 0; k < rows.size(); ++k) {
        const std::size_t i = rows[k];
        const int m = f.material[i];
        const double density = m >= 0 && std::size_t(m) < scene.materials.size() ? scene.materials[std::size_t(m)].density : 0.0;
        volume[k] = density > 0 ? f.mass[i] / density : std::pow(0.5 * scene.dx, 3);
        spacing_sum += std::cbrt(volume[k]);
    }
    const double h = rows.empty() ? 0.5 * scene.dx : spacing_sum / double(rows.size());
    const double vs = s.voxel * h;
    summary.voxel_size = vs;
    const auto transform = openvdb::math::Transform::createLinearTransform(vs);

    openvdb::FloatGrid::Ptr fraction = volume_fraction(f, rows, volume, h, vs, transform);

    // phi = 1/2 - fraction is negative inside; its zero contour becomes a signed-distance band.
    openvdb::FloatGrid::Ptr surface;
    if (fraction->activeVoxelCount() > 0) {
        for (auto it = fraction->beginValueOn(); it; ++it) it.setValue(0.5f - *it);
        fraction->tree().root().setBackground(0.5f, true);
        surface = openvdb::tools::levelSetRebuild(*fraction, 0.0f, float(s.half_width), &*transform);
        if (s.smooth > 0 && surface->activeVoxelCount() > 0) {
            openvdb::tools::LevelSetFilter<openvdb::FloatGrid> filter(*surface);
            for (int k = 0; k < s.smooth; ++k) filter.meanCurvature();
        }
    } else {
        surface = openvdb::createLevelSet<openvdb::FloatGrid>(vs, s.half_width);
    }
    surface->setName("surface");
    surface->setGridClass(openvdb::GRID_LEVEL_SET);
    surface->insertMeta("time", openvdb::DoubleMetadata(f.time));
    surface->insertMeta("particles", openvdb::Int64Metadata(openvdb::Int64(rows.size())));
    summary.active_voxels = std::size_t(surface->activeVoxelCount());

    write_surface_files(surface, f, rows.size(), vs, vdb_path, obj_path);
    return summary;
}

TriangleMesh read_vdb_surface(const std::string& vdb_path) {
    init_openvdb();
    try {
        openvdb::io::File file(vdb_path);
        file.open();
        openvdb::GridBase::Ptr base = file.readGrid("surface");
        file.close();
        auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(base);
        if (!grid) throw IoError(vdb_path + ": grid \"surface\" is not a float grid");
        return grid->activeVoxelCount() > 0 ? mesh_of(*grid) : TriangleMesh{};
    } catch (const openvdb::Exception& e) {
        throw IoError(vdb_path + ": " + e.what());
    }
}

}  // namespace matpoint
