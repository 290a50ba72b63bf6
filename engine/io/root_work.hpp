// Work that one process (rank 0 of a communicator) does between collective calls: a run
// file's lock and XDMF sidecar (output_hdf5.cpp), a checkpoint's metadata or a picture
// (scripting/distributed.hpp, on_root). Every process learns whether it failed and throws
// the same lpm::Error, so that none waits in the next collective for one that has failed
// and no MPI_Abort is needed to end the run. Collective over comm.
#pragma once
#include <functional>

namespace lpm {

// comm points at an MPI_Comm (null: a serial file or run, and fn runs where root is true).
// root must be true on rank 0 of comm and false elsewhere.
void on_root_of(const void* comm, bool root, const std::function<void()>& fn);

// Work every process of comm does (its rows of a collectively written file): when fn throws
// on any process, every process throws the lowest failing rank's message as an lpm::Error.
// Null comm: fn just runs. Collective over comm.
void on_every_process_of(const void* comm, const std::function<void()>& fn);

}  // namespace lpm
