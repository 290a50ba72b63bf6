// The halo of a distributed run on PETSc (halo.hpp, partition.hpp): ghost values move by
// one PetscSF star forest, roots the owned particles, leaves this process's ghosts, in
// PetscSFBcast; reductions are MPI collectives. lpm writes no message passing of its own.
#pragma once
#include <map>
#include <memory>
#include <vector>

#include <mpi.h>
#include <petscsf.h>

#include "engine/core/halo.hpp"
#include "engine/distributed/partition.hpp"

namespace lpm {

class PetscHalo final : public Halo {
 public:
  // Collective over comm; plan is this process's (plan_part with comm's rank and size).
  PetscHalo(MPI_Comm comm, const PartPlan& plan);
  ~PetscHalo() override;
  PetscHalo(const PetscHalo&) = delete;
  PetscHalo& operator=(const PetscHalo&) = delete;

  Index owned_begin() const override { return local_owned_begin_; }
  Index owned_end() const override { return local_owned_begin_ + owned_count_; }
  Index local_count() const override { return static_cast<Index>(global_.size()); }
  Index global_index(Index local) const override { return global_[local]; }
  void update_ghosts(double* field, int width) const override;
  // PetscSFBcastBegin / PetscSFBcastEnd of the same forest (widths 1 to 3).
  void begin_update(double* field, int width) const override;
  void end_update(double* field, int width) const override;
  void sum(double* values, int n) const override;
  using Halo::sum;
  double max(double x) const override;
  void max_location(double& key, Index& global, double* payload, int n) const override;
  int rank() const override { return rank_; }
  int size() const override { return size_; }

  std::vector<double> all_gather(const double* owned, int width) const override;
  std::vector<double> gather_on_root(const double* owned, int width) const override;
  Index global_count() const override { return bounds_.back(); }
  std::vector<double> gather_per_process(const double* values, int n) const override;
  // Bytes of ghost values this process has received by update_ghosts so far (the halo
  // traffic: each ghost's values once per call), and the number of calls.
  double bytes_received() const { return bytes_received_; }
  // Seconds spent inside PetscSFBcastEnd so far: the wait for ghost values that the work
  // between begin_update and end_update did not hide.
  double seconds_waiting() const { return seconds_waiting_; }
  long exchanges() const { return exchanges_; }
  Index ghost_count() const { return local_count() - owned_count_; }
  MPI_Comm comm() const { return comm_; }

 private:
  MPI_Datatype unit(int width) const;
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  std::vector<Index> global_;
  std::vector<Index> bounds_;
  Index local_owned_begin_ = 0, owned_count_ = 0;
  // One star forest per field width 1, 2, 3 with a leaf per value, so that each broadcast is
  // of plain MPI_DOUBLE (a derived unit makes PETSc allocate on every call); other widths
  // use a contiguous unit over sf_[0].
  PetscSF sf_[3] = {nullptr, nullptr, nullptr};
  mutable std::map<int, MPI_Datatype> units_;
  mutable double bytes_received_ = 0.0;
  mutable double seconds_waiting_ = 0.0;
  mutable long exchanges_ = 0;
};

// Builds this process's part of `whole` and its halo over comm (PETSc must be initialised),
// for Simulation(part.body, options, part.halo). `whole` is the whole body, or this
// process's band of it (Lattice::band, every process calling with its own band).
struct DistributedPart {
  Body body;
  std::shared_ptr<PetscHalo> halo;
};
DistributedPart distribute(const Body& whole, MPI_Comm comm);

}  // namespace lpm
