#pragma once
/// Loops over index ranges, in parallel only where it pays.
#include <cstddef>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace matpoint {

/// Calls f(range) over [0, n) in chunks of `grain`, through tbb::parallel_for only when there are
/// at least two chunks: a parallel_for of one chunk still spawns a task, which on the small
/// levels of a multigrid cycle cost more than their work (measured). Each index is visited once
/// either way, so per-index results are the same for any thread count.
template <class F>
void parallel_ranges(std::size_t n, std::size_t grain, F&& f) {
    if (n <= grain) {
        if (n > 0) f(tbb::blocked_range<std::size_t>(0, n, grain));
        return;
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), f);
}

}  // namespace matpoint
