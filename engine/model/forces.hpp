// Internal forces of Eq. 3 for a displacement and a damage field, as sparse products and
// element-wise expressions over preallocated vectors (no allocation after construction).
#pragma once
#include <memory>

#include "engine/core/halo.hpp"
#include "engine/core/parallel.hpp"
#include "engine/model/bond_law.hpp"
#include "engine/model/bond_scatter.hpp"
#include "engine/model/operators.hpp"

namespace lpm {

class InternalForce {
 public:
  explicit InternalForce(const Operators& ops);

  // Damage per particle; updates the damaged bond stiffness k (1 - D_IJ), D_IJ = (D_I+D_J)/2.
  void set_damage(const Eigen::Ref<const Arr>& D);
  // The same after D changed only at the given particles: k (1 - D_b) of their bonds alone,
  // equal to set_damage(D) bit for bit.
  void update_damage(const Eigen::Ref<const Arr>& D, const Index* changed, Index count);
  bool damaged() const { return damaged_; }
  // Takes the damaged path although this part's D may be all zero: a distributed run whose
  // body is damaged elsewhere (the tension-only kernel rounds differently from the
  // undamaged one, so every part must take the path the whole body takes).
  void mark_damaged();
  // Damage acts on elongated bonds only (docs/theory.md §1, "tension-only damage"): a bond
  // with dl <= 0 keeps k, and a particle whose non-local sum S <= 0 keeps its volumetric
  // term, so compressed damaged material still carries load. The energy stays
  // sum k (1 - D_b [dl > 0]) dl^2 + T/2 sum (1 - D [S > 0]) S^2, continuous in u, and the
  // force remains its gradient. Off by default (damage on every bond, as Eq. 3 reads).
  void set_tension_only(bool on) { tension_only_ = on; }
  // Another bond law than Eq. 3 (engine/model/bond_law.hpp): the force, f0 and the strain
  // energy then take the generic pass (generic_forces). Null or Eq. 3: the fused passes.
  // Needs C^T as pairs (a lattice body's operators) and no tension-only damage.
  void set_bond_law(std::shared_ptr<const BondLaw> law);
  bool tension_only() const { return tension_only_; }
  bool nonlocal() const { return ops_.T != 0.0; }

  // F = 2 B^T f with f of Eq. 3 at the current damage.
  void compute(const Vec& u, Vec& F);
  // Undamaged bond forces f0 (D = 0 in Eq. 3), the input of the stress of Eq. 18.
  void undamaged_bond_forces(const Vec& u, Vec& f0);

  // The two above in pieces that share dl = B u and S = C dl, so that the damage can be
  // updated from f0 between them (SimulationOptions::damage_at = Midpoint):
  //   elongations(u); undamaged_from_elongations(f0); ...set_damage(D)...; force_from_elongations(F)
  void elongations(const Vec& u);
  void undamaged_from_elongations(Vec& f0);
  void force_from_elongations(Vec& F);
  // FarFieldSkip's part of undamaged_bond_forces(u, f0): dl = B u of dl_bonds, S = C dl of
  // sum_particles (when T != 0) and f0 of f0_bonds, the others untouched; each value that of
  // the whole passes bit for bit (a bond's or a particle's arithmetic does not depend on
  // its neighbours in the vector). Needs partial_passes().
  bool partial_passes() const {
    return factored_ && ct_pairs_ && unit_incidence_ && !law_ && !halo_;
  }
  void undamaged_bond_forces_at(const Vec& u, const std::vector<IndexRun>& dl_bonds,
                                const std::vector<IndexRun>& sum_particles,
                                const std::vector<IndexRun>& f0_bonds, Vec& f0);
  // f0 of f0_bonds alone from the dl and S of the last elongations() (damage_at = midpoint).
  void undamaged_from_elongations_at(const std::vector<IndexRun>& f0_bonds, Vec& f0);
  // 1/2 u^T K(D) u = sum k(1-D_b) dl^2 + T/2 sum (1-D) S^2 (docs/theory.md §2). With a
  // halo, this process's share: its owned particles and the bonds whose first end it owns
  // (the caller sums over processes; u's ghosts must be current).
  double strain_energy(const Vec& u);
  // The same of the elongations the last pass left (dl and S of elongations(u), the damage
  // phase's undamaged_bond_forces(u) or compute(u)): the caller vouches that they are u's.
  double strain_energy();
  // A distributed run (halo.hpp): after S = C dl the ghosts' S come from their owners, since
  // a ghost's row of C lacks the bonds it has on other processes. Null: a whole body.
  void set_halo(const Halo* halo);
  // The step's variants for a distributed run, with the exchange of u's ghosts in flight
  // (the caller has called halo->begin_update(u, dim)): dl = B u on a run of bonds between
  // owned particles, then the exchange's end, then the bonds that reach a ghost; S = C dl
  // follows, and the exchange of S's ghosts begins, to end inside the bond-force pass once
  // its bonds between owned particles are done. Each bond's value is computed as in the
  // plain functions, so the results are theirs bit for bit. Needs overlaps().
  bool overlaps() const { return halo_ && factored_; }
  // How many bonds the overlapped passes do while the ghosts travel.
  Index interior_bonds() const { return interior_last_ - interior_first_; }
  void compute_overlapped(Vec& u, Vec& F);
  void undamaged_bond_forces_overlapped(Vec& u, Vec& f0);
  void elongations_overlapped(Vec& u);

  const Vec& elongation() const { return dl_; }       // valid after compute()
  const Vec& nonlocal_sum() const { return S_; }      // valid after compute() when T != 0
  const Operators& operators() const { return ops_; }

 private:
  const Operators& ops_;
  const Halo* halo_ = nullptr;
  Arr owned_bond_, owned_particle_;  // 1 where this process counts it (strain_energy)
  bool damaged_ = false;
  bool tension_only_ = false;
  std::shared_ptr<const BondLaw> law_;  // another law than Eq. 3; null for Eq. 3
  // out_b = law_->force(a, k_b, dl_b, t, s_i, s_j) for every bond (S's exchange ended).
  void generic_forces(const Vec& k, double a, const Vec& s, double t, Vec& out);
  // Bonds [interior_first_, interior_last_) have both ends owned (64-aligned, so that the
  // element-wise passes keep their SIMD/scalar split); S's ghosts in flight between
  // elongations_overlapped and the bond-force pass.
  Index interior_first_ = 0, interior_last_ = 0;
  bool s_in_flight_ = false;
  void finish_nonlocal_sum();
  // w_ = (1 - D) S on particles [first, last).
  void intact_sum(Index first, Index last);
  // bond_forces of S (intact = false) or of w_ = (1 - D) S, formed here; S's exchange, if in
  // flight, ended after the interior bonds.
  void bond_forces_overlapping(const Vec& k, double a, bool intact, double t, Vec& out);
  Vec kd_;       // k (1 - D_b)
  Arr intact_;   // 1 - D per particle
  Vec dl_, S_, f_, w_;
  // C and C^T hold only ones (the unsigned incidence), so their products skip the values,
  // and every row of C^T has the bond's two ends (multiply_pairs); checked once here, for
  // operators built or edited outside assemble_operators.
  bool unit_incidence_, ct_pairs_;
  // B and B^T by bond direction (directional.hpp; the same bits as the CSR product) when the
  // operators carry the direction codes, as assemble_operators makes them.
  bool factored_;
  // ops.k by direction code, when every bond's stiffness is its direction's (as Table 1
  // gives it: k1 or k2 by neighbour kind): the undamaged passes then read a code byte per
  // bond instead of k's 8 bytes. Empty otherwise.
  std::vector<double> k_of_code_;
  // The fused bond-order passes (bond_scatter.hpp), planned for the current thread count
  // (scatter() plans again when it changed); not usable without the above.
  BondScatter scatter_;
  int planned_chunks_ = 0;
  const BondScatter* scatter();
  void multiply_B(const Vec& u, Vec& dl) const;   // dl = B u
  void multiply_Bt(const Vec& f, Vec& F) const;   // F = B^T f
  void multiply_C(const Vec& x, Vec& y) const;   // y = C x
  void multiply_Ct(const Vec& x, Vec& y) const;  // y = C^T x
  void force_tension_only(Vec& F);
  // out = -a k o dl - t C^T s, the bond forces of Eq. 3 (f_, a = 2) and of f0 (a = 1).
  void bond_forces(const Vec& k, double a, const Vec& s, double t, Vec& out) const;
  void pair_forces(const Vec& k, double a, const Vec& s, double t, Vec& out, Index first, Index last) const;
};

}  // namespace lpm
