// lpm_bench: throughput, STREAM triad, skip speed-ups and prototype measurements, printed as
// JSON lines (one object per measurement) for tools/bench_report.py.
//
//   lpm_bench stream      [--threads 1,2]
//   lpm_bench throughput  [--sizes 1e4,1e5,1e6] [--threads 1,2] [--reps 5] [--scenes a,b]
//   lpm_bench skips       [--sizes 1e5] [--threads 1,2] [--reps 5]
//   lpm_bench prototypes  [--sizes 1e5,1e6] [--threads 1,2] [--reps 5]
//   lpm_bench accuracy    prototypes' results against the engine on a small fracture run
//   lpm_bench products    [--sizes 1e6] [--threads 1,2] [--reps 9] each sparse product of the
//                         step against its twin with local column indices (the CSR ceiling)
//
// Each timing is the median of --reps repetitions after a warm-up; a repetition runs enough
// steps for about --rep-seconds of work (at least 3 steps).
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iostream>

#include "bench/common.hpp"
#include "bench/prototypes.hpp"
#include "bench/stream.hpp"
#include "engine/core/spmv.hpp"
#include "engine/model/directional.hpp"
#include "engine/model/forces.hpp"
#include "engine/model/stress.hpp"

using namespace lpm;
using namespace lpm::bench;

namespace {

struct Args {
  std::string mode;
  std::vector<double> sizes;
  std::vector<int> threads{1, 2};
  std::vector<std::string> scenes;
  int reps = 5;
  double rep_seconds = 0.5;
  std::uint64_t seed = 20240601;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

Args parse(int argc, char** argv) {
  Args a;
  if (argc < 2) throw Error("usage: lpm_bench stream|throughput|skips|prototypes|accuracy|products [options]");
  a.mode = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw Error("missing value after " + k);
      return argv[++i];
    };
    if (k == "--sizes") {
      a.sizes.clear();
      for (const auto& s : split(next())) a.sizes.push_back(std::stod(s));
    } else if (k == "--threads") {
      a.threads.clear();
      for (const auto& s : split(next())) a.threads.push_back(std::stoi(s));
    } else if (k == "--scenes") {
      a.scenes = split(next());
    } else if (k == "--reps") {
      a.reps = std::stoi(next());
    } else if (k == "--rep-seconds") {
      a.rep_seconds = std::stod(next());
    } else if (k == "--seed") {
      a.seed = std::stoull(next());
    } else {
      throw Error("unknown option " + k);
    }
  }
  return a;
}

SceneSpec scene(const std::string& name, Index n) {
  SceneSpec s;
  s.name = name;
  s.target_particles = n;
  if (name == "2d_elastic") {
  } else if (name == "2d_damage") {
    s.fracture = s.damage = s.preset_damage = true;
  } else if (name == "3d_elastic") {
    s.dim = 3;
  } else if (name == "3d_damage") {
    s.dim = 3;
    s.fracture = s.damage = s.preset_damage = true;
  } else if (name == "2d_damage_midpoint") {
    s.fracture = s.damage = s.preset_damage = s.midpoint = true;
  } else if (name == "3d_damage_midpoint") {
    s.dim = 3;
    s.fracture = s.damage = s.preset_damage = s.midpoint = true;
  } else {
    throw Error("unknown scene " + name);
  }
  return s;
}

// Steps per repetition for about rep_seconds, from one timed step.
template <class StepFn>
Index calibrate(StepFn&& step, double rep_seconds) {
  step(1);
  const double t0 = now();
  step(2);
  const double per = std::max((now() - t0) / 2, 1e-7);
  return std::max<Index>(3, static_cast<Index>(rep_seconds / per));
}

struct Timing {
  double sec_per_step;
  Index steps;
  std::vector<double> reps;
};

template <class StepFn>
Timing time_steps(StepFn&& step, const Args& a) {
  const Index steps = calibrate(step, a.rep_seconds);
  const auto t = time_reps(a.reps, [&] { step(steps); });
  Timing r{median(t) / steps, steps, {}};
  for (double x : t) r.reps.push_back(x / steps);
  return r;
}

std::string profile_json(const Simulation& sim) {
  Json j;
  double total = 0;
  for (const auto& [name, s] : sim.profile()) total += s;
  for (const auto& [name, s] : sim.profile()) j(name, total > 0 ? s / total : 0.0);
  return j.str();
}

std::string bytes_json(const PhaseBytes& pb) {
  Json j;
  for (const auto& [k, v] : pb.by_phase) j(k, v);
  return j.str();
}

// ---- modes -------------------------------------------------------------------------------

void run_stream(const Args& a) {
  for (int t : a.threads) {
    const StreamResult r = stream_triad(t);
    Json()("kind", "stream")("threads", t)("elements", static_cast<long long>(r.elements))(
        "best_GBs", r.best_gbs)("median_GBs", r.median_gbs)
        .print();
  }
}

void run_throughput(const Args& a) {
  std::vector<std::string> scenes = a.scenes.empty()
                                        ? std::vector<std::string>{"2d_elastic", "2d_damage", "3d_damage"}
                                        : a.scenes;
  std::vector<double> sizes = a.sizes.empty() ? std::vector<double>{1e4, 1e5, 1e6} : a.sizes;
  for (const auto& name : scenes) {
    for (double n : sizes) {
      const SceneSpec spec = scene(name, static_cast<Index>(n));
      const double t_build = now();
      auto owned = make_scene(spec, a.seed);
      Simulation& sim = *owned;
      const double build_seconds = now() - t_build;
      const PhaseBytes pb = bytes_per_step(sim, spec.preset_damage);
      for (int th : a.threads) {
        set_threads(th);
        sim.enable_profiling(false);
        const Index steps = calibrate([&](Index k) { sim.step(k); }, a.rep_seconds);
        sim.step(steps);  // warm-up
        // Profiling costs two clock reads per phase (tens of ns against >= 100 us phases).
        // Switching it on clears it, so the profile is this thread count's reps alone.
        sim.enable_profiling(true);
        std::vector<double> t;
        for (int r = 0; r < a.reps; ++r) {
          const double t0 = now();
          sim.step(steps);
          t.push_back((now() - t0) / steps);
        }
        const double sec = median(t);
        // STREAM beside the scene, on the same threads, right after its repetitions: this
        // machine's bandwidth drifts by 2x between runs, so a percentage of a STREAM taken
        // minutes apart would say more about the host than about the engine.
        const StreamResult beside = stream_triad(th, std::size_t(1) << 25, 5);
        Json()("kind", "throughput")("scene", name)("dim", spec.dim)("particles", static_cast<long long>(sim.particles()))(
            "bonds", static_cast<long long>(sim.operators().bonds))("threads", th)("steps_per_rep", static_cast<long long>(steps))(
            "reps", a.reps)("sec_per_step", sec)("sec_per_step_reps", t)(
            "particle_steps_per_s", sim.particles() / sec)("bytes_per_step", pb.total)(
            "GBs", pb.total / sec / 1e9)("stream_beside_GBs", beside.best_gbs)("build_seconds", build_seconds)
            .raw("bytes_by_phase", bytes_json(pb))
            .raw("profile_share", profile_json(sim))
            .print();
      }
    }
  }
}

// The factored products of the step (engine/model/directional.hpp, particle_stress) beside
// their local twins: the index arrays they gather through (C^T's ends for B, C's pattern for
// B^T and P) replaced by a monotone sweep, as for the CSR products below.
void run_factored(const Args& a, const Operators& o, int dim, int reps) {
  Operators twin = o;
  auto sweep = [](SpMat& A, Index cols) {
    const double ratio = static_cast<double>(cols) / static_cast<double>(A.nonZeros());
    for (Index k = 0; k < A.nonZeros(); ++k) A.innerIndexPtr()[k] = static_cast<int>(static_cast<double>(k) * ratio);
  };
  sweep(twin.C, o.bonds);
  sweep(twin.Ct, o.particles);
  const Vec u = Vec::Random(o.dofs), f = Vec::Random(o.bonds);
  Vec dl(o.bonds), F(o.dofs), sigma(o.voigt * o.particles);
  struct Item {
    const char* name;
    double rows, nnz, bytes;
    std::function<void(const Operators&)> run;
  };
  const double w = 8.0, nb = static_cast<double>(o.bonds), nd = static_cast<double>(o.dofs);
  const Item items[] = {
      {"B", nb, 2 * nb, factored_B_bytes(o) + w * (nd + nb), [&](const Operators& x) { multiply_B(x, u, dl); }},
      {"Bt", nd, 2 * nb, factored_Bt_bytes(o) + w * (nb + nd), [&](const Operators& x) { multiply_Bt(x, f, F); }},
      {"P", static_cast<double>(sigma.size()), 2 * nb, stress_factor_bytes(o) + w * (nb + static_cast<double>(sigma.size())),
       [&](const Operators& x) { particle_stress(x, f, sigma); }}};
  // The fused passes of the step (bond_scatter.hpp), with no twin: sweeping C's or C^T's
  // indices would break the incidence they rely on.
  const double N = static_cast<double>(o.particles);
  Vec S = Vec::Random(o.particles);
  // A history above every stress: no 3D eigenvalue is computed (their cost depends on the
  // loading history), so the row times the pass's memory traffic, which its bytes count.
  Arr history = Arr::Constant(o.particles, 1e300);
  InternalForce undamaged(o);  // the f0 pass reads its own dl and S
  undamaged.elongations(u);
  Vec f0(o.bonds);
  std::vector<unsigned char> grew(o.particles);
  for (int th : a.threads) {
    set_threads(th);
    const BondScatter pass(o, th);
    struct Fused {
      const char* name;
      double rows, bytes;
      std::function<void()> run;
    };
    const Fused fused[] = {
        {"B+C", nb, factored_B_bytes(o) + w * (nd + nb + N) + N,
         [&] { pass.elongations_and_sums(u, dl, S); }},
        {"f+Bt", nd, factored_B_bytes(o) + w * (2 * nb + N + nd) + N,
         [&] { pass.forces(o.k, 2.0, f, &S, o.T, F); }},
        // f0 = -k dl - T/2 C^T S, one pass over the bonds (InternalForce::
        // undamaged_from_elongations): C^T's ends, dl read, k by the bond's
        // code byte, S gathered, f0 written
        {"f0", nb, o.T != 0.0 ? w * (2 * nb + N) + nb + sp_pairs_bytes(o.Ct) : w * (3 * nb),
         [&] { undamaged.undamaged_from_elongations(f0); }},
        // P f0 and the Rankine history in one pass (stress.hpp): f0 and
        // sigma_t read, sigma_t and the flags written (the damage phase)
        {"P+hist", N, stress_factor_bytes(o) + w * (nb + 2 * N) + N,
         [&] { raise_history_from_f0(o, f, 1e300, history, grew); }}};
    for (const Fused& it : fused) {
      const double t = median(time_reps(reps, it.run));
      Json()("kind", "product")("dim", dim)("particles", static_cast<long long>(o.particles))("operator", it.name)(
          "kernel", "fused")("threads", th)("rows", static_cast<long long>(it.rows))("nnz", static_cast<long long>(2 * nb))(
          "bytes", it.bytes)("sec", t)("GBs", it.bytes / t / 1e9)
          .print();
    }
  }
  for (const Item& it : items) {
    for (int th : a.threads) {
      set_threads(th);
      const double t = median(time_reps(reps, [&] { it.run(o); }));
      const double tl = median(time_reps(reps, [&] { it.run(twin); }));
      Json()("kind", "product")("dim", dim)("particles", static_cast<long long>(o.particles))(
          "operator", it.name)("kernel", "factored")("threads", th)(
          "rows", static_cast<long long>(it.rows))("nnz", static_cast<long long>(it.nnz))(
          "bytes", it.bytes)("sec", t)("GBs", it.bytes / t / 1e9)("local_sec", tl)("local_GBs", it.bytes / tl / 1e9)
          .print();
    }
  }
}

// Each sparse product of the step, alone, beside its "local twin": the same row pointers and
// values, the column indices replaced by a monotone sweep over the columns (inner[k] =
// k cols / nnz), so that x is read once in stream order. The twin moves the same compulsory
// bytes with no gather: its GB/s is what a CSR product of that shape reaches on this machine,
// the ceiling for the engine's kernel, measured in the same run as STREAM.
void run_products(const Args& a) {
  std::vector<double> sizes = a.sizes.empty() ? std::vector<double>{1e6} : a.sizes;
  const int reps = std::max(a.reps, 3);
  for (int dim : {2, 3}) {
    for (double n : sizes) {
      SceneSpec spec = scene(dim == 2 ? "2d_damage" : "3d_damage", static_cast<Index>(n));
      auto owned = make_scene(spec, a.seed);
      const Operators& o = owned->operators();
      // The kernel the engine uses for each (engine/model/forces.cpp): 0 values, 1 pattern, 2 pairs.
      struct Item {
        const char* name;
        const SpMat* A;
        int kernel;
      };
      // B, B^T and P of Eq. 18 as the CSR matrices the engine multiplied by before (P: the
      // matrix form's stress_matrix) here, and factored (what the step uses) in run_factored.
      const SpMat P = stress_matrix(o);
      const Item items[] = {{"B", &o.B, 0}, {"C", &o.C, 1}, {"Ct", &o.Ct, 2}, {"Bt", &o.Bt, 0}, {"P", &P, 0}};
      run_factored(a, o, dim, reps);
      for (const Item& it : items) {
        const SpMat& A = *it.A;
        SpMat twin = A;
        const double ratio = static_cast<double>(A.cols()) / static_cast<double>(A.nonZeros());
        for (Index k = 0; k < twin.nonZeros(); ++k)
          twin.innerIndexPtr()[k] = static_cast<int>(static_cast<double>(k) * ratio);
        const Vec x = Vec::Random(A.cols());
        Vec y(A.rows());
        const double bytes =
            (it.kernel == 2 ? sp_pairs_bytes(A) : it.kernel == 1 ? sp_pattern_bytes(A) : sp_bytes(A)) +
            8.0 * static_cast<double>(A.cols() + A.rows());
        auto product = [&](const SpMat& M) {
          if (it.kernel == 2)
            multiply_pairs(M, x, y);
          else if (it.kernel == 1)
            multiply_pattern(M, x, y);
          else
            multiply(M, x, y);
        };
        for (int th : a.threads) {
          set_threads(th);
          const double t = median(time_reps(reps, [&] { product(A); }));
          const double tl = median(time_reps(reps, [&] { product(twin); }));
          Json()("kind", "product")("dim", dim)("particles", static_cast<long long>(o.particles))(
              "operator", it.name)("kernel", it.kernel == 2 ? "pairs" : it.kernel == 1 ? "pattern" : "values")("threads", th)(
              "rows", static_cast<long long>(A.rows()))("nnz", static_cast<long long>(A.nonZeros()))(
              "bytes", bytes)("sec", t)("GBs", bytes / t / 1e9)("local_sec", tl)("local_GBs", bytes / tl / 1e9)
              .print();
        }
      }
    }
  }
}

// Pairs of scenes that differ by one thing the scene does not need.
void run_skips(const Args& a) {
  std::vector<double> sizes = a.sizes.empty() ? std::vector<double>{1e5} : a.sizes;
  for (double n : sizes) {
    struct Pair {
      std::string name, with, without;
      SceneSpec on, off;
    };
    std::vector<Pair> pairs;
    {  // damage phase: damage = true with a material that never reaches its strength
      SceneSpec off = scene("2d_elastic", n), on = off;
      on.fracture = on.damage = true;
      off.fracture = true;  // same material, damage = false
      pairs.push_back({"damage_off", "damage=true, strength never reached", "damage=false", on, off});
    }
    {  // T = 0: nu = 1/3 in plane stress skips the non-local products
      SceneSpec with = scene("2d_elastic", n), without = with;
      without.nu = 1.0 / 3.0;
      pairs.push_back({"nonlocal_T0_2d", "nu=0.3 (T!=0)", "nu=1/3 (T=0)", with, without});
    }
    {  // T = 0 in 3D: nu = 1/4
      SceneSpec with = scene("3d_elastic", n), without = with;
      without.nu = 0.25;
      pairs.push_back({"nonlocal_T0_3d", "nu=0.3 (T!=0)", "nu=1/4 (T=0)", with, without});
    }
    {  // crack tracking: a tracker over the whole body vs none (damage on)
      SceneSpec without = scene("2d_damage", n), with = without;
      with.crack_trackers = 1;
      pairs.push_back({"crack_tracking", "1 tracker over all particles", "no tracker", with, without});
    }
    for (int th : a.threads) {
      set_threads(th);
      for (auto& p : pairs) {
        auto pon = make_scene(p.on, a.seed), poff = make_scene(p.off, a.seed);
        Simulation &son = *pon, &soff = *poff;
        const Timing ton = time_steps([&](Index k) { son.step(k); }, a);
        const Timing toff = time_steps([&](Index k) { soff.step(k); }, a);
        std::string names_on, names_off;
        for (const auto& s : son.phase_names()) names_on += s + " ";
        for (const auto& s : soff.phase_names()) names_off += s + " ";
        Json()("kind", "skip")("skip", p.name)("particles", static_cast<long long>(son.particles()))("threads", th)(
            "with", p.with)("without", p.without)("sec_per_step_with", ton.sec_per_step)(
            "sec_per_step_without", toff.sec_per_step)("speedup", ton.sec_per_step / toff.sec_per_step)(
            "phases_with", names_on)("phases_without", names_off)
            .print();
      }
      {  // energies: computed only when asked; the cost of one call against one step
        auto owned = make_scene(scene("2d_elastic", n), a.seed);
        Simulation& sim = *owned;
        const Timing tstep = time_steps([&](Index k) { sim.step(k); }, a);
        const Timing ten = time_steps([&](Index k) {
          for (Index i = 0; i < k; ++i) {
            volatile double e = sim.energy().strain;
            (void)e;
          }
        }, a);
        Json()("kind", "skip")("skip", "energies")("particles", static_cast<long long>(sim.particles()))("threads", th)(
            "with", "energy() every step")("without", "energy() never (the default)")(
            "sec_per_step_with", tstep.sec_per_step + ten.sec_per_step)("sec_per_step_without", tstep.sec_per_step)(
            "speedup", (tstep.sec_per_step + ten.sec_per_step) / tstep.sec_per_step)("sec_per_energy_call", ten.sec_per_step)
            .print();
      }
    }
  }
}

// A small fracture run: a 2D steel plate with a damaged notch, stretched by a uniform strain
// rate (seeded noise on top), so damage grows from the notch in a few hundred steps.
std::unique_ptr<Simulation> fracture_scene(int nx, int ny, double dt_scale, std::uint64_t seed, bool damage = true) {
  const double a = 0.5e-3;
  Lattice lattice(2, a, {0, 0, nx * a, ny * a});
  Body body(std::move(lattice), steel(true), Model::PlaneStress, 1e-3);
  SimulationOptions opt;
  opt.damage = damage;
  opt.dt_safety = 0.8 * dt_scale;
  auto owned = std::make_unique<Simulation>(std::move(body), opt);
  Simulation& sim = *owned;
  const Vec& X = sim.body().lattice().reference_position();
  const double yc = 0.5 * ny * a, rate = 2000.0;  // 1/s: strength (strain 0.01) at 5 us
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Vec v = Vec::Zero(sim.operators().dofs);
  Arr D = Arr::Zero(sim.particles());
  for (Index p = 0; p < sim.particles(); ++p) {
    v[2 * p] = 0.01 * uni(rng);
    v[2 * p + 1] = rate * (X[2 * p + 1] - yc) + 0.01 * uni(rng);
    if (std::abs(X[2 * p + 1] - yc) < 0.5 * a + 1e-12 && X[2 * p] < 0.2 * nx * a) D[p] = 1.0;
  }
  sim.set_velocity(v);
  if (damage) sim.set_damage(D);
  return owned;
}

double rel(const Vec& x, const Vec& ref) { return (x - ref).lpNorm<Eigen::Infinity>() / ref.lpNorm<Eigen::Infinity>(); }

void run_accuracy(const Args& a) {
  set_threads(a.threads.empty() ? 1 : a.threads.front());
  const int nx = 200, ny = 100;
  const double t_end = 10e-6;  // 2x the time the strain rate needs to reach the strength
  // Time-step convergence: the engine at dt/16 is the reference all variants are compared
  // with (the report also extrapolates from dt/8 and dt/16, the engine being first order).
  auto ptruth = fracture_scene(nx, ny, 1.0 / 16, a.seed);
  Simulation& truth = *ptruth;
  truth.run_until(t_end);
  auto damage_stats = [](const Arr& D) {
    return std::pair<double, double>{D.sum(), static_cast<double>((D >= 0.95).count())};
  };
  const auto [dsum_truth, broken_truth] = damage_stats(truth.damage());
  auto report = [&](const std::string& name, double dt_scale, Index steps, const Vec& u, const Arr& D) {
    const auto [dsum, broken] = damage_stats(D);
    Json()("kind", "accuracy")("variant", name)("dt_scale", dt_scale)("particles", static_cast<long long>(truth.particles()))(
        "steps", static_cast<long long>(steps))("t_end", t_end)("u_rel_diff", rel(u, truth.displacement()))(
        "damage_sum", dsum)("damage_sum_ref", dsum_truth)("damage_sum_rel_err", dsum / dsum_truth - 1)(
        "broken", broken)("broken_ref", broken_truth)("D_max_abs_diff", (D - truth.damage()).abs().maxCoeff())
        .print();
  };
  for (double scale : {1.0, 0.5, 0.25, 0.125}) {
    auto pref = fracture_scene(nx, ny, scale, a.seed);
    Simulation& ref = *pref;
    const Index steps = static_cast<Index>(std::ceil(t_end / ref.dt() - 1e-9));
    std::vector<Index> region;  // the band |y - yc| < ny/8 cells, where the crack runs
    {
      const Vec& X = ref.body().lattice().reference_position();
      for (Index p = 0; p < ref.particles(); ++p)
        if (std::abs(X[2 * p + 1] - 0.5 * ny * 0.5e-3) < ny / 8.0 * 0.5e-3) region.push_back(p);
    }
    std::vector<std::pair<std::string, std::unique_ptr<ChainStepper>>> chain;
    for (Variant v : {Variant::Reference, Variant::FusedDamage, Variant::Float32,
                      Variant::Csr64, Variant::Region})
      chain.emplace_back(to_string(v), std::make_unique<ChainStepper>(ref, v, region));
    StencilStepper stencil(ref);
    ref.step(steps);
    for (auto& [name, c] : chain) c->step(steps);
    stencil.step(steps);
    report("engine", scale, steps, ref.displacement(), ref.damage());
    for (auto& [name, c] : chain) report(name, scale, steps, c->displacement(), c->damage_field());
    report("stencil", scale, steps, stencil.displacement(), stencil.damage_field());
  }
  // The matrix-free force against the engine's for a random displacement and damage field.
  {
    auto psim = fracture_scene(nx, ny, 1.0, a.seed, false);
    Simulation& sim = *psim;
    std::mt19937_64 rng(a.seed);
    std::uniform_real_distribution<double> uni(-1.0, 1.0);
    Vec u(sim.operators().dofs);
    for (Index i = 0; i < u.size(); ++i) u[i] = 1e-6 * uni(rng);
    Arr D(sim.particles());
    for (Index i = 0; i < D.size(); ++i) D[i] = 0.5 * (1 + uni(rng));
    sim.set_damage(D);
    Vec F_engine, F_stencil;
    sim.internal_force(u, F_engine);
    StencilStepper st(sim);
    st.force_only(u, F_stencil);
    Json()("kind", "accuracy")("variant", "stencil_force_vs_engine")("particles", static_cast<long long>(sim.particles()))(
        "F_rel_diff", rel(F_stencil, F_engine))
        .print();
  }
}

void run_prototypes(const Args& a) {
  std::vector<double> sizes = a.sizes.empty() ? std::vector<double>{1e5, 1e6} : a.sizes;
  for (const std::string name : {"2d_damage", "3d_damage", "2d_elastic"}) {
    for (double n : sizes) {
      const SceneSpec spec = scene(name, static_cast<Index>(n));
      auto owned = make_scene(spec, a.seed);
      Simulation& sim = *owned;
      const PhaseBytes pb = bytes_per_step(sim, spec.preset_damage);
      std::vector<Index> region;  // a quarter of the body: a band around the notch line
      {
        const Vec& X = sim.body().lattice().reference_position();
        const double H = sim.body().lattice().box()[spec.dim + 1] - sim.body().lattice().box()[1];
        for (Index p = 0; p < sim.particles(); ++p)
          if (std::abs(X[p * spec.dim + 1] - 0.5 * H) < H / 8) region.push_back(p);
      }
      for (int th : a.threads) {
        set_threads(th);
        const Timing te = time_steps([&](Index k) { sim.step(k); }, a);
        auto out = [&](const std::string& variant, const Timing& t, double bytes) {
          Json()("kind", "prototype")("scene", name)("particles", static_cast<long long>(sim.particles()))("threads", th)(
              "variant", variant)("sec_per_step", t.sec_per_step)("sec_per_step_reps", t.reps)(
              "particle_steps_per_s", sim.particles() / t.sec_per_step)("speedup_vs_engine", te.sec_per_step / t.sec_per_step)(
              "bytes_per_step", bytes)("GBs", bytes > 0 ? bytes / t.sec_per_step / 1e9 : 0.0)
              .print();
        };
        out("engine", te, pb.total);
        std::vector<Variant> variants{Variant::Reference, Variant::Float32, Variant::Csr64};
        if (spec.damage) {
          variants.push_back(Variant::FusedDamage);
          variants.push_back(Variant::Region);
        }
        for (Variant v : variants) {
          ChainStepper c(sim, v, region);
          const Timing t = time_steps([&](Index k) { c.step(k); }, a);
          out(to_string(v), t, 0.0);
        }
        StencilStepper st(sim);
        const Timing ts = time_steps([&](Index k) { st.step(k); }, a);
        out("stencil", ts, st.bytes_per_step());
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Args a = parse(argc, argv);
    std::fprintf(stderr, "lpm_bench %s: seed %llu\n", a.mode.c_str(), static_cast<unsigned long long>(a.seed));
    if (a.mode == "stream") run_stream(a);
    else if (a.mode == "throughput") run_throughput(a);
    else if (a.mode == "skips") run_skips(a);
    else if (a.mode == "prototypes") run_prototypes(a);
    else if (a.mode == "accuracy") run_accuracy(a);
    else if (a.mode == "products") run_products(a);
    else throw Error("unknown mode " + a.mode);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lpm_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
