#include "engine/model/band_cell.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/core/types.hpp"

namespace lpm {

namespace {

// One bond direction of the half set (each bond once per particle), from plane p to plane
// p + span (span = d.N >= 0).
struct PlaneBond {
  int span;
  double alpha;     // dl per unit gap of each plane crossed: (e.n)/2
  double beta;      // dl per unit lateral strain: (L/2)(1 - (e.n)^2)
  double k;         // Table 1
  double half_len;  // L/2 of Eq. 18
  double ee[6];     // e (x) e in Voigt order (2D: xx, yy, xy; 3D: xx, yy, zz, yz, xz, xy)
};

std::array<int, 3> canonical(std::array<int, 3> n) {
  for (int& c : n) c = std::abs(c);
  std::sort(n.begin(), n.end());
  return n;
}

class OrientedCell final : public BandCellModel {
 public:
  OrientedCell(const Material& m, Model model, double a, const std::array<int, 3>& N, int rows)
      : R_(rows), dim_(dimension(model)) {
    const BondStiffness s = bond_stiffness(m, model, a, 1.0);
    T_ = s.T;
    const double nn = std::sqrt(double(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]));
    V_ = dim_ == 2 ? a * a : a * a * a;
    area_ = (dim_ == 2 ? a : a * a) * nn;
    // The far field's uniaxial stress F / area across the band and its lateral strain.
    lateral_ = far_field_lateral_strain(m, model, area_);
    for (auto d : half_bond_directions(dim_)) {
      int span = d[0] * N[0] + d[1] * N[1] + d[2] * N[2];
      if (span < 0) {
        for (int& c : d) c = -c;
        span = -span;
      }
      const double len = std::sqrt(double(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
      const double e[3] = {d[0] / len, d[1] / len, d[2] / len};
      const double en = span / (len * nn);
      PlaneBond b;
      b.span = span;
      b.alpha = 0.5 * en;
      b.beta = 0.5 * a * len * (1 - en * en);
      b.k = len < 1.1 ? s.k1 : s.k2;
      b.half_len = 0.5 * a * len;
      if (dim_ == 2) {
        const double v[6] = {e[0] * e[0], e[1] * e[1], e[0] * e[1], 0, 0, 0};
        std::copy(v, v + 6, b.ee);
      } else {
        const double v[6] = {e[0] * e[0], e[1] * e[1], e[2] * e[2],
                             e[1] * e[2], e[0] * e[2], e[0] * e[1]};
        std::copy(v, v + 6, b.ee);
      }
      max_span_ = std::max(max_span_, span);
      bonds_.push_back(b);
    }
    nb_ = static_cast<int>(bonds_.size());
    LPM_REQUIRE(R_ > 2 * max_span_ + 2, "band cell rows = ", R_, " too few for bonds spanning ",
                max_span_, " planes");
    B1_ = 0;
    for (const auto& b : bonds_) B1_ += 2 * b.beta;
    // S_p's coefficient of gap p + o, o in [-max_span, max_span): each bond of the half
    // set crosses the gaps p .. p+span-1 from p and p-span .. p-1 towards p.
    s_coef_.assign(2 * max_span_, 0.0);
    for (const auto& b : bonds_)
      for (int o = 0; o < b.span; ++o) {
        s_coef_[max_span_ + o] += b.alpha;
        s_coef_[max_span_ - 1 - o] += b.alpha;
      }
    dl_.resize(R_ * nb_);
    S_.resize(R_);
    g_.resize(R_);
    sigma1_.resize(R_);
    K_.resize(R_, R_);
    M_.resize(R_, R_);
    c_.resize(R_);
    rhs_.resize(R_);
    x_.resize(R_);
    hb_ = 2 * (2 * max_span_ - 1);
    order_.resize(R_ - 1);
    L_.resize(R_ - 1, hb_ + 1);
    y1_.resize(R_ - 1);
    y2_.resize(R_ - 1);
  }

  int rows() const override { return R_; }
  double area() const override { return area_; }
  const Eigen::VectorXd& sigma1() const override { return sigma1_; }
  const Eigen::VectorXd& elongations() const override { return dl_; }
  const Eigen::VectorXd& nonlocal_sums() const override { return S_; }

  void solve(const Eigen::VectorXd& D, int band, double w) override {
    assemble(D);
    // dW/dg_q = F for every q, eps = lateral_ F: the unknowns are the gaps but the band's
    // (held at w) and F in its place, which keeps the system regular as the band's
    // stiffness vanishes. Solved through the banded other gaps, or densely where their
    // matrix is not numerically positive definite.
    if (!banded_solve(band, w)) {
      for (int q = 0; q < R_; ++q) {
        for (int p = 0; p < R_; ++p) M_(q, p) = K_(q, p);
        M_(q, band) = c_[q] * lateral_ - 1.0;
        rhs_[q] = -K_(q, band) * w;
      }
      gauss_solve();
    }
    const double F = x_[band];
    g_ = x_;
    g_[band] = w;
    const double eps = lateral_ * F;
    for (int p = 0; p < R_; ++p)
      for (int j = 0; j < nb_; ++j) {
        const PlaneBond& b = bonds_[j];
        double gsum = 0;
        for (int o = 0; o < b.span; ++o) gsum += g_[wrap(p + o)];
        dl_[p * nb_ + j] = b.alpha * gsum + b.beta * eps;
      }
    for (int p = 0; p < R_; ++p) {
      double s = 0;
      for (int j = 0; j < nb_; ++j) s += dl_[p * nb_ + j] + dl_[wrap(p - bonds_[j].span) * nb_ + j];
      S_[p] = s;
    }
    for (int p = 0; p < R_; ++p) sigma1_[p] = std::max(0.0, largest_principal(p)) / V_;
  }

  double dissipation_rate(const Eigen::VectorXd& dD, const Eigen::VectorXd& dl,
                          const Eigen::VectorXd& S) const override {
    double e = 0;
    for (int p = 0; p < R_; ++p) {
      for (int j = 0; j < nb_; ++j) {
        const double dDb = 0.5 * (dD[p] + dD[wrap(p + bonds_[j].span)]);
        e += bonds_[j].k * dl[p * nb_ + j] * dl[p * nb_ + j] * dDb;
      }
      e += 0.5 * T_ * S[p] * S[p] * dD[p];
    }
    return e;
  }

 private:
  // p mod R for p in [-R, 2R), every index the cell forms (a bond spans at most two planes,
  // the banded numbering reaches R/2 either side of the band): no division in the inner loops.
  int wrap(int p) const { return p < 0 ? p + R_ : p >= R_ ? p - R_ : p; }

  // The same system by superposition: the gaps but the band's, g_r, solve K_rr g_r =
  // (1 - lateral_ c_r) F - K_rb w (K without the band's row and column), so g_r = F y1 - w y2,
  // and the band's own row gives F. K_rr is symmetric positive definite (the strain energy of
  // the other gaps) and cyclic banded: K couples gaps less than 2 max_span apart. Numbered
  // from the band outwards on both sides in turn (band+1, band-1, band+2, band-2, ...), the
  // cyclic band becomes an ordinary one of half-width 2 (2 max_span - 1), so a banded Cholesky
  // factor costs O(R) where the dense elimination costs O(R^3) (docs/theory.md §5). False, and
  // nothing written, when a pivot is not positive: the caller solves densely.
  bool banded_solve(int band, double w) {
    const int n = R_ - 1, hb = hb_;
    for (int i = 0; i < n; ++i)
      order_[i] = i % 2 == 0 ? wrap(band + 1 + i / 2) : wrap(band - 1 - i / 2);
    // L_(i, d) = L(i, i - d), the factor's row i within the band (d = 0: 1 / L(i, i)).
    for (int i = 0; i < n; ++i) {
      const int j0 = std::max(0, i - hb);
      for (int j = j0; j <= i; ++j) {
        double v = K_(order_[i], order_[j]);
        for (int k = std::max(j0, j - hb); k < j; ++k) v -= L_(i, i - k) * L_(j, j - k);
        if (j == i) {
          if (!(v > 0) || !std::isfinite(v)) return false;
          L_(i, 0) = 1.0 / std::sqrt(v);  // the diagonal held inverted
        } else {
          L_(i, i - j) = v * L_(j, 0);
        }
      }
    }
    for (int i = 0; i < n; ++i) {
      y1_[i] = 1.0 - lateral_ * c_[order_[i]];
      y2_[i] = K_(order_[i], band);
    }
    auto substitute = [&](Eigen::VectorXd& y) {
      for (int i = 0; i < n; ++i) {
        double v = y[i];
        for (int k = std::max(0, i - hb); k < i; ++k) v -= L_(i, i - k) * y[k];
        y[i] = v * L_(i, 0);
      }
      for (int i = n - 1; i >= 0; --i) {
        double v = y[i];
        for (int k = i + 1; k <= std::min(n - 1, i + hb); ++k) v -= L_(k, k - i) * y[k];
        y[i] = v * L_(i, 0);
      }
    };
    substitute(y1_);
    substitute(y2_);
    // The band's row: K_br g_r + K_bb w + (lateral_ c_b - 1) F = 0.
    double a1 = 0, a2 = 0;
    for (int i = 0; i < n; ++i) {
      a1 += K_(band, order_[i]) * y1_[i];
      a2 += K_(band, order_[i]) * y2_[i];
    }
    const double F = w * (a2 - K_(band, band)) / (a1 + lateral_ * c_[band] - 1.0);
    if (!std::isfinite(F)) return false;
    for (int i = 0; i < n; ++i) x_[order_[i]] = F * y1_[i] - w * y2_[i];
    x_[band] = F;
    return true;
  }

  // M_ x_ = rhs_ by Gaussian elimination with partial pivoting, in place (M_ and rhs_ are
  // overwritten). Written out rather than Eigen's PartialPivLU, whose blocked update calls
  // the OpenMP-parallel GEMM: at R = 16-64 its threads cost more than the arithmetic.
  void gauss_solve() {
    for (int k = 0; k < R_; ++k) {
      int piv = k;
      for (int i = k + 1; i < R_; ++i)
        if (std::abs(M_(i, k)) > std::abs(M_(piv, k))) piv = i;
      if (piv != k) {
        M_.row(k).swap(M_.row(piv));
        std::swap(rhs_[k], rhs_[piv]);
      }
      const double inv = 1.0 / M_(k, k);
      for (int i = k + 1; i < R_; ++i) {
        const double f = M_(i, k) * inv;
        if (f == 0) continue;
        for (int j = k + 1; j < R_; ++j) M_(i, j) -= f * M_(k, j);
        rhs_[i] -= f * rhs_[k];
      }
    }
    for (int k = R_ - 1; k >= 0; --k) {
      double v = rhs_[k];
      for (int j = k + 1; j < R_; ++j) v -= M_(k, j) * x_[j];
      x_[k] = v / M_(k, k);
    }
  }

  // W = sum_p sum_j k_j (1 - D_b) dl_pj^2 + T/2 sum_p (1 - D_p) S_p^2, each dl and S a linear
  // form a.g + b eps: dW/dg = K g + c eps with K = sum 2 c_w a a^T, c = sum 2 c_w a b.
  void assemble(const Eigen::VectorXd& D) {
    K_.setZero();
    c_.setZero();
    for (int p = 0; p < R_; ++p) {
      for (const PlaneBond& b : bonds_) {
        if (b.span == 0) continue;  // in the plane: no gap, a constant of the lateral strain
        const double cw = 2 * b.k * (1 - 0.5 * (D[p] + D[wrap(p + b.span)]));
        for (int o = 0; o < b.span; ++o) {
          const int q = wrap(p + o);
          for (int o2 = 0; o2 < b.span; ++o2) K_(q, wrap(p + o2)) += cw * b.alpha * b.alpha;
          c_[q] += cw * b.alpha * b.beta;
        }
      }
      const double ct = T_ * (1 - D[p]);
      if (ct == 0) continue;
      const int n = 2 * max_span_;
      for (int i = 0; i < n; ++i) {
        const int q = wrap(p - max_span_ + i);
        for (int i2 = 0; i2 < n; ++i2) K_(q, wrap(p - max_span_ + i2)) += ct * s_coef_[i] * s_coef_[i2];
        c_[q] += ct * s_coef_[i] * B1_;
      }
    }
  }

  // Eq. 18 for row p with the undamaged bond forces -f0 = k dl + T/2 (S_I + S_J), over the
  // bonds up (from p) and down (from p - span) of every direction; its largest eigenvalue.
  double largest_principal(int p) const {
    double sig[6] = {0, 0, 0, 0, 0, 0};
    for (int j = 0; j < nb_; ++j) {
      const PlaneBond& b = bonds_[j];
      const int up = wrap(p + b.span), down = wrap(p - b.span);
      const double f = b.half_len * (b.k * dl_[p * nb_ + j] + 0.5 * T_ * (S_[p] + S_[up]) +
                                     b.k * dl_[down * nb_ + j] + 0.5 * T_ * (S_[p] + S_[down]));
      for (int c = 0; c < 6; ++c) sig[c] += f * b.ee[c];
    }
    if (dim_ == 2)
      return 0.5 * (sig[0] + sig[1]) + std::sqrt(0.25 * (sig[0] - sig[1]) * (sig[0] - sig[1]) + sig[2] * sig[2]);
    Eigen::Matrix3d A;
    A << sig[0], sig[5], sig[4], sig[5], sig[1], sig[3], sig[4], sig[3], sig[2];
    return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(A, Eigen::EigenvaluesOnly).eigenvalues()[2];
  }

  int R_, dim_, nb_ = 0, max_span_ = 0, hb_ = 0;
  std::vector<int> order_;  // the banded solve's numbering of the gaps but the band's
  Eigen::MatrixXd L_;       // its Cholesky factor, row by row within the band, 1/diagonal
  Eigen::VectorXd y1_, y2_;
  double T_ = 0, V_ = 0, area_ = 0, lateral_ = 0, B1_ = 0;
  std::vector<PlaneBond> bonds_;
  std::vector<double> s_coef_;
  Eigen::VectorXd dl_, S_, g_, sigma1_, c_, rhs_, x_;
  Eigen::MatrixXd K_, M_;
};

}  // namespace

bool oriented(const BandCell& cell) {
  return cell.normal[0] != 0 || cell.normal[1] != 0 || cell.normal[2] != 0;
}

std::unique_ptr<BandCellModel> oriented_band_cell(const Material& m, Model model, double a,
                                                  const std::array<int, 3>& normal, int rows) {
  const std::array<int, 3> c = canonical(normal);
  const bool ok = dimension(model) == 2
                      ? normal[2] == 0 && (c == std::array<int, 3>{0, 0, 1} || c == std::array<int, 3>{0, 1, 1})
                      : c == std::array<int, 3>{0, 0, 1} || c == std::array<int, 3>{0, 1, 1} ||
                            c == std::array<int, 3>{1, 1, 1};
  LPM_REQUIRE(ok, "band cell normal (", normal[0], ", ", normal[1], ", ", normal[2],
              ") is not a symmetric orientation of the ", to_string(model),
              " lattice: give (0,1,0) or (1,1,0) in 2D; (1,0,0), (1,1,0) or (1,1,1) in 3D");
  return std::make_unique<OrientedCell>(m, model, a, normal, rows);
}

const std::vector<std::array<int, 3>>& half_bond_directions(int dim) {
  static const std::vector<std::array<int, 3>> square = {{1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {-1, 1, 0}};
  static const std::vector<std::array<int, 3>> cubic = {
      {1, 0, 0}, {0, 0, 1}, {1, 0, 1}, {-1, 0, 1}, {0, 1, 0},
      {1, 1, 0}, {-1, 1, 0}, {0, 1, 1}, {0, 1, -1}};
  return dim == 2 ? square : cubic;
}

double far_field_lateral_strain(const Material& m, Model model, double area) {
  return (model == Model::PlaneStrain ? -m.nu * (1 + m.nu) : -m.nu) / m.E / area;
}

std::array<int, 3> lattice_diagonal(Model model) {
  return dimension(model) == 2 ? std::array<int, 3>{1, 1, 0} : std::array<int, 3>{1, 1, 1};
}

double energy_consistent_H_S_oriented(const Material& m, Model model, double a,
                                      const std::array<int, 3>& normal) {
  BandCell cell;
  cell.normal = normal;
  const double nn = std::sqrt(double(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]));
  if (nn > 0) cell.rows = 2 * static_cast<int>(std::ceil(0.5 * cell.rows * nn));
  return energy_consistent_H_S(m, model, a, cell);
}

}  // namespace lpm

namespace lpm {

double OrientedH_S::operator()(const double* n) const {
  if (dim == 2) {
    const double sum = std::abs(n[0]) + std::abs(n[1]);
    const double w = std::clamp((sum - 1) / (std::sqrt(2.0) - 1), 0.0, 1.0);
    return axis * std::pow(diagonal / axis, w);
  }
  // 3D: the projected width's weight reaches (110) at 1; the smallest component, zero on
  // the (100)-(110) edge, adds what (111) needs beyond it (docs/theory.md §5).
  const double x = std::abs(n[0]), y = std::abs(n[1]), z = std::abs(n[2]);
  const double sum = x + y + z, smallest = std::min({x, y, z});
  const double l0 = std::log(axis), l1 = std::log(face), l2 = std::log(diagonal);
  const double w_face = (sum - 1) / (std::sqrt(2.0) - 1);
  const double beyond = l2 - l0 - (std::sqrt(3.0) - 1) / (std::sqrt(2.0) - 1) * (l1 - l0);
  return std::exp(l0 + w_face * (l1 - l0) + std::sqrt(3.0) * smallest * beyond);
}

}  // namespace lpm
