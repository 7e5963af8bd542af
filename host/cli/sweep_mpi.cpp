#include "host/cli/sweep_mpi.hpp"

#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "host/cli/sweep_results.hpp"
#include "host/core/atomic_file.hpp"

#if defined(GLADIUS_HAVE_MPI)
#include <mpi.h>
#endif

namespace gladius::cli {

#if defined(GLADIUS_HAVE_MPI)

MpiWorld start_mpi() {
  MPI_Init(nullptr, nullptr);
  MpiWorld w;
  MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &w.size);
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, w.rank, MPI_INFO_NULL, &local);
  MPI_Comm_rank(local, &w.local_rank);
  MPI_Comm_free(&local);
  return w;
}

void gather_results(const MpiWorld& world, const std::string& table,
                    const std::filesystem::path& out) {
  // Tables are gathered through MPI, so rank 0 needs no shared file system for them.
  const int length = static_cast<int>(table.size());
  std::vector<int> lengths(static_cast<std::size_t>(world.size));
  MPI_Gather(&length, 1, MPI_INT, lengths.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<int> offsets(lengths.size(), 0);
  std::size_t total = 0;
  for (std::size_t r = 0; r < lengths.size(); ++r) {
    offsets[r] = static_cast<int>(total);
    total += static_cast<std::size_t>(lengths[r]);
  }
  std::string all(world.rank == 0 ? total : 0, '\0');
  MPI_Gatherv(table.data(), length, MPI_CHAR, all.data(), lengths.data(), offsets.data(), MPI_CHAR,
              0, MPI_COMM_WORLD);
  if (world.rank == 0) {
    const auto n = static_cast<std::size_t>(world.size);
    for (std::size_t r = 0; r < n; ++r) {
      write_file_atomically(
          out / results_file_name(std::make_pair(r, n)),
          all.substr(static_cast<std::size_t>(offsets[r]), static_cast<std::size_t>(lengths[r])));
    }
    merge_shard_tables(out);
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

void finish_mpi() {
  MPI_Finalize();
}

void abort_mpi() {
  MPI_Abort(MPI_COMM_WORLD, 1);
  std::exit(1);
}

#else

MpiWorld start_mpi() {
  throw std::runtime_error(
      "--mpi: this gladius was built without MPI; install Open MPI (Debian: libopenmpi-dev) "
      "and reconfigure, or use --shard i/N");
}
void gather_results(const MpiWorld&, const std::string&, const std::filesystem::path&) {}
void finish_mpi() {}
void abort_mpi() {
  std::exit(1);
}

#endif

}  // namespace gladius::cli
