#include "engine/model/lattice.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <utility>

namespace lpm {

namespace {

double orient(const double* a, const double* b, const double* p) {
  return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
}

// A bond's ends in one order whatever the numbering (the lower by z, then y, then x: that of
// the default numbering), so that a precrack through a lattice point cuts the same bonds
// with any axis slowest (the crossing tests round differently with the ends swapped).
std::pair<const double*, const double*> ends(const double* p, const double* q, int dim) {
  for (int a = dim - 1; a >= 0; --a)
    if (p[a] != q[a]) return p[a] < q[a] ? std::pair{p, q} : std::pair{q, p};
  return {p, q};
}

}  // namespace

// Half of the neighbour offsets (the other half is their negatives), so each bond is built
// once: 2D 2 first + 2 second, 3D 3 first + 6 second.
const std::vector<LatticeDirection>& lattice_directions(int dim) {
  static const std::vector<LatticeDirection> two{
      {{1, 0, 0}, 0}, {{0, 1, 0}, 0}, {{1, 1, 0}, 1}, {{1, -1, 0}, 1}};
  static const std::vector<LatticeDirection> three{
      {{1, 0, 0}, 0},  {{0, 1, 0}, 0},  {{0, 0, 1}, 0},  {{1, 1, 0}, 1},  {{1, -1, 0}, 1},
      {{1, 0, 1}, 1},  {{1, 0, -1}, 1}, {{0, 1, 1}, 1},  {{0, 1, -1}, 1}};
  return dim == 2 ? two : three;
}

std::array<Index, 3> Lattice::cells(int dim, double spacing, const std::vector<double>& box) {
  LPM_REQUIRE(dim == 2 || dim == 3, "lattice dimension ", dim, " must be 2 or 3");
  LPM_REQUIRE(std::isfinite(spacing) && spacing > 0, "spacing Dp = ", spacing, " must be > 0");
  LPM_REQUIRE(static_cast<int>(box.size()) == 2 * dim, "box needs ", 2 * dim, " numbers (",
              dim == 2 ? "xmin, ymin, xmax, ymax" : "xmin, ymin, zmin, xmax, ymax, zmax",
              "), got ", box.size());
  std::array<Index, 3> n{1, 1, 1};
  for (int a = 0; a < dim; ++a) {
    const double lo = box[a], hi = box[a + dim];
    LPM_REQUIRE(std::isfinite(lo) && std::isfinite(hi) && hi > lo, "box ", "xyz"[a],
                " range [", lo, ", ", hi, "] is empty");
    n[a] = static_cast<Index>(std::llround((hi - lo) / spacing));
    LPM_REQUIRE(n[a] >= 1, "box ", "xyz"[a], " length ", hi - lo, " is shorter than one spacing ",
                spacing);
  }
  return n;
}

namespace {
int slowest_of(int dim, int slowest) {
  LPM_REQUIRE(slowest >= -1 && slowest < dim, "the slowest axis ", slowest, " is not an axis of ",
              dim, "D (0 .. ", dim - 1, ")");
  return slowest < 0 ? dim - 1 : slowest;
}
}  // namespace

Lattice::Lattice(int dim, double spacing, const std::vector<double>& box, int slowest)
    : Lattice(dim, spacing, box, 0, layers(dim, spacing, box, slowest), slowest) {
  kind_ = Kind::Whole;
}

Index Lattice::layers(int dim, double spacing, const std::vector<double>& box, int slowest) {
  const std::array<Index, 3> n = cells(dim, spacing, box);
  return n[slowest_of(dim, slowest)];
}

Lattice Lattice::band(int dim, double spacing, const std::vector<double>& box, Index layer_begin,
                      Index layer_end, int slowest) {
  const Index layers = Lattice::layers(dim, spacing, box, slowest);
  LPM_REQUIRE(layer_begin >= 0 && layer_begin < layer_end && layer_end <= layers, "layers [",
              layer_begin, ", ", layer_end, ") are not a band of the lattice's ", layers,
              " layers along ", "xyz"[slowest_of(dim, slowest)]);
  return Lattice(dim, spacing, box, layer_begin, layer_end, slowest);
}

// Layers [layer_begin, layer_end) owned, with one more on each side where the grid has it:
// the whole lattice is the band of all its layers, without ghosts.
Lattice::Lattice(int dim, double spacing, const std::vector<double>& box, Index layer_begin,
                 Index layer_end, int slowest)
    : dim_(dim), spacing_(spacing), box_(box), kind_(Kind::Band) {
  cells_ = cells(dim, spacing, box);
  const int s = slowest_of(dim, slowest);
  for (int a = 0, k = 0; a < dim; ++a)
    if (a != s) order_[k++] = a;
  order_[dim - 1] = s;
  const Index layers = cells_[s], layer = cells_[0] * cells_[1] * cells_[2] / layers;
  const Index lo = std::max<Index>(layer_begin - 1, 0), hi = std::min(layer_end + 1, layers);
  const Index total = (hi - lo) * layer;
  LPM_REQUIRE(total < (Index(1) << 31) / 4, "lattice of ", total, " particles is too large");
  LPM_REQUIRE(layers * layer < (Index(1) << 31), "lattice of ", layers * layer,
              " particles is too large for the gathered fields of a distributed run");
  const Index first = lo * layer;
  grid_index_.resize(total);
  X_.resize(total * dim);
  // Particle index = grid index - first, x fastest: cells at min + (i + 1/2) Dp.
  for (Index q = 0; q < total; ++q) {
    const Index g = first + q;
    grid_index_[q] = g;
    Index rest = g;
    for (int k = 0; k < dim; ++k) {
      const int a = order_[k];
      const Index i = rest % cells_[a];
      rest /= cells_[a];
      X_[q * dim + a] = box[a] + (static_cast<double>(i) + 0.5) * spacing;
    }
  }
  owned_begin_ = (layer_begin - lo) * layer;
  owned_end_ = (layer_end - lo) * layer;
  build_bonds(first, lo, hi);
}

Index Lattice::owned_bond_count() const {
  if (kind_ == Kind::Whole) return static_cast<Index>(bonds_.size());
  Index n = 0;
  for (const auto& b : bonds_) n += owned_bond(b);
  return n;
}

// Built on the full grid of layers [layer_begin, layer_end) only (particle index = grid
// index - first_cell); removals filter later.
void Lattice::build_bonds(Index first_cell, Index layer_begin, Index layer_end) {
  bonds_.clear();
  const Index n = count();
  bonds_.reserve(n * (dim_ == 2 ? 4 : 9));
  const auto& offs = lattice_directions(dim_);
  const int slow = order_[dim_ - 1];
  for (Index p = 0; p < n; ++p) {
    Index g = grid_index_[p];
    Index c[3] = {0, 0, 0};
    for (int k = 0; k < dim_; ++k) {
      const int a = order_[k];
      c[a] = g % cells_[a];
      g /= cells_[a];
    }
    for (std::size_t d = 0; d < offs.size(); ++d) {
      const LatticeDirection& o = offs[d];
      Index q = 0, stride = 1;
      bool inside = true;
      for (int k = 0; k < dim_; ++k) {
        const int a = order_[k];
        const Index ca = c[a] + o.d[a];
        if (ca < 0 || ca >= cells_[a]) inside = false;
        if (a == slow && (ca < layer_begin || ca >= layer_end)) inside = false;
        q += ca * stride;
        stride *= cells_[a];
      }
      if (!inside) continue;
      q -= first_cell;
      bonds_.push_back({static_cast<int>(std::min(p, q)), static_cast<int>(std::max(p, q)), o.kind,
                        static_cast<std::uint8_t>(d)});
    }
  }
}

std::vector<int> Lattice::bond_counts() const {
  std::vector<int> nb(count(), 0);
  for (const auto& b : bonds_) {
    ++nb[b.i];
    ++nb[b.j];
  }
  return nb;
}

Index Lattice::remove_particles(const std::function<bool(const double* x)>& pred) {
  LPM_REQUIRE(!is_part(), "particles cannot be removed from a part of a distributed lattice");
  const Index n = count();
  std::vector<Index> new_index(n, -1);
  Index kept = 0, owned_kept = 0, kept_below = 0;
  for (Index p = 0; p < n; ++p) {
    if (pred(&X_[p * dim_])) continue;
    if (p < owned_begin_) ++kept_below;
    if (p >= owned_begin() && p < owned_end()) ++owned_kept;
    new_index[p] = kept++;
  }
  if (kept == n) return 0;
  const Index owned_removed = owned_end() - owned_begin() - owned_kept;
  if (kind_ == Kind::Band) {
    owned_begin_ = kept_below;
    owned_end_ = kept_below + owned_kept;
  }
  Vec X(kept * dim_);
  std::vector<Index> grid(kept);
  for (Index p = 0; p < n; ++p) {
    const Index q = new_index[p];
    if (q < 0) continue;
    X.segment(q * dim_, dim_) = X_.segment(p * dim_, dim_);
    grid[q] = grid_index_[p];
  }
  X_ = std::move(X);
  grid_index_ = std::move(grid);
  std::vector<Bond> bonds;
  bonds.reserve(bonds_.size());
  for (const auto& b : bonds_) {
    const Index i = new_index[b.i], j = new_index[b.j];
    if (i >= 0 && j >= 0) bonds.push_back({static_cast<int>(i), static_cast<int>(j), b.kind, b.direction});
  }
  bonds_ = std::move(bonds);
  for (auto& s : sets_) {
    std::vector<Index> kept_members;
    for (Index p : s)
      if (new_index[p] >= 0) kept_members.push_back(new_index[p]);
    s = std::move(kept_members);
  }
  return owned_removed;
}

Index Lattice::remove_bonds_where(const std::function<bool(const Bond&)>& cut) {
  LPM_REQUIRE(!is_part(), "bonds cannot be cut in a part of a distributed lattice");
  Index owned_cut = 0;
  std::erase_if(bonds_, [&](const Bond& b) {
    const bool c = cut(b);
    owned_cut += c && owned_bond(b);
    return c;
  });
  return owned_cut;
}

Index Lattice::cut_bonds(const std::array<double, 2>& a, const std::array<double, 2>& b) {
  LPM_REQUIRE(dim_ == 2, "a segment precrack needs a 2D lattice (use a rectangle in 3D)");
  LPM_REQUIRE(a != b, "precrack segment has zero length");
  return remove_bonds_where([&](const Bond& bond) {
    const auto [p, q] = ends(&X_[bond.i * 2], &X_[bond.j * 2], 2);
    // The bond's ends strictly on opposite sides of the notch line, and the notch's ends
    // on opposite sides of (or on) the bond's line.
    const double d1 = orient(a.data(), b.data(), p), d2 = orient(a.data(), b.data(), q);
    const double d3 = orient(p, q, a.data()), d4 = orient(p, q, b.data());
    return d1 * d2 < 0 && d3 * d4 <= 0;
  });
}

Index Lattice::cut_bonds(const std::array<double, 3>& p0, const std::array<double, 3>& p1,
                         const std::array<double, 3>& p2) {
  LPM_REQUIRE(dim_ == 3, "a rectangle precrack needs a 3D lattice (use a segment in 2D)");
  Eigen::Vector3d o(p0[0], p0[1], p0[2]);
  Eigen::Vector3d e1 = Eigen::Vector3d(p1[0], p1[1], p1[2]) - o;
  Eigen::Vector3d e2 = Eigen::Vector3d(p2[0], p2[1], p2[2]) - o;
  Eigen::Vector3d nrm = e1.cross(e2);
  LPM_REQUIRE(nrm.norm() > 0, "precrack rectangle is degenerate (edges parallel or zero)");
  Eigen::Matrix2d G;
  G << e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2);
  const Eigen::Matrix2d Ginv = G.inverse();
  return remove_bonds_where([&](const Bond& bond) {
    const auto [pi, qi] = ends(&X_[bond.i * 3], &X_[bond.j * 3], 3);
    Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(pi);
    Eigen::Vector3d q = Eigen::Map<const Eigen::Vector3d>(qi);
    const double sp = (p - o).dot(nrm), sq = (q - o).dot(nrm);
    if (!(sp * sq < 0)) return false;
    const Eigen::Vector3d x = p + (q - p) * (sp / (sp - sq)) - o;
    const Eigen::Vector2d ab = Ginv * Eigen::Vector2d(x.dot(e1), x.dot(e2));
    return ab[0] >= 0 && ab[0] <= 1 && ab[1] >= 0 && ab[1] <= 1;
  });
}

SetId Lattice::add_set(std::vector<Index> particles) {
  for (Index p : particles)
    LPM_REQUIRE(p >= 0 && p < count(), "particle index ", p, " out of range [0, ", count(), ")");
  sets_.push_back(std::move(particles));
  return static_cast<SetId>(sets_.size() - 1);
}

SetId Lattice::add_set(const std::function<bool(const double* x)>& pred) {
  std::vector<Index> members;
  for (Index p = owned_begin(); p < owned_end(); ++p)
    if (pred(&X_[p * dim_])) members.push_back(p);
  return add_set(std::move(members));
}

const std::vector<Index>& Lattice::set(SetId id) const {
  LPM_REQUIRE(id >= 0 && id < set_count(), "unknown particle set ", id);
  return sets_[id];
}

}  // namespace lpm

namespace lpm {

Lattice Lattice::part(const std::vector<Index>& particles, Index owned_begin, Index owned_end) const {
  LPM_REQUIRE(!is_part(), "a part of a lattice cannot be split again");
  LPM_REQUIRE(!is_band() || (owned_begin == owned_begin_ && owned_end == owned_end_),
              "a band's part owns the band's ", "particles [", owned_begin_, ", ", owned_end_,
              "), not [", owned_begin, ", ", owned_end, ")");
  LPM_REQUIRE(owned_begin <= owned_end, "owned range [", owned_begin, ", ", owned_end, ") is empty");
  const Index n = count();
  std::vector<Index> local(n, -1);
  Index first_owned = -1, last_owned = -1;
  for (std::size_t q = 0; q < particles.size(); ++q) {
    const Index p = particles[q];
    LPM_REQUIRE(p >= 0 && p < n, "particle index ", p, " out of range [0, ", n, ")");
    LPM_REQUIRE(q == 0 || p > particles[q - 1], "the particles of a part must be sorted and distinct");
    local[p] = static_cast<Index>(q);
    if (p == owned_begin) first_owned = static_cast<Index>(q);
    if (p == owned_end - 1) last_owned = static_cast<Index>(q);
  }
  LPM_REQUIRE(owned_begin == owned_end || (first_owned >= 0 && last_owned - first_owned == owned_end - owned_begin - 1),
              "the part's particles must include its whole owned range [", owned_begin, ", ", owned_end, ")");
  Lattice out = *this;
  out.sets_.clear();
  const Index m = static_cast<Index>(particles.size());
  out.grid_index_.resize(m);
  out.X_.resize(m * dim_);
  for (Index q = 0; q < m; ++q) {
    out.grid_index_[q] = grid_index_[particles[q]];
    out.X_.segment(q * dim_, dim_) = X_.segment(particles[q] * dim_, dim_);
  }
  const auto owned = [&](Index p) { return p >= owned_begin && p < owned_end; };
  out.bonds_.clear();
  for (const auto& b : bonds_) {
    if (!owned(b.i) && !owned(b.j)) continue;
    const Index i = local[b.i], j = local[b.j];
    LPM_REQUIRE(i >= 0 && j >= 0, "the part lacks a neighbour of an owned particle (bond ", b.i, "-", b.j, ")");
    out.bonds_.push_back({static_cast<int>(i), static_cast<int>(j), b.kind, b.direction});
  }
  for (const auto& s : sets_) {
    std::vector<Index> members;
    for (Index p : s)
      if (owned(p)) members.push_back(local[p]);
    out.sets_.push_back(std::move(members));
  }
  out.kind_ = Kind::Part;
  out.owned_begin_ = owned_begin == owned_end ? 0 : first_owned;
  out.owned_end_ = out.owned_begin_ + (owned_end - owned_begin);
  return out;
}

}  // namespace lpm
