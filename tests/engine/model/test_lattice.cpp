// The lattice: cell-centred particles, first and second neighbour bonds, removals, notches
// and particle sets (docs/theory.md §3; lattice.hpp).
#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <utility>
#include <vector>

#include "../support.hpp"
#include "engine/model/body.hpp"
#include "engine/model/lattice.hpp"

using namespace lpm;
using lpm::test::block_lattice;

namespace {

// Closed-form bond counts of a full block: first neighbours along each axis, and two
// diagonals per unit square in each coordinate plane.
long bonds_2d(long nx, long ny) { return (nx - 1) * ny + nx * (ny - 1) + 2 * (nx - 1) * (ny - 1); }
long bonds_3d(long nx, long ny, long nz) {
  const long first = (nx - 1) * ny * nz + nx * (ny - 1) * nz + nx * ny * (nz - 1);
  const long second = 2 * ((nx - 1) * (ny - 1) * nz + (nx - 1) * ny * (nz - 1) + nx * (ny - 1) * (nz - 1));
  return first + second;
}

// Bonds as pairs of particle positions rounded to the grid, so that bond sets of lattices
// with different particle numbering can be compared.
using Cell = std::array<long, 3>;
Cell cell(const Lattice& l, Index i) {
  Cell c{0, 0, 0};
  for (int d = 0; d < l.dim(); ++d) c[d] = lpm::test::cell_of(l, i, d);
  return c;
}
std::set<std::pair<Cell, Cell>> bond_cells(const Lattice& l) {
  std::set<std::pair<Cell, Cell>> out;
  for (const Bond& b : l.bonds()) {
    Cell ci = cell(l, b.i), cj = cell(l, b.j);
    if (cj < ci) std::swap(ci, cj);
    out.insert({ci, cj});
  }
  return out;
}

double orient(const std::array<double, 2>& p, const std::array<double, 2>& q, const double* r) {
  return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
}
// Proper crossing of segment a-b with the bond segment xi-xj (touching has measure zero).
bool crosses(const std::array<double, 2>& a, const std::array<double, 2>& b, const double* xi,
             const double* xj) {
  const std::array<double, 2> pi{xi[0], xi[1]}, pj{xj[0], xj[1]};
  return orient(a, b, xi) * orient(a, b, xj) < 0 && orient(pi, pj, a.data()) * orient(pi, pj, b.data()) < 0;
}
// Bond segment xi-xj crosses the rectangle p0 + s (p1 - p0) + r (p2 - p0), s, r in [0, 1],
// whose edges are orthogonal.
bool crosses(const std::array<double, 3>& p0, const std::array<double, 3>& p1,
             const std::array<double, 3>& p2, const double* xi, const double* xj) {
  Eigen::Vector3d o(p0.data()), e1 = Eigen::Vector3d(p1.data()) - o, e2 = Eigen::Vector3d(p2.data()) - o;
  Eigen::Vector3d a(xi), d = Eigen::Vector3d(xj) - a;
  const Eigen::Vector3d n = e1.cross(e2);
  const double denom = n.dot(d);
  if (denom == 0.0) return false;
  const double s = n.dot(o - a) / denom;
  if (s <= 0.0 || s >= 1.0) return false;
  const Eigen::Vector3d q = a + s * d - o;
  const double u = q.dot(e1) / e1.squaredNorm(), v = q.dot(e2) / e2.squaredNorm();
  return u > 0.0 && u < 1.0 && v > 0.0 && v < 1.0;
}

// cut, made from full by a cut that reported n cut bonds, lacks exactly the bonds of full
// that is_cut(x_i, x_j) says cross the cut.
template <class Crosses>
void check_cut(const Lattice& full, const Lattice& cut, Index n, Crosses&& is_cut) {
  const int d = full.dim();
  auto expected = bond_cells(full);
  const auto& X = full.reference_position();
  Index crossing = 0;
  for (const Bond& b : full.bonds())
    if (is_cut(&X[d * b.i], &X[d * b.j])) {
      ++crossing;
      Cell ci = cell(full, b.i), cj = cell(full, b.j);
      if (cj < ci) std::swap(ci, cj);
      expected.erase({ci, cj});
    }
  CHECK(n == crossing);
  CHECK(bond_cells(cut) == expected);
}

}  // namespace

TEST_SUITE("lattice") {

TEST_CASE("particle counts: n = round((max - min) / Dp) cells per axis, particles at centres") {
  // Paper Section 3.2: the 100 x 40 mm branching plate at Dp = 0.5 mm has ~16,000 particles.
  const Lattice plate(2, 0.5e-3, {0.0, 0.0, 0.1, 0.04});
  CHECK(plate.count() == 200 * 80);
  CHECK(plate.reference_position().size() == 2 * 16000);
  CHECK(plate.dim() == 2);
  CHECK(plate.spacing() == 0.5e-3);

  const Lattice cube(3, 1e-3, {-1e-3, 0.0, 2e-3, 4e-3, 4e-3, 5e-3});
  CHECK(cube.count() == 5 * 4 * 3);
  // Rounding of a box that is not a whole number of cells.
  CHECK(Lattice(2, 1e-3, {0.0, 0.0, 10.4e-3, 3.6e-3}).count() == 10 * 4);

  // Cell centres: every coordinate is min + (i + 1/2) Dp, all distinct, all in the box.
  for (const Lattice* l : {&plate, &cube}) {
    const int d = l->dim();
    const double a = l->spacing();
    std::set<Cell> cells;
    double worst = 0.0;
    for (Index i = 0; i < l->count(); ++i) {
      for (int axis = 0; axis < d; ++axis) {
        const double x = l->reference_position()[d * i + axis];
        const double t = (x - l->box()[axis]) / a - 0.5;
        worst = std::max(worst, std::abs(t - std::round(t)));
        CHECK(x > l->box()[axis]);
        CHECK(x < l->box()[d + axis]);
      }
      cells.insert(cell(*l, i));
    }
    CHECK(worst < 1e-9);  // positions are computed, not accumulated: a few ulp of x / a
    CHECK(static_cast<Index>(cells.size()) == l->count());
  }
}

TEST_CASE("bond counts of full blocks equal the closed form, with the right geometry") {
  for (auto [nx, ny] : std::vector<std::pair<int, int>>{{1, 1}, {1, 5}, {2, 2}, {7, 5}, {13, 4}}) {
    CAPTURE(nx);
    CAPTURE(ny);
    CHECK(static_cast<long>(block_lattice(2, 1e-3, nx, ny).bonds().size()) == bonds_2d(nx, ny));
  }
  for (auto [nx, ny, nz] : std::vector<std::array<int, 3>>{{1, 1, 1}, {2, 2, 2}, {4, 3, 5}, {1, 3, 2}}) {
    CAPTURE(nx);
    CAPTURE(ny);
    CAPTURE(nz);
    CHECK(static_cast<long>(block_lattice(3, 1e-3, nx, ny, nz).bonds().size()) == bonds_3d(nx, ny, nz));
  }
  // Geometry and completeness against an O(N^2) search of all pairs within sqrt(2) Dp.
  for (const Lattice& l : {block_lattice(2, 2e-3, 6, 5, 1, {0.3, -0.1, 0}),
                           block_lattice(3, 2e-3, 4, 3, 3, {0.3, -0.1, 1.0})}) {
    const int d = l.dim();
    const double a = l.spacing();
    std::set<std::pair<Index, Index>> seen;
    int wrong_length = 0, wrong_order = 0;
    for (const Bond& b : l.bonds()) {
      wrong_order += !(b.i < b.j);
      seen.insert({b.i, b.j});
      const double len = (l.reference_position().segment(d * b.i, d) -
                          l.reference_position().segment(d * b.j, d)).norm();
      const double expected = b.kind == 0 ? a : std::sqrt(2.0) * a;
      wrong_length += std::abs(len - expected) > 1e-9 * a || b.kind > 1;
    }
    CHECK(wrong_order == 0);
    CHECK(wrong_length == 0);
    CHECK(seen.size() == l.bonds().size());  // no duplicates
    size_t neighbours = 0;
    for (Index i = 0; i < l.count(); ++i)
      for (Index j = i + 1; j < l.count(); ++j) {
        const double len = (l.reference_position().segment(d * i, d) -
                            l.reference_position().segment(d * j, d)).norm();
        if (len < 1.5 * a) {
          ++neighbours;
          CHECK(seen.count({i, j}) == 1);
        }
      }
    CHECK(neighbours == l.bonds().size());
    CHECK(l.full_bond_count() == (d == 2 ? 8 : 18));
  }
}

TEST_CASE("bond_counts: interior 8 (2D) / 18 (3D), fewer at surfaces, summing to 2 x bonds") {
  for (const Lattice& l : {block_lattice(2, 1e-3, 6, 5), block_lattice(3, 1e-3, 5, 4, 4)}) {
    const int d = l.dim();
    const auto counts = l.bond_counts();
    REQUIRE(static_cast<Index>(counts.size()) == l.count());
    long sum = 0;
    int mismatches = 0;
    for (Index i = 0; i < l.count(); ++i) {
      sum += counts[i];
      // Expected: lattice offsets with one or two non-zero unit components that stay inside.
      const Cell c = cell(l, i);
      int expected = 0;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = (d == 3 ? -1 : 0); dz <= (d == 3 ? 1 : 0); ++dz) {
            const int nonzero = (dx != 0) + (dy != 0) + (dz != 0);
            if (nonzero < 1 || nonzero > 2) continue;
            const long q[3] = {c[0] + dx, c[1] + dy, c[2] + dz};
            bool inside = true;
            for (int axis = 0; axis < d; ++axis)
              inside &= q[axis] >= 0 && q[axis] < lpm::test::cells_along(l, axis);
            expected += inside;
          }
      mismatches += counts[i] != expected;
      if (lpm::test::is_inner(l, i, 1)) mismatches += counts[i] != l.full_bond_count();
    }
    CHECK(mismatches == 0);
    CHECK(sum == 2 * static_cast<long>(l.bonds().size()));
  }
  // Hand counts: a 2D corner has 2 first + 1 second neighbours, an edge 3 + 2; a 3D corner
  // 3 + 3.
  const Lattice l2 = block_lattice(2, 1e-3, 3, 3);
  const auto c2 = l2.bond_counts();
  for (Index i = 0; i < l2.count(); ++i) {
    const Cell c = cell(l2, i);
    const int on_edge = (c[0] != 1) + (c[1] != 1);
    CHECK(c2[i] == (on_edge == 2 ? 3 : on_edge == 1 ? 5 : 8));
  }
  const Lattice l3 = block_lattice(3, 1e-3, 2, 2, 2);
  for (int n : l3.bond_counts()) CHECK(n == 6);
}

TEST_CASE("remove_particles removes particles with their bonds and remaps sets") {
  const double a = 1e-3;
  Lattice l = block_lattice(2, a, 6, 5);
  const SetId left = l.add_set([&](const double* x) { return x[0] < 2 * a; });
  CHECK(l.set(left).size() == 10);
  // An explicit set; remember where its particles are.
  std::vector<Index> chosen = {0, 3, 7, 12, 29};
  std::set<Cell> chosen_cells;
  for (Index i : chosen) chosen_cells.insert(cell(l, i));
  const SetId picked = l.add_set(chosen);
  CHECK(l.set_count() == 2);

  const Index removed = l.remove_particles([&](const double* x) { return x[0] < a; });
  CHECK(removed == 5);
  CHECK(l.count() == 25);
  CHECK(static_cast<long>(l.bonds().size()) == bonds_2d(5, 5));
  for (const Bond& b : l.bonds()) {
    CHECK(b.i >= 0);
    CHECK(b.j < l.count());
  }
  // "left" keeps the second column only.
  CHECK(l.set(left).size() == 5);
  for (Index i : l.set(left)) CHECK(cell(l, i)[0] == 1);
  // "picked" keeps exactly the survivors among the chosen cells.
  std::set<Cell> survivors;
  for (const Cell& c : chosen_cells)
    if (c[0] != 0) survivors.insert(c);
  std::set<Cell> now;
  for (Index i : l.set(picked)) now.insert(cell(l, i));
  CHECK(now == survivors);
  CHECK(l.set(picked).size() == survivors.size());

  // One interior particle: its 8 bonds go and each neighbour loses one.
  Lattice hole = block_lattice(2, a, 5, 5);
  CHECK(hole.remove_particles([&](const double* x) {
    return std::abs(x[0] - 2.5 * a) < 0.1 * a && std::abs(x[1] - 2.5 * a) < 0.1 * a;
  }) == 1);
  CHECK(static_cast<long>(hole.bonds().size()) == bonds_2d(5, 5) - 8);
  long lost = 0;
  for (int n : hole.bond_counts()) lost += n;
  CHECK(lost == 2 * (bonds_2d(5, 5) - 8));

  // Removing nothing changes nothing.
  Lattice same = block_lattice(3, a, 3, 3, 3);
  CHECK(same.remove_particles([](const double*) { return false; }) == 0);
  CHECK(static_cast<long>(same.bonds().size()) == bonds_3d(3, 3, 3));
}

TEST_CASE("cut_bonds (2D) removes exactly the bonds crossing the segment: hand count") {
  // 4 x 4 cells of 1 mm, particles at 0.5 ... 3.5 mm. The segment x = 2 mm, y from -1 to
  // 2.7 mm crosses: horizontal bonds at y = 0.5, 1.5, 2.5 (3), and the two diagonals of each
  // unit square between the middle columns crossing x = 2 at y = 1 and y = 2 (4); the pair
  // crossing at y = 3 lies beyond the end. Total 7.
  const double a = 1e-3;
  Lattice l = block_lattice(2, a, 4, 4);
  const auto total = l.bonds().size();
  CHECK(l.cut_bonds({2 * a, -a}, {2 * a, 2.7 * a}) == 7);
  CHECK(l.bonds().size() == total - 7);
  // bond_counts after the cut: the particle at (1.5, 0.5) mm (bottom edge, 5 bonds) loses its
  // right and up-right bonds -> 3; (1.5, 1.5) loses right, up-right, down-right -> 5;
  // (1.5, 2.5) loses right and down-right -> 6; (1.5, 3.5) (top edge, 5) loses none.
  const auto counts = l.bond_counts();
  std::map<std::pair<long, long>, int> by_cell;
  for (Index i = 0; i < l.count(); ++i) by_cell[{cell(l, i)[0], cell(l, i)[1]}] = counts[i];
  CHECK(by_cell[{1, 0}] == 3);
  CHECK(by_cell[{1, 1}] == 5);
  CHECK(by_cell[{1, 2}] == 6);
  CHECK(by_cell[{1, 3}] == 5);
  CHECK(by_cell[{2, 0}] == 3);  // mirror images
  CHECK(by_cell[{2, 1}] == 5);
  CHECK(by_cell[{2, 2}] == 6);
  // A segment crossing nothing.
  CHECK(l.cut_bonds({-a, -a}, {-a, 5 * a}) == 0);
}

TEST_CASE("cut_bonds (3D) through a whole plane between two layers: hand count") {
  // 3 x 3 x 3 cells; the plane x = 1 mm between the first two layers is crossed by the n^2 = 9
  // first-neighbour bonds along x and by 2 (n - 1) n = 12 diagonals in each of the xy and
  // xz planes: 33.
  const double a = 1e-3;
  Lattice l = block_lattice(3, a, 3, 3, 3);
  const auto total = l.bonds().size();
  CHECK(l.cut_bonds({a, -a, -a}, {a, 4 * a, -a}, {a, -a, 4 * a}) == 33);
  CHECK(l.bonds().size() == total - 33);
}

TEST_CASE("cut_bonds agrees with an independent crossing test for random notches") {
  auto rng = lpm::test::seeded_rng(20240611);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double a = 1e-3;
  for (int trial = 0; trial < 20; ++trial) {
    CAPTURE(trial);
    const Lattice full = block_lattice(2, a, 8, 6);
    const std::array<double, 2> p{8 * a * unit(rng), 6 * a * unit(rng)}, q{8 * a * unit(rng), 6 * a * unit(rng)};
    Lattice cut = full;
    const Index n = cut.cut_bonds(p, q);
    check_cut(full, cut, n,
              [&](const double* xi, const double* xj) { return crosses(p, q, xi, xj); });
  }
  for (int trial = 0; trial < 10; ++trial) {
    CAPTURE(trial);
    const Lattice full = block_lattice(3, a, 5, 4, 4);
    Eigen::Vector3d p0(5 * a * unit(rng), 4 * a * unit(rng), 4 * a * unit(rng));
    Eigen::Vector3d e1 = 4 * a * Eigen::Vector3d(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
    Eigen::Vector3d e2 = 4 * a * Eigen::Vector3d(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
    e2 -= e2.dot(e1) / e1.squaredNorm() * e1;  // a rectangle: orthogonal edges
    const std::array<double, 3> c0{p0[0], p0[1], p0[2]};
    const std::array<double, 3> c1{p0[0] + e1[0], p0[1] + e1[1], p0[2] + e1[2]};
    const std::array<double, 3> c2{p0[0] + e2[0], p0[1] + e2[1], p0[2] + e2[2]};
    Lattice cut = full;
    const Index n = cut.cut_bonds(c0, c1, c2);
    check_cut(full, cut, n,
              [&](const double* xi, const double* xj) { return crosses(c0, c1, c2, xi, xj); });
  }
}

TEST_CASE("invalid lattices are refused with a message naming the value") {
  CHECK_THROWS_WITH_AS(Lattice(2, -0.25, {0.0, 0.0, 1.0, 1.0}), doctest::Contains("-0.25"), lpm::Error);
  CHECK_THROWS_AS(Lattice(2, 0.0, {0.0, 0.0, 1.0, 1.0}), lpm::Error);
  CHECK_THROWS_AS(Lattice(2, std::nan(""), {0.0, 0.0, 1.0, 1.0}), lpm::Error);
  // min >= max on an axis: the message names the offending bounds.
  CHECK_THROWS_WITH_AS(Lattice(2, 0.1, {0.0, 0.75, 1.0, 0.25}), doctest::Contains("0.75"), lpm::Error);
  CHECK_THROWS_AS(Lattice(2, 0.1, {0.0, 0.5, 1.0, 0.5}), lpm::Error);
  CHECK_THROWS_WITH_AS(Lattice(3, 0.1, {0.0, 0.0, 3.5, 1.0, 1.0, 1.25}), doctest::Contains("3.5"), lpm::Error);
  // Wrong box length: 4 values for 2D, 6 for 3D.
  CHECK_THROWS_WITH_AS(Lattice(2, 0.1, {0.0, 0.0, 1.0}), doctest::Contains("got 3"), lpm::Error);
  CHECK_THROWS_WITH_AS(Lattice(3, 0.1, {0.0, 0.0, 1.0, 1.0}), doctest::Contains("got 4"), lpm::Error);
  CHECK_THROWS_WITH_AS(Lattice(4, 0.1, {0, 0, 0, 0, 1, 1, 1, 1}), doctest::Contains("dimension 4"), lpm::Error);
  // A box smaller than half a cell has no particles.
  CHECK_THROWS_AS(Lattice(2, 1e-3, {0.0, 0.0, 0.4e-3, 1e-3}), lpm::Error);
  // Unknown set.
  const Lattice l = block_lattice(2, 1e-3, 3, 3);
  CHECK_THROWS_WITH_AS(l.set(17), doctest::Contains("17"), lpm::Error);
  CHECK_THROWS_AS(l.set(-1), lpm::Error);
  // A body with no particles left after removal.
  CHECK_THROWS_WITH_AS(([] {
                         Lattice empty = block_lattice(2, 1e-3, 3, 3);
                         empty.remove_particles([](const double*) { return true; });
                         Body body(std::move(empty), lpm::test::steel(), Model::PlaneStress);
                       }()),
                       doctest::Contains("particles"), lpm::Error);
}

}  // TEST_SUITE

TEST_CASE("part: the owned range and given ghosts, renumbered in order, with the bonds of owned particles") {
  // A distributed run's part (docs/ARCHITECTURE.md, "Distributed runs"): a 6 x 4 square
  // lattice, rows y = 1, 2 owned (particles 6..17), ghosts the rows below and above.
  Lattice whole(2, 1.0, {0, 0, 6, 4});
  const SetId left = whole.add_set([](const double* x) { return x[0] < 1; });
  std::vector<Index> particles;
  for (Index p = 0; p < 24; ++p) particles.push_back(p);
  const Lattice part = whole.part(particles, 6, 18);
  CHECK(part.is_part());
  CHECK(part.owned_begin() == 6);
  CHECK(part.owned_end() == 18);
  // Bonds with at least one owned end, in the whole's order, with the same local indices
  // (here every particle is in the part, so local = global).
  std::vector<Bond> expected;
  for (const auto& b : whole.bonds())
    if ((b.i >= 6 && b.i < 18) || (b.j >= 6 && b.j < 18)) expected.push_back(b);
  REQUIRE(part.bonds().size() == expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    CHECK(part.bonds()[k].i == expected[k].i);
    CHECK(part.bonds()[k].j == expected[k].j);
    CHECK(part.bonds()[k].direction == expected[k].direction);
  }
  // The bottom row's bonds among themselves are not the part's: 5 along x in row 0.
  CHECK(whole.bonds().size() - part.bonds().size() == 2 * 5);
  // Sets keep their owned members; sets made on the part see owned particles only.
  CHECK(part.set(left) == std::vector<Index>{6, 12});
  Lattice editable = part;
  CHECK(editable.set(editable.add_set([](const double*) { return true; })).size() == 12);
  CHECK_THROWS_WITH_AS(editable.remove_particles([](const double*) { return true; }),
                       doctest::Contains("part of a distributed lattice"), Error);
  CHECK_THROWS_WITH_AS(editable.cut_bonds(std::array<double, 2>{0, 2}, std::array<double, 2>{6, 2}),
                       doctest::Contains("part of a distributed lattice"), Error);
  CHECK_THROWS_WITH_AS(part.part(particles, 6, 18), doctest::Contains("cannot be split again"), Error);

  // Without the row above (particles 18..23), the owned row y = 2 lacks its neighbours.
  std::vector<Index> short_of(particles.begin(), particles.begin() + 18);
  CHECK_THROWS_WITH_AS(whole.part(short_of, 6, 18), doctest::Contains("lacks a neighbour"), Error);
  // A subset with a gap renumbers in order: owned row 2 (12..17) with its ghost rows 1 and 3
  // (row 0 is left out), so local q is global q + 6.
  std::vector<Index> rows(particles.begin() + 6, particles.end());
  const Lattice middle = whole.part(rows, 12, 18);
  CHECK(middle.count() == 18);
  CHECK(middle.owned_begin() == 6);
  CHECK(middle.owned_end() == 12);
  for (Index q = 0; q < 18; ++q)
    for (int a = 0; a < 2; ++a)
      CHECK(middle.reference_position()[2 * q + a] == whole.reference_position()[2 * (q + 6) + a]);
  std::size_t owned_bonds = 0;
  for (const auto& b : whole.bonds()) owned_bonds += (b.i >= 12 && b.i < 18) || (b.j >= 12 && b.j < 18);
  REQUIRE(middle.bonds().size() == owned_bonds);
  std::size_t k = 0;
  for (const auto& b : whole.bonds()) {
    if (!((b.i >= 12 && b.i < 18) || (b.j >= 12 && b.j < 18))) continue;
    CHECK(middle.bonds()[k].i == b.i - 6);
    CHECK(middle.bonds()[k].j == b.j - 6);
    ++k;
  }
  CHECK(middle.set(left) == std::vector<Index>{6});  // particle 12, the owned one of x < 1
}

namespace {

// The same edits on a whole lattice or a band of it: a hole removed, a precrack across a
// band boundary, a set. Returns {owned removed, owned bonds cut, the set}.
struct Edits {
  Index removed, cut;
  SetId set;
};
Edits edit(Lattice& l) {
  const int dim = l.dim();
  Edits e{};
  e.removed = l.remove_particles([](const double* x) {
    return std::hypot(x[0] - 3.2e-3, x[1] - 4.1e-3) < 1.6e-3;  // a hole across layers 2..5
  });
  if (dim == 2)  // y = 6 mm: between layers 5 and 6, the boundary of bands 1 and 2 of 3
    e.cut = l.cut_bonds(std::array<double, 2>{0.0, 6e-3}, std::array<double, 2>{7e-3, 6e-3});
  else  // z = 4 mm: between layers 3 and 4, the boundary of bands 1 and 2 of 3
    e.cut = l.cut_bonds(std::array<double, 3>{0, 0, 4e-3}, std::array<double, 3>{4e-3, 0, 4e-3},
                        std::array<double, 3>{0, 9e-3, 4e-3});
  e.set = l.add_set([](const double* x) { return x[0] < 2e-3; });
  return e;
}

}  // namespace

TEST_CASE(
    "band: a process's layers built alone are the whole lattice's, numbered in order, and sum to "
    "it") {
  // Lattice::band (docs/ARCHITECTURE.md, "Distributed runs"): band-local q is the whole
  // body's offset + (q - owned_begin), offset the particles of the lower bands. Checked
  // against the whole lattice with the same edits, particle by particle and bond by bond.
  // Along every axis numbered slowest (Lattice's slowest argument).
  for (int dim : {2, 3})
    for (int s = 0; s < dim; ++s) {
      CAPTURE(dim);
      CAPTURE(s);
      const std::vector<double> box = dim == 2 ? std::vector<double>{0, 0, 12e-3, 10e-3}
                                               : std::vector<double>{0, 0, 0, 7e-3, 9e-3, 7e-3};
      const double dp = 1e-3;
      Lattice whole(dim, dp, box, s);
      REQUIRE(whole.slowest_axis() == s);
      const Edits we = edit(whole);
      REQUIRE(we.removed > 0);
      REQUIRE(we.cut > 0);
      std::set<std::array<Index, 3>> whole_bonds;
      for (const auto& b : whole.bonds()) whole_bonds.insert({b.i, b.j, b.direction});
      const Index layers = Lattice::layers(dim, dp, box, s);
      const int ranks = 3;
      Index offset = 0, removed = 0, cut = 0, owned_bonds = 0;
      std::vector<Index> set_members;
      for (int r = 0; r < ranks; ++r) {
        CAPTURE(r);
        Lattice band = Lattice::band(dim, dp, box, layers * r / ranks, layers * (r + 1) / ranks, s);
        CHECK(band.is_band());
        const Edits be = edit(band);
        removed += be.removed;
        cut += be.cut;
        owned_bonds += band.owned_bond_count();
        const Index ob = band.owned_begin(), n = band.owned_end() - ob;
        const auto global = [&](Index q) { return offset + (q - ob); };
        // Its particles are the whole's, in order, and its ghosts one layer on each side.
        for (Index q = 0; q < band.count(); ++q) {
          const Index g = global(q);
          REQUIRE((g >= 0 && g < whole.count()));
          for (int a = 0; a < dim; ++a)
            CHECK(band.reference_position()[q * dim + a] ==
                  whole.reference_position()[g * dim + a]);
        }
        const double layer_lo = box[s] + dp * static_cast<double>(layers * r / ranks - (r > 0));
        CHECK(band.reference_position()[s] == doctest::Approx(layer_lo + 0.5 * dp));
        // Its bonds are the whole's; its owned ones exactly the whole's of its owned range.
        Index mine = 0;
        for (const auto& b : band.bonds()) {
          CHECK(whole_bonds.count({global(b.i), global(b.j), b.direction}) == 1);
          mine += band.owned_bond(b);
        }
        Index expected = 0;
        for (const auto& b : whole.bonds()) expected += b.i >= offset && b.i < offset + n;
        CHECK(mine == expected);
        // A set of owned particles only.
        for (Index q : band.set(be.set)) {
          CHECK((q >= ob && q < ob + n));
          set_members.push_back(global(q));
        }
        offset += n;
      }
      CHECK(offset == whole.count());
      CHECK(removed == we.removed);
      CHECK(cut == we.cut);
      CHECK(owned_bonds == static_cast<Index>(whole.bonds().size()));
      CHECK(set_members == whole.set(we.set));
    }
  CHECK_THROWS_WITH_AS(Lattice::band(2, 1e-3, {0, 0, 4e-3, 3e-3}, 2, 4),
                       doctest::Contains("not a band"), Error);
  CHECK_THROWS_WITH_AS(Lattice::band(2, 1e-3, {0, 0, 4e-3, 3e-3}, 1, 1),
                       doctest::Contains("not a band"), Error);
}

TEST_CASE("slowest axis: the same particles and bonds, numbered with that axis slowest") {
  // A lattice numbered with another axis slowest (so that a distributed run cuts its slabs
  // across the longest one) is the same body: the same positions and the same bonds between
  // them, with their kinds and directions; only the numbering differs, and along it the
  // slowest axis's coordinate never decreases.
  // With a precrack whose end lies on the crossing of diagonal bonds (the cut of those is
  // decided by round-off, the same whatever the numbering): cases/crack_branching.lua's is.
  const auto precrack = [](Lattice& l) {
    if (l.dim() == 2)
      return l.cut_bonds(std::array<double, 2>{0, 2e-3}, std::array<double, 2>{2e-3, 2e-3});
    return l.cut_bonds(std::array<double, 3>{0, 2e-3, 0}, std::array<double, 3>{2e-3, 2e-3, 0},
                       std::array<double, 3>{0, 2e-3, 2e-3});
  };
  for (int dim : {2, 3}) {
    const std::vector<double> box = dim == 2 ? std::vector<double>{0, 0, 5e-3, 4e-3}
                                             : std::vector<double>{0, 0, 0, 4e-3, 5e-3, 3e-3};
    Lattice plain(dim, 1e-3, box);
    const Index cut = precrack(plain);
    REQUIRE(cut > 0);
    CHECK(plain.slowest_axis() == dim - 1);
    const auto key = [&](const Lattice& l, Index q) {
      std::array<long, 3> k{0, 0, 0};
      for (int a = 0; a < dim; ++a) k[a] = std::lround(l.reference_position()[q * dim + a] * 1e4);
      return k;
    };
    const auto bonds = [&](const Lattice& l) {
      std::set<std::tuple<std::array<long, 3>, std::array<long, 3>, int, int>> out;
      for (const auto& b : l.bonds()) {  // its ends by position (the lower index may change)
        const auto p = key(l, b.i), q = key(l, b.j);
        out.insert({std::min(p, q), std::max(p, q), b.kind, b.direction});
      }
      return out;
    };
    for (int s = 0; s < dim; ++s) {
      CAPTURE(dim);
      CAPTURE(s);
      Lattice l(dim, 1e-3, box, s);
      CHECK(precrack(l) == cut);
      REQUIRE(l.count() == plain.count());
      std::set<std::array<long, 3>> a, b;
      for (Index q = 0; q < l.count(); ++q) {
        a.insert(key(plain, q));
        b.insert(key(l, q));
      }
      CHECK(a == b);
      CHECK(bonds(l) == bonds(plain));
      CHECK(Lattice::layers(dim, 1e-3, box, s) == Lattice::cells(dim, 1e-3, box)[s]);
      for (Index q = 1; q < l.count(); ++q)
        CHECK(l.reference_position()[q * dim + s] >= l.reference_position()[(q - 1) * dim + s]);
      if (s != dim - 1) CHECK(l.reference_position()[dim + s] == plain.reference_position()[s]);
    }
  }
  CHECK_THROWS_WITH_AS(Lattice(2, 1e-3, {0, 0, 4e-3, 3e-3}, 2), doctest::Contains("not an axis"),
                       Error);
}

TEST_CASE("band: its part owns the band's owned particles") {
  const Lattice band = Lattice::band(2, 1e-3, {0, 0, 4e-3, 4e-3}, 1, 3);  // ghosts: layers 0 and 3
  CHECK(band.count() == 16);
  CHECK(band.owned_begin() == 4);
  CHECK(band.owned_end() == 12);
  std::vector<Index> all(16);
  for (Index q = 0; q < 16; ++q) all[q] = q;
  const Lattice part = band.part(all, 4, 12);
  CHECK(part.is_part());
  // The band's bonds within a ghost layer are no owned particle's: 3 along x in each.
  CHECK(band.bonds().size() - part.bonds().size() == 2 * 3);
  CHECK_THROWS_WITH_AS(band.part(all, 4, 8), doctest::Contains("a band's part owns"), Error);
}

TEST_CASE("band: a body is limited by its particle count, not its values, and a band by its own") {
  // A distributed run gathers whole fields by rows of particles (PetscHalo::all_gather), so
  // the whole body may hold up to 2^31 - 1 particles, whatever the values per particle: a
  // 3D column of 10 x 10 x 2e7 = 2e9 particles (6e9 displacement values) has bands, one
  // of 10 x 10 x 2.2e7 has none. A band's own indices are int32 with room for 4 bond ends.
  const double n = 2e7;
  const Lattice band = Lattice::band(3, 1.0, {0, 0, 0, 10, 10, n}, 5, 7);
  CHECK(band.count() == 4 * 100);  // layers 4 .. 7
  CHECK(band.owned_end() - band.owned_begin() == 200);
  CHECK_THROWS_WITH_AS(Lattice::band(3, 1.0, {0, 0, 0, 10, 10, 1.1 * n}, 5, 7),
                       doctest::Contains("too large for the gathered fields"), Error);
  CHECK_THROWS_WITH_AS(Lattice::band(3, 1.0, {0, 0, 0, 1000, 1000, 1000}, 0, 600),
                       doctest::Contains("particles is too large"), Error);
}
