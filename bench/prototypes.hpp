// Prototypes of engine changes, measured in bench/ and not used by the engine:
//
//  ChainStepper    the engine's step rebuilt on its own Operators, with variants:
//    Reference       the engine's order (damage at u_{m+1}, its own B u and C dl), to check
//                    that the rebuild equals Simulation before a variant is timed; like the
//                    engine, D and k(1 - D_b) change only for the particles whose history
//                    grew past the strength (the former Incremental prototype, now adopted);
//    FusedDamage     damage evaluated at u_{m+1/2} inside the force phase, reusing the force's
//                    dl = B u and S = C dl (and, while undamaged, f = f0): the engine's
//                    damage_at = Midpoint;
//    Float32         B, Bt, C, Ct, P stored in single precision (values), vectors in double;
//    Csr64           the same hand-written CSR kernels in double (isolates the precision);
//    Region          the damage phase restricted to a region (rows of P, the bonds and
//                    particles they need), as a scene that knows where cracks can run would.
//  StencilStepper  matrix-free: a full grid block with a per-particle bond mask; dl, S, the
//                  stress and the forces computed from u and D on the fly (no index arrays,
//                  no bond vectors), damage fused at u_{m+1/2}.
#pragma once
#include <omp.h>

#include <array>
#include <atomic>
#include <bit>
#include <cmath>
#include <vector>

#include "bench/common.hpp"
#include <Eigen/LU>

#include "engine/model/stress.hpp"

namespace lpm::bench {

// ---- a CSR matrix with its own value type and an OpenMP row-parallel product -------------

template <class V>
struct Csr {
  Index rows = 0, cols = 0;
  std::vector<int> outer, inner;
  std::vector<V> values;
  explicit Csr(const SpMat& A = SpMat()) : rows(A.rows()), cols(A.cols()) {
    outer.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.outerSize() + 1);
    inner.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
    values.resize(A.nonZeros());
    for (Index k = 0; k < A.nonZeros(); ++k) values[k] = static_cast<V>(A.valuePtr()[k]);
  }
  double bytes() const {
    return (sizeof(V) + 4.0) * static_cast<double>(values.size()) + 4.0 * (rows + 1);
  }
  // y = A x, accumulated in double.
  void apply(const double* x, double* y) const {
    const int* o = outer.data();
    const int* in = inner.data();
    const V* val = values.data();
    const long n = static_cast<long>(rows);
#pragma omp parallel for schedule(static) if (n > 20000)
    for (long r = 0; r < n; ++r) {
      double s = 0;
      for (int k = o[r]; k < o[r + 1]; ++k) s += static_cast<double>(val[k]) * x[in[k]];
      y[r] = s;
    }
  }
};

// ---- ChainStepper -----------------------------------------------------------------------

enum class Variant { Reference, FusedDamage, Float32, Csr64, Region };

inline const char* to_string(Variant v) {
  switch (v) {
    case Variant::Reference: return "reference";
    case Variant::FusedDamage: return "fused_damage";
    case Variant::Float32: return "float32_operators";
    case Variant::Csr64: return "csr64_operators";
    case Variant::Region: return "damage_region";
  }
  return "?";
}

class ChainStepper {
 public:
  // Starts from the simulation's current state (u, v, D, and the history it implies).
  // region: particles where damage may change (Variant::Region only).
  ChainStepper(Simulation& sim, Variant variant, const std::vector<Index>& region = {})
      : ops_(sim.operators()), P_(stress_matrix(ops_)), variant_(variant), law_(sim.damage_law()),
        dt_(sim.dt()) {
    const Index N = ops_.particles, nb = ops_.bonds, nd = ops_.dofs;
    u_ = sim.displacement();
    v_ = sim.velocity();
    uh_ = F_ = Vec::Zero(nd);
    dl_ = f_ = f0_ = CtS_ = kd_ = Vec::Zero(nb);
    S_ = w_ = Vec::Zero(N);
    sigma0_ = Vec::Zero(ops_.voigt * N);
    sigma_t_ = Arr::Zero(N);
    grew_.assign(N, 0);
    changed_.reserve(N);
    D_ = sim.damage();
    if (law_)
      for (Index i = 0; i < N; ++i) sigma_t_[i] = law_->history_for(D_[i]);
    set_damage_all();
    if (variant_ == Variant::Float32 || variant_ == Variant::Csr64) {
      if (variant_ == Variant::Float32) {
        B32_ = Csr<float>(ops_.B), Bt32_ = Csr<float>(ops_.Bt), C32_ = Csr<float>(ops_.C);
        Ct32_ = Csr<float>(ops_.Ct), P32_ = Csr<float>(P_);
      } else {
        B64_ = Csr<double>(ops_.B), Bt64_ = Csr<double>(ops_.Bt), C64_ = Csr<double>(ops_.C);
        Ct64_ = Csr<double>(ops_.Ct), P64_ = Csr<double>(P_);
      }
    }
    if (variant_ == Variant::Region) build_region(region);
  }

  void step(Index n) {
    for (Index s = 0; s < n; ++s) {
      predict();
      if (variant_ == Variant::FusedDamage) {
        fused_forces();
      } else {
        forces(uh_, F_);
      }
      correct();
      if (law_ && variant_ != Variant::FusedDamage) {
        if (variant_ == Variant::Region) region_damage();
        else damage();
      }
    }
  }

  const Vec& displacement() const { return u_; }
  const Arr& damage_field() const { return D_; }
  // Bytes per step of the forces and damage phases, as bytes_per_step() counts them.
  double operator_bytes() const {
    if (variant_ == Variant::Float32)
      return B32_.bytes() + Bt32_.bytes() + C32_.bytes() + Ct32_.bytes() + P32_.bytes();
    return 0;
  }

 private:
  // y = A x with the variant's storage.
  void mul(const SpMat& A, const Csr<float>& A32, const Csr<double>& A64, const Vec& x, Vec& y) {
    if (variant_ == Variant::Float32) A32.apply(x.data(), y.data());
    else if (variant_ == Variant::Csr64) A64.apply(x.data(), y.data());
    else y.noalias() = A * x;
  }
  void mulB(const Vec& x, Vec& y) { mul(ops_.B, B32_, B64_, x, y); }
  void mulBt(const Vec& x, Vec& y) { mul(ops_.Bt, Bt32_, Bt64_, x, y); }
  void mulC(const Vec& x, Vec& y) { mul(ops_.C, C32_, C64_, x, y); }
  void mulCt(const Vec& x, Vec& y) { mul(ops_.Ct, Ct32_, Ct64_, x, y); }
  void mulP(const Vec& x, Vec& y) { mul(P_, P32_, P64_, x, y); }

  void predict() {
    const double h = 0.5 * dt_;
    for_chunks(ops_.dofs, [&](Index i, Index n) { uh_.segment(i, n) = u_.segment(i, n) + h * v_.segment(i, n); });
  }
  void correct() {
    const double dt = dt_, h2 = 0.5 * dt_ * dt_ / ops_.mass, dm = dt_ / ops_.mass;
    for_chunks(ops_.dofs, [&](Index i, Index n) {
      u_.segment(i, n) += dt * v_.segment(i, n) + h2 * F_.segment(i, n);
      v_.segment(i, n) += dm * F_.segment(i, n);
    });
  }
  // engine/model/forces.cpp InternalForce::compute.
  void forces(const Vec& u, Vec& F) {
    const Vec& k = damaged_ ? kd_ : ops_.k;
    const double T = ops_.T;
    mulB(u, dl_);
    if (T != 0.0) {
      mulC(dl_, S_);
      if (damaged_)
        for_chunks(ops_.particles, [&](Index i, Index n) {
          w_.segment(i, n) = intact_.segment(i, n) * S_.segment(i, n).array();
        });
      mulCt(damaged_ ? w_ : S_, f_);
    }
    bond_forces(k, T);
    mulBt(f_, F);
  }
  // f = -2 k dl - T f, where f holds C^T of the (weighted) S on entry; f = -2 k dl for T = 0.
  void bond_forces(const Vec& k, double T) {
    if (T != 0.0) {
      for_chunks(ops_.bonds, [&](Index i, Index n) {
        f_.segment(i, n) = -2.0 * k.segment(i, n).cwiseProduct(dl_.segment(i, n)) - T * f_.segment(i, n);
      });
    } else {
      for_chunks(ops_.bonds, [&](Index i, Index n) {
        f_.segment(i, n) = -2.0 * k.segment(i, n).cwiseProduct(dl_.segment(i, n));
      });
    }
  }
  // f0 from dl (and S = C dl) already computed.
  void undamaged_from_dl() {
    const double T = ops_.T;
    if (T != 0.0) {
      mulCt(S_, CtS_);
      for_chunks(ops_.bonds, [&](Index i, Index n) {
        f0_.segment(i, n) = -ops_.k.segment(i, n).cwiseProduct(dl_.segment(i, n)) - 0.5 * T * CtS_.segment(i, n);
      });
    } else {
      for_chunks(ops_.bonds, [&](Index i, Index n) {
        f0_.segment(i, n) = -ops_.k.segment(i, n).cwiseProduct(dl_.segment(i, n));
      });
    }
  }
  // sigma_t = max(sigma_t, <sigma_1>) from f0, as engine/dynamics/simulation.cpp damage_from_f0;
  // collects the particles whose history grew past the strength.
  void history_from_f0() {
    mulP(f0_, sigma0_);
    changed_.clear();
    if (raise_history(sigma0_, ops_.dim, ops_.particles, law_->strength(), sigma_t_, grew_) == 0) return;
    for (Index p = 0; p < ops_.particles; ++p)
      if (grew_[p]) changed_.push_back(p);
  }
  void set_damage_all() {
    damaged_ = (D_ > 0.0).any();
    intact_ = 1.0 - D_;
    kd_.noalias() = ops_.Ct * D_.matrix();
    kd_ = ops_.k.array() * (1.0 - 0.5 * kd_.array());
  }
  // Only the particles in changed_: their D, and the damaged stiffness of their bonds.
  void set_damage_changed() {
    if (changed_.empty()) return;
    if (!damaged_) {
      kd_ = ops_.k;
      intact_.setOnes();
    }
    for (Index p : changed_) {
      D_[p] = law_->damage(sigma_t_[p]);
      intact_[p] = 1.0 - D_[p];
    }
    damaged_ = true;
    const SpMat& C = ops_.C;  // row p lists p's bonds
    const SpMat& Ct = ops_.Ct;  // row b lists b's two ends
    for (Index p : changed_) {
      for (SpMat::InnerIterator it(C, p); it; ++it) {
        const Index b = it.col();
        double s = 0;
        for (SpMat::InnerIterator jt(Ct, b); jt; ++jt) s += D_[jt.col()];
        kd_[b] = ops_.k[b] * (1.0 - 0.5 * s);
      }
    }
  }
  void damage() {  // engine/dynamics/simulation.cpp update_damage
    mulB(u_, dl_);
    if (ops_.T != 0.0) mulC(dl_, S_);
    undamaged_from_dl();
    history_from_f0();
    set_damage_changed();
  }
  // Damage at u_{m+1/2} from the force phase's own products, then the forces.
  void fused_forces() {
    const double T = ops_.T;
    mulB(uh_, dl_);
    if (T != 0.0) mulC(dl_, S_);
    if (law_) {
      undamaged_from_dl();
      history_from_f0();
      set_damage_changed();
    }
    const Vec& k = damaged_ ? kd_ : ops_.k;
    if (T != 0.0) {
      if (damaged_) {
        for_chunks(ops_.particles, [&](Index i, Index n) {
          w_.segment(i, n) = intact_.segment(i, n) * S_.segment(i, n).array();
        });
        mulCt(w_, f_);
      } else if (law_) {
        f_ = CtS_;  // C^T S is already there from f0
      } else {
        mulCt(S_, f_);
      }
    }
    bond_forces(k, T);
    mulBt(f_, F_);
  }

  // Region: rows of P for the region's particles; the bonds those rows touch (Rb); the
  // particles at the ends of those bonds (Rp), whose S needs the bonds touching them (Rb2).
  void build_region(const std::vector<Index>& region) {
    const Index N = ops_.particles;
    region_ = region;
    std::vector<char> in_b(ops_.bonds, 0), in_p(N, 0), in_b2(ops_.bonds, 0);
    for (Index p : region)
      for (SpMat::InnerIterator it(ops_.C, p); it; ++it) in_b[it.col()] = 1;
    for (Index b = 0; b < ops_.bonds; ++b)
      if (in_b[b])
        for (SpMat::InnerIterator it(ops_.Ct, b); it; ++it) in_p[it.col()] = 1;
    for (Index p = 0; p < N; ++p)
      if (in_p[p])
        for (SpMat::InnerIterator it(ops_.C, p); it; ++it) in_b2[it.col()] = 1;
    auto list = [](const std::vector<char>& m) {
      std::vector<int> l;
      for (std::size_t i = 0; i < m.size(); ++i)
        if (m[i]) l.push_back(static_cast<int>(i));
      return l;
    };
    const std::vector<int> b1 = list(in_b), p1 = list(in_p), b2 = list(in_b2);
    // Selection matrices: rows picked from the full operators, columns renumbered locally.
    auto pick = [](const SpMat& A, const std::vector<int>& rows, const std::vector<int>& col_map,
                   Index ncols) {
      std::vector<Eigen::Triplet<double, int>> t;
      for (int r = 0; r < static_cast<int>(rows.size()); ++r)
        for (SpMat::InnerIterator it(A, rows[r]); it; ++it) {
          const int c = col_map.empty() ? static_cast<int>(it.col()) : col_map[it.col()];
          if (c >= 0) t.emplace_back(r, c, it.value());
        }
      SpMat M(static_cast<Index>(rows.size()), ncols);
      M.setFromTriplets(t.begin(), t.end());
      M.makeCompressed();
      return M;
    };
    std::vector<int> map_b1(ops_.bonds, -1), map_b2(ops_.bonds, -1), map_p1(N, -1);
    for (int i = 0; i < static_cast<int>(b1.size()); ++i) map_b1[b1[i]] = i;
    for (int i = 0; i < static_cast<int>(b2.size()); ++i) map_b2[b2[i]] = i;
    for (int i = 0; i < static_cast<int>(p1.size()); ++i) map_p1[p1[i]] = i;
    rB2_ = pick(ops_.B, b2, {}, ops_.dofs);             // dl on b2
    rC_ = pick(ops_.C, p1, map_b2, b2.size());          // S on p1 from dl on b2
    rCt_ = pick(ops_.Ct, b1, map_p1, p1.size());        // C^T S on b1
    std::vector<int> rows;
    for (int c = 0; c < ops_.voigt; ++c)
      for (Index p : region) rows.push_back(static_cast<int>(c * N + p));
    rP_ = pick(P_, rows, map_b1, b1.size());
    // dl on b1 is a sub-vector of dl on b2.
    b1_in_b2_.resize(b1.size());
    for (std::size_t i = 0; i < b1.size(); ++i) b1_in_b2_[i] = map_b2[b1[i]];
    rk_.resize(b1.size());
    for (std::size_t i = 0; i < b1.size(); ++i) rk_[i] = ops_.k[b1[i]];
    rdl2_ = Vec::Zero(b2.size());
    rS_ = Vec::Zero(p1.size());
    rCtS_ = rf0_ = Vec::Zero(b1.size());
    rsigma_ = Vec::Zero(ops_.voigt * region.size());
    rsigma1_ = Arr::Zero(region.size());
  }
  void region_damage() {
    rdl2_.noalias() = rB2_ * u_;
    const double T = ops_.T;
    if (T != 0.0) {
      rS_.noalias() = rC_ * rdl2_;
      rCtS_.noalias() = rCt_ * rS_;
    }
    for (Index i = 0; i < rf0_.size(); ++i)
      rf0_[i] = -rk_[i] * rdl2_[b1_in_b2_[i]] - (T != 0.0 ? 0.5 * T * rCtS_[i] : 0.0);
    rsigma_.noalias() = rP_ * rf0_;
    const Index R = static_cast<Index>(region_.size());
    max_principal(rsigma_, ops_.dim, R, rsigma1_);
    const double strength = law_->strength();
    changed_.clear();
    for (Index i = 0; i < R; ++i) {
      double& st = sigma_t_[region_[i]];
      if (rsigma1_[i] > st) {
        st = rsigma1_[i];
        if (st > strength) changed_.push_back(region_[i]);
      }
    }
    set_damage_changed();
  }

  const Operators& ops_;
  const SpMat P_;  // Eq. 18 as a sparse matrix (stress_matrix): the prototypes multiply by it
  Variant variant_;
  const DamageLaw* law_;
  double dt_;
  bool damaged_ = false;
  Vec u_, v_, uh_, F_, dl_, f_, f0_, CtS_, kd_, S_, w_, sigma0_;
  Arr sigma_t_, D_, intact_;
  std::vector<unsigned char> grew_;
  std::vector<Index> changed_;
  Csr<float> B32_, Bt32_, C32_, Ct32_, P32_;
  Csr<double> B64_, Bt64_, C64_, Ct64_, P64_;
  std::vector<Index> region_;
  SpMat rB2_, rC_, rCt_, rP_;
  std::vector<int> b1_in_b2_;
  Vec rk_, rdl2_, rS_, rCtS_, rf0_, rsigma_;
  Arr rsigma1_;
};

// ---- StencilStepper: matrix-free on a full grid block ------------------------------------

class StencilStepper {
 public:
  // The simulation's body must be a full nx x ny (x nz) block (particle = grid index).
  explicit StencilStepper(Simulation& sim)
      : ops_(sim.operators()), law_(sim.damage_law()), dt_(sim.dt()), dim_(sim.dim()) {
    const Lattice& lat = sim.body().lattice();
    const double a = lat.spacing();
    for (int d = 0; d < dim_; ++d) n_[d] = static_cast<int>(std::lround((lat.box()[dim_ + d] - lat.box()[d]) / a));
    LPM_REQUIRE(Index(n_[0]) * n_[1] * n_[2] == lat.count(), "StencilStepper needs a full block");
    // Neighbour offsets, all of them (not half): 8 in 2D, 18 in 3D.
    for (int dz = (dim_ == 3 ? -1 : 0); dz <= (dim_ == 3 ? 1 : 0); ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int m = std::abs(dx) + std::abs(dy) + std::abs(dz);
          if (m == 0 || m == 3) continue;
          Off o;
          o.d = {dx, dy, dz};
          o.delta = dx + n_[0] * (dy + n_[1] * dz);
          const double L = std::sqrt(double(m));
          // n_IJ = (X_I - X_J)/L with J = I + offset.
          o.n = {-dx / L, -dy / L, -dz / L};
          o.first = m == 1;
          o.half_length = 0.5 * L * a;
          offs_.push_back(o);
        }
    const BondStiffness st = bond_stiffness(sim.body().material(), sim.body().model(), a, sim.body().thickness());
    k1_ = st.k1, k2_ = st.k2, T_ = st.T;
    V_ = sim.body().particle_volume();
    full_ = lat.full_bond_count();
    const Index N = lat.count();
    mask_.assign(N, 0);
    const Vec& X = lat.reference_position();
    for (const Bond& b : lat.bonds()) {
      int d[3] = {0, 0, 0};
      for (int c = 0; c < dim_; ++c) d[c] = static_cast<int>(std::lround((X[b.j * dim_ + c] - X[b.i * dim_ + c]) / a));
      for (int o = 0; o < static_cast<int>(offs_.size()); ++o) {
        if (offs_[o].d[0] == d[0] && offs_[o].d[1] == d[1] && offs_[o].d[2] == d[2]) mask_[b.i] |= 1u << o;
        if (offs_[o].d[0] == -d[0] && offs_[o].d[1] == -d[1] && offs_[o].d[2] == -d[2]) mask_[b.j] |= 1u << o;
      }
    }
    u_ = sim.displacement();
    v_ = sim.velocity();
    uh_ = F_ = Vec::Zero(ops_.dofs);
    S_ = Vec::Zero(N);
    D_ = sim.damage();
    sigma_t_ = Arr::Zero(N);
    if (law_)
      for (Index i = 0; i < N; ++i) sigma_t_[i] = law_->history_for(D_[i]);
  }

  void step(Index n) {
    for (Index s = 0; s < n; ++s) {
      const double h = 0.5 * dt_;
      for_chunks(ops_.dofs, [&](Index i, Index m) { uh_.segment(i, m) = u_.segment(i, m) + h * v_.segment(i, m); });
      if (dim_ == 2) force_step<2>(uh_);
      else force_step<3>(uh_);
      const double dt = dt_, h2 = 0.5 * dt_ * dt_ / ops_.mass, dm = dt_ / ops_.mass;
      for_chunks(ops_.dofs, [&](Index i, Index m) {
        u_.segment(i, m) += dt * v_.segment(i, m) + h2 * F_.segment(i, m);
        v_.segment(i, m) += dm * F_.segment(i, m);
      });
    }
  }
  // F(u) at the current damage, no damage update (to compare with the engine's force).
  void force_only(const Vec& u, Vec& F) {
    const DamageLaw* keep = law_;
    law_ = nullptr;
    if (dim_ == 2) force_step<2>(u);
    else force_step<3>(u);
    law_ = keep;
    F = F_;
  }
  const Vec& displacement() const { return u_; }
  const Arr& damage_field() const { return D_; }
  // Bytes per step: predict 3 dofs, S pass (u, mask, S), damage pass (u, mask, S, sigma_t,
  // D), force pass (u, mask, S, D, F), correct 5 dofs.
  double bytes_per_step() const {
    const double N = static_cast<double>(ops_.particles), nd = static_cast<double>(ops_.dofs);
    double b = 3 * nd * 8 + 5 * nd * 8;
    if (T_ != 0) b += nd * 8 + N * 4 + N * 8;
    if (law_) b += nd * 8 + N * 4 + N * 8 * (T_ != 0) + 3 * N * 8;
    b += nd * 8 + N * 4 + N * 8 * (T_ != 0) + N * 8 + nd * 8;
    return b;
  }

 private:
  struct Off {
    std::array<int, 3> d;
    long delta;
    std::array<double, 3> n;
    bool first;
    double half_length;
  };

  template <int DIM>
  double elongation(const double* u, Index p, const Off& o) const {
    const Index q = p + o.delta;
    double s = 0;
    for (int c = 0; c < DIM; ++c) s += o.n[c] * (u[p * DIM + c] - u[q * DIM + c]);
    return 0.5 * s;  // Eq. 3
  }

  template <int DIM>
  void force_step(const Vec& uvec) {
    const long N = static_cast<long>(ops_.particles);
    const double* u = uvec.data();
    const int no = static_cast<int>(offs_.size());
    const Off* offs = offs_.data();
    const std::uint32_t* mask = mask_.data();
    double* S = S_.data();
    const double T = T_;
    if (T != 0.0) {
#pragma omp parallel for schedule(static)
      for (long p = 0; p < N; ++p) {
        double s = 0;
        const std::uint32_t m = mask[p];
        for (int o = 0; o < no; ++o)
          if (m >> o & 1u) s += elongation<DIM>(u, p, offs[o]);
        S[p] = s;
      }
    }
    double* D = D_.data();
    if (law_) {  // Eqs. 18, 5 at u_{m+1/2}
      const double strength = law_->strength();
      double* st = sigma_t_.data();
      bool any = false;
#pragma omp parallel for schedule(static) reduction(|| : any)
      for (long p = 0; p < N; ++p) {
        const std::uint32_t m = mask[p];
        double sig[6] = {0, 0, 0, 0, 0, 0};
        for (int o = 0; o < no; ++o) {
          if (!(m >> o & 1u)) continue;
          const Off& of = offs[o];
          const double dl = elongation<DIM>(u, p, of);
          const double f0 = -(of.first ? k1_ : k2_) * dl - (T != 0.0 ? 0.5 * T * (S[p] + S[p + of.delta]) : 0.0);
          const double c = -of.half_length * f0;
          const auto& n = of.n;
          sig[0] += c * n[0] * n[0];
          sig[1] += c * n[1] * n[1];
          if (DIM == 2) {
            sig[2] += c * n[0] * n[1];
          } else {
            sig[2] += c * n[2] * n[2];
            sig[3] += c * n[1] * n[2];
            sig[4] += c * n[0] * n[2];
            sig[5] += c * n[0] * n[1];
          }
        }
        const double Vs = V_ * std::popcount(m) / full_;
        double s1;
        if (DIM == 2) {
          const double xx = sig[0] / Vs, yy = sig[1] / Vs, xy = sig[2] / Vs;
          s1 = 0.5 * (xx + yy) + std::sqrt(0.25 * (xx - yy) * (xx - yy) + xy * xy);
        } else {
          Eigen::Matrix3d A;
          A << sig[0], sig[5], sig[4], sig[5], sig[1], sig[3], sig[4], sig[3], sig[2];
          A /= Vs;
          s1 = principal3(A);
        }
        st[p] = std::max(st[p], std::max(s1, 0.0));
        any = any || st[p] > strength;
      }
      if (any)
        law_->damage(sigma_t_, D_);
    }
    double* F = F_.data();
#pragma omp parallel for schedule(static)
    for (long p = 0; p < N; ++p) {
      const std::uint32_t m = mask[p];
      double acc[3] = {0, 0, 0};
      const double Dp = D[p], wp = (1.0 - Dp) * (T != 0.0 ? S[p] : 0.0);
      for (int o = 0; o < no; ++o) {
        if (!(m >> o & 1u)) continue;
        const Off& of = offs[o];
        const Index q = p + of.delta;
        const double dl = elongation<DIM>(u, p, of);
        // Eq. 3 with D_IJ = (D_I + D_J)/2.
        double f = -(1.0 - 0.5 * (Dp + D[q])) * (of.first ? k1_ : k2_) * dl;
        if (T != 0.0) f -= 0.5 * T * (wp + (1.0 - D[q]) * S[q]);
        for (int c = 0; c < DIM; ++c) acc[c] += f * of.n[c];
      }
      for (int c = 0; c < DIM; ++c) F[p * DIM + c] = acc[c];
    }
  }

  static double principal3(const Eigen::Matrix3d& A) {
    const double q = A.trace() / 3.0;
    const Eigen::Matrix3d B = A - q * Eigen::Matrix3d::Identity();
    const double p = std::sqrt(B.squaredNorm() / 6.0);
    if (!(p > 0)) return q;
    const double r = std::clamp((B / p).determinant() / 2.0, -1.0, 1.0);
    return q + 2.0 * p * std::cos(std::acos(r) / 3.0);
  }

  const Operators& ops_;
  const DamageLaw* law_;
  double dt_;
  int dim_;
  std::array<int, 3> n_{1, 1, 1};
  std::vector<Off> offs_;
  double k1_ = 0, k2_ = 0, T_ = 0, V_ = 0;
  int full_ = 8;
  std::vector<std::uint32_t> mask_;
  Vec u_, v_, uh_, F_, S_;
  Arr D_, sigma_t_;
};

}  // namespace lpm::bench
