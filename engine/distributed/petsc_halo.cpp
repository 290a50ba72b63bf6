#include "engine/distributed/petsc_halo.hpp"

#include <chrono>
#include <limits>
#include <string>

namespace lpm {

namespace {
void check(PetscErrorCode code, const char* what) {
  if (code) throw Error(detail::concat("PETSc error ", static_cast<int>(code), " in ", what));
}
constexpr const char* kDifferentBodies =
    "the processes built different bodies: a predicate given to remove_particles must be a "
    "function of the position alone, the same on every process";

void check_mpi(int code, const char* what) {
  if (code != MPI_SUCCESS) throw Error(detail::concat("MPI error ", code, " in ", what));
}
}  // namespace

PetscHalo::PetscHalo(MPI_Comm comm, const PartPlan& plan)
    : comm_(comm), global_(plan.particles), bounds_(plan.bounds) {
  check_mpi(MPI_Comm_rank(comm, &rank_), "MPI_Comm_rank");
  check_mpi(MPI_Comm_size(comm, &size_), "MPI_Comm_size");
  LPM_REQUIRE(plan.rank == rank_ && static_cast<int>(plan.bounds.size()) == size_ + 1,
              "the part was planned for rank ", plan.rank, " of ", plan.bounds.size() - 1,
              ", not rank ", rank_, " of ", size_);
  owned_count_ = plan.owned_end - plan.owned_begin;
  local_owned_begin_ = 0;
  while (local_owned_begin_ < local_count() && global_[local_owned_begin_] < plan.owned_begin) ++local_owned_begin_;
  // Leaves: the ghosts' local values; each points at (owner, index among its owned values).
  for (int w = 1; w <= 3; ++w) {
    std::vector<PetscInt> leaves;
    std::vector<PetscSFNode> remote;
    for (Index q = 0; q < local_count(); ++q) {
      if (q >= owned_begin() && q < owned_end()) continue;
      const int owner = plan.ghost_owner[q];
      for (int a = 0; a < w; ++a) {
        leaves.push_back(static_cast<PetscInt>(q * w + a));
        remote.push_back({owner, static_cast<PetscInt>((global_[q] - bounds_[owner]) * w + a)});
      }
    }
    PetscSF& sf = sf_[w - 1];
    check(PetscSFCreate(comm_, &sf), "PetscSFCreate");
    check(PetscSFSetGraph(sf, static_cast<PetscInt>(owned_count_ * w), static_cast<PetscInt>(leaves.size()),
                          leaves.data(), PETSC_COPY_VALUES, remote.data(), PETSC_COPY_VALUES),
          "PetscSFSetGraph");
    check(PetscSFSetUp(sf), "PetscSFSetUp");
  }
}

PetscHalo::~PetscHalo() {
  for (PetscSF& sf : sf_)
    if (sf) PetscSFDestroy(&sf);
  for (auto& [w, t] : units_) MPI_Type_free(&t);
}

MPI_Datatype PetscHalo::unit(int width) const {
  LPM_REQUIRE(width >= 1, "a field of ", width, " values per particle");
  auto it = units_.find(width);
  if (it != units_.end()) return it->second;
  MPI_Datatype t;
  check_mpi(MPI_Type_contiguous(width, MPI_DOUBLE, &t), "MPI_Type_contiguous");
  check_mpi(MPI_Type_commit(&t), "MPI_Type_commit");
  units_.emplace(width, t);
  return t;
}

void PetscHalo::update_ghosts(double* field, int width) const {
  begin_update(field, width);
  end_update(field, width);
}

// Roots are the owned block of the same array; the leaves (ghosts) lie outside it.
void PetscHalo::begin_update(double* field, int width) const {
  LPM_REQUIRE(width >= 1, "update_ghosts of a field of ", width, " values per particle");
  const double* roots = field + owned_begin() * width;
  PetscSF sf = width <= 3 ? sf_[width - 1] : sf_[0];
  const MPI_Datatype u = width <= 3 ? MPI_DOUBLE : unit(width);
  check(PetscSFBcastBegin(sf, u, roots, field, MPI_REPLACE), "PetscSFBcastBegin");
}

void PetscHalo::end_update(double* field, int width) const {
  LPM_REQUIRE(width >= 1, "update_ghosts of a field of ", width, " values per particle");
  const double* roots = field + owned_begin() * width;
  PetscSF sf = width <= 3 ? sf_[width - 1] : sf_[0];
  const MPI_Datatype u = width <= 3 ? MPI_DOUBLE : unit(width);
  const auto t0 = std::chrono::steady_clock::now();
  check(PetscSFBcastEnd(sf, u, roots, field, MPI_REPLACE), "PetscSFBcastEnd");
  seconds_waiting_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bytes_received_ += static_cast<double>(ghost_count() * width) * sizeof(double);
  ++exchanges_;
}

void PetscHalo::sum(double* values, int n) const {
  // Then rank 0's result everywhere: MPI does not promise every rank the same rounding,
  // and processes branch on these sums together (the Lanczos stop, a script's test).
  check_mpi(MPI_Allreduce(MPI_IN_PLACE, values, n, MPI_DOUBLE, MPI_SUM, comm_), "MPI_Allreduce");
  check_mpi(MPI_Bcast(values, n, MPI_DOUBLE, 0, comm_), "MPI_Bcast");
}

double PetscHalo::max(double x) const {
  check_mpi(MPI_Allreduce(MPI_IN_PLACE, &x, 1, MPI_DOUBLE, MPI_MAX, comm_), "MPI_Allreduce");
  return x;
}

void PetscHalo::max_location(double& key, Index& global, double* payload, int n) const {
  // MAXLOC keeps the lowest rank among equal keys, and ranks own increasing index ranges,
  // so the winner's candidate is the lowest global index among the ties.
  struct {
    double value;
    int rank;
  } in{global >= 0 ? key : -std::numeric_limits<double>::infinity(), rank_}, out{};
  check_mpi(MPI_Allreduce(&in, &out, 1, MPI_DOUBLE_INT, MPI_MAXLOC, comm_), "MPI_Allreduce");
  if (out.value == -std::numeric_limits<double>::infinity()) {
    global = -1;
    return;
  }
  LPM_REQUIRE(n >= 0 && n <= 6, "max_location carries at most 6 values, got ", n);
  double message[8];  // no allocation: trackers call this every step
  if (rank_ == out.rank) {
    message[0] = key;
    message[1] = static_cast<double>(global);
    for (int a = 0; a < n; ++a) message[a + 2] = payload[a];
  }
  check_mpi(MPI_Bcast(message, n + 2, MPI_DOUBLE, out.rank, comm_), "MPI_Bcast");
  key = message[0];
  global = static_cast<Index>(message[1]);
  for (int a = 0; a < n; ++a) payload[a] = message[a + 2];
}

namespace {
// Counts and displacements of every process's rows in particles, with a unit of `width`
// doubles (PetscHalo::unit): MPI's int counts then hold up to 2^31 - 1 particles, not values
// (a 3D stress of 6 values per particle would pass 2^31 doubles at 3.6e8 particles).
struct RowLayout {
  std::vector<int> counts, displs;
  explicit RowLayout(const std::vector<Index>& bounds) {
    LPM_REQUIRE(bounds.back() <= std::numeric_limits<int>::max(), "a gather of ", bounds.back(),
                " particles: more than MPI's int counts hold");
    const std::size_t n = bounds.size() - 1;
    counts.resize(n);
    displs.resize(n);
    for (std::size_t r = 0; r < n; ++r) {
      counts[r] = static_cast<int>(bounds[r + 1] - bounds[r]);
      displs[r] = static_cast<int>(bounds[r]);
    }
  }
};
}  // namespace

std::vector<double> PetscHalo::all_gather(const double* owned, int width) const {
  const RowLayout rows(bounds_);
  const MPI_Datatype row = unit(width);
  std::vector<double> whole(bounds_.back() * width);
  check_mpi(MPI_Allgatherv(owned, rows.counts[rank_], row, whole.data(), rows.counts.data(),
                           rows.displs.data(), row, comm_),
            "MPI_Allgatherv");
  return whole;
}

std::vector<double> PetscHalo::gather_on_root(const double* owned, int width) const {
  const RowLayout rows(bounds_);
  const MPI_Datatype row = unit(width);
  std::vector<double> whole(rank_ == 0 ? bounds_.back() * width : 0);
  check_mpi(MPI_Gatherv(owned, rows.counts[rank_], row, whole.data(), rows.counts.data(),
                        rows.displs.data(), row, 0, comm_),
            "MPI_Gatherv");
  return whole;
}

std::vector<double> PetscHalo::gather_per_process(const double* values, int n) const {
  std::vector<double> all(static_cast<std::size_t>(n) * size_);
  check_mpi(MPI_Allgather(values, n, MPI_DOUBLE, all.data(), n, MPI_DOUBLE, comm_), "MPI_Allgather");
  return all;
}

// `whole`: the whole body, or this process's band of it.
DistributedPart distribute(const Body& whole, MPI_Comm comm) {
  int rank = 0, size = 1;
  check_mpi(MPI_Comm_rank(comm, &rank), "MPI_Comm_rank");
  check_mpi(MPI_Comm_size(comm, &size), "MPI_Comm_size");
  if (!whole.lattice().is_band()) {
    const PartPlan plan = plan_part(whole.lattice(), rank, size);
    return {part_of(whole, plan), std::make_shared<PetscHalo>(comm, plan)};
  }
  // A band: the owned ranges follow from every band's count, and each ghost's reference
  // position must be its owner's. They differ only when the bands removed different
  // particles from the layers they share (a predicate that is no function of the position
  // alone, such as one of math.random), and then no process may go on.
  const Lattice& band = whole.lattice();
  const long long mine = band.owned_end() - band.owned_begin();
  std::vector<long long> counts(size);
  check_mpi(MPI_Allgather(&mine, 1, MPI_LONG_LONG, counts.data(), 1, MPI_LONG_LONG, comm),
            "MPI_Allgather");
  // A plan that fails on one process (a ghost outside the body) fails on all, before the
  // collective construction of the halo.
  PartPlan plan;
  std::string failure;
  try {
    plan = plan_band(band, rank, std::vector<Index>(counts.begin(), counts.end()));
  } catch (const Error& e) {
    failure = e.what();
  }
  int failed = !failure.empty();
  check_mpi(MPI_Allreduce(MPI_IN_PLACE, &failed, 1, MPI_INT, MPI_MAX, comm), "MPI_Allreduce");
  if (failed) throw Error(failure.empty() ? kDifferentBodies : failure);
  DistributedPart out{part_of(whole, plan), std::make_shared<PetscHalo>(comm, plan)};
  const int dim = band.dim();
  Vec X = out.body.lattice().reference_position();
  out.halo->update_ghosts(X.data(), dim);
  int bad = 0;
  for (Index q = 0; q < X.size(); ++q) bad |= X[q] != out.body.lattice().reference_position()[q];
  check_mpi(MPI_Allreduce(MPI_IN_PLACE, &bad, 1, MPI_INT, MPI_MAX, comm), "MPI_Allreduce");
  LPM_REQUIRE(!bad, kDifferentBodies);
  return out;
}

}  // namespace lpm
