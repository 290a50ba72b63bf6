// The fused bond-order passes against the row products they replace
// (engine/model/bond_scatter.hpp): the same bits, for any chunking and thread count.
#include <doctest/doctest.h>

#include <random>

#include "engine/core/spmv.hpp"
#include "engine/model/bond_scatter.hpp"
#include "engine/model/directional.hpp"
#include "engine/model/forces.hpp"
#include "../support.hpp"

using namespace lpm;

using lpm::test::same_bits;

namespace {
// Bodies with removed particles and cut bonds, so that rows of every length occur and seams
// fall on irregular rows; more than 4096 bonds, so that InternalForce plans chunks.
std::vector<Body> irregular_bodies() {
  const double a = 1e-3;
  std::vector<Body> bodies;
  bodies.push_back(lpm::test::block_body(Model::PlaneStress, lpm::test::steel(), a, 80, 70, 1, {0.013, -0.02, 0}));
  bodies.back().lattice().cut_bonds({30 * a, -a}, {30 * a, 20.2 * a});
  bodies.back().lattice().remove_particles([&](const double* x) { return x[0] > 60.5 * a && x[1] < 0.0; });
  bodies.push_back(lpm::test::block_body(Model::ThreeD, lpm::test::concrete(), a, 17, 17, 17));
  bodies.back().lattice().remove_particles([&](const double* x) { return x[0] < 4.1 * a && x[2] > 9.2 * a; });
  bodies.back().lattice().cut_bonds({{8.5 * a, -a, -a}}, {{8.5 * a, 6.3 * a, -a}}, {{8.5 * a, -a, 20 * a}});
  return bodies;
}
}  // namespace

TEST_CASE("the bond-order passes equal B u, C B u and B^T f bit for bit, for every chunking") {
  // A particle's sum takes its bonds in increasing order from zero (C's sorted row) whether
  // its chunk adds them on the way or the seam pass sums its row: the row products' order.
  std::mt19937_64 rng(11);
  for (const Body& body : irregular_bodies()) {
    const Operators ops = assemble_operators(body);
    REQUIRE(has_directions(ops));
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-3, 1e-3);
    const Vec k = lpm::test::random_vec(ops.bonds, rng, 1.0, 2.0);
    const Vec s = lpm::test::random_vec(ops.particles, rng, -1e-3, 1e-3);
    Vec dl_rows(ops.bonds), S_rows(ops.particles), F_rows(ops.dofs), F0_rows(ops.dofs), f(ops.bonds);
    multiply_B(ops, u, dl_rows);
    multiply_pattern(ops.C, dl_rows, S_rows);
    const int* ends = ops.Ct.innerIndexPtr();
    const double a = 2.0, t = 0.37;
    for (Index b = 0; b < ops.bonds; ++b) f[b] = bond_force(a, k[b], dl_rows[b], t, s[ends[2 * b]], s[ends[2 * b + 1]]);
    multiply_Bt(ops, f, F_rows);
    for (Index b = 0; b < ops.bonds; ++b) f[b] = -a * (k[b] * dl_rows[b]);  // T = 0
    multiply_Bt(ops, f, F0_rows);
    for (int chunks : {1, 2, 3, 7}) {
      const BondScatter pass(ops, chunks);
      REQUIRE(pass.usable());
      CAPTURE(body.dim());
      CAPTURE(chunks);
      // Seams exist exactly when there is a boundary between chunks (the seam pass is tested).
      CHECK((pass.seams() > 0) == (chunks > 1));
      for (int threads : {1, 2}) {
        CAPTURE(threads);
        Vec dl = Vec::Constant(ops.bonds, 9.0), S = Vec::Constant(ops.particles, 9.0);
        Vec F = Vec::Constant(ops.dofs, 9.0), F0 = Vec::Constant(ops.dofs, 9.0);
        lpm::test::on_threads(threads, [&] {
          pass.elongations_and_sums(u, dl, S);
          pass.forces(k, a, dl, &s, t, F);
          pass.forces(k, a, dl, nullptr, 0.0, F0);
        });
        CHECK(same_bits(dl, dl_rows));
        CHECK(same_bits(S, S_rows));
        CHECK(same_bits(F, F_rows));
        CHECK(same_bits(F0, F0_rows));
      }
    }
  }
}

TEST_CASE("operators the passes cannot rely on leave them unusable") {
  Body body = lpm::test::block_body(Model::PlaneStress, lpm::test::steel(), 1e-3, 70, 70, 1);
  const Operators ops = assemble_operators(body);
  REQUIRE(BondScatter(ops, 2).usable());
  SUBCASE("no direction codes") {
    Operators plain = ops;
    plain.bond_code.clear();
    CHECK_FALSE(BondScatter(plain, 2).usable());
  }
  SUBCASE("an entry code that does not match its bond's sign") {
    Operators wrong = ops;
    wrong.entry_code[5] ^= Operators::kNegative;
    CHECK_FALSE(BondScatter(wrong, 2).usable());
  }
  SUBCASE("a bond whose ends in C^T are not the rows of C that list it") {
    Operators wrong = ops;
    wrong.Ct.innerIndexPtr()[0] = static_cast<int>(ops.particles - 1);  // bond 0's first end
    CHECK_FALSE(BondScatter(wrong, 2).usable());
  }
}

TEST_CASE("InternalForce's step passes give the same bits on 1 and 2 threads, damaged or not") {
  // Planned again when the thread count changes (1 chunk, then 2 with seams): the same
  // force and non-local sums, and the energy those sums give.
  std::mt19937_64 rng(3);
  for (const Body& body : irregular_bodies()) {
    const Operators ops = assemble_operators(body);
    const Vec u = lpm::test::random_vec(ops.dofs, rng, -1e-4, 1e-4);
    const Arr D = lpm::test::random_arr(ops.particles, rng, 0.0, 0.9);
    for (bool damaged : {false, true}) {
      Vec F1(ops.dofs), F2(ops.dofs), S1, S2;
      InternalForce force(ops);
      if (damaged) force.set_damage(D);
      lpm::test::on_threads(1, [&] { force.compute(u, F1); });
      S1 = force.nonlocal_sum();
      lpm::test::on_threads(2, [&] { force.compute(u, F2); });
      S2 = force.nonlocal_sum();
      CAPTURE(body.dim());
      CAPTURE(damaged);
      CHECK(same_bits(F1, F2));
      CHECK(same_bits(S1, S2));
      // Against the row products: dl, S = C dl, f bond by bond, F = 2 B^T f.
      Vec dl(ops.bonds), S(ops.particles), f(ops.bonds), F(ops.dofs);
      multiply_B(ops, u, dl);
      multiply_pattern(ops.C, dl, S);
      const int* ends = ops.Ct.innerIndexPtr();
      Vec k = ops.k;
      Vec w = S;
      if (damaged) {
        for (Index b = 0; b < ops.bonds; ++b) k[b] = ops.k[b] * (1.0 - 0.5 * (D[ends[2 * b]] + D[ends[2 * b + 1]]));
        for (Index I = 0; I < ops.particles; ++I) w[I] = (1.0 - D[I]) * S[I];
      }
      for (Index b = 0; b < ops.bonds; ++b)
        f[b] = bond_force(2.0, k[b], dl[b], ops.T, w[ends[2 * b]], w[ends[2 * b + 1]]);
      multiply_Bt(ops, f, F);
      CHECK(same_bits(S1, S));
      // k (1 - D_b) rounds as set_damage forms it (C^T D as a product), so only to round-off.
      CHECK(lpm::test::rel_diff(F1, F) < 1e-14);
      if (!damaged) CHECK(same_bits(F1, F));
    }
  }
}
