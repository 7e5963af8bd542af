// The MPI path of `gladius sweep --mpi`: under `mpirun -np G`, rank r trains shard r/G on GPU
// (node-local rank) and rank 0 gathers every rank's results table into DIR/results.csv.
#pragma once

#include <filesystem>
#include <string>

namespace gladius::cli {

struct MpiWorld {
  int rank = 0;
  int size = 1;
  int local_rank = 0;  // rank among the processes of this host: the GPU it takes
};

// MPI_Init and the world's shape. Throws std::runtime_error when this gladius was built without
// MPI (the message says how to build it with).
MpiWorld start_mpi();
// Sends this rank's results table to rank 0, which writes every shard table into `out` and
// joins them into out/results.csv; every rank returns once that is done.
void gather_results(const MpiWorld& world, const std::string& table,
                    const std::filesystem::path& out);
// MPI_Finalize, or MPI_Abort(1) after an error on one rank (the others would wait forever).
void finish_mpi();
[[noreturn]] void abort_mpi();

}  // namespace gladius::cli
