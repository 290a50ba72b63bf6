// The model in matrix form from Lua (docs/lua-api.md, "Matrix form"; docs/verification.md):
// operator handles (B, C, P, K(D), M), export of the operators, modes and the PSD check of
// K(D), and static and quasi-static solves. The methods are added to lpm.Simulation's method
// table by register_matrix (called from register_simulation).
#include <cctype>
#include <cmath>

#include "engine/io/matrix_io.hpp"
#include "engine/matrix/modal.hpp"
#include "engine/matrix/static_solver.hpp"
#include "engine/matrix/stiffness.hpp"
#include "scripting/distributed.hpp"
#include "scripting/bindings.hpp"

namespace lpm::scripting {

namespace {

// A sparse matrix copied (or assembled) once, when sim:operator made it: later steps or damage
// do not change it.
struct OperatorHandle {
  std::string name;  // "B", "K", "B^T", ...
  std::string made;  // when it was made, for __tostring ("step 0, t = 0 s")
  SpMat matrix;
};

const std::vector<std::string>& operator_names() {
  static const std::vector<std::string> names{"B", "C", "P", "K", "mass"};
  return names;
}

std::string join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

OperatorHandle& check_operator(lua_State* L, int arg = 1) {
  return check_handle<OperatorHandle>(L, arg, kOperator);
}

void push_operator(lua_State* L, std::string name, std::string made, SpMat matrix) {
  auto& holder = new_handle<OperatorHandle>(L, kOperator);
  matrix.makeCompressed();
  holder = std::make_unique<OperatorHandle>(
      OperatorHandle{std::move(name), std::move(made), std::move(matrix)});
}

std::string state_text(const Simulation& sim) {
  return "step " + std::to_string(sim.step_count()) + ", t = " + format_short(sim.time()) + " s";
}

// ---- sim:operator and the handle's methods ---------------------------------------------------

int sim_operator(lua_State* L) {
  Simulation& sim = check_simulation(L, 1).sim;
  const std::string name = check_string(L, 2);
  const Operators& ops = sim.operators();
  SpMat A;
  if (name == "B") {
    A = ops.B;
  } else if (name == "C") {
    A = ops.C;
  } else if (name == "P") {
    A = stress_matrix(ops);
  } else if (name == "K") {
    A = stiffness_matrix(ops, sim.damage());
  } else if (name == "mass") {
    const Vec m = mass_vector(ops);
    A.resize(ops.dofs, ops.dofs);
    A.reserve(Eigen::VectorXi::Ones(ops.dofs));
    for (Index d = 0; d < ops.dofs; ++d) A.insert(d, d) = m[d];
  } else {
    // A guess only for a wrong case or a misspelt "mass": every other name is one letter,
    // one edit from any other letter.
    std::string guess;
    for (const auto& n : operator_names()) {
      if (n.size() != name.size()) continue;
      bool same = true;
      for (std::size_t i = 0; i < n.size(); ++i)
        same = same && std::tolower(static_cast<unsigned char>(n[i])) ==
                           std::tolower(static_cast<unsigned char>(name[i]));
      if (same) guess = n;
    }
    if (guess.empty() && name.size() > 2) guess = closest_name(name, operator_names());
    throw ArgError(2, "unknown operator '" + name + "' (" +
                          (guess.empty() ? "expected " + join(operator_names())
                                         : "did you mean '" + guess + "'?") +
                          ")");
  }
  push_operator(L, name, state_text(sim), std::move(A));
  return 1;
}

int op_apply(lua_State* L) {
  const OperatorHandle& op = check_operator(L);
  const Index rows = op.matrix.rows(), cols = op.matrix.cols();
  const std::string shape =
      op.name + " is " + std::to_string(rows) + " x " + std::to_string(cols) + ": ";
  if (lua_type(L, 2) != LUA_TTABLE)
    throw ArgError(2, shape + expected(L, 2, "a table of " + std::to_string(cols) + " numbers"));
  const std::size_t len = lua_rawlen(L, 2);
  if (len != static_cast<std::size_t>(cols))
    throw ArgError(2, shape + "a vector of " + std::to_string(cols) + " numbers expected, got " +
                          std::to_string(len));
  const auto x = read_numbers(L, 2, 2, "vector", len);
  const Vec y = op.matrix * Eigen::Map<const Vec>(x.data(), cols);
  push_array(L, y.data(), rows);
  return 1;
}

int op_size(lua_State* L) {
  const OperatorHandle& op = check_operator(L);
  lua_pushinteger(L, op.matrix.rows());
  lua_pushinteger(L, op.matrix.cols());
  return 2;
}

int op_nnz(lua_State* L) {
  lua_pushinteger(L, check_operator(L).matrix.nonZeros());
  return 1;
}

int op_get(lua_State* L) {
  const OperatorHandle& op = check_operator(L);
  const lua_Integer i = check_integer(L, 2), j = check_integer(L, 3);
  if (i < 1 || i > op.matrix.rows())
    throw ArgError(
        2, "row " + std::to_string(i) + " out of range 1.." + std::to_string(op.matrix.rows()));
  if (j < 1 || j > op.matrix.cols())
    throw ArgError(
        3, "column " + std::to_string(j) + " out of range 1.." + std::to_string(op.matrix.cols()));
  lua_pushnumber(L, op.matrix.coeff(static_cast<Index>(i - 1), static_cast<Index>(j - 1)));
  return 1;
}

int op_transpose(lua_State* L) {
  const OperatorHandle& op = check_operator(L);
  const std::string& n = op.name;
  const bool transposed = n.size() > 2 && n.compare(n.size() - 2, 2, "^T") == 0;
  const std::string name = transposed ? n.substr(0, n.size() - 2) : n + "^T";
  push_operator(L, name, op.made, SpMat(op.matrix.transpose()));
  return 1;
}

int op_index(lua_State* L) {
  const OperatorHandle& op = check_operator(L);
  if (push_method(L)) return 1;  // a method, or nil for a non-string key
  const std::string key = lua_tostring(L, 2);
  if (key == "name")
    lua_pushstring(L, op.name.c_str());
  else if (key == "rows")
    lua_pushinteger(L, op.matrix.rows());
  else if (key == "cols")
    lua_pushinteger(L, op.matrix.cols());
  else
    lua_pushnil(L);
  return 1;
}

int op_tostring(lua_State* L) {
  const OperatorHandle& op = check_operator(L);
  const std::string s =
      std::string(kOperator) + " " + op.name + ": " + std::to_string(op.matrix.rows()) + " x " +
      std::to_string(op.matrix.cols()) + ", " + std::to_string(op.matrix.nonZeros()) +
      " non-zeros (made at " + op.made + ")";
  lua_pushstring(L, s.c_str());
  return 1;
}

// ---- export ----------------------------------------------------------------------------------

// sim:export_operators(path) or sim:export_operators{file=, format="hdf5"|"mtx"}.
int sim_export_operators(lua_State* L) {
  Simulation& sim = check_simulation(L, 1).sim;
  std::string file, format = "hdf5";
  if (lua_type(L, 2) == LUA_TSTRING) {
    file = check_string(L, 2);
  } else {
    if (lua_type(L, 2) != LUA_TTABLE) throw ArgError(2, expected(L, 2, "string or table"));
    const Options o(L, 2, {"file", "format"});
    file = o.string("file");
    format = o.opt_string("format").value_or("hdf5");
    if (format != "hdf5" && format != "mtx")
      o.fail("format", "'hdf5' or 'mtx' expected, got '" + format + "'");
  }
  if (file.empty()) throw ArgError(2, "a file name expected, got ''");
  const Operators& ops = sim.operators();
  std::vector<std::string> written;
  if (format == "hdf5") {
    write_operators_hdf5(file, ops, sim.damage(), sim.body().lattice().reference_position());
    written.push_back(file);
  } else {
    // One file per operator: FILE_B.mtx, FILE_C.mtx, ... (FILE may end in .mtx).
    std::string prefix = file;
    if (prefix.size() > 4 && prefix.compare(prefix.size() - 4, 4, ".mtx") == 0)
      prefix.resize(prefix.size() - 4);
    auto matrix = [&](const char* name, const SpMat& A) {
      written.push_back(prefix + "_" + name + ".mtx");
      write_matrix_market(written.back(), A);
    };
    auto vector = [&](const char* name, const Vec& v) {
      written.push_back(prefix + "_" + name + ".mtx");
      write_matrix_market(written.back(), v);
    };
    matrix("B", ops.B);
    matrix("C", ops.C);
    matrix("P", stress_matrix(ops));
    matrix("K", stiffness_matrix(ops, sim.damage()));
    vector("mass", mass_vector(ops));
    vector("k", ops.k);
    vector("damage", sim.damage().matrix());
  }
  lua_createtable(L, static_cast<int>(written.size()), 0);
  for (std::size_t i = 0; i < written.size(); ++i) {
    lua_pushstring(L, written[i].c_str());
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
  }
  return 1;
}

// ---- spectra ---------------------------------------------------------------------------------

void set_number(lua_State* L, const char* key, double v) {
  lua_pushnumber(L, v);
  lua_setfield(L, -2, key);
}

void set_integer(lua_State* L, const char* key, lua_Integer v) {
  lua_pushinteger(L, v);
  lua_setfield(L, -2, key);
}

void set_string(lua_State* L, const char* key, const std::string& v) {
  lua_pushstring(L, v.c_str());
  lua_setfield(L, -2, key);
}

void set_boolean(lua_State* L, const char* key, bool v) {
  lua_pushboolean(L, v);
  lua_setfield(L, -2, key);
}

void set_array(lua_State* L, const char* key, const Vec& v) {
  push_array(L, v.data(), v.size());
  lua_setfield(L, -2, key);
}

int sim_modes(lua_State* L) {
  Simulation& sim = check_simulation(L, 1).sim;
  const Options o(L, 2, {"count", "vectors", "shift"});
  const Operators& ops = sim.operators();
  const double count = o.number("count");
  if (!(count >= 1 && std::floor(count) == count && count <= static_cast<double>(ops.dofs)))
    o.fail("count", "a whole number in 1.." + std::to_string(ops.dofs) + " expected, got " +
                        format_number(count));
  ModalOptions options;
  if (auto s = o.opt_number("shift")) {
    if (!(std::isfinite(*s) && *s > 0)) o.fail("shift", "must be > 0, got " + format_number(*s));
    options.shift = *s;
  }
  const bool vectors = o.opt_boolean("vectors").value_or(false);
  const Modes modes = lowest_modes(stiffness_matrix(ops, sim.damage()), mass_vector(ops),
                                   static_cast<int>(count), options);
  // The scale for "zero": omega_max^2 from the stable step 2/omega_max (the same M^-1 K(D)).
  const double omega_max = 2.0 / sim.stable_dt();
  const double lambda_max = omega_max * omega_max;
  Vec frequencies(modes.values.size());
  for (Index i = 0; i < frequencies.size(); ++i)
    frequencies[i] = std::sqrt(std::max(modes.values[i], 0.0)) / (2 * M_PI);

  lua_createtable(L, 0, 8);
  set_array(L, "values", modes.values);
  set_array(L, "frequencies", frequencies);
  set_array(L, "residuals", modes.residuals);
  set_integer(L, "zero_modes", count_zero_modes(modes, lambda_max));
  set_number(L, "lambda_max", lambda_max);
  set_string(L, "method", modes.method);
  set_integer(L, "steps", modes.steps);
  if (vectors) {
    ensure_stack(L, 3);
    lua_createtable(L, static_cast<int>(modes.vectors.cols()), 0);
    for (Index k = 0; k < modes.vectors.cols(); ++k) {
      const Vec phi = modes.vectors.col(k);
      push_array(L, phi.data(), phi.size());
      lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
    }
    lua_setfield(L, -2, "vectors");
  }
  return 1;
}

int sim_stiffness_check(lua_State* L) {
  Simulation& sim = check_simulation(L, 1).sim;
  const Operators& ops = sim.operators();
  const StiffnessCheck check = smallest_stiffness_eigenvalue(
      stiffness_matrix(ops, sim.damage()),
      rigid_body_modes(sim.body().lattice().reference_position(), ops.dim));
  lua_createtable(L, 0, 5);
  set_number(L, "smallest", check.smallest);
  set_number(L, "largest", check.largest);
  set_integer(L, "removed", check.removed);
  set_boolean(L, "psd", check.positive_semidefinite());
  set_string(L, "method", check.method);
  return 1;
}

// ---- static and quasi-static solves ----------------------------------------------------------

// One {set=, axis=, value=, name=} entry of displacements or tractions.
struct Entry {
  std::string name;
  std::vector<Index> particles;  // the simulation's own (under mpirun the part's owned members)
  Index total = 0;               // the whole set's size
  int axis = 0;
  double value = 0.0;
  std::vector<double> values;  // per particle (a function value)
};

int parse_axis(const Options& e, int dim) { return e.axis("axis", dim); }

// The entry table at `index`. Displacement values may be functions of the reference position.
Entry read_entry(lua_State* L, int index, bool displacement, const SimulationRef& s) {
  if (lua_type(L, index) != LUA_TTABLE)
    throw ArgError(0, expected(L, index, "table {set=, axis=, value=}"));
  const Options e(L, index, {"set", "axis", "value", "name"});
  const Simulation& sim = s.sim;
  const int dim = sim.dim();
  Entry entry;
  entry.name = e.opt_string("name").value_or("");
  if (e.push("set") != LUA_TUSERDATA || !luaL_testudata(L, -1, kSet)) {
    const std::string message = expected(L, -1, kSet);
    lua_pop(L, 1);
    e.fail("set", message);
  }
  const auto* set = static_cast<const SetHandle*>(lua_touserdata(L, -1));
  lua_pop(L, 1);
  if (set->body_id != s.body_id) e.fail("set", "the set belongs to another body");
  if (set->id >= static_cast<SetId>(s.set_sizes.size()))
    e.fail("set", "the set was made after the simulation");
  entry.particles = s.body.lattice().set(set->id);
  entry.total = s.set_sizes[set->id];
  if (entry.total == 0) e.fail("set", "the set is empty");
  entry.axis = parse_axis(e, dim);
  const int t = e.push("value");
  if (t == LUA_TNUMBER) {
    entry.value = lua_tonumber(L, -1);
    lua_pop(L, 1);
    if (!std::isfinite(entry.value)) e.fail("value", "must be finite");
  } else if (t == LUA_TNIL && displacement) {
    lua_pop(L, 1);  // a fixed component
  } else if (t == LUA_TFUNCTION && displacement) {
    const int fn = lua_gettop(L);
    const LuaRef where(L, fn);
    const Vec& X = s.body.lattice().reference_position();
    ensure_stack(L, dim + 3);
    entry.values.reserve(entry.particles.size());
    on_every_process(
        [&] {  // under mpirun at this process's particles: a failure is every process's
          for (Index p : entry.particles) {
            lua_pushvalue(L, fn);
            for (int a = 0; a < dim; ++a) lua_pushnumber(L, X[p * dim + a]);
            protected_call(L, dim, 1);
            if (lua_type(L, -1) != LUA_TNUMBER || !std::isfinite(lua_tonumber(L, -1))) {
              const std::string got =
                  lua_type(L, -1) == LUA_TNUMBER ? "a non-finite number" : type_name(L, -1);
              lua_pop(L, 2);
              throw LuaCallbackError(where.where() + ": the value function returned " + got +
                                     " for particle " + std::to_string(whole_index(sim, p) + 1) +
                                     " (a number expected)");
            }
            entry.values.push_back(lua_tonumber(L, -1));
            lua_pop(L, 1);
          }
        });
    lua_pop(L, 1);
  } else {
    const std::string message =
        expected(L, -1, displacement ? "number or function(x, y[, z])" : "number");
    lua_pop(L, 1);
    e.fail("value", message);
  }
  return entry;
}

// The list of entries in field `field` of the options (empty when absent).
std::vector<Entry> read_entries(lua_State* L, const Options& o, const char* field,
                                bool displacement, const SimulationRef& s) {
  std::vector<Entry> entries;
  const int t = o.push(field);
  if (t == LUA_TNIL) {
    lua_pop(L, 1);
    return entries;
  }
  if (t != LUA_TTABLE) {
    const std::string message = expected(L, -1, "table of {set=, axis=, value=} entries");
    lua_pop(L, 1);
    o.fail(field, message);
  }
  const int list = lua_gettop(L);
  lua_getfield(L, list, "set");
  const bool single = !lua_isnil(L, -1);
  lua_pop(L, 1);
  if (single) {
    lua_pop(L, 1);
    o.fail(field,
           std::string("a list of entries expected: ") + field + " = {{set=, axis=, value=}, ...}");
  }
  const std::size_t n = lua_rawlen(L, list);
  for (std::size_t i = 1; i <= n; ++i) {
    lua_rawgeti(L, list, static_cast<lua_Integer>(i));
    try {
      entries.push_back(read_entry(L, lua_gettop(L), displacement, s));
    } catch (const ArgError& e) {
      throw ArgError(o.arg(), std::string(field) + "[" + std::to_string(i) + "]: " + e.what());
    }
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  return entries;
}

struct Problem {
  StaticProblem problem;
  std::vector<Entry> displacements, tractions;
};

Problem read_problem(lua_State* L, const Options& o, const SimulationRef& s) {
  Problem p;
  p.displacements = read_entries(L, o, "displacements", true, s);
  p.tractions = read_entries(L, o, "tractions", false, s);
  for (const Entry& e : p.displacements)
    p.problem.displacements.push_back(DirichletDofs{e.particles, e.axis, e.value, e.values});
  for (const Entry& e : p.tractions)
    p.problem.tractions.push_back(Traction{e.particles, e.axis, e.value});
  if (o.has("forces")) {
    const auto f =
        o.numbers("forces", {static_cast<std::size_t>(whole_particles(s.sim) * s.body.dim())});
    p.problem.forces = Eigen::Map<const Vec>(f.data(), static_cast<Index>(f.size()));
  }
  return p;
}

// Sets t[key] for every named entry, and t[1..n] in order.
void set_entry_values(lua_State* L, const char* key, const std::vector<Entry>& entries,
                      const std::vector<double>& values) {
  ensure_stack(L, 3);
  lua_createtable(L, static_cast<int>(values.size()), 0);
  for (std::size_t i = 0; i < values.size(); ++i) {
    lua_pushnumber(L, values[i]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(i + 1));
    if (!entries[i].name.empty()) {
      lua_pushnumber(L, values[i]);
      lua_setfield(L, -2, entries[i].name.c_str());
    }
  }
  lua_setfield(L, -2, key);
}

// The result table of a solve: reactions per displacement entry [N], applied force per
// traction entry [N], the residual and the number of prescribed dofs.
void push_solution(lua_State* L, const std::vector<double>& reaction_totals, double residual,
                   Index constrained, const Problem& p, double factor, double area) {
  lua_createtable(L, 0, 8);
  set_entry_values(L, "reactions", p.displacements, reaction_totals);
  std::vector<double> applied;
  for (const Entry& e : p.tractions)
    applied.push_back(factor * e.value * area * static_cast<double>(e.total));
  set_entry_values(L, "applied", p.tractions, applied);
  set_number(L, "residual", residual);
  set_integer(L, "constrained", static_cast<lua_Integer>(constrained));
}

void push_solution(lua_State* L, const StaticSolution& sol, const Problem& p, double factor,
                   double area) {
  push_solution(L, sol.reaction_totals, sol.residual, static_cast<Index>(sol.constrained.size()), p,
                factor, area);
}

int sim_solve_static(lua_State* L) {
  enter_collective(L, "sim:solve_static");
  const SimulationRef s = check_simulation(L, 1, /*distributed=*/true);
  const Options o(L, 2, {"displacements", "tractions", "forces", "update"});
  const Problem p = read_problem(L, o, s);
  const bool update = o.opt_boolean("update").value_or(true);
  Simulation& sim = s.sim;
  if (sim.halo()) {  // under mpirun: PETSc KSP on the parts (each with its sets' owned members)
    const PartsSolution sol = solve_static_parts(sim, p.problem);
    if (update) sim.set_displacement(sol.displacement);
    push_solution(L, sol.reaction_totals, sol.residual, sol.constrained, p, 1.0, s.body.particle_area());
    if (!update) {
      const Vec whole = whole_field(sim, sol.displacement, sim.dim());
      set_array(L, "displacement", whole);
    }
    return 1;
  }
  const StaticSolution sol = solve_static(sim.body(), sim.operators(), p.problem, sim.damage());
  if (update) sim.set_displacement(sol.displacement);
  push_solution(L, sol, p, 1.0, sim.body().particle_area());
  if (!update) set_array(L, "displacement", sol.displacement);
  return 1;
}

// The load factors of sim:solve_quasi_static: steps = n (1/n ... 1) or factors = {...}.
std::vector<double> read_load_factors(lua_State* L, const Options& o) {
  std::vector<double> factors;
  if (o.has("steps") == o.has("factors"))
    o.fail("steps", "give either steps (load factors 1/steps ... 1) or factors = {...}");
  if (o.has("steps")) {
    const double n = o.number("steps");
    if (!(n >= 1 && std::floor(n) == n && n <= 1e7))
      o.fail("steps", "a whole number >= 1 expected, got " + format_number(n));
    for (int k = 1; k <= static_cast<int>(n); ++k) factors.push_back(k / n);
    return factors;
  }
  if (o.push("factors") != LUA_TTABLE) {
    const std::string message = expected(L, -1, "table of numbers");
    lua_pop(L, 1);
    o.fail("factors", message);
  }
  factors = read_numbers(L, -1, o.arg(), "field 'factors'", lua_rawlen(L, -1));
  lua_pop(L, 1);
  if (factors.empty()) o.fail("factors", "at least one load factor expected");
  for (double f : factors)
    if (!std::isfinite(f)) o.fail("factors", "load factors must be finite");
  return factors;
}

QuasiStaticOptions read_quasi_static_options(const Options& o) {
  QuasiStaticOptions options;
  if (auto m = o.opt_number("max_iterations")) {
    if (!(*m >= 1 && std::floor(*m) == *m && *m <= 1e6))
      o.fail("max_iterations", "a whole number >= 1 expected, got " + format_number(*m));
    options.max_iterations = static_cast<int>(*m);
  }
  if (auto tol = o.opt_number("damage_tolerance")) {
    if (!(std::isfinite(*tol) && *tol >= 0))
      o.fail("damage_tolerance", "must be >= 0, got " + format_number(*tol));
    options.damage_tolerance = *tol;
  }
  return options;
}

// One load step's result table, left on the stack.
void push_load_step(lua_State* L, const LoadStepReport& r, const Problem& p, double area,
                    Index constrained) {
  push_solution(L, r.solution.reaction_totals, r.solution.residual, constrained, p, r.load_factor, area);
  set_number(L, "load_factor", r.load_factor);
  set_integer(L, "iterations", r.iterations);
  set_boolean(L, "converged", r.converged);
  set_number(L, "damage_change", r.damage_change);
  set_number(L, "max_damage", r.max_damage);
}

int sim_solve_quasi_static(lua_State* L) {
  enter_collective(L, "sim:solve_quasi_static");
  const SimulationRef s = check_simulation(L, 1, /*distributed=*/true);
  const Options o(L, 2,
                  {"displacements", "tractions", "forces", "steps", "factors", "on_step",
                   "max_iterations", "damage_tolerance"});
  Simulation& sim = s.sim;
  if (sim.damage_law() == nullptr)
    throw lpm::Error(
        "sim:solve_quasi_static needs a simulation with damage on (a material with strength "
        "and Gf); for an elastic solve at a frozen damage field use sim:solve_static");
  if (sim.options().tension_only_damage)
    throw lpm::Error(
        "sim:solve_quasi_static: tension_only_damage makes the secant stiffness depend on the "
        "sign of each bond's elongation; the quasi-static solver's K(D) weakens every damaged "
        "bond. Use a simulation without tension_only_damage for matrix-form solves");
  if (sim.options().damage_criterion != "rankine")
    throw lpm::Error(
        "sim:solve_quasi_static takes the Rankine criterion only (its damage update "
        "is <sigma_1>'s), not damage_criterion = '" +
        sim.options().damage_criterion + "'");
  const Problem p = read_problem(L, o, s);
  const std::vector<double> factors = read_load_factors(L, o);
  const QuasiStaticOptions options = read_quasi_static_options(o);
  int callback = 0;
  if (o.has("on_step")) {
    if (o.push("on_step") != LUA_TFUNCTION) {
      const std::string message = expected(L, -1, "function");
      lua_pop(L, 1);
      o.fail("on_step", message);
    }
    callback = lua_gettop(L);  // stays on the stack during the loop
  }

  // Serially CHOLMOD (QuasiStaticSolver); under mpirun PETSc KSP on the parts.
  std::unique_ptr<QuasiStaticSolver> serial;
  std::unique_ptr<PartsQuasiStatic> parts;
  if (sim.halo()) {
    parts = std::make_unique<PartsQuasiStatic>(sim, p.problem, options);
  } else {
    serial = std::make_unique<QuasiStaticSolver>(sim.body(), sim.operators(), *sim.damage_law(),
                                                 p.problem, options, sim.oriented_H_S());
    serial->set_crack_normals(sim.crack_normal());
    serial->set_damage(sim.damage());
  }
  const double area = s.body.particle_area();
  lua_createtable(L, static_cast<int>(factors.size()), 0);
  const int curve = lua_gettop(L);
  for (std::size_t k = 0; k < factors.size(); ++k) {
    LoadStepReport r;
    Index constrained = 0;
    if (parts) {
      r = parts->step(factors[k]);
      constrained = parts->constrained();
    } else {
      r = serial->step(factors[k]);
      sim.set_displacement(serial->displacement());
      if (sim.oriented_H_S())
        sim.set_damage(serial->damage(), serial->crack_normals());
      else
        sim.set_damage(serial->damage());
      constrained = static_cast<Index>(r.solution.constrained.size());
    }
    push_load_step(L, r, p, area, constrained);
    lua_pushvalue(L, -1);
    lua_rawseti(L, curve, static_cast<lua_Integer>(k + 1));
    if (callback == 0) {
      lua_pop(L, 1);
      continue;
    }
    ensure_stack(L, 4);
    lua_pushvalue(L, callback);
    lua_insert(L, -2);
    lua_pushinteger(L, static_cast<lua_Integer>(k + 1));
    lua_insert(L, -2);  // callback, k, result
    protected_call(L, 2, 1);
    const bool stop = lua_type(L, -1) == LUA_TBOOLEAN && !lua_toboolean(L, -1);
    lua_pop(L, 1);
    if (stop) break;
  }
  return 1;
}

}  // namespace

void register_matrix(lua_State* L) {
  static const luaL_Reg sim_methods[] = {
      {"operator", guarded<sim_operator>},
      {"export_operators", guarded<sim_export_operators>},
      {"modes", guarded<sim_modes>},
      {"stiffness_check", guarded<sim_stiffness_check>},
      {"solve_static", guarded<sim_solve_static>},
      {"solve_quasi_static", guarded<sim_solve_quasi_static>},
      {nullptr, nullptr},
  };
  // The simulation's methods are the upvalue of its __index (new_metatable).
  luaL_getmetatable(L, kSimulation);
  lua_getfield(L, -1, "__index");
  if (lua_getupvalue(L, -1, 1) == nullptr || !lua_istable(L, -1))
    throw lpm::Error("internal error: lpm.Simulation has no method table");
  luaL_setfuncs(L, sim_methods, 0);
  lua_pop(L, 3);

  static const luaL_Reg op_methods[] = {
      {"apply", guarded<op_apply>}, {"size", guarded<op_size>},           {"nnz", guarded<op_nnz>},
      {"get", guarded<op_get>},     {"transpose", guarded<op_transpose>}, {nullptr, nullptr},
  };
  new_metatable(L, kOperator, op_methods, guarded<handle_gc<OperatorHandle>>, guarded<op_tostring>,
                guarded<op_index>);
}

}  // namespace lpm::scripting
