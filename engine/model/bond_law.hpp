// The bond law: one bond's force from its half elongation dl, its stiffness k (k_b (1 - D_b)
// in the step's force, k_b for the undamaged f0 of Eq. 18) and the non-local sums s_i, s_j of
// its two ends, and the energy of its local part. Eq. 3 is the paper's and the default: its
// arithmetic is written once, here (Eq3), and the fused passes inline it. Another law is a
// class and a registration (CONTRIBUTING.md, "a new bond law"); InternalForce then steps it
// through one generic pass, without an edit of the others.
#pragma once
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace lpm {

// Eq. 3: f = -a k dl - t (s_i + s_j) (a = 2, t = T, s = (1 - D) S for the step's force; a = 1,
// t = T/2, s = S for f0), as one fused multiply-add so that every caller rounds it alike
// whatever its compile flags. The strain energy is the sum of the bonds' k dl^2 and of the
// particles' T/2 (1 - D) S^2 (docs/theory.md §2); its energy functions take doubles or Eigen
// arrays, so that a sum over the body is one vectorised reduction of the same expression.
struct Eq3 {
  static double force(double a, double k, double dl, double t, double si, double sj) {
    const double ct = 0.0 + si + sj;
    return std::fma(-a * k, dl, -(t * ct));
  }
  static double local_force(double a, double k, double dl) { return -a * (k * dl); }  // T = 0
  // The general operators' pass (C^T not as bond ends): ct = (C^T s)_b formed beforehand, over
  // Eigen arrays, unfused as that vector expression has always been rounded.
  template <class K, class D, class S>
  static auto force_of_sums(double a, const K& k, const D& dl, double t, const S& ct) {
    return -a * (k * dl) - t * ct;
  }
  template <class K, class D>
  static auto bond_energy(const K& k, const D& dl) {
    return k * (dl * dl);
  }
  // Without T's factor 1/2 (the caller scales the sum once).
  template <class W, class S>
  static auto site_energy(const W& intact, const S& s) {
    return intact * (s * s);
  }

  // The tension-only reading (SimulationOptions::tension_only_damage): the damage weakens an
  // elongated bond (dl > 0) and an expanded particle (S > 0) only, so that a closing crack
  // carries compression. Rounded as its pass always has, without the fused multiply-add.
  static double tension_only_stiffness(double kd, double k, double dl) { return dl > 0.0 ? kd : k; }
  static double tension_only_sum(double intact, double S) { return S > 0.0 ? intact * S : S; }
  static double tension_only_force(double kb, double dl, double t, double ct) {
    return -2.0 * kb * dl - t * ct;
  }
};

class BondLaw {
 public:
  virtual ~BondLaw() = default;
  virtual std::string name()
      const = 0;  // registered and chosen under (SimulationOptions::bond_law)
  // The bond's force term as Eq3::force's arguments give it. Its tangent in dl may not exceed
  // a k: the stable step's bound (docs/theory.md §6) assumes Eq. 3's stiffness.
  virtual double force(double a, double k, double dl, double t, double si, double sj) const = 0;
  // The local part's energy, whose dl-derivative is the force's local part at a = 2.
  virtual double bond_energy(double k, double dl) const = 0;
  // True for Eq. 3 only: the fused passes.
  virtual bool is_eq3() const { return false; }
};

class Eq3BondLaw final : public BondLaw {
 public:
  std::string name() const override { return "eq3"; }
  double force(double a, double k, double dl, double t, double si, double sj) const override {
    return Eq3::force(a, k, dl, t, si, sj);
  }
  double bond_energy(double k, double dl) const override { return Eq3::bond_energy(k, dl); }
  bool is_eq3() const override { return true; }
};

// The registry of bond laws by name; "eq3" is always there and cannot be replaced.
using BondLawFactory = std::function<std::shared_ptr<const BondLaw>()>;
void register_bond_law(const std::string& name, BondLawFactory factory);
std::shared_ptr<const BondLaw> make_bond_law(
    const std::string& name);  // throws naming the registered
bool is_bond_law(const std::string& name);
std::string bond_law_names();  // "'eq3', ...", for a message

}  // namespace lpm
