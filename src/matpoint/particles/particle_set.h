#pragma once
/// Struct-of-arrays particle set.
#include <cstdint>
#include <cstring>

#include <tbb/parallel_for.h>
#include <numeric>
#include <vector>

#include "matpoint/core/types.h"

namespace matpoint {

/// Every attribute is one array of length size(). Units: x [m], v [m/s], m [kg], V0 [m^3] (reference
/// volume, at J = 1), F [-] deformation gradient, J = det F [-], C [1/s] APIC affine matrix (also the
/// velocity gradient used to update F), material: index into the simulation's materials, body: index
/// into its bodies, id: stable 64-bit identifier that survives every reordering.
///
/// Fluid models read only J; their F stays at the identity (see Material::uses_F).
/// Storage unit of the reusable reordering buffer (aligned for every particle attribute).
struct alignas(16) PermuteChunk {
    unsigned char bytes[16];
};

template <class T, int dim>
struct ParticleSet {
    std::vector<Vec<T, dim>> x;
    std::vector<Vec<T, dim>> v;
    std::vector<T> m;
    std::vector<T> V0;
    std::vector<Mat<T, dim>> F;
    std::vector<T> J;
    std::vector<Mat<T, dim>> C;
    std::vector<std::int32_t> material;
    std::vector<std::int32_t> body;
    std::vector<std::int64_t> id;

    std::size_t size() const { return x.size(); }

    void push_back(const Vec<T, dim>& xp, const Vec<T, dim>& vp, T mp, T V0p, T Jp, std::int32_t mat,
                   std::int32_t bod) {
        x.push_back(xp);
        v.push_back(vp);
        m.push_back(mp);
        V0.push_back(V0p);
        F.push_back(Mat<T, dim>::Identity());
        J.push_back(Jp);
        C.push_back(Mat<T, dim>::Zero());
        material.push_back(mat);
        body.push_back(bod);
        id.push_back(static_cast<std::int64_t>(id.size()));
    }

    /// Reorder every attribute so that new position k holds old particle perm[k]. scratch is a
    /// reusable buffer (grown once, never freed here): no allocation per step.
    void permute(const std::vector<std::uint32_t>& perm, std::vector<PermuteChunk>& scratch) {
        apply(x, perm, scratch);
        apply(v, perm, scratch);
        apply(m, perm, scratch);
        apply(V0, perm, scratch);
        apply(F, perm, scratch);
        apply(J, perm, scratch);
        apply(C, perm, scratch);
        apply(material, perm, scratch);
        apply(body, perm, scratch);
        apply(id, perm, scratch);
    }
    void permute(const std::vector<std::uint32_t>& perm) {
        std::vector<PermuteChunk> scratch;
        permute(perm, scratch);
    }

private:
    template <class A>
    static void apply(std::vector<A>& a, const std::vector<std::uint32_t>& perm, std::vector<PermuteChunk>& scratch) {
        // Eigen's fixed-size types hold their coefficients inline: copying bytes copies them.
        static_assert(alignof(A) <= alignof(PermuteChunk));
        const std::size_t n = perm.size();
        const std::size_t words = (n * sizeof(A) + sizeof(PermuteChunk) - 1) / sizeof(PermuteChunk);
        if (scratch.size() < words) scratch.resize(words);
        A* out = reinterpret_cast<A*>(scratch.data());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& r) {
            for (std::size_t k = r.begin(); k != r.end(); ++k)
                std::memcpy(static_cast<void*>(out + k), static_cast<const void*>(&a[perm[k]]), sizeof(A));
        });
        std::memcpy(static_cast<void*>(a.data()), out, n * sizeof(A));
    }
};

}  // namespace matpoint
