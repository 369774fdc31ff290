// libFuzzer target: mesh files through assimp into a MeshSolid (welding, repair, CGAL inside
// tests, volume). The first byte picks the format (the extension assimp is told); the rest is the
// file. A MeshError is the acceptable outcome for a bad file; anything else is a defect.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "matpoint/geometry/mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 1) return 0;
    static const char* extensions[] = {".obj", ".stl", ".ply", ".off", ".gltf", ".glb"};
    const std::string path = "/tmp/matpoint_fuzz_mesh_" + std::to_string(getpid()) + extensions[data[0] % 6];
    if (FILE* f = std::fopen(path.c_str(), "wb")) {
        std::fwrite(data + 1, 1, size - 1, f);
        std::fclose(f);
    } else {
        return 0;
    }
    try {
        matpoint::TriangleMesh mesh = matpoint::load_triangle_mesh(path);
        if (mesh.faces.size() <= 5000) {
            const auto inside = data[0] & 8 ? matpoint::InsideMethod::winding_number : matpoint::InsideMethod::side_of_mesh;
            const auto repair = data[0] & 16 ? matpoint::MeshRepair::fill_holes : matpoint::MeshRepair::none;
            matpoint::MeshSolid solid(std::move(mesh), inside, repair, "fuzz");
            (void)solid.volume();
            const matpoint::Vec<double, 3> centre = 0.5 * (solid.bounds_min() + solid.bounds_max());
            (void)solid.inside(centre);
            (void)solid.signed_distance(centre);
        }
    } catch (const matpoint::MeshError&) {
    }
    std::remove(path.c_str());
    return 0;
}
