// Memory bandwidth of this machine, STREAM-style [McCalpin 1995]: copy and triad over arrays far
// larger than the caches, best of 10 repetitions. For the roofline ratio in README.md.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

int main(int argc, char** argv) {
    const int threads = argc > 1 ? std::atoi(argv[1]) : 1;
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    const std::size_t n = std::size_t(1) << 25;  // 32 Mi doubles = 256 MiB per array
    std::vector<double> a(n, 1.0), b(n, 2.0), c(n, 0.0);
    double best_copy = 1e30, best_triad = 1e30;
    for (int rep = 0; rep < 10; ++rep) {
        auto t0 = std::chrono::steady_clock::now();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const auto& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) c[i] = a[i];
        });
        auto t1 = std::chrono::steady_clock::now();
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n), [&](const auto& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) a[i] = b[i] + 3.0 * c[i];
        });
        auto t2 = std::chrono::steady_clock::now();
        best_copy = std::min(best_copy, std::chrono::duration<double>(t1 - t0).count());
        best_triad = std::min(best_triad, std::chrono::duration<double>(t2 - t1).count());
    }
    std::printf("threads %d: copy %.2f GB/s, triad %.2f GB/s (checksum %g)\n", threads, 2.0 * 8 * n / best_copy / 1e9,
                3.0 * 8 * n / best_triad / 1e9, a[n / 2]);
    return 0;
}
