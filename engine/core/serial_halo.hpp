// The exchange of a run that holds the whole body (halo.hpp): every particle is owned,
// there are no ghosts, and each collective is the identity. Simulation steps through it
// where a distributed run exchanges or sums, so that one path serves both.
#pragma once
#include "engine/core/halo.hpp"

namespace lpm {

class SerialHalo final : public Halo {
 public:
  explicit SerialHalo(Index particles = 0) : n_(particles) {}
  Index owned_begin() const override { return 0; }
  Index owned_end() const override { return n_; }
  Index local_count() const override { return n_; }
  Index global_index(Index local) const override { return local; }
  void update_ghosts(double*, int) const override {}
  void sum(double*, int) const override {}
  double max(double x) const override { return x; }
  void max_location(double&, Index&, double*, int) const override {}
  std::vector<double> all_gather(const double* owned, int width) const override;
  std::vector<double> gather_on_root(const double* owned, int width) const override {
    return all_gather(owned, width);
  }
  Index global_count() const override { return n_; }
  std::vector<double> gather_per_process(const double* values, int n) const override;
  int rank() const override { return 0; }
  int size() const override { return 1; }

 private:
  Index n_;
};

}  // namespace lpm
