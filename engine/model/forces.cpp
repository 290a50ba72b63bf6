#include "engine/model/forces.hpp"

#include <algorithm>

#include "engine/core/parallel.hpp"
#include "engine/core/prefetch.hpp"
#include "engine/core/spmv.hpp"
#include "engine/model/directional.hpp"

namespace lpm {

InternalForce::InternalForce(const Operators& ops)
    : ops_(ops),
      kd_(ops.k),
      intact_(Arr::Ones(ops.particles)),
      dl_(Vec::Zero(ops.bonds)),
      S_(Vec::Zero(ops.particles)),
      f_(Vec::Zero(ops.bonds)),
      w_(Vec::Zero(ops.particles)),
      unit_incidence_(unit_values(ops.C) && unit_values(ops.Ct)),
      ct_pairs_(unit_incidence_ && two_per_row(ops.Ct)),
      factored_(has_directions(ops)) {
  scatter();
  if (!factored_) return;
  std::vector<double> by_code(256, 0.0);
  std::vector<unsigned char> seen(256, 0);
  for (Index b = 0; b < ops.bonds; ++b) {
    const std::uint8_t c = ops.bond_code[b];
    if (!seen[c]) {
      seen[c] = 1;
      by_code[c] = ops.k[b];
    }
    if (!(by_code[c] == ops.k[b])) return;  // a stiffness not of its direction (or NaN): k itself
  }
  k_of_code_ = std::move(by_code);
}

// The passes' chunks follow the threads, and a body too small for a parallel pass (the
// products' threshold, spmv.cpp) gets one chunk: no seams. Planning again allocates, so a
// step allocates only after the thread count changed.
const BondScatter* InternalForce::scatter() {
  if (!factored_ || !ct_pairs_) return nullptr;  // ct_pairs_ implies unit_incidence_
  const int chunks = ops_.bonds >= 4096 ? std::max(1, threads()) : 1;
  if (planned_chunks_ != chunks) {  // an unusable plan is not tried again
    scatter_ = BondScatter(ops_, chunks);
    planned_chunks_ = chunks;
  }
  return scatter_.usable() ? &scatter_ : nullptr;
}

void InternalForce::multiply_B(const Vec& u, Vec& dl) const {
  if (factored_)
    lpm::multiply_B(ops_, u, dl);
  else
    multiply(ops_.B, u, dl);
}

void InternalForce::multiply_Bt(const Vec& f, Vec& F) const {
  if (factored_)
    lpm::multiply_Bt(ops_, f, F);
  else
    multiply(ops_.Bt, f, F);
}

void InternalForce::multiply_C(const Vec& x, Vec& y) const {
  if (unit_incidence_)
    multiply_pattern(ops_.C, x, y);
  else
    multiply(ops_.C, x, y);
}

void InternalForce::multiply_Ct(const Vec& x, Vec& y) const {
  if (ct_pairs_)
    multiply_pairs(ops_.Ct, x, y);
  else if (unit_incidence_)
    multiply_pattern(ops_.Ct, x, y);
  else
    multiply(ops_.Ct, x, y);
}

void InternalForce::set_damage(const Eigen::Ref<const Arr>& D) {
  LPM_ASSERT(D.size() == ops_.particles);
  damaged_ = (D > 0.0).any();
  intact_ = 1.0 - D;
  // D_IJ = (D_I + D_J)/2 = (C^T D)_b / 2 (Eq. 3).
  kd_.noalias() = ops_.Ct * D.matrix();
  kd_ = ops_.k.array() * (1.0 - 0.5 * kd_.array());
}

void InternalForce::mark_damaged() {
  if (damaged_) return;
  kd_ = ops_.k;  // stale while undamaged (update_damage): D = 0 here
  intact_.setOnes();
  damaged_ = true;
}

void InternalForce::update_damage(const Eigen::Ref<const Arr>& D, const Index* changed, Index count) {
  LPM_ASSERT(D.size() == ops_.particles);
  if (count == 0) return;
  if (!damaged_) {  // kd_ and intact_ are stale while undamaged: start from D = 0
    kd_ = ops_.k;
    intact_.setOnes();
  }
  const auto* row = ops_.C.outerIndexPtr();
  const auto* bond = ops_.C.innerIndexPtr();
  const auto* end_row = ops_.Ct.outerIndexPtr();
  const auto* end = ops_.Ct.innerIndexPtr();
  bool any = damaged_;
  for (Index c = 0; c < count; ++c) {
    const Index I = changed[c];
    intact_[I] = 1.0 - D[I];
    any |= D[I] > 0.0;
    for (auto j = row[I]; j < row[I + 1]; ++j) {
      const Index b = bond[j];
      // (C^T D)_b summed in the order of C^T's row, as in set_damage.
      double sum = 0.0;
      for (auto e = end_row[b]; e < end_row[b + 1]; ++e) sum += D[end[e]];
      kd_[b] = ops_.k[b] * (1.0 - 0.5 * sum);
    }
  }
  damaged_ = any;
}

void InternalForce::compute(const Vec& u, Vec& F) {
  elongations(u);
  force_from_elongations(F);
}

// dl is written by the first pass and read back by the second, although only S and f0 are
// wanted here: the first pass is bound by its scatter, not by the store, and forming the
// elongation again from u in the f0 pass would slow it with u's gathers (docs/performance.md,
// "Designs measured and not kept").
void InternalForce::undamaged_bond_forces(const Vec& u, Vec& f0) {
  elongations(u);
  undamaged_from_elongations(f0);
}

void InternalForce::elongations(const Vec& u) {
  finish_nonlocal_sum();  // never two exchanges of S at once (none is in flight here)
  if (ops_.T == 0.0) {
    multiply_B(u, dl_);
    return;
  }
  if (const BondScatter* pass = scatter())
    pass->elongations_and_sums(u, dl_, S_);
  else {
    multiply_B(u, dl_);
    multiply_C(dl_, S_);
  }
  if (halo_) halo_->update_ghosts(S_.data(), 1);
}

void InternalForce::set_halo(const Halo* halo) {
  halo_ = halo;
  if (!halo) {
    owned_bond_ = owned_particle_ = Arr();
    return;
  }
  owned_particle_ = Arr::Zero(ops_.particles);
  owned_particle_.segment(halo->owned_begin(), halo->owned_end() - halo->owned_begin()) = 1.0;
  // C^T's row b lists the bond's two ends; the lower is its first end in the whole body too
  // (a part keeps the order of the particles).
  owned_bond_ = Arr::Zero(ops_.bonds);
  for (Index b = 0; b < ops_.bonds; ++b) {
    Index first = ops_.particles;
    for (SpMat::InnerIterator it(ops_.Ct, b); it; ++it) first = std::min<Index>(first, it.col());
    owned_bond_[b] = first >= halo->owned_begin() && first < halo->owned_end() ? 1.0 : 0.0;
  }
  // The longest run of bonds between owned particles. A part lists its bonds as the lattice
  // does, by the particle that generated them (Lattice::build_bonds), so with slabs
  // (partition.hpp) the run spans from the second owned row to the last: the bonds of the
  // lower ghosts and of the first and last owned rows wait for the exchange.
  interior_first_ = interior_last_ = 0;
  if (!factored_) return;
  const int* ends = ops_.Ct.innerIndexPtr();
  const Index ob = halo->owned_begin(), oe = halo->owned_end();
  const auto inside = [&](Index b) {
    return ends[2 * b] >= ob && ends[2 * b] < oe && ends[2 * b + 1] >= ob && ends[2 * b + 1] < oe;
  };
  Index lo = 0, hi = 0;
  for (Index b = 0; b < ops_.bonds;) {
    if (!inside(b)) {
      ++b;
      continue;
    }
    Index e = b;
    while (e < ops_.bonds && inside(e)) ++e;
    if (e - b > hi - lo) {
      lo = b;
      hi = e;
    }
    b = e;
  }
  lo = (lo + 63) / 64 * 64;
  hi = hi / 64 * 64;
  if (hi > lo) {
    interior_first_ = lo;
    interior_last_ = hi;
  }
}

void InternalForce::compute_overlapped(Vec& u, Vec& F) {
  elongations_overlapped(u);
  force_from_elongations(F);
}

void InternalForce::undamaged_bond_forces_overlapped(Vec& u, Vec& f0) {
  elongations_overlapped(u);
  undamaged_from_elongations(f0);
}

void InternalForce::elongations_overlapped(Vec& u) {
  LPM_REQUIRE(overlaps(), "elongations_overlapped needs a halo and the factored operators");
  finish_nonlocal_sum();
  lpm::multiply_B(ops_, u, dl_, interior_first_, interior_last_);
  halo_->end_update(u.data(), ops_.dim);
  lpm::multiply_B(ops_, u, dl_, 0, interior_first_);
  lpm::multiply_B(ops_, u, dl_, interior_last_, ops_.bonds);
  if (ops_.T != 0.0) {
    multiply_C(dl_, S_);
    halo_->begin_update(S_.data(), 1);
    s_in_flight_ = true;
  }
}

void InternalForce::finish_nonlocal_sum() {
  if (!s_in_flight_) return;
  s_in_flight_ = false;  // first: an end that throws must not be ended twice
  halo_->end_update(S_.data(), 1);
}

void InternalForce::intact_sum(Index first, Index last) {
  for_chunks(last - first, [&](Index i, Index n) {
    w_.segment(first + i, n) = intact_.segment(first + i, n) * S_.segment(first + i, n).array();
  });
}

// bond_forces of S, or of w = (1 - D) S (intact), with S's exchange possibly in flight: the
// bonds between owned particles read owned values only, so they go first; the exchange
// ends; then the bonds that reach a ghost.
void InternalForce::bond_forces_overlapping(const Vec& k, double a, bool intact, double t, Vec& out) {
  const Vec& s = intact ? w_ : S_;
  if (!s_in_flight_ || !ct_pairs_) {
    finish_nonlocal_sum();
    if (intact) intact_sum(0, ops_.particles);
    bond_forces(k, a, s, t, out);
    return;
  }
  const Index ob = halo_->owned_begin(), oe = halo_->owned_end();
  if (intact) intact_sum(ob, oe);
  pair_forces(k, a, s, t, out, interior_first_, interior_last_);
  finish_nonlocal_sum();
  if (intact) {
    intact_sum(0, ob);
    intact_sum(oe, ops_.particles);
  }
  pair_forces(k, a, s, t, out, 0, interior_first_);
  pair_forces(k, a, s, t, out, interior_last_, ops_.bonds);
}

// out = -a k o dl - t C^T s. With C^T as pairs (assemble_operators), C^T s is gathered at each
// bond's two ends and summed as multiply_pairs does, in the pass that forms the bond force,
// so no bond-length vector is written and read back.
void InternalForce::bond_forces(const Vec& k, double a, const Vec& s, double t, Vec& out) const {
  if (ct_pairs_) {
    pair_forces(k, a, s, t, out, 0, ops_.bonds);
    return;
  }
  multiply_Ct(s, out);
  for_chunks(ops_.bonds, [&](Index i, Index n) {
    out.segment(i, n).array() = Eq3::force_of_sums(
        a, k.segment(i, n).array(), dl_.segment(i, n).array(), t, out.segment(i, n).array());
  });
}

// Bonds [first, last) of bond_forces' pairs path.
void InternalForce::pair_forces(const Vec& k, double a, const Vec& s, double t, Vec& out, Index first,
                                Index last) const {
  const int* ends = ops_.Ct.innerIndexPtr();
  const double* sp = s.data();
  const double* dl = dl_.data();
  double* f = out.data();
  const auto bonds = [&, ends, sp, dl, f](auto stiffness, const double* k_stream) {
    for_chunks(last - first, [&](Index i, Index n) {
      const Index end = first + i + n;
      for (Index b = first + i; b < end; ++b) {
        if (prefetch_point(b, end)) {
          const Index ahead = b + kPrefetchBonds;
          prefetch_ends(ends, ahead);
          if (k_stream) prefetch_read(k_stream + ahead);
          prefetch_read(dl + ahead);
          prefetch_write(f + ahead);
        }
        f[b] = bond_force(a, stiffness(b), dl[b], t, sp[ends[2 * b]], sp[ends[2 * b + 1]]);
      }
    });
  };
  // The undamaged stiffness (f0, or the force before any damage) from the bond's code: the
  // same k_b, 1 byte per bond read instead of 8, since the f0 pass is bound by memory
  // (docs/performance.md, "Designs measured and not kept").
  if (&k == &ops_.k && !k_of_code_.empty()) {
    const std::uint8_t* code = ops_.bond_code.data();
    const double* kc = k_of_code_.data();
    bonds([code, kc](Index b) { return kc[code[b]]; }, nullptr);
  } else {
    const double* kb = k.data();
    bonds([kb](Index b) { return kb[b]; }, kb);
  }
}

void InternalForce::set_bond_law(std::shared_ptr<const BondLaw> law) {
  if (law && law->is_eq3()) law = nullptr;
  if (law) {
    LPM_REQUIRE(ct_pairs_, "bond law '", law->name(),
                "' needs a lattice body's operators (C^T as bond ends)");
    LPM_REQUIRE(!tension_only_, "bond law '", law->name(),
                "': tension-only damage is Eq. 3's reading only");
  }
  law_ = std::move(law);
}

void InternalForce::generic_forces(const Vec& k, double a, const Vec& s, double t, Vec& out) {
  finish_nonlocal_sum();
  const int* ends = ops_.Ct.innerIndexPtr();
  const BondLaw& law = *law_;
  for_chunks(ops_.bonds, [&](Index i, Index n) {
    for (Index b = i; b < i + n; ++b)
      out[b] = law.force(a, k[b], dl_[b], t, s[ends[2 * b]], s[ends[2 * b + 1]]);
  });
}

void InternalForce::force_from_elongations(Vec& F) {
  if (law_) {  // another bond law: one generic pass, then F = 2 B^T f
    const Vec& k = damaged_ ? kd_ : ops_.k;
    if (ops_.T != 0.0 && damaged_) {
      finish_nonlocal_sum();
      intact_sum(0, ops_.particles);
    }
    generic_forces(k, 2.0, damaged_ ? w_ : S_, ops_.T, f_);
    multiply_Bt(f_, F);
    return;
  }
  if (damaged_ && tension_only_) {
    finish_nonlocal_sum();
    force_tension_only(F);
    return;
  }
  const Vec& k = damaged_ ? kd_ : ops_.k;
  const double T = ops_.T;
  // One bond pass forms 2 f of Eq. 3 and adds it to F, when S is here (its exchange, if
  // any, is not left in flight for the pass to overlap).
  if (!s_in_flight_) {
    if (const BondScatter* pass = scatter()) {
      if (T == 0.0) {
        pass->forces(k, 2.0, dl_, nullptr, 0.0, F);
      } else {
        if (damaged_) intact_sum(0, ops_.particles);
        pass->forces(k, 2.0, dl_, damaged_ ? &w_ : &S_, T, F);
      }
      return;
    }
  }
  // f_ holds 2 f of Eq. 3, so that F = 2 B^T f is one product.
  if (T != 0.0) {
    bond_forces_overlapping(k, 2.0, /*intact=*/damaged_, T, f_);
  } else {
    const double *kb = k.data(), *dl = dl_.data();
    double* f = f_.data();
    for_chunks(ops_.bonds, [&](Index i, Index n) {
      for (Index b = i; b < i + n; ++b) f[b] = Eq3::local_force(2.0, kb[b], dl[b]);
    });
  }
  multiply_Bt(f_, F);
}

// Eq. 3 with the damage applied to elongated bonds (dl > 0) and expanded particles (S > 0)
// only: the gradient of the tension-only energy of strain_energy().
void InternalForce::force_tension_only(Vec& F) {
  // Plain loops, element by element: the same bits for a bond wherever it sits in the vector
  // (a part of a distributed run numbers it differently), where Eigen's packets and scalar
  // tails may contract a*b - c*d differently.
  const double T = ops_.T;
  const double* dl = dl_.data();
  const double* kd = kd_.data();
  const double* k = ops_.k.data();
  double* f = f_.data();
  if (T != 0.0) {
    const double* S = S_.data();
    const double* intact = intact_.data();
    double* w = w_.data();
    for_chunks(ops_.particles, [&](Index i, Index n) {
      for (Index p = i; p < i + n; ++p) w[p] = Eq3::tension_only_sum(intact[p], S[p]);
    });
    if (ct_pairs_) {
      const int* ends = ops_.Ct.innerIndexPtr();
      for_chunks(ops_.bonds, [&](Index i, Index n) {
        for (Index b = i; b < i + n; ++b) {
          const double ct = 0.0 + w[ends[2 * b]] + w[ends[2 * b + 1]];
          f[b] = Eq3::tension_only_force(Eq3::tension_only_stiffness(kd[b], k[b], dl[b]), dl[b], T,
                                         ct);
        }
      });
    } else {
      multiply_Ct(w_, f_);
      for_chunks(ops_.bonds, [&](Index i, Index n) {
        for (Index b = i; b < i + n; ++b)
          f[b] = Eq3::tension_only_force(Eq3::tension_only_stiffness(kd[b], k[b], dl[b]), dl[b], T,
                                         f[b]);
      });
    }
  } else {
    for_chunks(ops_.bonds, [&](Index i, Index n) {
      for (Index b = i; b < i + n; ++b)
        f[b] = Eq3::local_force(2.0, Eq3::tension_only_stiffness(kd[b], k[b], dl[b]), dl[b]);
    });
  }
  multiply_Bt(f_, F);
}

void InternalForce::undamaged_from_elongations(Vec& f0) {
  const double T = ops_.T;
  if (law_) {
    generic_forces(ops_.k, 1.0, S_, 0.5 * T, f0);
    return;
  }
  if (T != 0.0) {
    bond_forces_overlapping(ops_.k, 1.0, /*intact=*/false, 0.5 * T, f0);
  } else {
    const double *kb = ops_.k.data(), *dl = dl_.data();
    double* f = f0.data();
    for_chunks(ops_.bonds, [&](Index i, Index n) {
      for (Index b = i; b < i + n; ++b) f[b] = Eq3::local_force(1.0, kb[b], dl[b]);
    });
  }
}

void InternalForce::undamaged_bond_forces_at(const Vec& u, const std::vector<IndexRun>& dl_bonds,
                                             const std::vector<IndexRun>& sum_particles,
                                             const std::vector<IndexRun>& f0_bonds, Vec& f0) {
  LPM_ASSERT(partial_passes());
  finish_nonlocal_sum();
  lpm::multiply_B_runs(ops_, u, dl_, dl_bonds);
  if (ops_.T != 0.0) {
    // From zero in the order of C's sorted row, as the fused pass and the row product add.
    const int* outer = ops_.C.outerIndexPtr();
    const int* bond = ops_.C.innerIndexPtr();
    const double* dl = dl_.data();
    double* S = S_.data();
    for_runs(sum_particles, [&](Index first, Index last) {
      for (Index I = first; I < last; ++I) {
        double s = 0.0;
        for (int e = outer[I]; e < outer[I + 1]; ++e) s += dl[bond[e]];
        S[I] = s;
      }
    });
  }
  undamaged_from_elongations_at(f0_bonds, f0);
}

void InternalForce::undamaged_from_elongations_at(const std::vector<IndexRun>& f0_bonds, Vec& f0) {
  LPM_ASSERT(partial_passes());
  finish_nonlocal_sum();
  const int* ends = ops_.Ct.innerIndexPtr();
  const double* sp = S_.data();
  const double* dl = dl_.data();
  const double* kb = ops_.k.data();
  const double t = 0.5 * ops_.T;
  double* f = f0.data();
  const bool nonlocal = ops_.T != 0.0;
  // The expressions of pair_forces (a = 1, k_b read by code there: the same value) and of
  // undamaged_from_elongations' local loop.
  for_runs(f0_bonds, [&](Index first, Index last) {
    if (nonlocal)
      for (Index b = first; b < last; ++b)
        f[b] = bond_force(1.0, kb[b], dl[b], t, sp[ends[2 * b]], sp[ends[2 * b + 1]]);
    else
      for (Index b = first; b < last; ++b) f[b] = Eq3::local_force(1.0, kb[b], dl[b]);
  });
}

double InternalForce::strain_energy(const Vec& u) {
  elongations(u);
  return strain_energy();
}

double InternalForce::strain_energy() {
  finish_nonlocal_sum();  // an overlapped pass may leave S's exchange to the next reader
  if (law_) {             // another bond law; with a halo, this process's share
    const Vec& k = damaged_ ? kd_ : ops_.k;
    double W = 0.0;
    for (Index b = 0; b < ops_.bonds; ++b)
      W += (halo_ ? owned_bond_[b] : 1.0) * law_->bond_energy(k[b], dl_[b]);
    if (ops_.T != 0.0) {
      const Arr own = halo_ ? owned_particle_ : Arr::Ones(ops_.particles);
      W += 0.5 * ops_.T * (own * intact_ * S_.array().square()).sum();
    }
    return W;
  }
  if (halo_) {  // this process's share (on demand, so the temporaries are allowed)
    const auto dl = dl_.array();
    const Arr kb = damaged_ && tension_only_ ? Arr((dl > 0.0).select(kd_.array(), ops_.k.array()))
                                              : Arr((damaged_ ? kd_ : ops_.k).array());
    double W = (owned_bond_ * Eq3::bond_energy(kb, dl)).sum();
    if (ops_.T != 0.0) {
      const auto S = S_.array();
      const Arr a = damaged_ && tension_only_ ? Arr((S > 0.0).select(intact_, 1.0)) : intact_;
      W += 0.5 * ops_.T * (owned_particle_ * Eq3::site_energy(a, S)).sum();
    }
    return W;
  }
  if (damaged_ && tension_only_) {
    const auto dl = dl_.array();
    double W = Eq3::bond_energy((dl > 0.0).select(kd_.array(), ops_.k.array()), dl).sum();
    if (ops_.T != 0.0) {
      const auto S = S_.array();
      W += 0.5 * ops_.T * Eq3::site_energy((S > 0.0).select(intact_, 1.0), S).sum();
    }
    return W;
  }
  const Vec& k = damaged_ ? kd_ : ops_.k;
  double W = Eq3::bond_energy(k.array(), dl_.array()).sum();
  if (ops_.T != 0.0) W += 0.5 * ops_.T * Eq3::site_energy(intact_, S_.array()).sum();
  return W;
}

}  // namespace lpm
