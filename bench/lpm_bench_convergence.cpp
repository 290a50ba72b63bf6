// lpm_bench_convergence: run time against error for an elastic problem with a closed form.
//
// The fundamental longitudinal mode of a free-free 1D-strain column: a 2D plane-stress steel
// block L x W (nu = 0.3, so the non-local term is active), every particle's y velocity held
// at 0, started from u_x = A cos(pi x / L) at rest. In the continuum this mode has frequency
// f = c_l / (2 L), c_l = sqrt(E / (rho (1 - nu^2))) (plane-stress longitudinal speed, the
// model's c). The frequency is measured from the zero crossings of the mean x displacement
// of the left end column (linear interpolation between steps) over --periods periods.
// Lattice dispersion, the free lateral rows and the time step make the error, which shrinks
// as Dp -> 0 and dt -> 0.
//
//   lpm_bench_convergence [--cells 20,40,80,160] [--safety 0.2,0.5,0.8,0.95] [--aspect 1]
//                         [--periods 4] [--threads 1] [--reps 3]
// One JSON line per (cells, safety): error, run time (median of --reps), particles, steps.
#include <cstdio>

#include "bench/common.hpp"

using namespace lpm;
using namespace lpm::bench;

namespace {

struct Result {
  double frequency = 0, seconds = 0;
  Index particles = 0, steps = 0;
  double dt = 0;
  int crossings = 0;
};

Result run(int nx, double safety, double aspect, int periods) {
  const double L = 0.1, a = L / nx;
  const int ny = std::max(1, static_cast<int>(std::lround(nx * aspect)));
  Material m = steel(false);
  Lattice lattice(2, a, {0, 0, L, ny * a});
  const SetId all = lattice.add_set([](const double*) { return true; });
  const SetId left = lattice.add_set([&](const double* x) { return x[0] < a; });
  Body body(std::move(lattice), m, Model::PlaneStress, 1e-3);
  body.fix(all, 1);  // 1D strain: no lateral motion anywhere
  SimulationOptions opt;
  opt.damage = false;
  opt.dt_safety = safety;
  Simulation sim(std::move(body), opt);
  const double c = wave_speeds(m, Model::PlaneStress).longitudinal;
  const double f_exact = c / (2 * L);
  const Vec& X = sim.body().lattice().reference_position();
  Vec u = Vec::Zero(sim.operators().dofs);
  const double A = 1e-6;
  for (Index p = 0; p < sim.particles(); ++p) u[2 * p] = A * std::cos(M_PI * X[2 * p] / L);
  sim.set_displacement(u);
  const auto& members = sim.body().lattice().set(left);
  auto end_u = [&] {
    double s = 0;
    for (Index p : members) s += sim.displacement()[2 * p];
    return s / members.size();
  };
  const Index steps = static_cast<Index>(std::ceil((periods + 0.5) / f_exact / sim.dt()));
  std::vector<double> crossings;
  double prev = end_u(), t_prev = 0;
  const double t0 = now();
  for (Index s = 0; s < steps; ++s) {
    sim.step(1);
    const double cur = end_u(), t = sim.time();
    if ((prev > 0) != (cur > 0)) crossings.push_back(t_prev + (t - t_prev) * prev / (prev - cur));
    prev = cur;
    t_prev = t;
  }
  Result r;
  r.seconds = now() - t0;
  r.particles = sim.particles();
  r.steps = steps;
  r.dt = sim.dt();
  r.crossings = static_cast<int>(crossings.size());
  // Zero crossings are half a period apart: a least-squares line through t_k = t_0 + k T/2.
  const int n = r.crossings;
  if (n >= 2) {
    double sk = 0, st = 0, skk = 0, skt = 0;
    for (int k = 0; k < n; ++k) {
      sk += k, st += crossings[k], skk += double(k) * k, skt += k * crossings[k];
    }
    const double slope = (n * skt - sk * st) / (n * skk - sk * sk);
    r.frequency = 1.0 / (2 * slope);
  }
  return r;
}

std::vector<double> list(const std::string& s) {
  std::vector<double> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::stod(item));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<double> cells{20, 40, 80, 160}, safety{0.2, 0.5, 0.8, 0.95};
    double aspect = 1.0;
    int periods = 4, threads = 1, reps = 3;
    for (int i = 1; i < argc; ++i) {
      const std::string k = argv[i];
      if (i + 1 >= argc) throw Error("missing value after " + k);
      const std::string v = argv[++i];
      if (k == "--cells") cells = list(v);
      else if (k == "--safety") safety = list(v);
      else if (k == "--aspect") aspect = std::stod(v);
      else if (k == "--periods") periods = std::stoi(v);
      else if (k == "--threads") threads = std::stoi(v);
      else if (k == "--reps") reps = std::stoi(v);
      else throw Error("unknown option " + k);
    }
    set_threads(threads);
    const Material m = steel(false);
    const double c = wave_speeds(m, Model::PlaneStress).longitudinal, L = 0.1;
    for (double nx : cells) {
      for (double s : safety) {
        std::vector<double> times;
        Result r;
        for (int k = 0; k < reps; ++k) {
          r = run(static_cast<int>(nx), s, aspect, periods);
          times.push_back(r.seconds);
        }
        const double f_exact = c / (2 * L);
        Json()("kind", "convergence")("problem", "free-free 1D-strain column, plane stress, nu=0.3")(
            "cells", static_cast<int>(nx))("aspect", aspect)("dt_safety", s)("Dp", L / nx)(
            "particles", static_cast<long long>(r.particles))("steps", static_cast<long long>(r.steps))("dt", r.dt)(
            "threads", threads)("crossings", r.crossings)("f_measured", r.frequency)("f_exact", f_exact)(
            "rel_error", r.frequency / f_exact - 1)("seconds", median(times))("seconds_reps", times)
            .print();
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lpm_bench_convergence: %s\n", e.what());
    return 1;
  }
  return 0;
}
