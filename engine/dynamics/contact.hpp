// Contact within a body: crack faces whose bonds are fully damaged and the faces of a notch
// cut by precrack do not pass through each other (docs/theory.md §8). Two particles closer
// than the contact distance d_c that no load-carrying bond joins repel along their line of
// centres, f = k_c (d_c - r), with the energy k_c (d_c - r)^2 / 2; a bond carries load until
// its damage D_b = (D_I + D_J)/2 (Eq. 3) reaches kContactBondDamage (Eq. 5 reaches 1 only
// asymptotically), and always under tension-only damage, whose damaged bonds keep their
// compressive stiffness. A force term (force_term.hpp): its own
// phase after the bonds' forces, its stiffness in the stable step, its energy in the balance.
#pragma once
#include <optional>
#include <vector>

#include "engine/dynamics/force_term.hpp"

namespace lpm {

struct ContactOptions {
  std::optional<double> distance;  // d_c [m]; default kContactDistance x Dp
  double stiffness_factor = 1.0;   // k_c = factor x k1 / 2, the first-neighbour bond's axial spring
  // The most particles one may touch at once, which the stable step's bound assumes; default
  // kContacts2D / kContacts3D (a face particle between two, or four, of the opposite face).
  std::optional<int> max_contacts;
};
inline constexpr int kContacts2D = 4, kContacts3D = 6;
inline constexpr double kContactClosest = 0.75;     // r / d_c below which the bound fails
inline constexpr double kContactDistance = 0.9;     // d_c / Dp by default
inline constexpr double kContactBondDamage = 0.99;  // 1% of its stiffness left: a crack face
// The candidates are rebuilt when one has moved by 0.4 of this skin (x Dp) since the last
// build: until then no pair outside the list can come within d_c.
inline constexpr double kContactSkin = 0.3;

class Contact final : public ForceTerm {
 public:
  // damage must outlive it (the simulation's D). Throws lpm::Error for bad options.
  Contact(const Body& body, const Operators& ops, const Arr& damage, const ContactOptions& options,
          bool bonds_carry_compression);
  std::string name() const override { return "contact"; }
  void add(const Vec& u_half, double t_half, Vec& F) override;
  // Gershgorin over a particle's contacts: at most max_contacts of them, none closer than
  // kContactClosest d_c, each adds at most 2 (k_c + f/r) <= 2 (1 + 1/3) k_c to its row of
  // M^-1 K (f/r = k_c (d_c - r)/r). add() checks both and throws lpm::Error, naming the
  // particle, where a step leaves the bound.
  double stiffness_bound() const override;
  double energy(const Vec& u) const override;

  // The damage changed: the candidates and the pairs a bond still joins are found again at
  // the next add.
  void damage_changed() { stale_ = true; }
  double distance() const { return d_; }
  double stiffness() const { return k_; }
  Index pairs_in_contact() const { return touching_; }  // at the last add
  Index rebuilds() const { return rebuilds_; }

 private:
  void rebuild(const Vec& u);
  bool needs_rebuild(const Vec& u) const;
  bool carries_load(Index I, Index J) const;  // an intact, or not fully damaged, bond joins them
  template <class Pair>
  void for_each_touching(const Vec& u, Pair&& pair) const;

  const Operators& ops_;
  const Arr& D_;
  const Vec& X_;  // reference positions
  int dim_;
  double d_ = 0.0, k_ = 0.0, skin_ = 0.0;
  int max_contacts_ = 0;
  std::vector<int> count_;  // contacts per particle in this add (zero between adds)
  std::vector<Index> touched_;  // the particles with a contact in this add
  bool compression_bonds_;
  std::vector<unsigned char> surface_;  // 1: a bond is missing (a free surface, a notch face)
  std::vector<Index> candidates_;
  std::vector<Index> pairs_;  // two particles per pair within d_c + skin at the build
  Vec u_built_;               // the candidates' displacements at the build
  bool stale_ = true;
  Index touching_ = 0, rebuilds_ = 0;
  // The cell list's buffers, kept between builds.
  std::vector<Index> cell_of_, cell_start_, sorted_, fill_, js_;
};

}  // namespace lpm
