// PLY point clouds and VTK XML PolyData (.vtp + .pvd) from cache frames.
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "matpoint/core/errors.h"
#include "matpoint/export/exports.h"

namespace matpoint {

static_assert(std::endian::native == std::endian::little, "the PLY and VTK writers write the host's byte order");

namespace {

/// Writes `bytes` to path via path.tmp and a rename.
void write_file(const std::string& path, const std::string& header, const std::vector<char>& body,
                const std::string& trailer) {
    const std::string tmp = path + ".tmp";
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) throw IoError(path + ": cannot create");
        out.write(header.data(), std::streamsize(header.size()));
        out.write(body.data(), std::streamsize(body.size()));
        out.write(trailer.data(), std::streamsize(trailer.size()));
        out.flush();
        if (!out) throw IoError(path + ": cannot write (disk full?)");
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw IoError(path + ": cannot replace: " + ec.message());
}

template <class V>
void put(std::vector<char>& out, V v) {
    char b[sizeof(V)];
    std::memcpy(b, &v, sizeof(V));
    out.insert(out.end(), b, b + sizeof(V));
}

/// Component a of row i of a vector attribute, 0 for the z of a 2D frame.
double component(const std::vector<double>& data, const FrameData& f, std::size_t i, int a) {
    return a < f.dim ? data[i * std::size_t(f.dim) + std::size_t(a)] : 0.0;
}

}  // namespace

void write_ply(const FrameData& f, const CacheScene& scene, const std::string& path) {
    std::ostringstream h;
    h << "ply\nformat binary_little_endian 1.0\n"
      << "comment matpoint particles, frame time " << f.time << " s, " << f.dim << "D cache " << scene.path << "\n"
      << "comment units: position m, velocity m/s, mass kg" << (f.dim == 2 ? " per m depth (z = 0)" : "") << "\n";
    for (std::size_t k = 0; k < scene.materials.size(); ++k)
        h << "comment material " << k << " " << scene.materials[k].name << "\n";
    h << "element vertex " << f.n << "\n"
      << "property double x\nproperty double y\nproperty double z\n"
      << "property double vx\nproperty double vy\nproperty double vz\n"
      << "property double mass\nproperty double J\n"
      << (f.plastic.empty() ? "" : "property double plastic\n")
      << "property int material\nproperty int body\nproperty uint id\n"
      << "end_header\n";
    std::vector<char> body;
    body.reserve(f.n * (9 * 8 + 3 * 4));
    for (std::size_t i = 0; i < f.n; ++i) {
        for (int a = 0; a < 3; ++a) put(body, component(f.position, f, i, a));
        for (int a = 0; a < 3; ++a) put(body, component(f.velocity, f, i, a));
        put(body, f.mass[i]);
        put(body, f.J[i]);
        if (!f.plastic.empty()) put(body, f.plastic[i]);
        put(body, std::int32_t(f.material[i]));
        put(body, std::int32_t(f.body.empty() ? f.material[i] : f.body[i]));
        put(body, std::uint32_t(f.id[i]));
    }
    write_file(path, h.str(), body, "");
}

void write_vtp(const FrameData& f, const CacheScene& scene, const std::string& path) {
    // Appended raw data: each array is a UInt64 byte count followed by its values; offsets count
    // from the first byte after the '_' marker.
    std::vector<char> data;
    std::ostringstream arrays_points, arrays_verts, arrays_point_data;
    auto begin_array = [&](std::ostringstream& xml, const char* type, const char* name, int components,
                           std::size_t bytes) {
        xml << "        <DataArray type=\"" << type << "\" Name=\"" << name << "\" NumberOfComponents=\"" << components
            << "\" format=\"appended\" offset=\"" << data.size() << "\"/>\n";
        put(data, std::uint64_t(bytes));
    };
    const std::size_t n = f.n;
    begin_array(arrays_points, "Float64", "Points", 3, n * 24);
    for (std::size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) put(data, component(f.position, f, i, a));
    begin_array(arrays_verts, "Int64", "connectivity", 1, n * 8);
    for (std::size_t i = 0; i < n; ++i) put(data, std::int64_t(i));
    begin_array(arrays_verts, "Int64", "offsets", 1, n * 8);
    for (std::size_t i = 0; i < n; ++i) put(data, std::int64_t(i + 1));
    begin_array(arrays_point_data, "Float64", "velocity", 3, n * 24);
    for (std::size_t i = 0; i < n; ++i)
        for (int a = 0; a < 3; ++a) put(data, component(f.velocity, f, i, a));
    begin_array(arrays_point_data, "Float64", "mass", 1, n * 8);
    for (std::size_t i = 0; i < n; ++i) put(data, f.mass[i]);
    begin_array(arrays_point_data, "Float64", "J", 1, n * 8);
    for (std::size_t i = 0; i < n; ++i) put(data, f.J[i]);
    if (!f.plastic.empty()) {  // the plastic models' state (io/particle_cache.h)
        begin_array(arrays_point_data, "Float64", "plastic", 1, n * 8);
        for (std::size_t i = 0; i < n; ++i) put(data, f.plastic[i]);
    }
    begin_array(arrays_point_data, "Int32", "material", 1, n * 4);
    for (std::size_t i = 0; i < n; ++i) put(data, std::int32_t(f.material[i]));
    begin_array(arrays_point_data, "Int32", "body", 1, n * 4);
    for (std::size_t i = 0; i < n; ++i) put(data, std::int32_t(f.body.empty() ? f.material[i] : f.body[i]));
    begin_array(arrays_point_data, "Int64", "id", 1, n * 8);
    for (std::size_t i = 0; i < n; ++i) put(data, std::int64_t(f.id[i]));

    std::ostringstream h;
    h.precision(17);
    h << "<?xml version=\"1.0\"?>\n"
      << "<!-- matpoint particles, " << f.dim << "D cache " << scene.path << "; units m, m/s, kg -->\n"
      << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
      << "  <PolyData>\n"
      << "    <FieldData>\n      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">"
      << f.time << "</DataArray>\n    </FieldData>\n"
      << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
      << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
      << "      <PointData Scalars=\"J\" Vectors=\"velocity\">\n"
      << arrays_point_data.str() << "      </PointData>\n"
      << "      <Points>\n" << arrays_points.str() << "      </Points>\n"
      << "      <Verts>\n" << arrays_verts.str() << "      </Verts>\n"
      << "    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";
    write_file(path, h.str(), data, "\n  </AppendedData>\n</VTKFile>\n");
}

void write_pvd(const std::vector<std::pair<double, std::string>>& frames, const std::string& path) {
    std::ostringstream x;
    x.precision(17);
    x << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      << "  <Collection>\n";
    for (const auto& [t, file] : frames)
        x << "    <DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << file << "\"/>\n";
    x << "  </Collection>\n</VTKFile>\n";
    write_file(path, x.str(), {}, "");
}

}  // namespace matpoint
