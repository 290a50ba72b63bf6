#include "engine/model/h_s_table.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

#include "engine/core/interrupt.hpp"
#include "engine/core/parallel.hpp"
#include "engine/model/h_s_cache.hpp"

namespace lpm {

int HSTable::default_nodes(double lch_min, double lch_max) {
  if (!(lch_max > lch_min * (1 + 1e-12))) return 1;
  // log H_S is smooth in log l_ch, but each band cell's value carries its path's error (about
  // 1e-4, docs/theory.md §5): past 3 + 1.5 nodes per factor e of range the table's error is
  // that noise, not the interpolation's (tests/engine/model/test_h_s_table.cpp).
  const double span = std::log(lch_max / lch_min);
  return std::clamp(3 + static_cast<int>(std::ceil(1.5 * span)), 3, 12);
}

void HSTable::Nodes::place(int n, double a, double b) {
  for (int k = 0; k < n; ++k) {
    // Chebyshev-Lobatto points and their barycentric weights (-1)^k, halved at the ends.
    x.push_back(n == 1 ? a : 0.5 * (a + b) + 0.5 * (b - a) * std::cos(M_PI * k / (n - 1)));
    w.push_back((k % 2 ? -1.0 : 1.0) * (k == 0 || k == n - 1 ? 0.5 : 1.0));
  }
}

double HSTable::Nodes::interpolate(const std::vector<double>& values,
                                   const std::vector<double>& logs, double lch) const {
  // At a node, the band cell's value itself (not exp of its log): a field of zero CoV gives
  // the uniform material's H_S to the bit.
  if (x.size() == 1) return values[0];
  const double at = std::log(lch);
  double num = 0, den = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    const double d = at - x[k];
    if (d == 0) return values[k];
    const double t = w[k] / d;
    num += t * logs[k];
    den += t;
  }
  return std::exp(num / den);
}

HSTable::HSTable(const Material& nominal, Model model, double spacing, double lch_min,
                 double lch_max, bool oriented, int nodes)
    : dim_(dimension(model)), oriented_(oriented) {
  LPM_REQUIRE(lch_min > 0 && lch_max >= lch_min && std::isfinite(lch_max),
              "H_S table: l_ch range [", lch_min, ", ", lch_max, "] m is not a range");
  const int n = nodes > 0 ? nodes : default_nodes(lch_min, lch_max);
  nodes_.place(n, std::log(lch_min), std::log(lch_max));
  axis_value_.assign(n, 0.0);
  face_value_.assign(oriented ? n : 0, 0.0);
  diagonal_value_.assign(oriented ? n : 0, 0.0);
  std::vector<std::string> fallbacks(n);
  // The nodes' band cells are independent: solved on the threads the engine may use, each
  // node's values in its own slot, so the table is the same on any number of threads.
  std::atomic<int> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    for (int k = next++; k < n; k = next++) {
      const double lch = std::exp(nodes_.x[k]);
      Material m = nominal;
      // The same l_ch from the strength at the nominal G_f and E: H_S depends on l_ch / Dp.
      m.strength = std::sqrt(2 * *nominal.fracture_energy * nominal.E / lch);
      try {
        if (oriented) {
          const OrientedH_S o = cached_oriented_H_S(m, model, spacing);
          axis_value_[k] = o.axis;  // cached_energy_H_S's value at this l_ch
          diagonal_value_[k] = o.diagonal;
          face_value_[k] = dim_ == 3 ? o.face : o.diagonal;
          fallbacks[k] = o.fallback;
        } else {
          axis_value_[k] = cached_energy_H_S(m, model, spacing);
        }
      } catch (const Interrupted&) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = n;
      } catch (const Error& e) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure)
          failure = std::make_exception_ptr(Error(detail::concat(
              "the particles' l_ch = 2 G_f E / strength^2 span [", lch_min, ", ", lch_max,
              "] m; at l_ch = ", lch, " m (l_ch / Dp = ", lch / spacing, "): ", e.what())));
        next = n;
      }
    }
  };
  const int workers = std::max(1, std::min(n, available_threads()));
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  for (const std::string& f : fallbacks)
    if (!f.empty() && fallback_.find(f) == std::string::npos)
      fallback_ += (fallback_.empty() ? "" : "; ") + f;
  for (auto [values, logs] : {std::pair{&axis_value_, &axis_}, std::pair{&face_value_, &face_},
                              std::pair{&diagonal_value_, &diagonal_}})
    for (double v : *values) logs->push_back(std::log(v));
}

double HSTable::axis(double lch) const { return nodes_.interpolate(axis_value_, axis_, lch); }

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
  OrientedH_S o = at(dim_, axis(lch), nodes_.interpolate(face_value_, face_, lch),
                     nodes_.interpolate(diagonal_value_, diagonal_, lch));
  o.fallback = fallback_;
  return o;
}

double HSTable::H_S(double lch, const double* n) const {
  LPM_ASSERT(oriented_);
  return at(dim_, axis(lch), nodes_.interpolate(face_value_, face_, lch),
            nodes_.interpolate(diagonal_value_, diagonal_, lch))(n);
}

}  // namespace lpm
