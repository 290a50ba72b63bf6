#include "engine/model/h_s_table.hpp"

#include <algorithm>
#include <cmath>

#include "engine/core/interrupt.hpp"
#include "engine/model/h_s_cache.hpp"

namespace lpm {

int HSTable::default_nodes(double lch_min, double lch_max) {
  if (!(lch_max > lch_min * (1 + 1e-12))) return 1;
  // log H_S is smooth in log l_ch: Chebyshev interpolation converges geometrically, and
  // 5 nodes per factor e^1 of range keep it below 1e-4 (the test's measure).
  const double span = std::log(lch_max / lch_min);
  return std::clamp(3 + static_cast<int>(std::ceil(3 * span)), 3, 16);
}

HSTable::HSTable(const Material& nominal, Model model, double spacing, double lch_min,
                 double lch_max, bool oriented, int nodes)
    : dim_(dimension(model)), oriented_(oriented) {
  LPM_REQUIRE(lch_min > 0 && lch_max >= lch_min && std::isfinite(lch_max),
              "H_S table: l_ch range [", lch_min, ", ", lch_max, "] m is not a range");
  const int n = nodes > 0 ? nodes : default_nodes(lch_min, lch_max);
  const double a = std::log(lch_min), b = std::log(lch_max);
  for (int k = 0; k < n; ++k) {
    // Chebyshev-Lobatto points and their barycentric weights (-1)^k, halved at the ends.
    const double x = n == 1 ? a : 0.5 * (a + b) + 0.5 * (b - a) * std::cos(M_PI * k / (n - 1));
    x_.push_back(x);
    w_.push_back((k % 2 ? -1.0 : 1.0) * (k == 0 || k == n - 1 ? 0.5 : 1.0));
    const double lch = std::exp(x);
    Material m = nominal;
    // The same l_ch from the strength at the nominal G_f and E: H_S depends on l_ch / Dp.
    m.strength = std::sqrt(2 * *nominal.fracture_energy * nominal.E / lch);
    try {
      if (oriented) {
        const OrientedH_S o = cached_oriented_H_S(m, model, spacing);
        axis_value_.push_back(o.axis);
        diagonal_value_.push_back(o.diagonal);
        face_value_.push_back(dim_ == 3 ? o.face : o.axis);
        if (!o.fallback.empty() && fallback_.find(o.fallback) == std::string::npos)
          fallback_ += (fallback_.empty() ? "" : "; ") + o.fallback;
      } else {
        axis_value_.push_back(cached_energy_H_S(m, model, spacing));
      }
    } catch (const Interrupted&) {
      throw;
    } catch (const Error& e) {
      throw Error(detail::concat("the particles' l_ch = 2 G_f E / strength^2 span [", lch_min, ", ",
                                 lch_max, "] m; at l_ch = ", lch, " m (l_ch / Dp = ", lch / spacing,
                                 "): ", e.what()));
    }
  }
  for (auto [values, logs] : {std::pair{&axis_value_, &axis_}, std::pair{&face_value_, &face_},
                              std::pair{&diagonal_value_, &diagonal_}})
    for (double v : *values) logs->push_back(std::log(v));
}

double HSTable::interpolate(const std::vector<double>& logs, double lch) const {
  // At a node, the band cell's value itself (not exp of its log): a field of zero CoV gives
  // the uniform material's H_S to the bit.
  const std::vector<double>& at_nodes = &logs == &axis_   ? axis_value_
                                        : &logs == &face_ ? face_value_
                                                          : diagonal_value_;
  if (x_.size() == 1) return at_nodes[0];
  const double x = std::log(lch);
  double num = 0, den = 0;
  for (std::size_t k = 0; k < x_.size(); ++k) {
    const double d = x - x_[k];
    if (d == 0) return at_nodes[k];
    const double t = w_[k] / d;
    num += t * logs[k];
    den += t;
  }
  return std::exp(num / den);
}

double HSTable::axis(double lch) const { return interpolate(axis_, lch); }

namespace {
OrientedH_S at(int dim, double axis, double face, double diagonal) {
  OrientedH_S o;
  o.dim = dim;
  o.axis = axis;
  o.diagonal = diagonal;
  o.face = dim == 3 ? face : 0.0;
  return o;
}
}  // namespace

OrientedH_S HSTable::oriented(double lch) const {
  LPM_ASSERT(oriented_);
  OrientedH_S o =
      at(dim_, interpolate(axis_, lch), interpolate(face_, lch), interpolate(diagonal_, lch));
  o.fallback = fallback_;
  return o;
}

double HSTable::H_S(double lch, const double* n) const {
  LPM_ASSERT(oriented_);
  return at(dim_, interpolate(axis_, lch), interpolate(face_, lch), interpolate(diagonal_, lch))(n);
}

}  // namespace lpm
