// The crack normal recorded at damage onset and the "isotropic" regularisation's H_S per
// particle (engine/dynamics/simulation.hpp crack_normal(), docs/theory.md §5).
#include <doctest/doctest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "../support.hpp"
#include "engine/dynamics/simulation.hpp"

using namespace lpm;

namespace {
// u = e0 (n . X) n: a uniaxial strain along n, whose stress (Hooke's law, exact two layers in
// from the surface by Table 1; docs/theory.md §3) has its largest principal value along n.
Vec uniaxial_strain(const Lattice& lattice, const double* n, double e0) {
  const int dim = lattice.dim();
  const Vec& X = lattice.reference_position();
  Vec u(X.size());
  for (Index p = 0; p < lattice.count(); ++p) {
    double along = 0;
    for (int c = 0; c < dim; ++c) along += n[c] * X[p * dim + c];
    for (int c = 0; c < dim; ++c) u[p * dim + c] = e0 * along * n[c];
  }
  return u;
}

// One step from that strain, above the strength. The surface layers move in the step (their
// force is not zero), and a particle's stress reads its neighbours' non-local sums, which
// read theirs: the particles 5 layers in keep the affine field's stress.
std::unique_ptr<Simulation> strained(Model model, const double* n, const SimulationOptions& options) {
  const int cells = model == Model::ThreeD ? 12 : 14;
  Body body = test::block_body(model, test::concrete(true), 1e-3, cells, cells,
                               model == Model::ThreeD ? cells : 1);
  auto sim = std::make_unique<Simulation>(std::move(body), options);
  // sigma_1 = (lambda + 2 mu) e0 = 1.1 E e0 > sigma_U = 4.5 MPa (E = 32 GPa, nu = 0.2).
  sim->set_displacement(uniaxial_strain(sim->body().lattice(), n, 2e-4));
  sim->step();
  return sim;
}
}  // namespace

TEST_SUITE("crack_normal") {

TEST_CASE("crack normal: the principal direction of a homogeneous stress at onset, 2D and 3D") {
  SimulationOptions o;
  o.H_S = 0.3;  // any law: the normal is recorded whatever the regularisation
  const double deg = M_PI / 180;
  std::vector<std::vector<double>> normals;
  for (double angle : {0.0, 10.0, 26.57, 45.0, 60.0, 100.0, 135.0})
    normals.push_back({std::cos(angle * deg), std::sin(angle * deg)});
  normals.push_back({1.0 / 3, 2.0 / 3, 2.0 / 3});
  normals.push_back({0.0, 0.0, 1.0});
  normals.push_back({-0.6, 0.0, 0.8});
  for (const auto& n : normals) {
    const Model model = n.size() == 2 ? Model::PlaneStress : Model::ThreeD;
    const int dim = static_cast<int>(n.size());
    const auto ps = strained(model, n.data(), o);
    const Simulation& sim = *ps;
    const Lattice& lat = sim.body().lattice();
    int inner = 0;
    for (Index p = 0; p < lat.count(); ++p) {
      const double* c = &sim.crack_normal()[p * dim];
      double dot = 0, norm = 0;
      for (int k = 0; k < dim; ++k) {
        dot += c[k] * n[k];
        norm += c[k] * c[k];
      }
      if (sim.damage()[p] == 0) {  // no onset: no normal
        CHECK(norm == 0);
        continue;
      }
      CHECK(std::abs(norm - 1) < 1e-12);
      if (!test::is_inner(lat, p, 5)) continue;
      ++inner;
      INFO("n = (" << n[0] << ", " << n[1] << (dim == 3 ? ", " + std::to_string(n[2]) : "") << ")");
      // Hooke's law is exact in the interior up to round-off; the direction of a 2x2 or 3x3
      // eigenvector of well-separated eigenvalues (ratio nu/(1-nu) = 0.25) to ~1e-15.
      CHECK(std::abs(dot) > 1 - 1e-12);
      // The sign: the largest component positive.
      int big = 0;
      for (int k = 1; k < dim; ++k)
        if (std::abs(c[k]) > std::abs(c[big])) big = k;
      CHECK(c[big] > 0);
    }
    CHECK(inner > 0);
  }
}

TEST_CASE("isotropic: a particle's H_S from its crack normal, the axis and diagonal values at 0 and 45 degrees") {
  SimulationOptions iso;
  iso.regularization = Regularization::Isotropic;
  SimulationOptions energy;  // the band along an axis
  energy.regularization = Regularization::Energy;
  const double deg = M_PI / 180;
  for (double angle : {0.0, 26.57, 45.0}) {
    const double n[2] = {std::cos(angle * deg), std::sin(angle * deg)};
    const auto pi = strained(Model::PlaneStress, n, iso), pe = strained(Model::PlaneStress, n, energy);
    const Simulation &si = *pi, &se = *pe;
    CHECK(si.regularization() == "isotropic");
    CHECK(si.H_S() == se.H_S());  // the axis value
    const double H0 = si.H_S(), H45 = si.H_S_diagonal();
    CHECK(H45 > H0);
    CHECK(std::isnan(se.H_S_diagonal()));
    const double strength = *si.body().material().strength;
    const Lattice& lat = si.body().lattice();
    for (Index p = 0; p < lat.count(); ++p) {
      if (!test::is_inner(lat, p, 5)) continue;
      const double st = si.stress_history()[p];
      REQUIRE(st > strength);
      const double D = si.damage()[p];
      if (angle == 0.0) CHECK(D == se.damage()[p]);  // the energy rule's bits along the axis
      if (angle == 45.0) CHECK(D == doctest::Approx(DamageLaw::with_H_S(strength, H45).damage(st)).epsilon(1e-12));
      if (angle == 26.57) {  // strictly between the axis and diagonal laws
        CHECK(D > DamageLaw::with_H_S(strength, H0).damage(st));
        CHECK(D < DamageLaw::with_H_S(strength, H45).damage(st));
      }
    }
  }
}

TEST_CASE(
    "isotropic in 3D: the rule takes each band cell's H_S at its normal and one value when they "
    "agree") {
  // docs/theory.md §5: log H_S = l0 + w (l1 - l0) + sqrt 3 min|n_i| (l2 - l0 - (sqrt 3 - 1) /
  // (sqrt 2 - 1) (l1 - l0)), w = (sum |n_i| - 1) / (sqrt 2 - 1). Exact at the vertices up to
  // the log/exp round trip (1e-14).
  OrientedH_S r;
  r.dim = 3;
  r.axis = 0.2;
  r.face = 0.4;
  r.diagonal = 0.3;
  const double s2 = 1 / std::sqrt(2.0), s3 = 1 / std::sqrt(3.0);
  const double axis[3] = {0, -1, 0}, face[3] = {s2, 0, -s2}, diag[3] = {-s3, s3, s3};
  CHECK(r(axis) == doctest::Approx(0.2).epsilon(1e-14));
  CHECK(r(face) == doctest::Approx(0.4).epsilon(1e-14));
  CHECK(r(diag) == doctest::Approx(0.3).epsilon(1e-14));
  // The lattice's symmetries: a permutation and sign changes of n give the same value.
  const double n[3] = {0.48, -0.6, 0.64}, m[3] = {0.6, 0.64, -0.48};
  CHECK(r(n) == doctest::Approx(r(m)).epsilon(1e-14));
  // On the (100)-(110) edge (one component zero) the 2D rule with the axis and face values.
  OrientedH_S planar;
  planar.axis = 0.2;
  planar.diagonal = 0.4;
  const double e3[3] = {0.8, 0.6, 0.0}, e2[2] = {0.8, 0.6};
  CHECK(r(e3) == doctest::Approx(planar(e2)).epsilon(1e-14));
  // Equal cells: the same H_S for every normal.
  OrientedH_S flat;
  flat.dim = 3;
  flat.axis = flat.face = flat.diagonal = 0.25;
  CHECK(flat(n) == doctest::Approx(0.25).epsilon(1e-14));
}

TEST_CASE("isotropic in 3D: a particle's H_S from its normal, the (100) and (111) cells' values") {
  SimulationOptions iso;
  iso.regularization = Regularization::Isotropic;
  SimulationOptions energy;
  energy.regularization = Regularization::Energy;
  const double s3 = 1 / std::sqrt(3.0);
  const std::vector<std::vector<double>> normals = {{1, 0, 0}, {s3, s3, s3}};
  for (const auto& n : normals) {
    const auto pi = strained(Model::ThreeD, n.data(), iso),
               pe = strained(Model::ThreeD, n.data(), energy);
    const Simulation &si = *pi, &se = *pe;
    CHECK(si.H_S() == se.H_S());
    CHECK(si.H_S_face() > 0);
    CHECK(si.H_S_diagonal() > 0);
    CHECK(std::isnan(se.H_S_face()));
    const double strength = *si.body().material().strength;
    const double H = n[1] == 0 ? si.H_S() : si.H_S_diagonal();
    const Lattice& lat = si.body().lattice();
    int inner = 0;
    for (Index p = 0; p < lat.count(); ++p) {
      if (!test::is_inner(lat, p, 5)) continue;
      ++inner;
      const double st = si.stress_history()[p];
      REQUIRE(st > strength);
      // The normal to 1e-12 (the test above), so the rule's H_S to ~1e-11 relative.
      CHECK(si.damage()[p] ==
            doctest::Approx(DamageLaw::with_H_S(strength, H).damage(st)).epsilon(1e-10));
    }
    CHECK(inner > 0);
  }
}

}  // TEST_SUITE
