// The matrix-form API (docs/lua-api.md, "Matrix form"): operator handles, export, modes, the
// PSD check, static and quasi-static solves, run in-process through the Interpreter.
#include <hdf5.h>

#include <cmath>
#include <limits>

#include "support.hpp"

using lpm::scripting::Interpreter;
using namespace lpm::test;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Seed of the random vectors below (Lua's math.randomseed: the same sequence everywhere).
constexpr int kSeed = 20240606;

// Lua helpers: dot product, max |a_i|, max |a_i - b_i|, a random vector in [-1, 1]^n.
const char* const kHelpers = R"lua(
function dot(a, b) local s = 0 for i = 1, #a do s = s + a[i] * b[i] end return s end
function absdot(a, b) local s = 0 for i = 1, #a do s = s + math.abs(a[i] * b[i]) end return s end
function maxabs(a) local m = 0 for i = 1, #a do m = math.max(m, math.abs(a[i])) end return m end
function maxdiff(a, b) local m = 0 for i = 1, #a do m = math.max(m, math.abs(a[i] - b[i])) end return m end
function random_vector(n) local v = {} for i = 1, n do v[i] = 2 * math.random() - 1 end return v end
)lua";

void prepare(Interpreter& lua, bool with_sim = true) {
  run_ok(lua, std::string(kHelpers) + "math.randomseed(" + std::to_string(kSeed) + ")");
  run_ok(lua, kSmallBody);
  if (with_sim) run_ok(lua, "sim = lpm.simulation{body = body, damage = false}");
  MESSAGE("random vectors: math.randomseed(" << kSeed << ")");
}

// |a/b - 1|: a relative error (doctest's Approx adds an absolute floor, epsilon x 1, which is
// meaningless for strains of 1e-4 or time steps of 1e-7 s).
double rel(double a, double b) { return std::abs(a / b - 1); }

bool h5_exists(hid_t file, const std::string& name) {
  return H5Lexists(file, name.c_str(), H5P_DEFAULT) > 0;
}

}  // namespace

TEST_CASE("sim:operator: sizes, non-zeros and rigid motions") {
  Interpreter lua;
  prepare(lua);
  run_ok(lua,
         "B = sim:operator('B') C = sim:operator('C') P = sim:operator('P')"
         " K = sim:operator('K') M = sim:operator('mass')");
  // kSmallBody: 10 x 5 particles, 2 dofs each; 85 first-neighbour and 72 diagonal bonds
  // (test_api.cpp counts them).
  CHECK(eval(lua, "sim.bonds") == 157);
  CHECK(eval(lua, "select(1, B:size())") == 157);
  CHECK(eval(lua, "select(2, B:size())") == 100);
  CHECK(eval(lua, "B.rows * 1000 + B.cols") == 157100);
  // B stores 1/2 n_a at each end for the non-zero components of n (operators.cpp leaves the
  // exact zeros of axis-aligned bonds out): 2 entries per first-neighbour bond, 4 per diagonal.
  CHECK(eval(lua, "B:nnz()") == 2 * 85 + 4 * 72);
  // C: particles x bonds, one 1 per bond end.
  CHECK(eval(lua, "C.rows") == 50);
  CHECK(eval(lua, "C:nnz()") == 2 * 157);
  // P: (3 voigt x particles) x bonds.
  CHECK(eval(lua, "P.rows") == 150);
  CHECK(eval(lua, "P.cols") == 157);
  CHECK(eval(lua, "K.rows") == 100);
  CHECK(eval(lua, "K.cols") == 100);
  // The mass operator is diagonal, rho Dp^2 t per dof.
  CHECK(eval(lua, "M:nnz()") == 100);
  CHECK(rel(eval(lua, "M:get(7, 7)"), 2450 * 1e-6 * 0.01) < 1e-15);
  CHECK(eval(lua, "M:get(7, 8)") == 0);
  // A half-bond elongation: 1/2 n . (u_I - u_J), |n_a| = 1 or 1/sqrt 2.
  CHECK(eval(lua, "math.abs(B:get(1, 1))") == 0.5);
  CHECK(
      contains(eval_string(lua, "B"), "lpm.Operator B: 157 x 100, 458 non-zeros (made at step 0"));
  CHECK(eval_string(lua, "B:transpose().name") == "B^T");
  CHECK(eval_string(lua, "B:transpose():transpose().name") == "B");

  // A rigid translation stretches no bond: B u = 0 exactly (u_I - u_J = 0 for every bond).
  run_ok(lua, "t = {} for i = 1, 50 do t[2*i-1] = 1.5e-3 t[2*i] = -0.7e-3 end");
  // (To round-off of the row sums: a diagonal's row adds +a +b -a -b in column order, so
  // a few eps x max|u|; for K, test_stiffness.cpp's 50 eps max|K| max|u|.)
  CHECK(eval(lua, "maxabs(B:apply(t))") <= 4 * kEps * 1.5e-3);
  run_ok(lua,
         "maxK = 0 for i = 1, 100 do for j = 1, 100 do"
         " maxK = math.max(maxK, math.abs(K:get(i, j))) end end");
  CHECK(eval(lua, "maxabs(K:apply(t))") <= 50 * kEps * eval(lua, "maxK") * 1.5e-3);
  // A linearised rotation u = w x X: n . (w x (X_I - X_J)) = 0 for n along X_I - X_J, to
  // round-off of the products (|X| <= 1e-2 m, so a few eps x 1e-2).
  run_ok(lua,
         "X = sim:get('reference_position') r = {}"
         " for i = 1, 50 do r[2*i-1] = -X[2*i] r[2*i] = X[2*i-1] end");
  CHECK(eval(lua, "maxabs(B:apply(r))") <= 4 * kEps * 1e-2);

  // The handle is a copy made at the call: damage set later does not change it.
  run_ok(lua,
         "u = random_vector(100) Ku0 = K:apply(u) sim:set('damage', function() return 0.5 end)");
  CHECK(eval(lua, "maxdiff(K:apply(u), Ku0)") == 0);
  CHECK(eval(lua, "maxdiff(sim:operator('K'):apply(u), Ku0) / maxabs(Ku0)") > 0.1);
}

TEST_CASE("K(D) u equals minus the force of the dynamic path") {
  Interpreter lua;
  prepare(lua);
  // Random displacement and damage (exact 0 and 1 included): sim:get('force') is -K(D) u
  // computed by the time step's own products (Eq. 3).
  run_ok(lua,
         "u = random_vector(100) for i = 1, 100 do u[i] = 1e-6 * u[i] end"
         " d = {} for i = 1, 50 do d[i] = math.min(1, math.max(0, 1.4 * math.random() - 0.2)) end"
         " sim:set('displacement', u) sim:set('damage', d)"
         " K = sim:operator('K') F = sim:get('force') Ku = K:apply(u)"
         " for i = 1, 100 do F[i] = -F[i] end");
  // Same linear map, different order of summation: round-off of a sum of a few tens of terms,
  // bounded like test_stiffness.cpp does (50 eps max|K| max|u|).
  const double bound = 50 * kEps *
                       eval(lua,
                            "(function() local m = 0 for i = 1, 100 do"
                            " for j = 1, 100 do m = math.max(m, math.abs(K:get(i, j)))"
                            " end end return m end)()") *
                       eval(lua, "maxabs(u)");
  CHECK(eval(lua, "maxdiff(Ku, F)") <= bound);
  CHECK(eval(lua, "maxabs(Ku)") > 1e3 * bound);  // not trivially small
}

TEST_CASE("two particles: K by hand") {
  Interpreter lua;
  // Two particles 1 mm apart along x: one first-neighbour bond, n = (-1, 0) from I = 1 to J = 2
  // (or its opposite), B = [1/2 n, -1/2 n]. With S_I = S_J = dl (each has only this bond),
  // Eq. 3 gives f = -(k1 + T) dl, so K = 2 (k1 + T) B^T B: K_11 = (k1 + T)/2 = -K_13 and
  // every y entry 0. Table 1, plane stress: k1 = 2Et/(1+nu), T =
  // Et(3nu-1)/(2(1+nu)(1-nu)(1+sqrt2)^2).
  run_ok(lua,
         "mat = lpm.material{E = 32e9, nu = 0.2, rho = 2450}"
         " pair = lpm.body{lattice = 'square', spacing = 1e-3, box = {0, 0, 2e-3, 1e-3},"
         " thickness = 0.01, material = mat}"
         " s2 = lpm.simulation{body = pair} K = s2:operator('K')");
  const double E = 32e9, nu = 0.2, t = 0.01;
  const double k1 = 2 * E * t / (1 + nu);
  const double T =
      E * t * (3 * nu - 1) / (2 * (1 + nu) * (1 - nu) * std::pow(1 + std::sqrt(2.0), 2));
  const double k11 = (k1 + T) / 2;
  // A few ulp: the assembly multiplies and adds a handful of O(k) numbers.
  CHECK(rel(eval(lua, "K:get(1, 1)"), k11) < 8 * kEps);
  CHECK(rel(eval(lua, "K:get(1, 3)"), -k11) < 8 * kEps);
  CHECK(rel(eval(lua, "K:get(3, 3)"), k11) < 8 * kEps);
  CHECK(eval(lua, "K:get(2, 2)") == 0);
  CHECK(eval(lua, "K:nnz()") == 4);
  run_ok(lua, "y = K:apply({1e-6, 0, 0, 0})");
  CHECK(rel(eval(lua, "y[1]"), k11 * 1e-6) < 8 * kEps);
  CHECK(rel(eval(lua, "y[3]"), -k11 * 1e-6) < 8 * kEps);
  CHECK(eval(lua, "y[2]") == 0);
  // The force path: pulling particle 1 by 1 um along x, the bond pulls it back.
  run_ok(lua, "s2:set('displacement', {1e-6, 0, 0, 0}) F = s2:get('force')");
  CHECK(rel(eval(lua, "F[1]"), -k11 * 1e-6) < 8 * kEps);
}

TEST_CASE("op:transpose() is the adjoint: x . (A y) = (A^T x) . y") {
  Interpreter lua;
  prepare(lua);
  run_ok(lua, "sim:set('damage', function(x, y) return x > 5e-3 and 0.3 or 0 end)");
  for (const char* name : {"B", "C", "P", "K", "mass"}) {
    INFO(name);
    run_ok(lua, std::string("A = sim:operator('") + name +
                    "') At = A:transpose()"
                    " x = random_vector(A.rows) y = random_vector(A.cols)"
                    " lhs = dot(x, A:apply(y)) rhs = dot(At:apply(x), y)"
                    " size = absdot(x, A:apply(y)) + absdot(At:apply(x), y)");
    CHECK(eval(lua, "At.rows") == eval(lua, "A.cols"));
    // Both sides sum the same products x_i A_ij y_j in different orders: round-off bounded by
    // (number of terms per sum ~ 100) eps times the sum of their magnitudes.
    CHECK(eval(lua, "math.abs(lhs - rhs)") <= 200 * kEps * eval(lua, "size"));
  }
  // K(D) is symmetric for every damage field (docs/theory.md §3).
  run_ok(lua, "K = sim:operator('K') y = random_vector(100)");
  CHECK(eval(lua, "maxdiff(K:apply(y), K:transpose():apply(y)) / maxabs(K:apply(y))") <=
        100 * kEps);
}

TEST_CASE("sim:export_operators writes HDF5 (CSR) and Matrix Market files") {
  Interpreter lua;
  prepare(lua);
  TempDir dir;
  run_ok(lua, "files = sim:export_operators('" + dir / "ops.h5" + "')");
  CHECK(eval_string(lua, "files[1]") == dir / "ops.h5");
  {
    const hid_t f = H5Fopen((dir / "ops.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    REQUIRE(f >= 0);
    for (const char* g : {"B", "C", "P", "K"})
      for (const char* d : {"data", "indices", "indptr", "shape"})
        CHECK_MESSAGE(h5_exists(f, std::string("/") + g + "/" + d), g << "/" << d);
    for (const char* d : {"/mass", "/k", "/damage", "/position"}) CHECK_MESSAGE(h5_exists(f, d), d);
    // /B/data holds nnz(B) values (matrix_io.hpp's CSR layout).
    const hid_t ds = H5Dopen2(f, "/B/data", H5P_DEFAULT);
    const hid_t space = H5Dget_space(ds);
    hsize_t n = 0;
    H5Sget_simple_extent_dims(space, &n, nullptr);
    CHECK(n == 458);
    H5Sclose(space);
    H5Dclose(ds);
    H5Fclose(f);
  }
  run_ok(lua, "files = sim:export_operators{file = '" + dir / "bar" + "', format = 'mtx'}");
  CHECK(eval(lua, "#files") == 7);
  CHECK(eval_string(lua, "files[1]") == dir / "bar_B.mtx");
  const std::string b = read_file(dir / "bar_B.mtx");
  CHECK(b.rfind("%%MatrixMarket matrix coordinate real general\n", 0) == 0);
  CHECK(contains(b, "\n157 100 458\n"));
  CHECK(read_file(dir / "bar_mass.mtx").rfind("%%MatrixMarket matrix array real general\n", 0) ==
        0);
  CHECK(contains(read_file(dir / "bar_K.mtx"), "\n100 100 "));
  // A trailing .mtx is the same prefix.
  run_ok(lua, "files = sim:export_operators{file = '" + dir / "two.mtx" + "', format = 'mtx'}");
  CHECK(eval_string(lua, "files[4]") == dir / "two_K.mtx");
  CHECK(contains(run_error(lua, "sim:export_operators{file = 'x', format = 'csv'}"),
                 "test:1: bad argument #1 to 'export_operators' (field 'format': 'hdf5' or 'mtx' "
                 "expected, got 'csv')"));
  CHECK(contains(run_error(lua, "sim:export_operators('" + dir / "no/such/dir.h5" + "')"),
                 "test:1: cannot write"));
}

TEST_CASE("sim:modes, sim:stiffness_check and sim:stable_dt agree") {
  Interpreter lua;
  prepare(lua);
  // All 100 eigenvalues (dense solver below 1500 dofs).
  run_ok(lua, "m = sim:modes{count = 100} c = sim:stiffness_check()");
  CHECK(eval_string(lua, "m.method") == "dense");
  // A free 2D body: 3 zero modes, the linearised rigid motions (docs/theory.md §3).
  CHECK(eval(lua, "m.zero_modes") == 3);
  CHECK(eval(lua, "#m.values") == 100);
  CHECK(eval(lua, "m.values[3] / m.values[100]") < 1e-12);  // round-off (test_spectral: ~1e-15)
  CHECK(eval(lua, "m.values[4] / m.values[100]") > 1e-3);   // first elastic mode: ~1e-2 there
  CHECK(rel(eval(lua, "m.frequencies[4]"), eval(lua, "math.sqrt(m.values[4]) / (2 * math.pi)")) <
        1e-15);
  // The stable step is 2/omega_max: Lanczos (80 steps) against the dense largest eigenvalue,
  // which on 100 dofs it resolves to round-off (docs/verification.md: 1e-14 on 14 x 10).
  CHECK(rel(eval(lua, "sim:stable_dt()"), eval(lua, "2 / math.sqrt(m.values[100])")) < 1e-9);
  CHECK(rel(eval(lua, "m.lambda_max"), eval(lua, "m.values[100]")) < 1e-9);
  // The default dt is 0.8 Dp / c_l (Eq. 15), below the limit (80-88% of it per
  // docs/theory.md §6).
  const double cl = std::sqrt(32e9 / (2450 * (1 - 0.2 * 0.2)));
  CHECK(rel(eval(lua, "sim.dt"), 0.8e-3 / cl) < 1e-14);
  const double ratio = eval(lua, "sim.dt / sim:stable_dt()");
  CHECK(ratio > 0.75);
  CHECK(ratio < 0.9);
  // PSD check: 3 rigid modes removed, K's smallest eigenvalue off them is m lambda_4 (M = m I,
  // so K phi = lambda m phi), its largest m lambda_max (dense both: to round-off).
  const double mass = 2450 * 1e-6 * 0.01;
  CHECK(eval_string(lua, "c.psd") == "true");
  CHECK(eval(lua, "c.removed") == 3);
  CHECK(rel(eval(lua, "c.smallest"), mass * eval(lua, "m.values[4]")) < 1e-9);
  CHECK(rel(eval(lua, "c.largest"), mass * eval(lua, "m.values[100]")) < 1e-9);
  // Vectors on request: M-orthonormal, phi^T M phi = 1.
  run_ok(lua, "v = sim:modes{count = 5, vectors = true}");
  CHECK(eval(lua, "#v.vectors") == 5);
  CHECK(rel(eval(lua, "dot(v.vectors[5], v.vectors[5]) * 2450e-8"), 1) < 1e-12);
  CHECK(contains(run_error(lua, "sim:modes{count = 0}"),
                 "test:1: bad argument #1 to 'modes' (field 'count': a whole number in 1..100"));
  CHECK(contains(run_error(lua, "sim:modes{cout = 3}"), "did you mean 'count'?"));
}

namespace {
// A plane-stress bar 40 x 9 particles (Dp = 1 mm, t = 10 mm), nu = 1/3 (T = 0) or 0.2.
std::string bar(const char* nu, bool damage = false) {
  return std::string(kHelpers) + "mat = lpm.material{E = 32e9, nu = " + nu +
         ", rho = 2450, strength = 3e6, Gf = 3.0}"
         " body = lpm.body{lattice = 'square', spacing = 1e-3, box = {0, 0, 0.040, 0.009},"
         " thickness = 0.01, material = mat}"
         " left = body:point_set(function(x, y) return x < 2e-3 end)"
         " right = body:point_set(function(x, y) return x > 0.039 end)"
         " right2 = body:point_set(function(x, y) return x > 0.038 end)"
         " ends = body:point_set(function(x, y) return x < 2e-3 or x > 0.038 end)"
         " pin = body:point_set(function(x, y) return x < 2e-3 and math.abs(y - 4.5e-3) < 1e-4 end)"
         " both_pins = body:point_set(function(x, y)"
         "   return (x < 2e-3 or x > 0.038) and math.abs(y - 4.5e-3) < 1e-4 end)"
         " sim = lpm.simulation{body = body, damage = " +
         (damage ? "true" : "false") +
         "}"
         // particle index at column i, row j (0-based; x fastest)
         " function at(i, j) return j * 40 + i + 1 end"
         " function ux(u, i, j) return u[2 * at(i, j) - 1] end"
         " function uy(u, i, j) return u[2 * at(i, j)] end";
}
}  // namespace

TEST_CASE("sim:solve_static: uniaxial bar under displacement control") {
  Interpreter lua;
  const double nu = 0.2, E = 32e9, eps0 = 1e-4;
  run_ok(lua, bar("0.2"));
  // Two end layers at u_x = eps0 (x - x_mid), u_y held at the centre row of those layers only:
  // lateral contraction free (docs/verification.md §3, test_static_solver.cpp).
  run_ok(lua,
         "r = sim:solve_static{displacements = {"
         "  {set = left, axis = 'x', value = function(x, y) return 1e-4 * (x - 0.020) end, name = "
         "'left'},"
         "  {set = right2, axis = 'x', value = function(x, y) return 1e-4 * (x - 0.020) end},"
         "  {set = both_pins, axis = 'y'}}}"
         " u = sim:get('displacement') s = sim:get('stress')");
  // The solution is written into the simulation, and the solve is exact to round-off.
  CHECK(eval(lua, "r.residual") < 1e-12);
  CHECK(eval(lua, "r.constrained") == 4 * 9 + 4);
  // Closed form (plane stress, uniaxial): uniform sigma_xx = E eps_xx, sigma_yy = 0,
  // eps_yy = -nu eps_xx. At the interior particle at the centre (column 20, row 4), strains by
  // central differences. Tolerances: docs/verification.md measures |sigma/(E eps) - 1| =
  // 7.7e-7 and nu to 2e-5 (relative) on this 40 x 9 bar; 1e-5 and 1e-4 here.
  const double exx = eval(lua, "(ux(u, 21, 4) - ux(u, 19, 4)) / 2e-3");
  const double eyy = eval(lua, "(uy(u, 20, 6) - uy(u, 20, 2)) / 4e-3");
  CHECK(rel(eval(lua, "s[3 * (at(20, 4) - 1) + 1]"), E * exx) < 1e-5);
  CHECK(std::abs(eval(lua, "s[3 * (at(20, 4) - 1) + 2]")) < 1e-4 * E * exx);
  CHECK(rel(eyy, -nu * exx) < 1e-4);
  // The interior strain is eps0 up to the disturbance of the prescribed end layers (measured
  // 1.15e-4 here; it does not shrink with refinement at fixed aspect ratio, verification.md).
  CHECK(rel(exx, eps0) < 1e-3);
  // Equilibrium: with no external load, the reactions at the two ends cancel (K annihilates
  // translations, so the internal forces sum to zero): round-off of the solve.
  CHECK(eval(lua, "r.reactions.left") < 0);  // the left support pulls the bar outwards
  CHECK(std::abs(eval(lua, "r.reactions[1] + r.reactions[2]")) <
        1e-10 * std::abs(eval(lua, "r.reactions.left")));
  CHECK(eval(lua, "r.reactions.left") == eval(lua, "r.reactions[1]"));
  // The force through the bar is E eps t (W - c Dp), c = 0.18758 spacings at nu = 0.2
  // (docs/verification.md §3): to 1e-3 of the force (c's digits, and exx's end disturbance).
  CHECK(rel(eval(lua, "r.reactions[2]"), E * exx * 0.01 * (9 - 0.18758) * 1e-3) < 1e-3);
  // update = false leaves the state alone and returns the displacement.
  run_ok(lua,
         "sim:set('displacement', function() return 0, 0 end)"
         " r2 = sim:solve_static{update = false, displacements = {"
         "  {set = ends, axis = 'x', value = function(x, y) return 1e-4 * (x - 0.020) end},"
         "  {set = both_pins, axis = 'y'}}}");
  // (One entry for both ends: its reaction total is zero.)
  CHECK(eval(lua, "maxabs(sim:get('displacement'))") == 0);
  CHECK(eval(lua, "maxdiff(r2.displacement, u)") <= 1e-12 * eps0 * 0.02);
}

TEST_CASE("sim:solve_static: uniaxial bar under traction") {
  Interpreter lua;
  const double nu = 1.0 / 3.0, E = 32e9, sigma = 1e6;
  run_ok(lua, bar("1/3"));
  // Left two layers held in x, the centre particle of the first column in y; traction sigma
  // along x on the right column.
  run_ok(lua,
         "r = sim:solve_static{"
         "  displacements = {{set = left, axis = 'x', value = 0, name = 'left'},"
         "                   {set = pin, axis = 'y', value = 0}},"
         "  tractions = {{set = right, axis = 'x', value = 1e6, name = 'pull'}}}"
         " u = sim:get('displacement')");
  // Applied force: sigma x (Dp t) per particle x 9 particles (TractionBC's area).
  const double force = sigma * 1e-3 * 0.01 * 9;
  CHECK(rel(eval(lua, "r.applied.pull"), force) < 1e-15);
  // Equilibrium of the whole bar: the supports take exactly the applied force (internal
  // forces sum to zero), to the solve's round-off.
  CHECK(rel(eval(lua, "r.reactions.left"), -force) < 1e-10);
  CHECK(std::abs(eval(lua, "r.reactions[2]")) < 1e-10 * force);
  // Interior strain. The closed form of plane stress is eps = sigma/E with sigma = F/(W t),
  // but the lattice's surface rows are softer than the continuum: the bar carries
  // F = E eps t (W - c Dp), with c = 1/4 exactly at nu = 1/3 (docs/verification.md §3, from
  // counting the bonds a section cuts; measured 0.24992). So eps = sigma/E * W/(W - Dp/4),
  // W = 9 Dp. Tolerance 2e-4: the measured c differs from 1/4 by 8e-5 spacings (1e-5 of the
  // strain) and the centre is 20 Dp from the loaded ends (their disturbance ~1e-6,
  // docs/verification.md's displacement-controlled bar).
  const double exx = eval(lua, "(ux(u, 21, 4) - ux(u, 19, 4)) / 2e-3");
  const double eyy = eval(lua, "(uy(u, 20, 6) - uy(u, 20, 2)) / 4e-3");
  const double expected_exx = sigma / E * 9.0 / (9.0 - 0.25);
  CHECK(rel(exx, expected_exx) < 2e-4);
  // So sigma/E alone is 2.9% off (9/8.75 - 1): the correction is needed, not round-off.
  CHECK(rel(exx, sigma / E) > 0.02);
  // Poisson: eps_yy = -nu eps_xx (docs/verification.md: nu reproduced to 2e-5 relative).
  CHECK(rel(eyy / exx, -nu) < 1e-4);
}

TEST_CASE("sim:solve_quasi_static: damage between solves, load-reaction curve") {
  Interpreter lua;
  run_ok(lua, bar("0.2", true));
  // Displacement control, the right end pulled to 40 um (mean strain 1e-3, far past the
  // strength 3 MPa / 32 GPa ~ 1e-4): damage must appear and the reaction soften.
  run_ok(lua,
         "seen = 0"
         " curve = sim:solve_quasi_static{"
         "  displacements = {{set = left, axis = 'x', value = 0, name = 'left'},"
         "                   {set = pin, axis = 'y'},"
         "                   {set = right, axis = 'x', value = 4e-5, name = 'right'}},"
         "  steps = 8, on_step = function(k, result) seen = k assert(result.load_factor == k / 8) "
         "end}");
  CHECK(eval(lua, "#curve") == 8);
  CHECK(eval(lua, "seen") == 8);
  CHECK(eval(lua, "curve[1].load_factor") == 0.125);
  // First step: the two ends carry opposite reactions (no external force) to the round-off of
  // K u at the held dofs. That round-off scales with the internal forces, not with the net
  // reaction: at a mean strain of 1.25e-4 (past the strength) the bar has softened to
  // 0.068 N, 2e-4 of the elastic E eps W t = 360 N whose size the bond forces keep. (A bound
  // of 1e-9 of the softened reaction held by luck of rounding; B's values from the exact
  // lattice directions, which differ from the coordinates' in the last bits, moved the
  // imbalance from below 6.8e-11 N to 1.4e-10 N, 4e-13 of the elastic force.) Tolerance
  // 2e-12 of the elastic force: 5x the measured round-off, still 4 orders below the net
  // reaction, so a real imbalance (a missing or doubled force) fails.
  const double elastic_force = 32e9 * 1.25e-4 * 0.009 * 0.01;
  CHECK(std::abs(eval(lua, "curve[1].reactions.left + curve[1].reactions.right")) <
        2e-12 * elastic_force);
  CHECK(std::abs(eval(lua, "curve[1].reactions.right")) < 1e-3 * elastic_force);  // softened
  CHECK(eval(lua, "curve[1].reactions.right") > 0);  // the support pulls the right end outwards
  // Damage grew and was written into the simulation, with the displacement of the last step.
  CHECK(eval(lua, "curve[8].max_damage") > 0.5);
  CHECK(eval(lua, "maxabs(sim:get('damage'))") == eval(lua, "curve[8].max_damage"));
  CHECK(eval(lua, "sim:get('displacement')[2 * at(39, 4) - 1]") == 4e-5);
  // Softening: the last reaction is below the peak of the curve.
  CHECK(eval(lua,
             "(function() local p = 0 for _, s in ipairs(curve) do"
             " p = math.max(p, s.reactions.right) end return curve[8].reactions.right / p end)()") <
        0.9);
  CHECK(eval_string(lua, "type(curve[8].converged)") == "boolean");
  CHECK(eval(lua, "curve[8].iterations") >= 1);

  // on_step returning false stops; explicit factors.
  run_ok(lua,
         "sim:set('damage', function() return 0 end)"
         " c2 = sim:solve_quasi_static{displacements = {{set = left, axis = 'x'}, {set = pin, axis "
         "= 'y'},"
         "  {set = right, axis = 'x', value = 1e-6}}, factors = {0.5, 1, 2},"
         "  on_step = function(k) return k < 2 end}");
  CHECK(eval(lua, "#c2") == 2);
  // Elastic (no damage below the strength): the reaction is linear in the load factor.
  CHECK(rel(eval(lua, "c2[2].reactions[3] / c2[1].reactions[3]"), 2) < 1e-10);
  CHECK(eval(lua, "c2[1].max_damage") == 0);
}

TEST_CASE("matrix-form errors name the script line") {
  Interpreter lua;
  prepare(lua, false);
  run_ok(lua,
         "left = body:point_set(function(x, y) return x < 1e-3 end)"
         " other = lpm.body{lattice = 'square', spacing = 1e-3, box = {0, 0, 0.002, 0.002},"
         " material = mat} elsewhere = other:point_set(function() return true end)"
         " sim = lpm.simulation{body = body, damage = false} K = sim:operator('K')");
  CHECK(contains(run_error(lua, "sim:operator('Q')"),
                 "test:1: bad argument #1 to 'operator' (unknown operator 'Q' (expected B, C, P, "
                 "K, mass))"));
  CHECK(
      contains(run_error(lua, "sim:operator('k')"), "(unknown operator 'k' (did you mean 'K'?))"));
  CHECK(contains(run_error(lua, "sim:operator('mas')"), "(did you mean 'mass'?)"));
  CHECK(contains(run_error(lua, "\nK:apply({1, 2, 3})"),
                 "test:2: bad argument #1 to 'apply' (K is 100 x 100: a vector of 100 numbers "
                 "expected, got 3)"));
  CHECK(contains(run_error(lua, "K:apply(5)"), "a table of 100 numbers expected, got number"));
  CHECK(contains(run_error(lua, "v = {} for i = 1, 100 do v[i] = 0 end v[7] = 'x' K:apply(v)"),
                 "vector: entry 7: number expected, got string"));
  CHECK(contains(run_error(lua, "K:get(0, 1)"), "row 0 out of range 1..100"));
  CHECK(contains(run_error(lua, "sim.operator(nil, 'K')"), "lpm.Simulation expected, got nil"));
  // Under-constrained: the engine's lpm::Error, located at the call.
  const std::string free_body =
      run_error(lua, "\n\nsim:solve_static{displacements = {{set = left, axis = 'x', value = 0}}}");
  CHECK(contains(free_body, "test:3: static solve: the body is not constrained enough"));
  CHECK(contains(free_body, "fix 2 of the 3 rigid-body modes"));
  CHECK(contains(run_error(lua, "sim:solve_static{}"),
                 "test:1: static solve: the body is not constrained"));
  // Argument errors inside the entries.
  CHECK(contains(run_error(lua, "sim:solve_static{displacements = {{set = left, axis = 'z'}}}"),
                 "test:1: bad argument #1 to 'solve_static' (displacements[1]: field 'axis': axis "
                 "'z' does not exist in a 2D body (x or y))"));
  CHECK(contains(run_error(lua, "sim:solve_static{displacements = {{set = left, axis = 'w'}}}"),
                 "axis 'w' is not an axis"));
  CHECK(
      contains(run_error(lua, "sim:solve_static{displacements = {{set = elsewhere, axis = 'x'}}}"),
               "displacements[1]: field 'set': the set belongs to another body"));
  CHECK(contains(run_error(lua, "sim:solve_static{displacements = {{set = 'left', axis = 'x'}}}"),
                 "displacements[1]: field 'set': lpm.Set expected, got string"));
  CHECK(contains(
      run_error(lua, "sim:solve_static{displacements = {{set = left, axis = 'x', vale = 1}}}"),
      "displacements[1]: unknown field 'vale' (did you mean 'value'?)"));
  CHECK(contains(run_error(lua, "sim:solve_static{tractions = {{set = left, axis = 'x'}}}"),
                 "tractions[1]: field 'value': number expected, got nil"));
  CHECK(contains(run_error(lua, "sim:solve_static{displacements = {set = left, axis = 'x'}}"),
                 "field 'displacements': a list of entries expected"));
  CHECK(contains(run_error(lua, "sim:solve_static{displacement = {}}"),
                 "(did you mean 'displacements'?)"));
  CHECK(contains(
      run_error(lua,
                "sim:solve_static{displacements = {{set = left, axis = 'x', value = function() "
                "return 'a' end}}}"),
      "test:1: the value function returned string for particle 1"));
  // Quasi-static needs the damage law.
  CHECK(contains(run_error(lua, "sim:solve_quasi_static{steps = 2}"),
                 "test:1: sim:solve_quasi_static needs a simulation with damage on"));
}
