// The energy-consistent H_S over a range of l_ch (docs/theory.md §10): a body whose strength
// or G_f varies by particle needs each particle's H_S, and the band cell's value depends on the
// material through l_ch / Dp alone (for one model and nu). So the cell is solved at a few
// Chebyshev nodes in log l_ch and log H_S is interpolated between them.
#pragma once
#include <vector>

#include "engine/model/band_cell.hpp"
#include "engine/model/material.hpp"

namespace lpm {

class HSTable {
 public:
  // The nominal material (its strength and G_f set the other constants' use only through
  // l_ch), over [lch_min, lch_max] (m). oriented: "isotropic"'s axis, (110) and diagonal
  // values; otherwise the axis value alone. Throws lpm::Error where a node's l_ch has no H_S,
  // naming it.
  HSTable(const Material& nominal, Model model, double spacing, double lch_min, double lch_max,
          bool oriented, int nodes = 0);
  // The number of nodes by default for a range: the interpolation's error is measured in
  // tests/engine/model/test_h_s_table.cpp. The oriented values ("isotropic"'s diagonal and
  // (110)) take the same nodes: with half as many the diagonal's error was 1.9e-3 against
  // 1.3e-4 (branching concrete, a factor 4 of l_ch), for a set-up of 10^6 3D particles of
  // 3.1 s against 3.7 s.
  static int default_nodes(double lch_min, double lch_max);

  double axis(double lch) const;
  OrientedH_S oriented(double lch) const;
  // "isotropic"'s H_S of a particle of l_ch whose crack normal is n (OrientedH_S's rule);
  // allocates nothing (a step calls it at a particle's onset).
  double H_S(double lch, const double* n) const;
  int nodes() const { return static_cast<int>(nodes_.x.size()); }
  const std::string& fallback() const { return fallback_; }

 private:
  // Chebyshev-Lobatto nodes in log l_ch with their barycentric weights, and per node the
  // values interpolated (H_S, and their logs).
  struct Nodes {
    std::vector<double> x, w;
    void place(int n, double a, double b);
    double interpolate(const std::vector<double>& values, const std::vector<double>& logs,
                       double lch) const;
  };
  Nodes nodes_;
  std::vector<double> axis_, face_, diagonal_;  // log H_S at the nodes
  std::vector<double> axis_value_, face_value_, diagonal_value_;  // H_S at the nodes
  int dim_ = 2;
  bool oriented_ = false;
  std::string fallback_;
};

}  // namespace lpm
