#include "engine/model/regularization.hpp"

#include "engine/model/band_cell.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/core/interrupt.hpp"
#include "engine/core/types.hpp"

namespace lpm {

std::string to_string(Regularization r) {
  return r == Regularization::Energy ? "energy" : r == Regularization::Isotropic ? "isotropic" : "paper";
}

Regularization regularization_from_string(const std::string& name) {
  if (name == "energy") return Regularization::Energy;
  if (name == "paper") return Regularization::Paper;
  if (name == "isotropic") return Regularization::Isotropic;
  throw Error("unknown regularization '" + name + "' (expected 'energy', 'isotropic' or 'paper')");
}

namespace {

// One bond direction of the half set from a row to itself (dy = 0) or to the row above.
struct Direction {
  double alpha;  // dl per unit gap: n_y / 2
  double beta;   // dl per unit lateral strain: r/2 (n_x^2 + n_z^2)
  double k;      // Table 1
  double r;      // bond length
  double ny2, nlat2;  // n_y^2 and n_x^2 (2D) / n_x^2 (3D; n_z^2 is the same by symmetry)
  double nz2;
  bool up;       // dy = 1
};

class Cell final : public BandCellModel {
 public:
  Cell(const Material& m, Model model, double a, int rows) : R_(rows), dim_(dimension(model)) {
    const BondStiffness s = bond_stiffness(m, model, a, 1.0);
    T_ = s.T;
    V_ = dim_ == 2 ? a * a : a * a * a;
    area_ = dim_ == 2 ? a : a * a;
    // Far-field uniaxial stress: the lateral strain of every row (compatibility along the
    // band) is that of the elastic far field.
    lateral_ = far_field_lateral_strain(m, model, area_);
    for (const auto& d : half_bond_directions(dim_)) {
      const double len = std::sqrt(double(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
      Direction dir;
      const double nx = d[0] / len, ny = d[1] / len, nz = d[2] / len;
      dir.alpha = 0.5 * ny;
      dir.beta = 0.5 * a * len * (nx * nx + nz * nz);
      dir.k = len < 1.1 ? s.k1 : s.k2;
      dir.r = a * len;
      dir.ny2 = ny * ny;
      dir.nlat2 = nx * nx;
      dir.nz2 = nz * nz;
      dir.up = d[1] != 0;
      dirs_.push_back(dir);
    }
    nd_ = static_cast<int>(dirs_.size());
    A1_ = 0;
    B1_ = 0;
    for (const auto& d : dirs_) {
      if (d.up) A1_ += d.alpha;
      B1_ += 2 * d.beta;
    }
    dl_.resize(R_ * nd_);
    S_.resize(R_);
    g_.resize(R_);
    sigma1_.resize(R_);
    diag_.resize(R_);
    upper_.resize(R_);
    fcol_.resize(R_);
    r1_.resize(R_);
    r2_.resize(R_);
    cprime_.resize(R_);
  }

  int rows() const override { return R_; }
  double area() const override { return area_; }

  // Equilibrium for the damage D with the gap of the band (between rows band and band+1)
  // held at w: fills the gaps, dl, S, the force F and the Rankine stress of every particle.
  void solve(const Eigen::VectorXd& D, int band, double w) override {
    // dW/dg_p = F for every p, eps = lateral_ F. The stiffness of the gaps is cyclic
    // tridiagonal (a gap couples to its neighbours through the rows' non-local sums); with
    // the band's gap held at w, the other R-1 gaps form an open chain, tridiagonal and
    // symmetric positive definite, bordered by the column of F and the band's own row. Two
    // Thomas sweeps (right-hand sides: the load of the held gap, and F's column) and the
    // band's row give F, then the gaps: O(R) instead of a dense LU of the bordered system,
    // whose unknown F keeps it regular as the band's stiffness vanishes.
    diag_.setZero();
    upper_.setZero();
    fcol_.setZero();
    for (int p = 0; p < R_; ++p) {
      const int above = (p + 1) % R_, below = (p + R_ - 1) % R_;
      for (int j = 0; j < nd_; ++j) {
        const Direction& d = dirs_[j];
        if (!d.up) continue;
        const double kd = d.k * (1 - 0.5 * (D[p] + D[above]));
        diag_[p] += 2 * kd * d.alpha * d.alpha;
        fcol_[p] += 2 * kd * d.alpha * d.beta * lateral_;
      }
      // S_p = A1 (g_p + g_{p-1}) + B1 eps enters dW/dg_p and dW/dg_{p-1}: upper_[q] is the
      // coupling of gaps q and q+1 (mod R).
      const double c = T_ * (1 - D[p]);
      diag_[p] += c * A1_ * A1_;
      diag_[below] += c * A1_ * A1_;
      upper_[below] += c * A1_ * A1_;
      fcol_[p] += c * A1_ * B1_ * lateral_;
      fcol_[below] += c * A1_ * B1_ * lateral_;
    }
    for (int p = 0; p < R_; ++p) fcol_[p] -= 1.0;  // ... = F
    // The chain k = 0 .. R-2 holds the gaps band+1+k (mod R).
    const int n = R_ - 1;
    auto gap = [&](int k) { return (band + 1 + k) % R_; };
    for (int k = 0; k < n; ++k) {
      const int q = gap(k);
      r1_[k] = 0.0;
      r2_[k] = fcol_[q];
    }
    r1_[0] -= upper_[band] * w;          // gap band+1 couples to the held gap below it
    r1_[n - 1] -= upper_[gap(n - 1)] * w;  // gap band-1 couples to it above
    // Forward elimination (no pivoting: the chain's matrix is SPD), then back substitution.
    double prev_c = 0.0;
    for (int k = 0; k < n; ++k) {
      const double off_below = k > 0 ? upper_[gap(k - 1)] : 0.0;
      const double m = diag_[gap(k)] - off_below * prev_c;
      const double up = k + 1 < n ? upper_[gap(k)] : 0.0;
      cprime_[k] = up / m;
      r1_[k] = (r1_[k] - off_below * (k > 0 ? r1_[k - 1] : 0.0)) / m;
      r2_[k] = (r2_[k] - off_below * (k > 0 ? r2_[k - 1] : 0.0)) / m;
      prev_c = cprime_[k];
    }
    for (int k = n - 2; k >= 0; --k) {
      r1_[k] -= cprime_[k] * r1_[k + 1];
      r2_[k] -= cprime_[k] * r2_[k + 1];
    }
    // The band's row: couplings to gaps band+1 (k = 0) and band-1 (k = n-1).
    const double a_up = upper_[band], a_down = upper_[gap(n - 1)];
    F_ = (-diag_[band] * w - a_up * r1_[0] - a_down * r1_[n - 1]) /
         (fcol_[band] - a_up * r2_[0] - a_down * r2_[n - 1]);
    g_[band] = w;
    for (int k = 0; k < n; ++k) g_[gap(k)] = r1_[k] - F_ * r2_[k];
    const double eps = lateral_ * F_;
    for (int p = 0; p < R_; ++p)
      for (int j = 0; j < nd_; ++j)
        dl_[p * nd_ + j] = (dirs_[j].up ? dirs_[j].alpha * g_[p] : 0.0) + dirs_[j].beta * eps;
    for (int p = 0; p < R_; ++p) {
      const int below = (p + R_ - 1) % R_;
      double s = 0;
      for (int j = 0; j < nd_; ++j)
        s += dirs_[j].up ? dl_[p * nd_ + j] + dl_[below * nd_ + j] : 2 * dl_[p * nd_ + j];
      S_[p] = s;
    }
    // Eq. 18 with the undamaged bond forces -f0 = k dl + T/2 (S_I + S_J); the shear
    // components vanish by symmetry, so the principal values are the normal components.
    for (int p = 0; p < R_; ++p) {
      const int above = (p + 1) % R_, below = (p + R_ - 1) % R_;
      double sx = 0, sy = 0, sz = 0;
      auto bond = [&](const Direction& d, double dl, double S_other, double count) {
        const double f = count * 0.5 * d.r * (d.k * dl + 0.5 * T_ * (S_[p] + S_other));
        sx += f * d.nlat2;
        sy += f * d.ny2;
        sz += f * d.nz2;
      };
      for (int j = 0; j < nd_; ++j) {
        const Direction& d = dirs_[j];
        if (d.up) {
          bond(d, dl_[p * nd_ + j], S_[above], 1);
          bond(d, dl_[below * nd_ + j], S_[below], 1);
        } else {
          bond(d, dl_[p * nd_ + j], S_[p], 2);
        }
      }
      sigma1_[p] = std::max({0.0, sx, sy, dim_ == 3 ? sz : 0.0}) / V_;
    }
  }

  const Eigen::VectorXd& sigma1() const override { return sigma1_; }
  const Eigen::VectorXd& elongations() const override { return dl_; }
  const Eigen::VectorXd& nonlocal_sums() const override { return S_; }

  // sum_b k_b dl_b^2 dD_b + T/2 sum_I S_I^2 dD_I for the current state and a damage change.
  using BandCellModel::dissipation_rate;
  double dissipation_rate(const Eigen::VectorXd& dD, const Eigen::VectorXd& dl,
                          const Eigen::VectorXd& S) const override {
    double e = 0;
    for (int p = 0; p < R_; ++p) {
      const int above = (p + 1) % R_;
      for (int j = 0; j < nd_; ++j) {
        const double dDb = dirs_[j].up ? 0.5 * (dD[p] + dD[above]) : dD[p];
        e += dirs_[j].k * dl[p * nd_ + j] * dl[p * nd_ + j] * dDb;
      }
      e += 0.5 * T_ * S[p] * S[p] * dD[p];
    }
    return e;
  }

 private:
  int R_, dim_, nd_ = 0;
  double T_ = 0, V_ = 0, area_ = 0, lateral_ = 0, A1_ = 0, B1_ = 0, F_ = 0;
  std::vector<Direction> dirs_;
  Eigen::VectorXd dl_, S_, g_, sigma1_;
  // The tridiagonal system of solve(): diagonal, coupling of gaps q and q+1, F's column, and
  // the Thomas sweep's two right-hand sides and modified upper diagonal.
  Eigen::VectorXd diag_, upper_, fcol_, r1_, r2_, cprime_;
};

}  // namespace

BandResult band_dissipation(const Material& m, Model model, double a, double H_S,
                            const BandCell& opt) {
  LPM_REQUIRE(m.can_damage(), "the band cell needs a material with strength and Gf");
  LPM_REQUIRE(std::isfinite(H_S) && H_S > 0, "H_S = ", H_S, " must be > 0");
  LPM_REQUIRE(opt.rows >= 6 && opt.rows % 2 == 0, "band cell rows = ", opt.rows,
              " must be even and >= 6");
  LPM_REQUIRE(opt.path_points >= 20, "band cell path_points must be >= 20");
  LPM_REQUIRE(opt.centred_rows >= 0 && opt.centred_rows <= 2,
              "band cell centred_rows = ", opt.centred_rows, " must be 0, 1 or 2");
  if (oriented(opt)) return follow_band_path(*oriented_band_cell(m, model, a, opt.normal, opt.rows), m, H_S, opt);
  Cell cell(m, model, a, opt.rows);
  return follow_band_path(cell, m, H_S, opt);
}

namespace {
// The band's mirror: row p mirrors row mirror(p) about the gap between the band's two rows,
// about the band's row (BandCell::centred_rows = 1), or not at all (centred_rows = 0).
struct BandMirror {
  int R;
  bool on_row, free_band;
  int operator()(int p) const { return free_band ? p : on_row ? (2 * R - 2 - p) % R : R - 1 - p; }
  // The band is kept symmetric about its centre line: round-off would otherwise let one
  // neighbour row take off and the band grow to one side, a second mode as near neutral as
  // the uniform one (docs/theory.md §5).
  void symmetric(Eigen::VectorXd& v) const {
    for (int p = 0; p < R / 2; ++p) v[p] = v[(*this)(p)] = 0.5 * (v[p] + v[(*this)(p)]);
  }
};

// The band's damage at the path's openings from the peak: half the points uniform in the
// damage, half uniform in -log(1 - D) up to D = 1 - 1e-10 (the exponential tail), in
// increasing order; Eq. 5 maps them to the band's history, and the band's stress grows
// nearly in proportion to its gap.
std::vector<double> band_path_openings(int n) {
  std::vector<double> targets;
  for (int i = 1; i <= n / 2; ++i) targets.push_back(double(i) / (n / 2 + 1));
  const double s_max = -std::log(1e-10);
  for (int i = 1; i <= n / 2; ++i) targets.push_back(1 - std::exp(-s_max * double(i) / (n / 2)));
  std::sort(targets.begin(), targets.end());
  return targets;
}

// One opening of the path at the load w: the histories h (over the strength) that solve
// h = target(sigma1(D(h))), from the step's start h_step, with the scratch of the path.
struct BandStep {
  BandCellModel& cell;
  const DamageLaw& law;
  const Eigen::VectorXd& seed;
  const BandMirror& mirror;
  const std::vector<unsigned char>& may_damage;
  const Eigen::VectorXd& h_step;
  double sU, w;
  int band;
  Eigen::VectorXd &s, &s_try, &h_try, &DD;
  std::vector<int>& active;

  void stress_of(const Eigen::VectorXd& hh, Eigen::VectorXd& ss) {
    for (int p = 0; p < mirror.R; ++p) DD[p] = law.damage(hh[p]);
    cell.solve(DD, band, w);
    ss = cell.sigma1().cwiseProduct(seed) / sU;
    mirror.symmetric(ss);
  }
  // The history a particle takes from its stress: Eq. 5's max over time, held below the
  // strength where the row may not damage yet.
  double target(int p, double sp) const {
    return std::max(h_step[p], may_damage[p] ? sp : std::min(sp, 1.0));
  }
  double residual(const Eigen::VectorXd& hh, const Eigen::VectorXd& ss) const {
    double res = 0;
    for (int p = 0; p < mirror.R; ++p)
      res = std::max(res, std::abs(target(p, ss[p]) - hh[p]) / hh[p]);
    return res;
  }
  // Semi-smooth Newton on the histories: the Newton step on the particles that damage and
  // load (the derivative by differences), or the plain substitution when Newton does not
  // lower the residual. s is the stress of h throughout; returns the iterations taken.
  int converge(Eigen::VectorXd& h, double& res) {
    const int R = mirror.R;
    int it = 0;
    for (; it < 100 && res > 1e-12; ++it) {
      // Newton over mirror pairs (q, mirror(q)), the lower row standing for both (every row
      // for a band free of the mirror).
      active.clear();
      for (int q = 0; q < (mirror.free_band ? R : R / 2); ++q)
        if (may_damage[q] && s[q] > h_step[q] && h[q] > 1.0) active.push_back(q);
      if (!active.empty() && newton(h, res)) continue;
      // Substitution, relaxed when it has not converged quickly (it can cycle where the
      // stress falls steeply with the history, right after the peak of a brittle law).
      const double relax = it < 20 ? 1.0 : it < 50 ? 0.5 : 0.2;
      for (int p = 0; p < R; ++p) h[p] += relax * (target(p, s[p]) - h[p]);
      mirror.symmetric(h);
      stress_of(h, s);
      res = residual(h, s);
    }
    return it;
  }
  // The Newton step on `active`; taken (true) when it lowers the residual.
  bool newton(Eigen::VectorXd& h, double& res) {
    const int R = mirror.R;
    const int na = static_cast<int>(active.size());
    Eigen::MatrixXd J = Eigen::MatrixXd::Identity(na, na);
    Eigen::VectorXd r(na);
    for (int i = 0; i < na; ++i) r[i] = s[active[i]] - h[active[i]];
    for (int jq = 0; jq < na; ++jq) {
      const int q = active[jq];
      h_try = h;
      const double dh = 1e-7 * h[q];
      h_try[q] += dh;
      if (mirror(q) != q) h_try[mirror(q)] += dh;
      stress_of(h_try, s_try);
      for (int i = 0; i < na; ++i) J(i, jq) -= (s_try[active[i]] - s[active[i]]) / dh;
    }
    const Eigen::VectorXd step = J.partialPivLu().solve(r);
    for (int p = 0; p < R; ++p) h_try[p] = target(p, s[p]);
    for (int i = 0; i < na; ++i) {
      const int q = active[i];
      h_try[q] = h_try[mirror(q)] = std::max(h_step[q], h[q] + step[i]);
    }
    stress_of(h_try, s_try);
    const double res_try = residual(h_try, s_try);
    if (!(res_try < res)) return false;
    h = h_try;
    s = s_try;
    res = res_try;
    return true;
  }
};
}  // namespace

BandResult follow_band_path(BandCellModel& cell, const Material& m, double H_S, const BandCell& opt) {
  const double sU = *m.strength;
  // Eq. 5 in the history over the strength, x = sigma_t / sigma_U.
  const DamageLaw law = DamageLaw::with_H_S(1.0, H_S);
  const int R = cell.rows(), band = R / 2 - 1;
  // The band's two rows are weaker by 1e-9, so that the band forms there and nowhere else.
  Eigen::VectorXd seed = Eigen::VectorXd::Ones(R);
  // A band on one row (BandCell::centred_rows = 1) has only that row seeded; its mirror is
  // about the row, p -> R - 2 - p (mod R), instead of about the gap, p -> R - 1 - p.
  // A band free of the mirror (centred_rows = 0) has both rows seeded unequally, and each row
  // is its own mirror.
  const bool on_row = opt.centred_rows == 1;
  const bool free_band = opt.centred_rows == 0;
  const int second = on_row ? band : band + 1;
  const BandMirror mirror{R, on_row, free_band};
  seed[band] = seed[second] = 1 + 1e-9;
  if (free_band) seed[second] = 1 + 0.5e-9;

  // The peak: undamaged, the band rows reach the strength.
  Eigen::VectorXd D = Eigen::VectorXd::Zero(R), Dprev = D, dD(R);
  cell.solve(D, band, 1.0);
  const double w_peak = sU / (cell.sigma1()[band] * seed[band]);
  Eigen::VectorXd h = (cell.sigma1() * w_peak).cwiseProduct(seed) / sU;  // histories / sigma_U
  Eigen::VectorXd h_step = h;

  std::vector<double> targets = band_path_openings(opt.path_points);

  BandResult out;
  cell.solve(D, band, w_peak);
  Eigen::VectorXd dl_prev = cell.elongations(), S_prev = cell.nonlocal_sums();
  Eigen::VectorXd s(R), s_try(R), h_try(R), DD(R);
  std::vector<unsigned char> may_damage(R);
  std::vector<int> active;
  // A step whose histories do not converge is halved (up to twice) and taken again. The
  // halvings are counted over the whole path too: a step that fails at every size would
  // otherwise be halved towards the last opening without end (each accepted quarter leaves
  // the rest of the step to be halved again), so past kBandHalvings every step is taken as
  // it converges, and worst_residual reports it.
  std::reverse(targets.begin(), targets.end());
  double D_done = 0.0;
  int halvings = 0;
  while (!targets.empty()) {
    check_interrupt("the band cell's path (regularization = 'energy')");
    const double Dt = targets.back();
    const double w = w_peak * law.history_for(Dt);
    // Damage spreads from the band row by row: a row may start to damage only beside a row
    // that has. This keeps the path on the localised branch; the uniform branch, every row
    // softening together, is an equilibrium too, and near it when the softening is slow.
    for (int p = 0; p < R; ++p)
      may_damage[p] = h_step[p] > 1 || h_step[(p + 1) % R] > 1 || h_step[(p + R - 1) % R] > 1 ||
                      p == band || p == second;
    // Start from the band's history at its target: close to the solution, whose band stress
    // grows nearly in proportion to the gap.
    const double x_target = law.history_for(Dt);
    h[band] = std::max(h[band], x_target);
    h[second] = std::max(h[second], x_target);
    BandStep step{cell, law,  seed, mirror, may_damage, h_step, sU,
                  w,    band, s,    s_try,  h_try,      DD,     active};
    step.stress_of(h, s);
    double res = step.residual(h, s);
    const int it = step.converge(h, res);
    out.max_newton = std::max(out.max_newton, it);
    if (res > 1e-9 && halvings < 2 && out.halved < kBandHalvings) {
      ++out.halved;
      h = h_step;
      targets.push_back(0.5 * (D_done + Dt));
      ++halvings;
      continue;
    }
    targets.pop_back();
    D_done = Dt;
    halvings = 0;
    out.worst_residual = std::max(out.worst_residual, res);
    out.converged = out.worst_residual <= 1e-2;
    for (int p = 0; p < R; ++p)
      if (!may_damage[p]) out.held = std::max(out.held, s[p] - 1.0);
    for (int p = 0; p < R; ++p) D[p] = law.damage(h[p]);
    cell.solve(D, band, w);
    h_step = h;
    dD = D - Dprev;
    // Trapezoid in D: the quadratic forms at both ends of the step times its damage change.
    out.dissipation += 0.5 * (cell.dissipation_rate(dD) + cell.dissipation_rate(dD, dl_prev, S_prev));
    dl_prev = cell.elongations();
    S_prev = cell.nonlocal_sums();
    Dprev = D;
    // Damage has reached the rows farthest from the band: the verdict below is "not
    // localised" whatever the rest of the path does (D only grows), and that rest, every row
    // softening, is where the path is slowest (steps that take every iteration and are
    // halved; docs/theory.md §5). The dissipation is then the path's so far.
    if (D[0] >= 1e-3 || D[R - 1] >= 1e-3) break;
  }
  // The band spread to the rows farthest from it: the cell is too short for it, or the
  // softening too slow for the damage to localise.
  out.localised = D[0] < 1e-3 && D[R - 1] < 1e-3 && std::isfinite(out.dissipation);
  out.dissipation /= cell.area();
  out.ratio = out.dissipation / *m.fracture_energy;
  out.band_rows = D.sum();
  out.damage.assign(D.data(), D.data() + R);
  return out;
}

namespace {
// What to do when the band cell cannot be followed (docs/theory.md §5, "Supported inputs").
std::string band_cell_advice(const Material& m, Model model, double a) {
  const double lch = DamageLaw::max_length(*m.strength, *m.fracture_energy, m.E);
  return detail::concat(to_string(model), ", nu = ", m.nu, ", l_ch / Dp = ", lch / a,
                        "; supported: ", describe_band_cell_range(model),
                        ", docs/theory.md §5). Give H_S= or lstar= explicitly, or use "
                        "regularization = 'paper'");
}
}  // namespace

double energy_consistent_H_S(const Material& m, Model model, double a, const BandCell& cell) {
  LPM_REQUIRE(m.can_damage(), "the energy-consistent regularisation needs strength and Gf");
  validate_band_cell(m, model, a);
  const double sU = *m.strength, Gf = *m.fracture_energy, E = m.E;
  const double lch = DamageLaw::max_length(sU, Gf, E);
  // A band wider than the cell is computed again in a cell twice as tall.
  // The band widens with l_ch / Dp (about 2 rows at 5, 4 at 76, 6 at 160): the cell starts
  // at 16 rows, 32 past l_ch / Dp = 50, 64 past 200.
  BandCell first = cell;
  const double slender = lch / a;
  if (slender > 50) first.rows = std::max(first.rows, 32);
  if (slender > 200) first.rows = std::max(first.rows, 64);
  auto evaluate = [&](double H) {
    BandCell c = first;
    for (;;) {
      const BandResult r = band_dissipation(m, model, a, H, c);
      if (r.localised || c.rows >= 2 * first.rows) return r;
      c.rows *= 2;
    }
  };
  // The root of g(x) = log(ratio) in x = log H_S: nearly linear (the dissipation falls
  // about as a power of H_S), so that regula falsi lands close in a few evaluations. A band
  // that does not localise in the cell counts as too tough (ratio 2).
  double last_H = std::nan("");
  BandResult last;
  auto g = [&](double H) {
    check_interrupt("the band cell's calibration of H_S (regularization = 'energy')");
    last = evaluate(H);
    last_H = H;
    LPM_REQUIRE(std::isfinite(last.ratio), "the band cell's dissipation at H_S = ", H,
                " is not finite (", band_cell_advice(m, model, a));
    return last.localised ? std::log(last.ratio) : std::log(2.0);
  };
  double lo = H_S_from_lstar(sU, Gf, E, std::min(2 * a, 0.5 * lch));
  double glo = g(lo);
  // Slower softening dissipates more; 4^20 times slower than the start and still below G_f
  // is a cell that does not behave as a band.
  for (int quarter = 0; glo < 0; ++quarter) {
    LPM_REQUIRE(quarter < 20, "the energy-consistent regularisation found no H_S: even H_S = ",
                lo, " dissipates only ", std::exp(glo), " Gf in the band cell (",
                band_cell_advice(m, model, a));
    glo = g(lo *= 0.25);
  }
  // A nearly instantaneous drop (H_S = H_max) dissipates the least a band can; when even
  // that is more than G_f, nothing fits.
  const double H_max = 1e3;
  double hi = lo, ghi = glo;
  while (ghi > 0) {
    LPM_REQUIRE(hi < H_max, "the material's characteristic length l_ch = 2 Gf E / strength^2 = ",
                lch, " m is too small for the lattice spacing Dp = ", a,
                " m: even a brittle drop of the stress dissipates ", std::exp(ghi),
                " Gf per unit crack area on this lattice (docs/theory.md §5). Refine Dp (below about ",
                a / std::exp(ghi), " m) or use a tougher material");
    ghi = g(hi = std::min(4 * hi, H_max));
  }
  double llo = std::log(lo), lhi = std::log(hi), root = 0.5 * (llo + lhi);
  int kept = 0;  // which end the last step kept: -1 lo, +1 hi
  for (int it = 0; it < 100 && lhi - llo > 1e-12; ++it) {
    // Regula falsi, Illinois: an end kept twice in a row has its value halved, so that
    // both ends move and the bracket closes superlinearly.
    root = (llo * ghi - lhi * glo) / (ghi - glo);
    const double gm = g(std::exp(root));
    if (std::abs(gm) < 1e-7) break;
    if ((gm > 0) == (glo > 0)) {
      llo = root;
      glo = gm;
      if (kept == +1) ghi *= 0.5;
      kept = +1;
    } else {
      lhi = root;
      ghi = gm;
      if (kept == -1) glo *= 0.5;
      kept = -1;
    }
  }
  const double H_S = std::exp(root);
  const BandResult r = H_S == last_H ? last : evaluate(H_S);
  LPM_REQUIRE(r.localised && r.converged && std::abs(r.ratio - 1) < 1e-4,
              "the energy-consistent regularisation found no H_S for this material and spacing "
              "(Dp = ", a, " m, l_ch = ", lch, " m): at H_S = ", H_S, " the band cell dissipates ",
              r.ratio, " Gf (localised: ", r.localised ? "yes" : "no", "; worst history residual ",
              r.worst_residual, "; ", band_cell_advice(m, model, a));
  return H_S;
}

}  // namespace lpm
