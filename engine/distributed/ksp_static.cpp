#include "engine/distributed/ksp_static.hpp"

#include <petscksp.h>

#include <algorithm>
#include <cmath>

#include "engine/matrix/stiffness.hpp"
#include "engine/model/forces.hpp"
#include "engine/model/stress.hpp"

namespace lpm {

namespace {
void check(PetscErrorCode code, const char* what) {
  if (code) throw Error(detail::concat("PETSc error ", static_cast<int>(code), " in ", what));
}

// This process's share of K(D) = H^T W H (stiffness.hpp), over the part's dofs: the bonds
// whose first end is owned and the owned particles' non-local rows, whose rows of B and C B
// are whole here; over every process the shares add up to the whole body's K.
SpMat owned_stiffness(const Operators& ops, const Halo& halo, const Arr& D) {
  const Index ob = halo.owned_begin(), oe = halo.owned_end();
  Vec wb = bond_weights(ops, D);
  for (Index b = 0; b < ops.bonds; ++b) {
    Index first = ops.particles;
    for (SpMat::InnerIterator it(ops.Ct, b); it; ++it) first = std::min<Index>(first, it.col());
    if (first < ob || first >= oe) wb[b] = 0.0;
  }
  SpMat K = SpMat(ops.B.transpose()) * wb.asDiagonal() * ops.B;
  if (ops.T != 0.0) {
    Vec wp = site_weights(ops, D);
    wp.head(ob).setZero();
    wp.tail(ops.particles - oe).setZero();
    const SpMat CB = ops.C * ops.B;
    K += SpMat(SpMat(CB.transpose()) * wp.asDiagonal() * CB);
  }
  K.prune(0.0);
  return K;
}

struct PetscObjects {  // destroyed in any case
  Mat A = nullptr, A0 = nullptr, pre = nullptr;
  ::Vec x = nullptr, b = nullptr, r = nullptr, f = nullptr;
  KSP ksp = nullptr;
  ~PetscObjects() {
    if (ksp) KSPDestroy(&ksp);
    for (Mat* m : {&A, &A0, &pre})
      if (*m) MatDestroy(m);
    for (::Vec* v : {&x, &b, &r, &f})
      if (*v) VecDestroy(v);
  }
};
}  // namespace

namespace {
// The part's dofs in PETSc's global numbering: the owned ones are contiguous from first.
struct PartDofs {
  int dim;
  Index ob;  // first owned particle
  PetscInt own, first;
  const PetscHalo& halo;
  PetscInt global(Index local_dof) const {
    return static_cast<PetscInt>(halo.global_index(local_dof / dim) * dim + local_dof % dim);
  }
};

// A (and A0, its copy before the constraints, for the reactions) from this process's share
// of K, preallocated from the same insertions (MATPREALLOCATOR).
void assemble(PetscObjects& o, const SpMat& K, const PartDofs& p, MPI_Comm comm) {
  const auto add_all = [&](Mat M) {
    std::vector<PetscInt> cols;
    std::vector<PetscScalar> vals;
    for (Index r = 0; r < K.rows(); ++r) {
      cols.clear();
      vals.clear();
      for (SpMat::InnerIterator it(K, r); it; ++it) {
        cols.push_back(p.global(it.col()));
        vals.push_back(it.value());
      }
      if (cols.empty()) continue;
      const PetscInt row = p.global(r);
      check(MatSetValues(M, 1, &row, static_cast<PetscInt>(cols.size()), cols.data(), vals.data(), ADD_VALUES),
            "MatSetValues");
    }
    check(MatAssemblyBegin(M, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
    check(MatAssemblyEnd(M, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  };
  check(MatCreate(comm, &o.pre), "MatCreate");
  check(MatSetType(o.pre, MATPREALLOCATOR), "MatSetType");
  check(MatSetSizes(o.pre, p.own, p.own, PETSC_DETERMINE, PETSC_DETERMINE), "MatSetSizes");
  check(MatSetUp(o.pre), "MatSetUp");
  add_all(o.pre);
  check(MatCreate(comm, &o.A), "MatCreate");
  check(MatSetType(o.A, MATAIJ), "MatSetType");
  check(MatSetSizes(o.A, p.own, p.own, PETSC_DETERMINE, PETSC_DETERMINE), "MatSetSizes");
  check(MatPreallocatorPreallocate(o.pre, PETSC_TRUE, o.A), "MatPreallocatorPreallocate");
  add_all(o.A);
  check(MatDuplicate(o.A, MAT_COPY_VALUES, &o.A0), "MatDuplicate");
}

// f = f_ext and x = the prescribed values (owned dofs); then K_ff u_f = f_f - K_fc u_c, the
// prescribed rows and columns replaced by the identity.
void constrain(PetscObjects& o, const Vec& f_local, const Constraints& c, const PartDofs& p) {
  check(MatCreateVecs(o.A, &o.x, &o.b), "MatCreateVecs");
  check(VecDuplicate(o.b, &o.f), "VecDuplicate");
  check(VecDuplicate(o.b, &o.r), "VecDuplicate");
  {
    PetscScalar* fb;
    check(VecGetArray(o.f, &fb), "VecGetArray");
    for (PetscInt i = 0; i < p.own; ++i) fb[i] = f_local[p.ob * p.dim + i];
    check(VecRestoreArray(o.f, &fb), "VecRestoreArray");
  }
  check(VecCopy(o.f, o.b), "VecCopy");
  check(VecSet(o.x, 0.0), "VecSet");
  std::vector<PetscInt> rows;
  {
    PetscScalar* xb;
    check(VecGetArray(o.x, &xb), "VecGetArray");
    for (std::size_t i = 0; i < c.dofs.size(); ++i) {
      const PetscInt g = p.global(c.dofs[i]);
      rows.push_back(g);
      xb[g - p.first] = c.values[static_cast<Index>(i)];
    }
    check(VecRestoreArray(o.x, &xb), "VecRestoreArray");
  }
  check(MatZeroRowsColumns(o.A, static_cast<PetscInt>(rows.size()), rows.data(), 1.0, o.x, o.b),
        "MatZeroRowsColumns");
}

// A direct solve (MUMPS) where PETSc has it, else CG + GAMG; -ksp_* options override.
// Returns the method's name.
std::string solve(PetscObjects& o, MPI_Comm comm) {
  check(KSPCreate(comm, &o.ksp), "KSPCreate");
  check(KSPSetOperators(o.ksp, o.A, o.A), "KSPSetOperators");
  PC pc;
  check(KSPGetPC(o.ksp, &pc), "KSPGetPC");
#if defined(PETSC_HAVE_MUMPS)
  check(KSPSetType(o.ksp, KSPPREONLY), "KSPSetType");
  check(PCSetType(pc, PCLU), "PCSetType");
  check(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS), "PCFactorSetMatSolverType");
#else
  check(KSPSetType(o.ksp, KSPCG), "KSPSetType");
  check(PCSetType(pc, PCGAMG), "PCSetType");
  check(KSPSetTolerances(o.ksp, 1e-12, 1e-50, PETSC_DEFAULT, 10000), "KSPSetTolerances");
#endif
  check(KSPSetFromOptions(o.ksp), "KSPSetFromOptions");
  check(KSPSetInitialGuessNonzero(o.ksp, PETSC_FALSE), "KSPSetInitialGuessNonzero");
  check(KSPSolve(o.ksp, o.b, o.x), "KSPSolve");
  KSPConvergedReason reason;
  check(KSPGetConvergedReason(o.ksp, &reason), "KSPGetConvergedReason");
  if (reason < 0) {
    PCFailedReason pcr;
    PCGetFailedReason(pc, &pcr);
    throw Error(detail::concat(
        "the distributed static solve failed (KSP reason ", static_cast<int>(reason), ", PC reason ",
        static_cast<int>(pcr), "): K_ff is singular when the prescribed displacements leave a rigid "
        "motion free or a part of the body is loose"));
  }
  KSPType kt;
  PCType pt;
  MatSolverType st = nullptr;
  KSPGetType(o.ksp, &kt);
  PCGetType(pc, &pt);
  PCFactorGetMatSolverType(pc, &st);
  return detail::concat(kt, " + ", pt, st ? detail::concat(" (", st, ")") : std::string());
}

// The residual of the eliminated system, the reactions K u - f_ext at the prescribed dofs
// (summed per prescribed set over every process) and the displacement with its ghosts.
void collect(PetscObjects& o, const Constraints& c, const PartDofs& p, std::size_t sets,
             PartStaticSolution& s) {
  PetscReal rn = 0, bn = 0;
  check(MatMult(o.A, o.x, o.r), "MatMult");
  check(VecAXPY(o.r, -1.0, o.b), "VecAXPY");
  check(VecNorm(o.r, NORM_2, &rn), "VecNorm");
  check(VecNorm(o.b, NORM_2, &bn), "VecNorm");
  s.residual = bn > 0 ? rn / bn : rn;
  check(MatMult(o.A0, o.x, o.r), "MatMult");
  check(VecAXPY(o.r, -1.0, o.f), "VecAXPY");
  s.reaction_totals.assign(sets, 0.0);
  {
    const PetscScalar *rb, *xb;
    check(VecGetArrayRead(o.r, &rb), "VecGetArrayRead");
    check(VecGetArrayRead(o.x, &xb), "VecGetArrayRead");
    for (std::size_t i = 0; i < c.dofs.size(); ++i)
      s.reaction_totals[static_cast<std::size_t>(c.owner[i])] += rb[p.global(c.dofs[i]) - p.first];
    for (PetscInt i = 0; i < p.own; ++i) s.displacement[p.ob * p.dim + i] = xb[i];
    check(VecRestoreArrayRead(o.x, &xb), "VecRestoreArrayRead");
    check(VecRestoreArrayRead(o.r, &rb), "VecRestoreArrayRead");
  }
  if (!s.reaction_totals.empty())
    p.halo.sum(s.reaction_totals.data(), static_cast<int>(s.reaction_totals.size()));
  p.halo.update_ghosts(s.displacement.data(), p.dim);
  s.constrained = static_cast<Index>(p.halo.sum(static_cast<double>(c.dofs.size())));
}
}  // namespace

PartStaticSolution solve_static_part(const Body& part, const Operators& ops, const PetscHalo& halo,
                                     const StaticProblem& problem, const Arr& D) {
  LPM_REQUIRE(ops.B.rows() == ops.bonds, "solve_static_part needs the operators' CSR B");
  const int dim = part.dim();
  const Index ob = halo.owned_begin(), oe = halo.owned_end();
  const PartDofs p{dim, ob, static_cast<PetscInt>((oe - ob) * dim),
                   static_cast<PetscInt>(halo.global_index(ob) * dim), halo};
  const Constraints c = constraints_of(problem, part);
  PetscObjects o;
  assemble(o, owned_stiffness(ops, halo, D), p, halo.comm());
  constrain(o, external_force(problem, part), c, p);
  PartStaticSolution s;
  s.method = solve(o, halo.comm());
  s.displacement = Vec::Zero(ops.dofs);
  collect(o, c, p, problem.displacements.size(), s);
  return s;
}

PartQuasiStaticSolver::PartQuasiStaticSolver(const Body& part, const Operators& ops,
                                             const PetscHalo& halo, const DamageLaw& law,
                                             StaticProblem problem, QuasiStaticOptions options,
                                             const OrientedH_S* oriented)
    : part_(part),
      ops_(ops),
      halo_(halo),
      problem_(std::move(problem)),
      damage_(ops, law, options, &halo, oriented),
      u_(Vec::Zero(ops.dofs)) {
  LPM_REQUIRE(!part.material().varies_by_particle(),
              "the quasi-static solver takes a uniform material: its damage iteration has one "
              "strength (random fields step in dynamic runs only)");
}

PartQuasiStaticSolver::~PartQuasiStaticSolver() = default;

void PartQuasiStaticSolver::set_damage(const Arr& D) { damage_.set_damage(D); }

PartLoadStep PartQuasiStaticSolver::step(double load_factor) {
  LPM_REQUIRE(std::isfinite(load_factor), "load factor ", load_factor, " is not finite");
  StaticProblem scaled = problem_;
  for (auto& d : scaled.displacements) {
    d.value *= load_factor;
    for (double& v : d.values) v *= load_factor;
  }
  for (auto& t : scaled.tractions) t.value *= load_factor;
  if (scaled.forces.size()) scaled.forces *= load_factor;
  PartLoadStep report;
  report.load_factor = load_factor;
  const DamageIteration::Result r = damage_.step([&](const Arr& D) -> const Vec& {
    report.solution = solve_static_part(part_, ops_, halo_, scaled, D);
    return report.solution.displacement;
  });
  damage_.report(r, report);
  u_ = report.solution.displacement;
  return report;
}

}  // namespace lpm
