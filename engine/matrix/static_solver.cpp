#include "engine/matrix/static_solver.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "engine/core/interrupt.hpp"
#include "engine/model/forces.hpp"
#include "engine/matrix/stiffness.hpp"
#include "engine/model/stress.hpp"

namespace lpm {

namespace {

const char* axis_name(int axis) { return axis == 0 ? "x" : axis == 1 ? "y" : "z"; }

std::string particle_at(const Body& body, Index particle) {
  const int dim = body.dim();
  const Vec& X = body.lattice().reference_position();
  std::string s = detail::concat("particle ", particle, " at (", X[particle * dim]);
  for (int a = 1; a < dim; ++a) s += detail::concat(", ", X[particle * dim + a]);
  return s + ")";
}

std::string vector_text(const Eigen::VectorXd& v) {
  std::string s = "(";
  for (Index i = 0; i < v.size(); ++i)
    s += detail::concat(i ? ", " : "", std::abs(v[i]) < 1e-12 ? 0.0 : v[i]);
  return s + ")";
}

// A free rigid motion in words. v holds its coefficients on rigid_body_motions' columns
// (translations, then rotations about the centroid scaled by 1/size): u(x) = t + w x (x - c).
// A rotation with t . w = 0 has a fixed axis through c + (w x t) / |w|^2.
std::string describe_rigid_motion(const Eigen::VectorXd& v, const RigidFrame& frame, int dim) {
  static const char* axis[] = {"x", "y", "z"};
  // Dynamic 3-vectors: GCC 12 warns falsely about fixed-size ones in Eigen's AVX-512 code.
  Eigen::VectorXd t = Eigen::VectorXd::Zero(3), w = Eigen::VectorXd::Zero(3);
  Eigen::VectorXd c = Eigen::VectorXd::Zero(3);
  for (int a = 0; a < dim; ++a) {
    t[a] = v[a];
    c[a] = frame.centroid[a];
  }
  for (int a = 0; a < (dim == 2 ? 1 : 3); ++a) w[dim == 2 ? 2 : a] = v[dim + a] / frame.size;
  auto dominant = [](const Eigen::VectorXd& d) {  // index of a coordinate axis along d, or -1
    for (int a = 0; a < 3; ++a)
      if (std::abs(d[a]) > (1 - 1e-6) * d.norm()) return a;
    return -1;
  };
  if (w.norm() * frame.size < 1e-6 * t.norm()) {
    const int a = dominant(t);
    return a >= 0 ? detail::concat("translation ", axis[a])
                  : "translation along " + vector_text((t / t.norm()).head(dim));
  }
  if (std::abs(t.dot(w)) > 1e-6 * t.norm() * w.norm()) {
    return "a screw motion (rotation about " + vector_text(w / w.norm()) +
           " with translation along it)";
  }
  Eigen::VectorXd wxt(3);  // w x t
  wxt << w[1] * t[2] - w[2] * t[1], w[2] * t[0] - w[0] * t[2], w[0] * t[1] - w[1] * t[0];
  const Eigen::VectorXd p = c + wxt / w.squaredNorm();
  const int a = dominant(w);
  const std::string about = a >= 0 ? std::string(axis[a]) : vector_text(w / w.norm());
  return "rotation about " + about +
         (dim == 2 ? " around the point " : " about the axis through ") + vector_text(p.head(dim));
}

// Throws unless the prescribed dofs fix every linearised rigid motion: the rigid motions
// restricted to the prescribed dofs must have full column rank. Their entries are O(1)
// (rotations scaled by the body's size), so a fixing set has singular values of order
// (lattice spacing / body size) or more and a free motion round-off (~1e-16): the threshold
// 1e-9 lies between for bodies up to ~10^8 particles per side.
void check_rigid_modes_fixed(const Body& body, const std::vector<Index>& constrained) {
  const int dim = body.dim();
  const int nmodes = dim == 2 ? 3 : 6;
  // (rigid_body_motions reads an empty list as "all dofs": no rows means nothing fixed.)
  const Eigen::MatrixXd Rc =
      constrained.empty()
          ? Eigen::MatrixXd(0, nmodes)
          : rigid_body_motions(body.lattice().reference_position(), dim, constrained);
  Eigen::MatrixXd V = Eigen::MatrixXd::Identity(nmodes, nmodes);
  int fixed = 0;
  if (Rc.rows() > 0) {
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Rc, Eigen::ComputeFullV);
    const Eigen::VectorXd sv = svd.singularValues();
    for (Index i = 0; i < sv.size(); ++i) fixed += sv[i] > 1e-9 * std::max(1.0, sv[0]);
    V = svd.matrixV();
  }
  if (fixed == nmodes) return;
  std::string free_modes;
  const RigidFrame frame = rigid_frame(body.lattice().reference_position(), dim);
  for (int k = fixed; k < nmodes; ++k) {
    if (!free_modes.empty()) free_modes += "; ";
    free_modes += describe_rigid_motion(V.col(k), frame, dim);
  }
  throw Error(detail::concat(
      "static solve: the body is not constrained enough: the prescribed displacements fix ", fixed,
      " of the ", nmodes, " rigid-body modes of a ", dim, "D body (free: ", free_modes,
      "). Prescribe more displacement components (", constrained.size(),
      " dofs are prescribed now)."));
}

}  // namespace

Constraints constraints_of(const StaticProblem& problem, const Body& body) {
  const int dim = body.dim();
  const Index N = body.lattice().count(), n = N * dim;
  std::vector<int> owner(n, -1);
  Vec value = Vec::Zero(n);
  for (std::size_t e = 0; e < problem.displacements.size(); ++e) {
    const DirichletDofs& bc = problem.displacements[e];
    LPM_REQUIRE(bc.axis >= 0 && bc.axis < dim, "prescribed displacement ", e + 1, ": axis ",
                bc.axis, " does not exist in a ", dim, "D body");
    LPM_REQUIRE(bc.values.empty() || bc.values.size() == bc.particles.size(),
                "prescribed displacement ", e + 1, ": ", bc.values.size(), " values for ",
                bc.particles.size(), " particles");
    for (std::size_t i = 0; i < bc.particles.size(); ++i) {
      const Index p = bc.particles[i];
      LPM_REQUIRE(p >= 0 && p < N, "prescribed displacement ", e + 1, ": particle ", p,
                  " out of range [0, ", N, ")");
      const double v = bc.values.empty() ? bc.value : bc.values[i];
      LPM_REQUIRE(std::isfinite(v), "prescribed displacement ", e + 1, " is not finite");
      owner[p * dim + bc.axis] = static_cast<int>(e);
      value[p * dim + bc.axis] = v;
    }
  }
  Constraints c;
  for (Index d = 0; d < n; ++d) {
    if (owner[d] < 0) continue;
    c.dofs.push_back(d);
    c.owner.push_back(owner[d]);
  }
  c.values.resize(static_cast<Index>(c.dofs.size()));
  for (std::size_t i = 0; i < c.dofs.size(); ++i) c.values[i] = value[c.dofs[i]];
  return c;
}

Vec external_force(const StaticProblem& problem, const Body& body) {
  const int dim = body.dim();
  const Index N = body.lattice().count(), n = N * dim;
  LPM_REQUIRE(problem.forces.size() == 0 || problem.forces.size() == n, "external forces have ",
              problem.forces.size(), " entries, expected ", n, " (particles x dim)");
  Vec f = problem.forces.size() ? problem.forces : Vec::Zero(n);
  LPM_REQUIRE(f.allFinite(), "external forces have non-finite entries");
  const double area = body.particle_area();
  for (std::size_t e = 0; e < problem.tractions.size(); ++e) {
    const Traction& t = problem.tractions[e];
    LPM_REQUIRE(t.axis >= 0 && t.axis < dim, "traction ", e + 1, ": axis ", t.axis,
                " does not exist in a ", dim, "D body");
    LPM_REQUIRE(std::isfinite(t.value), "traction ", e + 1, " is not finite");
    for (Index p : t.particles) {
      LPM_REQUIRE(p >= 0 && p < N, "traction ", e + 1, ": particle ", p, " out of range [0, ", N,
                  ")");
      f[p * dim + t.axis] += t.value * area;
    }
  }
  return f;
}

// ---- StaticSolver ----------------------------------------------------------------------

StaticSolver::StaticSolver(const Body& body, const Operators& ops, std::vector<Index> constrained)
    : body_(body), ops_(ops), constrained_(std::move(constrained)) {
  LPM_REQUIRE(ops.dofs == body.lattice().count() * body.dim(),
              "operators and body disagree on the number of dofs");
  std::sort(constrained_.begin(), constrained_.end());
  constrained_.erase(std::unique(constrained_.begin(), constrained_.end()), constrained_.end());
  for (Index d : constrained_)
    LPM_REQUIRE(d >= 0 && d < ops.dofs, "prescribed dof ", d, " out of range [0, ", ops.dofs, ")");
  check_rigid_modes_fixed(body, constrained_);
  free_index_.assign(ops.dofs, -1);
  std::vector<char> is_constrained(ops.dofs, 0);
  for (Index d : constrained_) is_constrained[d] = 1;
  for (Index d = 0; d < ops.dofs; ++d) {
    if (is_constrained[d]) continue;
    free_index_[d] = static_cast<Index>(free_.size());
    free_.push_back(d);
  }
}

void StaticSolver::set_damage(const Arr& D) {
  const Arr damage = D.size() ? D : Arr::Zero(ops_.particles);
  if (K_.rows() == ops_.dofs && damage.size() == damage_.size() && (damage == damage_).all())
    return;
  K_ = stiffness_matrix(ops_, damage);
  damage_ = damage;
  const Index nf = static_cast<Index>(free_.size());
  if (nf == 0) return;
  // K_ff: the rows and columns of the free dofs, in their order (row-major K, so rows in turn).
  std::vector<Eigen::Triplet<double, int>> t;
  t.reserve(static_cast<std::size_t>(K_.nonZeros()));
  for (Index r = 0; r < nf; ++r) {
    for (SpMat::InnerIterator it(K_, free_[r]); it; ++it) {
      const Index c = free_index_[it.col()];
      if (c >= 0) t.emplace_back(static_cast<int>(r), static_cast<int>(c), it.value());
    }
  }
  Kff_.resize(nf, nf);
  Kff_.setFromTriplets(t.begin(), t.end());
  Kff_.makeCompressed();
  const int dim = body_.dim();
  const char* loose =
      "The prescribed displacements fix every rigid motion, so part of the body is loose: a "
      "particle or piece held by no bond (all its bonds cut by a notch or removed), or by "
      "bonds whose both ends are fully damaged (D = 1)";
  if (!factor_.factorize(Kff_)) {
    const Index d = free_[factor_.failed_dof()];
    throw Error(
        detail::concat("static solve: the stiffness of the free dofs is singular (CHOLMOD: "
                       "not positive definite at dof ",
                       d, ", ", particle_at(body_, d / dim), ", axis ",
                       axis_name(static_cast<int>(d % dim)), "). ", loose, "."));
  }
  // A loose piece can also factorise with a round-off-sized pivot instead of a zero one;
  // CHOLMOD's estimate of 1/cond is then ~1e-16, while a fixed lattice of n particles per side
  // has cond ~ n^2 (1e-12 would need n ~ 10^6 per side).
  const double rc = factor_.rcond();
  if (!(rc > 1e-12)) {
    throw Error(
        detail::concat("static solve: the stiffness of the free dofs is numerically singular"
                       " (CHOLMOD estimate of 1/cond = ",
                       rc, "). ", loose, "."));
  }
}

StaticSolution StaticSolver::solve(const Vec& prescribed, const Vec& f_ext) const {
  LPM_REQUIRE(K_.rows() == ops_.dofs, "StaticSolver::solve before set_damage");
  LPM_REQUIRE(prescribed.size() == static_cast<Index>(constrained_.size()),
              "prescribed values: ", prescribed.size(), " entries for ", constrained_.size(),
              " prescribed dofs");
  LPM_REQUIRE(f_ext.size() == ops_.dofs, "external force has ", f_ext.size(), " entries, expected ",
              ops_.dofs);
  StaticSolution sol;
  sol.constrained = constrained_;
  Vec u = Vec::Zero(ops_.dofs);
  for (std::size_t i = 0; i < constrained_.size(); ++i) u[constrained_[i]] = prescribed[i];
  const Index nf = static_cast<Index>(free_.size());
  if (nf > 0) {
    // rhs_f = f_f - K_fc u_c, read off f - K u0 with u0 the prescribed part alone.
    const Vec r = f_ext - K_ * u;
    Vec rhs(nf), uf;
    for (Index i = 0; i < nf; ++i) rhs[i] = r[free_[i]];
    factor_.solve(rhs, uf);
    const double scale = rhs.norm();
    sol.residual = scale > 0 ? (Kff_ * uf - rhs).norm() / scale : (Kff_ * uf).norm();
    for (Index i = 0; i < nf; ++i) u[free_[i]] = uf[i];
  }
  const Vec Ku = K_ * u;
  sol.reactions.resize(static_cast<Index>(constrained_.size()));
  for (std::size_t i = 0; i < constrained_.size(); ++i)
    sol.reactions[i] = Ku[constrained_[i]] - f_ext[constrained_[i]];
  sol.displacement = std::move(u);
  return sol;
}

namespace {
void fill_totals(StaticSolution& sol, const Constraints& c, std::size_t entries) {
  sol.reaction_totals.assign(entries, 0.0);
  for (std::size_t i = 0; i < c.dofs.size(); ++i)
    sol.reaction_totals[c.owner[i]] += sol.reactions[i];
}
}  // namespace

StaticSolution solve_static(const Body& body, const Operators& ops, const StaticProblem& problem,
                            const Arr& D) {
  const Constraints c = constraints_of(problem, body);
  const Vec f = external_force(problem, body);
  StaticSolver solver(body, ops, c.dofs);
  solver.set_damage(D);
  StaticSolution sol = solver.solve(c.values, f);
  fill_totals(sol, c, problem.displacements.size());
  return sol;
}

// ---- QuasiStaticSolver -------------------------------------------------------------------

QuasiStaticSolver::QuasiStaticSolver(const Body& body, const Operators& ops, const DamageLaw& law,
                                     StaticProblem problem, QuasiStaticOptions options,
                                     const OrientedH_S* oriented)
    : problem_(std::move(problem)),
      constraints_(constraints_of(problem_, body)),
      f_ext_(external_force(problem_, body)),
      solver_(body, ops, constraints_.dofs),
      damage_(ops, law, options, nullptr, oriented),
      u_(Vec::Zero(ops.dofs)) {
  LPM_REQUIRE(!body.material().varies_by_particle(),
              "the quasi-static solver takes a uniform material: its damage iteration has one "
              "strength (random fields step in dynamic runs only)");
}

QuasiStaticSolver::~QuasiStaticSolver() = default;

void QuasiStaticSolver::set_damage(const Arr& D) { damage_.set_damage(D); }

LoadStepReport QuasiStaticSolver::step(double load_factor) {
  LPM_REQUIRE(std::isfinite(load_factor), "load factor ", load_factor, " is not finite");
  LoadStepReport report;
  report.load_factor = load_factor;
  const Vec prescribed = load_factor * constraints_.values;
  const Vec f = load_factor * f_ext_;
  const DamageIteration::Result r = damage_.step([&](const Arr& D) -> const Vec& {
    check_interrupt("a quasi-static load step");
    solver_.set_damage(D);  // refactorises only when D changed
    report.solution = solver_.solve(prescribed, f);
    return report.solution.displacement;
  });
  damage_.report(r, report);
  u_ = report.solution.displacement;
  fill_totals(report.solution, constraints_, problem_.displacements.size());
  return report;
}

}  // namespace lpm
