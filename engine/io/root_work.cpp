#include "engine/io/root_work.hpp"

#include <exception>
#include <string>

#include "engine/core/types.hpp"

#ifdef LPM_HDF5_PARALLEL
#include <mpi.h>
#endif

namespace lpm {

void on_root_of(const void* comm, bool root, const std::function<void()>& fn) {
  if (!comm) {
    if (root) fn();
    return;
  }
#ifdef LPM_HDF5_PARALLEL
  const MPI_Comm c = *static_cast<const MPI_Comm*>(comm);
  int rank = 0;
  MPI_Comm_rank(c, &rank);
  LPM_REQUIRE(root == (rank == 0), "the process doing rank 0's work must be rank 0 of its communicator");
  std::string error;
  if (root) {
    try {
      fn();
    } catch (const std::exception& e) {
      error = e.what();
      if (error.empty()) error = "rank 0 failed";
    } catch (...) {
      error = "rank 0 failed";
    }
  }
  int length = static_cast<int>(error.size());
  MPI_Bcast(&length, 1, MPI_INT, 0, c);
  if (length == 0) return;
  error.resize(static_cast<std::size_t>(length));
  MPI_Bcast(error.data(), length, MPI_CHAR, 0, c);
  throw Error(error);
#else
  if (root) fn();
#endif
}

}  // namespace lpm
