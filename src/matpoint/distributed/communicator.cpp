#include "matpoint/distributed/communicator.h"

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#ifdef MATPOINT_MPI
// The C API only: without these, Open MPI's mpi.h pulls in its deprecated C++ bindings.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace matpoint {

namespace {

#ifdef MATPOINT_MPI
bool g_started_mpi = false;
#endif

/// Adds the seconds of its scope to the communicator's waiting time.
struct Clock {
    double& into;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    explicit Clock(double& s) : into(s) {}
    ~Clock() { into += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
};

#ifdef MATPOINT_MPI
void check(int rc, const char* what) {
    if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}
/// MPI counts and displacements are int: a payload past 2 GiB is refused, not truncated.
int as_count(std::size_t n) {
    if (n > std::size_t(0x7fffffff)) throw std::runtime_error("MPI: a message over 2 GiB");
    return int(n);
}
#endif

}  // namespace

Communicator& Communicator::world() {
    static Communicator c;
    return c;
}

bool Communicator::available() {
#ifdef MATPOINT_MPI
    return true;
#else
    return false;
#endif
}

void Communicator::initialise(int* argc, char*** argv) {
    const bool launched = std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
#ifdef MATPOINT_MPI
    if (!launched) return;
    int provided = 0;
    // Threads inside a rank (oneTBB) never call MPI: the main thread does all communication.
    check(MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    g_started_mpi = true;
    Communicator& c = world();
    MPI_Comm_rank(MPI_COMM_WORLD, &c.m_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &c.m_size);
#else
    (void)argc, (void)argv;
    if (launched && std::getenv("OMPI_COMM_WORLD_SIZE") && std::strcmp(std::getenv("OMPI_COMM_WORLD_SIZE"), "1") != 0)
        throw std::runtime_error("started by mpirun, but this matpoint was built without MPI (MATPOINT_MPI=OFF)");
#endif
}

void Communicator::finalise() {
#ifdef MATPOINT_MPI
    if (g_started_mpi) MPI_Finalize();
    g_started_mpi = false;
#endif
}

std::vector<Communicator::Bytes> Communicator::exchange(std::vector<Bytes> send) {
    if (int(send.size()) != m_size) throw std::logic_error("Communicator::exchange: one buffer per rank expected");
    if (m_size == 1) return send;
#ifdef MATPOINT_MPI
    Clock clock(m_stats.seconds);
    std::vector<int> send_counts(static_cast<std::size_t>(m_size)), recv_counts(static_cast<std::size_t>(m_size));
    std::vector<int> send_displs(static_cast<std::size_t>(m_size)), recv_displs(static_cast<std::size_t>(m_size));
    std::size_t send_total = 0;
    for (int s = 0; s < m_size; ++s) {
        send_counts[std::size_t(s)] = as_count(send[std::size_t(s)].size());
        send_displs[std::size_t(s)] = as_count(send_total);
        send_total += send[std::size_t(s)].size();
        if (s != m_rank && !send[std::size_t(s)].empty()) {
            m_stats.bytes_sent += send[std::size_t(s)].size();
            ++m_stats.messages;
        }
    }
    check(MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, MPI_COMM_WORLD), "MPI_Alltoall");
    std::size_t recv_total = 0;
    for (int s = 0; s < m_size; ++s) {
        recv_displs[std::size_t(s)] = as_count(recv_total);
        recv_total += std::size_t(recv_counts[std::size_t(s)]);
    }
    Bytes out(send_total), in(recv_total);
    for (int s = 0; s < m_size; ++s)
        if (!send[std::size_t(s)].empty())
            std::memcpy(out.data() + send_displs[std::size_t(s)], send[std::size_t(s)].data(), send[std::size_t(s)].size());
    check(MPI_Alltoallv(out.data(), send_counts.data(), send_displs.data(), MPI_BYTE, in.data(), recv_counts.data(),
                        recv_displs.data(), MPI_BYTE, MPI_COMM_WORLD),
          "MPI_Alltoallv");
    std::vector<Bytes> recv(static_cast<std::size_t>(m_size));
    for (int s = 0; s < m_size; ++s) {
        const char* b = in.data() + recv_displs[std::size_t(s)];
        recv[std::size_t(s)].assign(b, b + recv_counts[std::size_t(s)]);
    }
    return recv;
#else
    return send;
#endif
}

Communicator::Bytes Communicator::all_gather(const Bytes& mine) {
    if (m_size == 1) return mine;
#ifdef MATPOINT_MPI
    Clock clock(m_stats.seconds);
    const int n = as_count(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(m_size)), displs(static_cast<std::size_t>(m_size));
    check(MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD), "MPI_Allgather");
    std::size_t total = 0;
    for (int s = 0; s < m_size; ++s) displs[std::size_t(s)] = as_count(total), total += std::size_t(counts[std::size_t(s)]);
    Bytes all(total);
    m_stats.bytes_sent += mine.size() * std::size_t(m_size - 1);
    check(MPI_Allgatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, MPI_COMM_WORLD),
          "MPI_Allgatherv");
    return all;
#else
    return mine;
#endif
}

void Communicator::gather_into(const Bytes& mine, Bytes& all, std::vector<std::size_t>& offsets, int root) {
    if (m_size == 1) {
        all = mine;
        offsets = {0, mine.size()};
        return;
    }
#ifdef MATPOINT_MPI
    Clock clock(m_stats.seconds);
    const int n = as_count(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(m_size)), displs(static_cast<std::size_t>(m_size));
    check(MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, root, MPI_COMM_WORLD), "MPI_Gather");
    std::size_t total = 0;
    offsets.assign(static_cast<std::size_t>(m_size) + 1, 0);
    for (int s = 0; s < m_size; ++s) {
        displs[std::size_t(s)] = as_count(total), offsets[std::size_t(s)] = total;
        total += std::size_t(counts[std::size_t(s)]);
    }
    offsets.back() = total;
    if (m_rank == root) all.resize(total);
    else m_stats.bytes_sent += mine.size();
    check(MPI_Gatherv(mine.data(), n, MPI_BYTE, m_rank == root ? all.data() : nullptr, counts.data(), displs.data(), MPI_BYTE,
                      root, MPI_COMM_WORLD),
          "MPI_Gatherv");
#else
    (void)root;
#endif
}

void Communicator::broadcast(Bytes& data, int root) {
    if (m_size == 1) return;
#ifdef MATPOINT_MPI
    Clock clock(m_stats.seconds);
    std::uint64_t n = data.size();
    check(MPI_Bcast(&n, 1, MPI_UINT64_T, root, MPI_COMM_WORLD), "MPI_Bcast");
    data.resize(std::size_t(n));
    check(MPI_Bcast(data.data(), as_count(std::size_t(n)), MPI_BYTE, root, MPI_COMM_WORLD), "MPI_Bcast");
#else
    (void)data, (void)root;
#endif
}

void Communicator::broadcast(std::string& s, int root) {
    Bytes b(s.begin(), s.end());
    broadcast(b, root);
    s.assign(b.begin(), b.end());
}

int Communicator::broadcast(int value, int root) {
#ifdef MATPOINT_MPI
    if (m_size == 1) return value;
    Clock clock(m_stats.seconds);
    check(MPI_Bcast(&value, 1, MPI_INT, root, MPI_COMM_WORLD), "MPI_Bcast");
#else
    (void)root;
#endif
    return value;
}

double Communicator::max(double v) {
#ifdef MATPOINT_MPI
    if (m_size == 1) return v;
    Clock clock(m_stats.seconds);
    double out = v;
    check(MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD), "MPI_Allreduce");
    return out;
#else
    return v;
#endif
}

double Communicator::sum(double v) {
    std::vector<double> one{v};
    sum(one);
    return one[0];
}

std::int64_t Communicator::min(std::int64_t v) {
#ifdef MATPOINT_MPI
    if (m_size == 1) return v;
    Clock clock(m_stats.seconds);
    std::int64_t out = v;
    check(MPI_Allreduce(&v, &out, 1, MPI_INT64_T, MPI_MIN, MPI_COMM_WORLD), "MPI_Allreduce");
    return out;
#else
    return v;
#endif
}

std::int64_t Communicator::max(std::int64_t v) {
#ifdef MATPOINT_MPI
    if (m_size == 1) return v;
    Clock clock(m_stats.seconds);
    std::int64_t out = v;
    check(MPI_Allreduce(&v, &out, 1, MPI_INT64_T, MPI_MAX, MPI_COMM_WORLD), "MPI_Allreduce");
    return out;
#else
    return v;
#endif
}

void Communicator::sum(std::vector<std::int64_t>& v) {
#ifdef MATPOINT_MPI
    if (m_size == 1 || v.empty()) return;
    Clock clock(m_stats.seconds);
    check(MPI_Allreduce(MPI_IN_PLACE, v.data(), as_count(v.size()), MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD), "MPI_Allreduce");
#else
    (void)v;
#endif
}

void Communicator::sum(std::vector<double>& v) {
    if (m_size == 1 || v.empty()) return;
    // Gathered and added in rank order on every rank: MPI_Allreduce may associate differently.
    Bytes mine(v.size() * sizeof(double));
    std::memcpy(mine.data(), v.data(), mine.size());
    const Bytes all = all_gather(mine);
    std::vector<double> parts(all.size() / sizeof(double));
    std::memcpy(parts.data(), all.data(), all.size());
    for (std::size_t k = 0; k < v.size(); ++k) {
        double s = 0;
        for (int r = 0; r < m_size; ++r) s += parts[std::size_t(r) * v.size() + k];
        v[k] = s;
    }
}

void Communicator::barrier() {
#ifdef MATPOINT_MPI
    if (m_size == 1) return;
    Clock clock(m_stats.seconds);
    check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier");
#endif
}

void Communicator::abort(int code) {
#ifdef MATPOINT_MPI
    if (g_started_mpi) MPI_Abort(MPI_COMM_WORLD, code);
#endif
    std::exit(code);
}

}  // namespace matpoint
