// Shared pieces of the benchmark programs: scenes, timing, the bytes-per-step model of the
// operator chain, and JSON-lines output. Benchmarks measure speed; correctness lives in tests/.
#pragma once
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "engine/core/parallel.hpp"
#include "engine/dynamics/simulation.hpp"

namespace lpm::bench {

// ---- output -----------------------------------------------------------------------------

// One JSON object per line; keys in insertion order. Numbers with 6 significant digits.
class Json {
 public:
  Json& operator()(const std::string& key, const std::string& value) {
    add(key, "\"" + escape(value) + "\"");
    return *this;
  }
  Json& operator()(const std::string& key, const char* value) { return (*this)(key, std::string(value)); }
  Json& operator()(const std::string& key, double value) {
    if (!std::isfinite(value)) {
      add(key, "null");
      return *this;
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", value);
    add(key, buf);
    return *this;
  }
  Json& operator()(const std::string& key, int value) { return (*this)(key, static_cast<long long>(value)); }
  Json& operator()(const std::string& key, long value) { return (*this)(key, static_cast<long long>(value)); }
  Json& operator()(const std::string& key, long long value) {
    add(key, std::to_string(value));
    return *this;
  }
  Json& operator()(const std::string& key, bool value) {
    add(key, value ? "true" : "false");
    return *this;
  }
  Json& operator()(const std::string& key, const std::vector<double>& values) {
    std::string s = "[";
    for (std::size_t i = 0; i < values.size(); ++i) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%s%.6g", i ? ", " : "", values[i]);
      s += buf;
    }
    add(key, s + "]");
    return *this;
  }
  // A nested object given as already formatted JSON.
  Json& raw(const std::string& key, const std::string& json) {
    add(key, json);
    return *this;
  }
  std::string str() const { return "{" + body_ + "}"; }
  void print() const {
    std::printf("%s\n", str().c_str());
    std::fflush(stdout);
  }

 private:
  static std::string escape(const std::string& s) {
    std::string out;
    for (char c : s) {
      if (c == '"' || c == '\\') out += '\\';
      out += c;
    }
    return out;
  }
  void add(const std::string& key, const std::string& value) {
    if (!body_.empty()) body_ += ", ";
    body_ += "\"" + key + "\": " + value;
  }
  std::string body_;
};

// ---- timing -----------------------------------------------------------------------------

inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Times `work(steps)` `reps` times after one warm-up call; returns the seconds per call.
inline std::vector<double> time_reps(int reps, const std::function<void()>& work) {
  work();  // warm-up: page faults, caches, OpenMP thread start
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const double t0 = now();
    work();
    t.push_back(now() - t0);
  }
  return t;
}

// ---- scenes -----------------------------------------------------------------------------

// Kalthoff-Winkler maraging steel (paper Section 3.1); elastic unless fracture is asked.
inline Material steel(bool fracture, double nu = 0.3) {
  Material m;
  m.E = 190e9;
  m.nu = nu;
  m.rho = 8000.0;
  if (fracture) {
    m.strength = 1.9e9;
    m.fracture_energy = 22130.0;
  }
  return m;
}

struct SceneSpec {
  std::string name;  // "2d_elastic", "2d_damage", "3d_damage", ...
  int dim = 2;
  Index target_particles = 10000;
  bool fracture = false;        // material with strength and G_f
  bool damage = false;          // SimulationOptions::damage
  bool preset_damage = false;   // a fully damaged strip: the damaged stiffness is in use
  bool midpoint = false;        // SimulationOptions::damage_at = Midpoint
  double nu = 0.3;
  int crack_trackers = 0;
};

// Side length in cells of a square / cube of about n particles.
inline int side_for(Index n, int dim) {
  return static_cast<int>(std::lround(std::pow(static_cast<double>(n), 1.0 / dim)));
}

// A square (2D plane stress, thickness 1 mm) or cube (3D) block of steel with Dp = 0.5 mm,
// a seeded random velocity field of 1 m/s amplitude (stresses ~ rho c v ~ 40 MPa, far below
// the 1.9 GPa strength), and optionally a damaged strip at D = 1, so that the forces use the
// damaged stiffness and every step evaluates the Eq. 18 stress and the Rankine history, as
// in a fracture run after initiation (Eq. 5 itself runs only where the history passes the
// strength: a few particles per step near a crack tip, none here).
inline std::unique_ptr<Simulation> make_scene(const SceneSpec& s, std::uint64_t seed = 20240601) {
  const double a = 0.5e-3;
  const int n = side_for(s.target_particles, s.dim);
  std::vector<double> box = s.dim == 2 ? std::vector<double>{0, 0, n * a, n * a}
                                       : std::vector<double>{0, 0, 0, n * a, n * a, n * a};
  Lattice lattice(s.dim, a, box);
  const Model model = s.dim == 2 ? Model::PlaneStress : Model::ThreeD;
  const SetId everything = s.crack_trackers > 0 ? lattice.add_set([](const double*) { return true; }) : -1;
  Body body(std::move(lattice), steel(s.fracture, s.nu), model, 1e-3);
  SimulationOptions opt;
  opt.damage = s.damage;
  if (s.midpoint) opt.damage_at = SimulationOptions::DamageAt::Midpoint;
  auto owned = std::make_unique<Simulation>(std::move(body), opt);
  Simulation& sim = *owned;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Vec v(sim.dofs());
  for (Index i = 0; i < v.size(); ++i) v[i] = uni(rng);
  sim.set_velocity(v);
  if (s.preset_damage) {
    Arr D = Arr::Zero(sim.particles());
    const Vec& X = sim.body().lattice().reference_position();
    for (Index p = 0; p < sim.particles(); ++p) {
      const double x = X[p * s.dim], y = X[p * s.dim + 1];
      if (std::abs(y - 0.5 * n * a) < a && x < 0.25 * n * a) D[p] = 1.0;
    }
    sim.set_damage(D);
  }
  for (int c = 0; c < s.crack_trackers; ++c)
    sim.add_crack_tracker("tip" + std::to_string(c), {0.0, 0.5 * n * a, 0.0}, everything);
  return owned;
}

// ---- bytes the operator chain must move per step ----------------------------------------
//
// The compulsory traffic of each phase: every sparse matrix read once (values 8 B + inner
// indices 4 B per non-zero, outer indices 4 B per row + 1) and every vector read or written
// once (8 B per entry), counted from the sizes as the phase's code touches them
// (engine/model/forces.cpp, engine/dynamics/simulation.cpp, engine/model/stress.cpp). Gathered reads of the
// right-hand side of a product count once (the minimum, as if the cache kept them); writes
// count once (no write-allocate), the STREAM convention, so the ratio to the STREAM triad
// figure compares like with like.
inline double sp_bytes(const SpMat& A) {
  return 12.0 * static_cast<double>(A.nonZeros()) + 4.0 * static_cast<double>(A.outerSize() + 1);
}

// The incidence products read the pattern only (spmv.hpp, multiply_pattern): no values.
inline double sp_pattern_bytes(const SpMat& A) {
  return 4.0 * static_cast<double>(A.nonZeros()) + 4.0 * static_cast<double>(A.outerSize() + 1);
}

// C^T, two entries per row, needs no row pointers either (multiply_pairs).
inline double sp_pairs_bytes(const SpMat& A) { return 4.0 * static_cast<double>(A.nonZeros()); }

// B and B^T in factored form (engine/model/directional.hpp): C^T's two ends and a code byte
// per bond; C's pattern and a code byte per entry.
inline double factored_B_bytes(const Operators& o) { return sp_pairs_bytes(o.Ct) + static_cast<double>(o.bonds); }
inline double factored_Bt_bytes(const Operators& o) {
  return sp_pattern_bytes(o.C) + static_cast<double>(o.C.nonZeros());
}

// Eq. 18 in factored form (particle_stress): C's pattern, one direction byte per entry and
// the per-particle scale -1/V*; the weight table (9 x 6 doubles) stays in cache.
inline double stress_factor_bytes(const Operators& o) {
  return sp_pattern_bytes(o.C) + static_cast<double>(o.C.nonZeros()) + 8.0 * static_cast<double>(o.particles);
}

struct PhaseBytes {
  std::map<std::string, double> by_phase;
  double total = 0.0;
};

inline PhaseBytes bytes_per_step(const Simulation& sim, bool damaged) {
  const Operators& o = sim.operators();
  const double N = static_cast<double>(o.particles), nb = static_cast<double>(o.bonds),
               nd = static_cast<double>(o.dofs), w = 8.0;
  const bool T = o.T != 0.0;
  const bool midpoint = sim.options().damage_at == SimulationOptions::DamageAt::Midpoint;
  PhaseBytes pb;
  auto add = [&](const std::string& phase, double b) { pb.by_phase[phase] += b; };
  add("predict", 3 * nd * w);  // read u, v; write u_half
  // With the fused bond passes (bond_scatter.hpp, what assemble_operators' operators get):
  // dl = B u and S = C dl in one bond pass (C^T's ends, a code byte, u, dl and S written, a
  // seam flag per particle); f and F = B^T f in another (ends, code, k, dl, S gathered, F
  // written, the flags). The row products otherwise.
  const bool fused = BondScatter(o, 1).usable();
  // dl = B u; S = C dl
  const double elongations = factored_B_bytes(o) + nd * w + nb * w +
                             (T ? (fused ? N * w + N : sp_pattern_bytes(o.C) + nb * w + N * w) : 0.0);
  // f0 = -k dl - T/2 Ct S, one pass (forces.cpp): C^T's ends, S gathered, dl read, f0 written,
  // and k_b by the bond's code byte (the scenes' k is their directions', Table 1)
  const double undamaged = T ? sp_pairs_bytes(o.Ct) + N * w + 2 * nb * w + nb : 3 * nb * w;
  // forces: [w = (1-D) S]; f = -2k dl - T Ct w and F = Bt f, fused or in two passes
  double f = T && damaged ? 3 * N * w : 0.0;
  if (fused)
    f += factored_B_bytes(o) + 2 * nb * w + (T ? N * w : 0.0) + nd * w + N;
  else
    f += (T ? sp_pairs_bytes(o.Ct) + N * w + 3 * nb * w : 3 * nb * w) + factored_Bt_bytes(o) + nb * w + nd * w;
  // Eq. 18 sigma0 = P f0 (factored) and the history in the same pass (raise_history_from_f0:
  // the stress stays in the kernel's registers and an L1 buffer): f0 and sigma_t read, the
  // flags (1 byte) and sigma_t where it rises (counted in full) written. Eq. 5 and the
  // damaged stiffness touch only the particles whose history passed the strength (none in
  // these scenes).
  const double stress = stress_factor_bytes(o) + nb * w + 2 * N * w + N;
  add("correct", 5 * nd * w);  // read u, v, F; write u, v
  add("stability_check", 2 * nd * w / 10.0);  // two passes over v every 10 steps
  if (!sim.damage_enabled()) {
    add("forces", elongations + f);
  } else if (midpoint) {
    add("forces_damage", elongations + undamaged + stress + f);  // dl and S shared
  } else {
    add("forces", elongations + f);
    add("damage", elongations + undamaged + stress);  // again at u_{m+1} (Fig. 4)
  }
  for (const auto& [k, v] : pb.by_phase) pb.total += v;
  return pb;
}

inline std::string model_name(int dim) { return dim == 2 ? "plane_stress" : "3d"; }

}  // namespace lpm::bench
