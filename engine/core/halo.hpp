// What a simulation needs from a distributed run (docs/ARCHITECTURE.md, "Distributed runs"):
// the process holds a part of the body, its owned particles and a layer of ghosts, the
// neighbours its bonds reach on other processes. The engine stays free of MPI: an
// implementation (lpm::distributed, engine/distributed/petsc_halo.hpp) moves the values.
// Every member is collective: all processes call it, in the same order.
#pragma once
#include <vector>

#include "engine/core/types.hpp"

namespace lpm {

class Halo {
 public:
  virtual ~Halo() = default;
  // Local indices [owned_begin, owned_end) of the owned particles; the others are ghosts.
  virtual Index owned_begin() const = 0;
  virtual Index owned_end() const = 0;
  virtual Index local_count() const = 0;
  // The particle's index in the whole body.
  virtual Index global_index(Index local) const = 0;
  // Overwrites the ghost entries of a per-particle field, `width` values per particle
  // (1 for D, S; dim for u), with the values their owners hold.
  virtual void update_ghosts(double* field, int width) const = 0;
  // update_ghosts in two halves, so that work on owned values can run while the ghosts'
  // values travel (the step's products on interior bonds, InternalForce). Between begin and
  // end the owned entries of field must not change and its ghost entries must not be read;
  // one update is in flight at a time per width. The default moves everything at end.
  virtual void begin_update(double* field, int width) const { (void)field, (void)width; }
  virtual void end_update(double* field, int width) const { update_ghosts(field, width); }
  // Sums over processes, in place, of n values.
  virtual void sum(double* values, int n) const = 0;
  double sum(double x) const {
    sum(&x, 1);
    return x;
  }
  virtual double max(double x) const = 0;
  // The largest key over processes; among equal keys the smallest global index. key,
  // global and the n payload values become the winner's on every process (global = -1
  // and key unchanged when no process offers one, i.e. every global is -1).
  virtual void max_location(double& key, Index& global, double* payload, int n) const = 0;
  // The whole body's field, particle-major, from every process's owned values (`owned`
  // points at the part's first owned particle), on every process: for the front end's
  // whole-body fields and gathered output, not for the step.
  virtual std::vector<double> all_gather(const double* owned, int width) const = 0;
  // The same on rank 0 only (empty elsewhere): what rank 0 alone uses (a picture), so that
  // no other process holds the whole field.
  virtual std::vector<double> gather_on_root(const double* owned, int width) const = 0;
  virtual Index global_count() const = 0;
  // n values from every process, in rank order, on every process.
  virtual std::vector<double> gather_per_process(const double* values, int n) const = 0;
  virtual int rank() const = 0;
  virtual int size() const = 0;
};

}  // namespace lpm
