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

void on_every_process_of(const void* comm, const std::function<void()>& fn) {
  if (!comm) {
    fn();
    return;
  }
#ifdef LPM_HDF5_PARALLEL
  const MPI_Comm c = *static_cast<const MPI_Comm*>(comm);
  int rank = 0, size = 1;
  MPI_Comm_rank(c, &rank);
  MPI_Comm_size(c, &size);
  std::string error;
  bool failed = false;
  try {
    fn();
  } catch (const std::exception& e) {
    failed = true;
    error = e.what();
  } catch (...) {
    failed = true;
  }
  if (failed && error.empty()) error = "process " + std::to_string(rank) + " failed";
  int first = failed ? rank : size;
  MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, c);
  if (first == size) return;
  int length = static_cast<int>(error.size());
  MPI_Bcast(&length, 1, MPI_INT, first, c);
  error.resize(static_cast<std::size_t>(length));
  MPI_Bcast(error.data(), length, MPI_CHAR, first, c);
  throw Error(error);
#else
  fn();
#endif
}

}  // namespace lpm
