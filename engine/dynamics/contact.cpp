#include "engine/dynamics/contact.hpp"

#include <algorithm>
#include <cmath>

namespace lpm {

Contact::Contact(const Body& body, const Operators& ops, const Arr& damage,
                 const ContactOptions& options, bool bonds_carry_compression)
    : ops_(ops),
      D_(damage),
      X_(body.lattice().reference_position()),
      dim_(ops.dim),
      compression_bonds_(bonds_carry_compression) {
  const double a = body.spacing();
  d_ = options.distance.value_or(kContactDistance * a);
  LPM_REQUIRE(std::isfinite(d_) && d_ > 0.0 && d_ < a, "contact distance must lie in (0, Dp = ", a,
              " m), got ", d_, " m: at Dp or beyond, bonded neighbours would touch");
  LPM_REQUIRE(std::isfinite(options.stiffness_factor) && options.stiffness_factor > 0.0,
              "contact stiffness_factor must be positive and finite, got ",
              options.stiffness_factor);
  LPM_REQUIRE(ops.Ct.nonZeros() == 2 * ops.bonds, "contact needs a lattice body's operators");
  const BondStiffness k = bond_stiffness(body.material(), body.model(), a, body.thickness());
  k_ = options.stiffness_factor * 0.5 * k.k1;  // W = k dl^2 with dl = n.(u_I - u_J)/2
  max_contacts_ = options.max_contacts.value_or(dim_ == 2 ? kContacts2D : kContacts3D);
  LPM_REQUIRE(max_contacts_ >= 1, "contact max_contacts must be at least 1, got ", max_contacts_);
  count_.assign(static_cast<std::size_t>(ops.particles), 0);
  skin_ = kContactSkin * a;
  // A particle with fewer bonds than the lattice gives one (8 in 2D, 18 in 3D) lies on a free
  // surface or a notch face.
  const Index full = dim_ == 2 ? 8 : 18;
  surface_.assign(static_cast<std::size_t>(ops.particles), 0);
  for (Index I = 0; I < ops.particles; ++I)
    surface_[I] = ops.C.outerIndexPtr()[I + 1] - ops.C.outerIndexPtr()[I] < full ? 1 : 0;
}

double Contact::stiffness_bound() const {
  const double geometric = (1.0 - kContactClosest) / kContactClosest;  // f / (r k_c) at the closest
  return 2.0 * (1.0 + geometric) * max_contacts_ * k_ / ops_.mass;
}

bool Contact::carries_load(Index I, Index J) const {
  const int* ends = ops_.Ct.innerIndexPtr();
  for (SpMat::InnerIterator it(ops_.C, I); it; ++it) {
    const Index b = it.col();
    const Index other = ends[2 * b] == I ? ends[2 * b + 1] : ends[2 * b];
    if (other != J) continue;
    return compression_bonds_ || 0.5 * (D_[I] + D_[J]) < kContactBondDamage;
  }
  return false;  // no bond joins them (cut by a notch, or never neighbours)
}

bool Contact::needs_rebuild(const Vec& u) const {
  if (stale_) return true;
  // 0.4 skin, not 0.5: the energy is read at u_{m+1}, half a step past the last add's u.
  const double limit = 0.16 * skin_ * skin_;
  for (std::size_t c = 0; c < candidates_.size(); ++c) {
    double m2 = 0.0;
    for (int a = 0; a < dim_; ++a) {
      const double du = u[candidates_[c] * dim_ + a] - u_built_[static_cast<Index>(c) * dim_ + a];
      m2 += du * du;
    }
    if (m2 > limit) return true;
  }
  return false;
}

// The candidates (surface or damaged particles) binned in cells of d_c + skin; the pairs of
// them within d_c + skin that no load-carrying bond joins. The buffers grow only when the
// candidates or pairs outgrow them.
void Contact::rebuild(const Vec& u) {
  ++rebuilds_;
  stale_ = false;
  candidates_.clear();
  for (Index I = 0; I < ops_.particles; ++I)
    if (surface_[I] || D_[I] > 0.0) candidates_.push_back(I);
  const Index n = static_cast<Index>(candidates_.size());
  u_built_.resize(n * dim_);
  pairs_.clear();
  if (n == 0) return;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (Index c = 0; c < n; ++c)
    for (int a = 0; a < dim_; ++a) {
      const Index q = candidates_[c] * dim_ + a;
      u_built_[c * dim_ + a] = u[q];
      const double x = X_[q] + u[q];
      lo[a] = c == 0 ? x : std::min(lo[a], x);
      hi[a] = c == 0 ? x : std::max(hi[a], x);
    }
  // Cells of at least d_c + skin, and not more of them than a few per candidate (far-flung
  // particles would otherwise ask for a grid of empty cells).
  const double reach = d_ + skin_;
  for (int a = 0; a < dim_; ++a)
    LPM_REQUIRE(std::isfinite(hi[a] - lo[a]),
                "contact: a particle's position is not finite (the run has blown up)");
  double h = reach;
  Index cells[3] = {1, 1, 1}, total = 1;
  for (;;) {  // counted in doubles, so that no count overflows before h is large enough
    double count = 1.0;
    for (int a = 0; a < dim_; ++a) count *= std::floor((hi[a] - lo[a]) / h) + 1.0;
    if (count <= static_cast<double>(8 * n + 64)) break;
    h *= 2.0;
  }
  for (int a = 0; a < dim_; ++a) {
    cells[a] = static_cast<Index>(std::floor((hi[a] - lo[a]) / h)) + 1;
    total *= cells[a];
  }
  cell_of_.resize(static_cast<std::size_t>(n));
  cell_start_.assign(static_cast<std::size_t>(total + 1), 0);
  const auto cell_index = [&](const Index* g) {
    return g[0] + cells[0] * (g[1] + cells[1] * (dim_ == 3 ? g[2] : 0));
  };
  for (Index c = 0; c < n; ++c) {
    Index g[3] = {0, 0, 0};
    for (int a = 0; a < dim_; ++a) {
      const Index q = candidates_[c] * dim_ + a;
      g[a] = std::min(cells[a] - 1, static_cast<Index>(std::floor((X_[q] + u[q] - lo[a]) / h)));
    }
    cell_of_[c] = cell_index(g);
    ++cell_start_[cell_of_[c] + 1];
  }
  for (Index k = 0; k < total; ++k) cell_start_[k + 1] += cell_start_[k];
  sorted_.resize(static_cast<std::size_t>(n));
  fill_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (Index c = 0; c < n; ++c) sorted_[fill_[cell_of_[c]]++] = c;
  const double reach2 = reach * reach;
  for (Index c = 0; c < n; ++c) {
    const Index I = candidates_[c];
    Index g[3] = {0, 0, 0};
    Index rest = cell_of_[c];
    g[0] = rest % cells[0];
    rest /= cells[0];
    g[1] = rest % cells[1];
    g[2] = rest / cells[1];
    js_.clear();
    const int zr = dim_ == 3 ? 1 : 0;
    for (int dz = -zr; dz <= zr; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Index o[3] = {g[0] + dx, g[1] + dy, g[2] + dz};
          if (o[0] < 0 || o[1] < 0 || o[2] < 0 || o[0] >= cells[0] || o[1] >= cells[1] ||
              (dim_ == 3 && o[2] >= cells[2]))
            continue;
          const Index k = cell_index(o);
          for (Index s = cell_start_[k]; s < cell_start_[k + 1]; ++s) {
            const Index J = candidates_[sorted_[s]];
            if (J <= I) continue;
            double r2 = 0.0;
            for (int a = 0; a < dim_; ++a) {
              const double dx_ =
                  X_[J * dim_ + a] + u[J * dim_ + a] - X_[I * dim_ + a] - u[I * dim_ + a];
              r2 += dx_ * dx_;
            }
            if (r2 >= reach2 || carries_load(I, J)) continue;
            js_.push_back(J);
          }
        }
    // In the order of (I, J), whenever the list was built: the touching pairs' forces then
    // add up in one order, so a restart (which builds afresh) has the uninterrupted run's bits.
    std::sort(js_.begin(), js_.end());
    for (Index J : js_) {
      pairs_.push_back(I);
      pairs_.push_back(J);
    }
  }
  touched_.reserve(pairs_.size());  // add() then never grows it inside a step
}

template <class Pair>
void Contact::for_each_touching(const Vec& u, Pair&& pair) const {
  const Index n = static_cast<Index>(pairs_.size()) / 2;
  for (Index p = 0; p < n; ++p) {
    const Index I = pairs_[2 * p], J = pairs_[2 * p + 1];
    double e[3] = {0, 0, 0}, r2 = 0.0;
    for (int a = 0; a < dim_; ++a) {
      e[a] = X_[J * dim_ + a] + u[J * dim_ + a] - X_[I * dim_ + a] - u[I * dim_ + a];
      r2 += e[a] * e[a];
    }
    if (!(r2 < d_ * d_) || r2 == 0.0) continue;
    const double r = std::sqrt(r2);
    for (int a = 0; a < dim_; ++a) e[a] /= r;
    pair(I, J, r, e);
  }
}

void Contact::add(const Vec& u_half, double t_half, Vec& F) {
  if (needs_rebuild(u_half)) rebuild(u_half);
  Index touching = 0, crowded = -1, deepest = -1;
  touched_.clear();  // the particles whose count_ this add raised
  for_each_touching(u_half, [&](Index I, Index J, double r, const double* e) {
    const double f = k_ * (d_ - r);  // pushes J away from I along e
    for (int a = 0; a < dim_; ++a) {
      F[I * dim_ + a] -= f * e[a];
      F[J * dim_ + a] += f * e[a];
    }
    ++touching;
    for (Index P : {I, J})
      if (count_[P]++ == 0) touched_.push_back(P);
    if (r < kContactClosest * d_) deepest = I;
  });
  touching_ = touching;
  int most = 0;
  for (Index P : touched_) {
    if (count_[P] > most) most = count_[P];
    if (count_[P] > max_contacts_) crowded = P;
    count_[P] = 0;
  }
  if (crowded >= 0)
    throw Error(detail::concat(
        "contact at t = ", t_half, " s: particle ", crowded, " touches ", most,
        " others, and the stable step assumes at most max_contacts = ", max_contacts_,
        ": give contact = {max_contacts = ", most, "} (a smaller default step follows)"));
  if (deepest >= 0)
    throw Error(detail::concat(
        "contact at t = ", t_half, " s: particle ", deepest, " is closer than ", kContactClosest,
        " d_c = ", kContactClosest * d_,
        " m to another, past what the stable step's bound covers: a stiffer contact (contact = "
        "{stiffness_factor = ...}) keeps particles apart"));
}

double Contact::energy(const Vec& u) const {
  double E = 0.0;
  for_each_touching(
      u, [&](Index, Index, double r, const double*) { E += 0.5 * k_ * (d_ - r) * (d_ - r); });
  return E;
}

}  // namespace lpm
