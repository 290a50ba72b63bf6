#!/usr/bin/env python3
"""Runs lpm's benchmarks and regenerates docs/performance.md and docs/stability.md.

Normally run by the CMake target `bench` (bench/CMakeLists.txt):
    cmake --build build --target bench
which calls
    bench_report.py --bin-dir build/bench --out-dir build/bench --docs-dir docs ...
Every measurement is appended as one JSON line to <out-dir>/results.jsonl (the file is
rewritten per run); the reports are generated from those lines only, so
    bench_report.py --from-results build/bench/results.jsonl --docs-dir docs
regenerates them without measuring again. --quick runs tiny sizes (a smoke test: the
figures are then not the report's). --sections picks parts: stream, throughput, skips,
prototypes, accuracy, convergence, peer, kalthoff, stability.
"""
import argparse
import datetime
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ALL_SECTIONS = ["stream", "products", "throughput", "skips", "prototypes", "accuracy", "convergence", "peer",
                "setup", "kalthoff", "stability"]


# Hand-written: the far-field skip's paired whole runs (tools/far_field_skip.sh; not a bench
# program's), printed as they are on every regeneration.
FAR_FIELD_SKIP = """## The far-field skip

`skip_far_field = true` (docs/theory.md §9) evaluates the damage phase only on the tiles whose
particles may reach the strength. Measured on 2026-12-25 on the 2-core AMD EPYC of the issue
(the default 2 threads), each pair in turn (with, without, with, ...), medians of 3 whole
processes; the skipped share and the phase profile from `bash tools/far_field_skip.sh`, which
also checks that the outputs are the same bits:

| run | evaluations skipped | whole run, with / without the skip (min–max) |
|---|---|---|
| Kalthoff–Winkler 0.25 mm, 90 µs (319,600 particles) | 70.9% | 0.989 (0.887–1.027) |
| John–Shah 1 mm, γ = 0.5 (17,404 particles) | 62.4% | 0.828 (0.704–0.872) |
| compact tension 3D 2 mm, 100 µs (111,254 particles) | 7.4% | 1.36 (0.82–1.38) |

So the skip does not pay yet where waves fill the body, and in 3D it costs more than it
saves; it is off by default. In Kalthoff–Winkler's first 5 µs it skips 97.9% and the damage
phase falls from 48% to 16% of the step (`--threads 1`), but over the whole run the tiles near
the waves are evaluated nearly every step: a tile's box of velocities spans its neighbours,
24 cells across, and holds a wave front's whole velocity jump. A tile's passes also cost about
six times a stream's per bond visit (the two-bond ring, short runs, their sort and merge), so
they run only while the tiles to evaluate hold less than a sixth of the body's work; above
that the whole passes run. Tried and measured in the same sitting: tiles of 4 cells (96.4%
skipped in the first 40 µs, the damage phase no faster: four times the tiles' overhead); the
whole passes from half of the work on instead of a sixth (Kalthoff–Winkler 0.25 mm 1.25×
slower than without the skip).

"""

# Hand-written: the alternatives measured once and not kept (their figures left the code
# comments, CONTRIBUTING.md); printed as they are on every regeneration.
DESIGNS_NOT_KEPT = """## Designs measured and not kept

Alternatives of the step's passes that give the same bits and were measured against the
engine's way in one process (interleaved pairs), kept here so that the code says only why
it is as it is (CONTRIBUTING.md):

| where | alternative | measured | so the engine |
|---|---|---|---|
| `InternalForce::undamaged_bond_forces` | S without storing dl, the elongation formed again from u in the f0 pass | 10⁶ particles, 2 threads: 46.5 against 33.9 ms (3D), 23.8 against 18.8 ms (2D) | writes dl in the first pass and reads it back |
| `InternalForce::pair_forces` | the undamaged k_b read as a double per bond | reading it by the bond's direction code took 0.84–0.91× the time at 10⁶ particles (2D and 3D, 1 and 2 threads, 31 pairs) | reads k by code |
| `BondScatter::forces_` | the first end's sum carried in registers through its run of bonds | 1.07–1.09× this pass's time in 3D (1.03–1.07× in `elongations_and_sums_`), 0.94–0.95× in 2D | sums through memory |
| `Simulation::damage_from_f0` | f0 formed inside the stress/history pass from dl and S at each end | 2D from 15% slower to 13% faster by size and run, 3D 10–15% slower | writes f0 once before the pass |
| `core/prefetch.hpp` | no software prefetch | with it, at 10⁶ particles on 1 thread: B + C 2D 13.3–14.0 → 10.3–10.7 ms, 3D 30.0–30.8 → 26.1–26.8 ms; P 3D 25–29 → 22.6–23.7 ms; no gain in F = Bᵀ f | prefetches all passes but the force pass |
| `scripting/main.cpp` | OpenMP's default spinning wait | on a 2-core machine running two other busy processes a Kalthoff–Winkler case took 2.6× the median wall time of passive waiting, which costs 5% on an idle machine | sets `OMP_WAIT_POLICY=passive` unless the user set it |

"""


def log(msg):
    print(f"[bench] {msg}", file=sys.stderr, flush=True)


def run_jsonl(cmd, env=None):
    """Runs a program that prints JSON lines; returns the parsed objects."""
    log(" ".join(cmd))
    out = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True, env=env).stdout
    rows = []
    for line in out.splitlines():
        line = line.strip()
        if line.startswith("{"):
            rows.append(json.loads(line))
    return rows


class JsonlLog(list):
    """A list of result rows that also writes each row to a JSON-lines file as it arrives."""

    def __init__(self, path):
        super().__init__()
        self._file = open(path, "w")

    def append(self, row):
        super().append(row)
        self._file.write(json.dumps(row) + "\n")
        self._file.flush()

    def __iadd__(self, new_rows):
        for r in new_rows:
            self.append(r)
        return self


def machine_info():
    info = {"kind": "machine", "date": datetime.datetime.now().isoformat(timespec="seconds"),
            "host": platform.node(), "cores": os.cpu_count(),
            "environment": {k: os.environ.get(k, "") for k in ("GLIBC_TUNABLES", "OMP_WAIT_POLICY")}}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
            f.seek(0)
            flags = next((l for l in f if l.startswith("flags")), "")
            info["avx512"] = " avx512f" in flags
    except OSError:
        pass
    try:
        info["load_average"] = os.getloadavg()
    except OSError:
        pass
    try:
        info["compiler"] = subprocess.run(["c++", "--version"], stdout=subprocess.PIPE, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        pass
    return info


# ---- LAMMPS peer ------------------------------------------------------------------------

LAMMPS_INPUT = """# Generated by tools/bench_report.py: a simple-cubic peridynamic block, pair_style peri/pmb,
# horizon 1.5 a (the 6 first + 12 second neighbours of the LPM 3D lattice), fix nve.
units           si
boundary        s s s
atom_style      peri
atom_modify     map array
lattice         sc {a}
region          box block -0.25 {nm} -0.25 {nm} -0.25 {nm}
create_box      1 box
create_atoms    1 box
set             group all density {rho}
set             group all volume {volume}
# c = 18 K / (pi delta^4), K = E / (3 (1 - 2 nu)) with PMB's nu = 1/4; s00 large: no breakage
pair_style      peri/pmb
pair_coeff      * * {c} {horizon} 0.05 0.25
neighbor        {skin} bin
neigh_modify    delay 0 every 1000 check yes
velocity        all ramp vx -1.0 1.0 x 0 {length} units box
fix             integrate all nve
timestep        {dt}
thermo          {steps}
run             {warmup}
run             {steps}
"""


def lammps_run(lmp, mpirun, n_side, steps, ranks, workdir):
    a = 0.5e-3
    E, rho = 190e9, 8000.0
    K = E / (3 * (1 - 2 * 0.25))
    horizon = 1.5 * a
    c = 18 * K / (math.pi * horizon ** 4)
    dt = 0.5 * a / math.sqrt(E / rho)
    text = LAMMPS_INPUT.format(a=a, nm=n_side - 0.75, rho=rho, volume=a ** 3, c=c,
                               horizon=horizon + 1e-9, skin=0.1 * a, length=n_side * a, dt=dt,
                               steps=steps, warmup=max(1, steps // 10))
    path = os.path.join(workdir, f"in.peri_{n_side}")
    with open(path, "w") as f:
        f.write(text)
    cmd = [lmp, "-in", path, "-log", "none", "-screen", os.path.join(workdir, f"screen_{n_side}_{ranks}.txt")]
    if ranks > 1:
        cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    t0 = time.time()
    subprocess.run(cmd, check=True, cwd=workdir, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.time() - t0
    screen = open(os.path.join(workdir, f"screen_{n_side}_{ranks}.txt")).read()
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", screen)
    if not loops:
        raise RuntimeError("no 'Loop time' line in LAMMPS output:\n" + screen[-2000:])
    loop_time, procs, nsteps, atoms = loops[-1]
    return float(loop_time), int(procs), int(nsteps), int(atoms), wall


def run_peer(args, sizes, reps, lpm_rows):
    rows = []
    if args.lammps in ("", "none") or not shutil.which(args.lammps):
        msg = "LAMMPS (lmp) not found: peer comparison skipped. Install it with: tools/install-deps.sh --bench (Debian's lammps)"
        log(msg)
        return [{"kind": "peer_skipped", "reason": msg}]
    help_text = subprocess.run([args.lammps, "-h"], stdout=subprocess.PIPE, text=True).stdout
    has_omp = bool(re.search(r"Installed packages:[\s\S]*?\bOPENMP\b", help_text))
    has_peri = "peri/pmb" in help_text
    rows.append({"kind": "peer_info", "lammps": args.lammps, "version": help_text.split("\n")[1].strip() if help_text else "",
                 "openmp_package": has_omp, "peri_pmb": has_peri,
                 "mpirun": args.mpirun if args.mpirun not in ("", "none") else None})
    if not has_peri:
        return rows
    workdir = tempfile.mkdtemp(prefix="lpm_lammps_")
    for n in sizes:
        n_side = round(n ** (1 / 3))
        rank_list = [1] + ([2] if args.mpirun not in ("", "none") and shutil.which(args.mpirun) else [])
        for ranks in rank_list:
            # steps so that a repetition is ~1-3 s at ~1e6 particle-steps/s
            steps = max(10, int(2e6 / n_side ** 3))
            times = []
            atoms = 0
            for _ in range(reps):
                loop, procs, nsteps, atoms, wall = lammps_run(args.lammps, args.mpirun, n_side, steps, ranks, workdir)
                times.append(loop / nsteps)
            sec = statistics.median(times)
            rows.append({"kind": "peer", "code": "LAMMPS peri/pmb", "particles": atoms, "ranks": ranks,
                         "mode": "MPI" if ranks > 1 else "serial", "steps_per_rep": steps, "reps": reps,
                         "sec_per_step": sec, "sec_per_step_reps": times, "particle_steps_per_s": atoms / sec})
            log(f"LAMMPS {atoms} atoms, {ranks} rank(s): {atoms / sec:.3g} particle-steps/s")
    return rows


# ---- Kalthoff-Winkler hook --------------------------------------------------------------

# The 3D compact tension at Dp = 1 mm (850,300 particles): everything before its first step.
SETUP_CASE = ["model=3d", "U=3.993", "dp=1e-3", "t_end=1e-9"]


def run_setup(args, reps):
    case = os.path.abspath(os.path.join(args.cases_dir, "compact_tension.lua"))
    lpm = os.path.abspath(args.lpm) if args.lpm not in ("", "none") else args.lpm
    if lpm in ("", "none") or not os.path.exists(lpm) or not os.path.exists(case):
        return [{"kind": "setup_skipped", "reason": "the lpm runner or cases/compact_tension.lua is missing"}]
    rows = []
    # `lpm --profile` prints the set-up parts of the simulation and the time from the start of
    # the script to its first step; one step (t_end = 1 ns) ends the run. Each repetition is a
    # new process, as a user's run is.
    for rep in range(max(reps, 3)):
        outdir = tempfile.mkdtemp(prefix="lpm_setup_")
        env = dict(os.environ, OMP_NUM_THREADS="2")
        proc = subprocess.run([lpm, "--profile", "-q", "run", case] + SETUP_CASE +
                              [f"out={os.path.join(outdir, 'ct.h5')}"], cwd=outdir, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        shutil.rmtree(outdir, ignore_errors=True)
        row = {"kind": "setup", "rep": rep, "returncode": proc.returncode, "parts": {}, "calls": {}}
        part = False
        for line in proc.stdout.splitlines():
            m = re.match(r"\s+before the first step\s+([0-9.]+) s", line)
            if m:
                row["before_first_step"] = float(m.group(1))
            m = re.match(r"\s+set-up of the simulation: ([0-9.]+) s wall", line)
            if m:
                row["simulation"] = float(m.group(1))
                part = True
                continue
            m = re.match(r"\s+(\(?[a-z_]+\)?)\s+([0-9.]+) s$", line)
            if m and part:
                row["parts"][m.group(1)] = float(m.group(2))
                continue
            part = False
            m = re.match(r"\s+([a-z_]+)\s+([0-9.]+) s\s+[0-9.]+%\s+x\d+$", line)
            if m:
                row["calls"][m.group(1)] = float(m.group(2))
        rows.append(row)
        log(f"set-up of the 3D compact tension: {row.get('before_first_step')} s before the first step")
    return rows


BASELINE_SCENES = "3d_damage,3d_elastic,2d_damage,2d_elastic"


def whole_run_seconds(lpm, case, params, reps):
    """Wall time of whole `lpm run` processes (set-up, the steps, output, exit), one list."""
    out = []
    for _ in range(reps):
        outdir = tempfile.mkdtemp(prefix="lpm_whole_")
        env = dict(os.environ, OMP_NUM_THREADS="2")
        t0 = time.time()
        proc = subprocess.run([lpm, "-q", "run", case] + params + [f"out={os.path.join(outdir, 'x.h5')}"],
                              cwd=outdir, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out.append(time.time() - t0 if proc.returncode == 0 else math.nan)
        shutil.rmtree(outdir, ignore_errors=True)
    return out


def run_baseline(args, bench, rep_args):
    """An earlier build beside this one, in turn, in this run: throughput at 10^6 and the
    whole-process time of the set-up command (SETUP_CASE, one step)."""
    old = os.path.join(args.baseline_bin_dir, "lpm_bench")
    if not os.path.exists(old):
        return [{"kind": "baseline_skipped", "reason": f"{old} does not exist"}]
    rows = []
    for which, prog in (("baseline", old), ("current", bench), ("baseline", old), ("current", bench)):
        for r in run_jsonl([prog, "throughput", "--sizes", "1e6", "--threads", "1,2", "--scenes", BASELINE_SCENES] + rep_args):
            if r.get("kind") == "throughput":
                rows.append(dict(r, kind="before_after", build=which, label=args.baseline_label))
    case = os.path.abspath(os.path.join(args.cases_dir, "compact_tension.lua"))
    lpm_new = os.path.abspath(args.lpm)
    lpm_old = os.path.abspath(args.baseline_lpm) if args.baseline_lpm != "none" else None
    if lpm_old and os.path.exists(lpm_old) and os.path.exists(lpm_new):
        for _ in range(3):
            for which, prog in (("baseline", lpm_old), ("current", lpm_new)):
                for t in whole_run_seconds(prog, case, SETUP_CASE, 1):
                    rows.append({"kind": "before_after_setup", "build": which, "seconds": t})
    log(f"before/after: {len(rows)} rows")
    return rows


def run_kalthoff(args):
    case = os.path.abspath(os.path.join(args.cases_dir, "kalthoff_winkler.lua"))
    lpm = os.path.abspath(args.lpm) if args.lpm not in ("", "none") else args.lpm
    if not os.path.exists(case):
        return [{"kind": "kalthoff_skipped", "reason": f"{case} does not exist"}]
    if lpm in ("", "none") or not os.path.exists(lpm):
        return [{"kind": "kalthoff_skipped", "reason": "the lpm runner was not built"}]
    rows = []
    # `lpm run cases/kalthoff_winkler.lua dp=... dt_safety=...` (the case's own interface) in a
    # scratch directory, 2 threads; the case prints its summary ("  key = value" lines), whose
    # crack angle and dissipated energy per crack are compared with 70° and 1766.27 J/m.
    for at, dp, safety in [(a, d, s) for a in args.kalthoff_damage_at for d in args.kalthoff_dp
                           for s in args.kalthoff_safety]:
        if True:
            env = dict(os.environ, OMP_NUM_THREADS="2")
            outdir = tempfile.mkdtemp(prefix="lpm_kw_")
            t0 = time.time()
            proc = subprocess.run([lpm, "run", case, f"dp={dp}", f"dt_safety={safety}", f"damage_at={at}",
                                   f"out={os.path.join(outdir, 'kw.h5')}"], cwd=outdir,
                                  env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            seconds = time.time() - t0
            summary = {}
            for line in proc.stdout.splitlines():
                m = re.match(r"\s+(\w+) = (\S+)$", line)
                if m:
                    try:
                        summary[m.group(1)] = float(m.group(2))
                    except ValueError:
                        pass
            shutil.rmtree(outdir, ignore_errors=True)
            rows.append({"kind": "kalthoff", "Dp": dp, "dt_safety": safety, "damage_at": at, "seconds": seconds,
                         "command": "/usr/bin/python3 tools/bench_report.py " + " ".join(sys.argv[1:]),
                         "returncode": proc.returncode, "summary": summary,
                         "output_tail": proc.stdout[-600:] if proc.returncode else ""})
            log(f"Kalthoff-Winkler Dp = {dp}, dt_safety = {safety}, damage_at = {at}: {seconds:.1f} s, "
                f"angle {summary.get('crack_angle_deg')}, U_d {summary.get('dissipated_energy_per_crack')}")
    return rows


def plot_kalthoff(kw, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, ref, label in ((axes[0], "crack_angle_deg", 70.0, "|angle − 70°| [°]"),
                                (axes[1], "dissipated_energy_per_crack", 1766.27, "|U_d − 1766.27| / 1766.27")):
        for at, safety in sorted({(r.get("damage_at", "step_end"), r["dt_safety"]) for r in kw}):
            pts = sorted((r["seconds"], abs(r["summary"][key] - ref) / (1 if key == "crack_angle_deg" else ref), r["Dp"])
                         for r in kw if r["dt_safety"] == safety and r.get("damage_at", "step_end") == at
                         and key in r["summary"])
            if pts:
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-" if at == "step_end" else "s--",
                        label=f"{at}, dt = {safety} Dp/c_l")
                for t, e, dp in pts:
                    ax.annotate(f"{dp * 1e3:g} mm", (t, e), fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_xlabel("run time [s] (2 threads)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Kalthoff–Winkler: error against run time")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


# ---- stability figures (from the stress tests' MESSAGE lines) ---------------------------

def run_stability(args):
    exe = os.path.join(args.bin_dir, "lpm_bench_stability")
    log(exe + " --test-suite=stress -s")
    t0 = time.time()
    proc = subprocess.run([exe, "--test-suite=stress", "-s", "--no-colors"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    seconds = time.time() - t0
    rows = []
    case = None
    for line in proc.stdout.splitlines():
        m = re.match(r"TEST CASE:\s+(.*)", line)
        if m:
            case = m.group(1).strip()
        m = re.search(r"MESSAGE: (.*)", line)
        if m and case:
            rows.append({"kind": "stability_message", "case": case, "message": m.group(1).strip()})
    summary = [l for l in proc.stdout.splitlines() if l.startswith("[doctest] test cases") or l.startswith("[doctest] assertions")]
    rows.append({"kind": "stability_summary", "seconds": seconds, "returncode": proc.returncode, "summary": summary})
    return rows


# ---- reports ----------------------------------------------------------------------------

def fmt(x, digits=3):
    if x is None:
        return "–"
    if isinstance(x, str):
        return x
    if x == 0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-2:
        return f"{x:.{digits}g}"
    return f"{x:.{digits}g}" if abs(x) < 100 else f"{x:.0f}"


def mps(x):
    return f"{x / 1e6:.2f}"


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        out.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(out)


def plot_convergence(conv, png):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, ax = plt.subplots(figsize=(7, 4.5))
    square = [r for r in conv if r["aspect"] == 1]
    for s in sorted({r["dt_safety"] for r in square}):
        pts = sorted((r["seconds"], abs(r["rel_error"]), r["cells"]) for r in square if r["dt_safety"] == s)
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"dt = {s} Dp/c_l")
        if s == max({r["dt_safety"] for r in square}):
            for t, e, c in pts:
                ax.annotate(f"L/Dp={c}", (t, e), textcoords="offset points", xytext=(4, 4), fontsize=7)
    for tol in (1e-2, 1e-3):
        ax.axhline(tol, color="grey", lw=0.6, ls="--")
    ax.set_xlabel("run time [s] (1 thread)")
    ax.set_ylabel("|f / f_exact - 1|")
    ax.set_title("Free-free 1D-strain column, fundamental mode: error vs run time")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return True


def cheapest(goal, ok, describe, otherwise):
    """The bullet naming the fastest of the runs ok that meet goal, described by describe(run)."""
    if not ok:
        return f"- **{goal}**: {otherwise}"
    return f"- **{goal}**: cheapest " + describe(min(ok, key=lambda r: r["seconds"]))


def figure(plot, rows, docs_dir, png, alt):
    """Draws rows with plot into docs_dir/png; the Markdown line that shows it on a page in docs_dir."""
    plot(rows, os.path.join(docs_dir, png))
    return f"![{alt}]({png})\n"


def performance_md(rows, docs_dir, command):
    by = lambda k: [r for r in rows if r.get("kind") == k]
    mach = (by("machine") or [{}])[0]
    stream = {r["threads"]: r for r in by("stream")}
    thr = by("throughput")
    md = []
    md.append("# Performance\n")
    md.append("Generated by `tools/bench_report.py` from `build/bench/results.jsonl` (one JSON object per "
              "measurement); do not edit by hand. Regenerate with `cmake --build build --target bench` "
              "(all measurements, ~30 min) or `tools/bench_report.py --from-results build/bench/results.jsonl "
              "--docs-dir docs` (text only).\n")
    md.append(f"Machine: {mach.get('cpu', '?')}, {mach.get('cores', '?')} cores, AVX-512: {mach.get('avx512', '?')}; "
              f"{mach.get('compiler', '')}; measured {mach.get('date', '?')} (load average at start "
              f"{', '.join(f'{x:.1f}' for x in mach.get('load_average', []))}, at the end "
              f"{', '.join(f'{x:.1f}' for x in (by('machine_end') or [{}])[0].get('load_average', []))}; a load "
              f"above about 1 means other work shared the 2 cores, which hurts the 2-thread figures most). "
              f"Command: `{mach.get('command', command)}`. Environment of the bench programs, as lpm sets "
              f"it for itself (docs/memory.md, docs/threads.md): "
              f"{'; '.join(f'`{k}={v}`' for k, v in mach.get('environment', {}).items()) or 'not recorded'}.\n")
    reps_seen = sorted({int(r["reps"]) for r in rows if isinstance(r.get("reps"), (int, float))})
    md.append(f"Every timing is the median of {', '.join(map(str, reps_seen)) or 'several'} repetitions after a warm-up (each repetition runs enough steps for "
              "≥ 0.5 s); ratios compare figures measured in the same run. The peer comparison needs LAMMPS: "
              "`tools/install-deps.sh --bench` installs it (Debian's `lammps` and `openmpi-bin`); the bench "
              "target skips it with a message when `lmp` is absent.\n")

    # STREAM
    md.append("## Memory bandwidth: STREAM triad\n")
    md.append("`a[i] = b[i] + s c[i]` over 3 × 2²⁵ doubles (768 MiB, far beyond cache), OpenMP, 24 bytes per "
              "element (no write-allocate), best and median of 10.\n")
    md.append(table(["threads", "best GB/s", "median GB/s"],
                    [[t, fmt(r["best_GBs"]), fmt(r["median_GBs"])] for t, r in sorted(stream.items())]))
    md.append("")

    # Throughput
    md.append("## Throughput\n")
    md.append("Scenes (`bench/common.hpp`): steel (E = 190 GPa, ν = 0.3, so T ≠ 0), Dp = 0.5 mm, a square "
              "(plane stress) or a cube (3D) of the given size, seeded random velocities of 1 m/s, no boundary "
              "conditions. *Elastic*: `damage = false`. *Damage*: `damage = true` and a strip at D = 1, so that "
              "the forces use the damaged stiffness and every step evaluates the Eq. 18 stress and the Rankine "
              "history, as in a fracture run after initiation; the paper's order (Fig. 4: damage at u_{m+1}, "
              "its own B u and C δl). *Damage_midpoint*: the same with `damage_at = \"midpoint\"` (damage at "
              "u_{m+1/2} in the force phase, sharing its products). Eq. 5 and the damaged stiffness are "
              "updated only for the particles whose history passed the strength in the step (a few near a "
              "crack tip; none here), and the 3D eigenvalue only where the bound q + 2p could raise the "
              "history (3–17% of the particles in these scenes).\n")
    md.append("*Bytes/step* is the traffic the operator chain must move (bench/common.hpp `bytes_per_step`: "
              "each sparse matrix's values, inner and outer indices once, as the engine's kernels read them (C without "
              "its values, Cᵀ without values or row pointers; B, Bᵀ and P factored by bond direction: Cᵀ's ends "
              "or C's pattern and one code byte per bond or entry), each vector read or written by a phase "
              "once; no write-allocate, as STREAM); *GB/s* is that divided by the time, and *% STREAM* compares "
              "it with a triad on the same threads taken right after the scene (*STREAM beside*, below the "
              "table). At 10⁴ particles the working set fits in the caches, "
              "so that figure can exceed 100%.\n")
    def pct_stream(gbs, threads):
        st = stream.get(threads, {}).get("best_GBs")
        return f"{100 * gbs / st:.0f}%" if st else "–"

    def stream_of(r):
        # The triad taken beside the scene (lpm_bench throughput), else the one at the start.
        return r.get("stream_beside_GBs") or stream.get(r["threads"], {}).get("best_GBs")

    def pct_beside(r):
        st = stream_of(r)
        return f"{100 * r['GBs'] / st:.0f}%" if st else "–"

    trows = []
    for r in sorted(thr, key=lambda r: (r["scene"], r["particles"], r["threads"])):
        trows.append([r["scene"], f"{r['particles']:,}", r["threads"], mps(r["particle_steps_per_s"]),
                      fmt(r["sec_per_step"] * 1e3), fmt(r["bytes_per_step"] / r["particles"]),
                      fmt(r["GBs"]), fmt(r.get("stream_beside_GBs")), pct_beside(r)])
    md.append(table(["scene", "particles", "threads", "M particle-steps/s", "ms/step", "bytes/step/particle",
                     "GB/s", "STREAM beside [GB/s]", "% STREAM"], trows))
    beside = {}
    for r in thr:
        if r.get("stream_beside_GBs"):
            beside.setdefault(r["threads"], []).append(r["stream_beside_GBs"])
    if beside:
        md.append("*STREAM beside* is a triad (best of 5, 3 × 2²⁵ doubles, the same threads) run right after "
                  "the scene's repetitions, and *% STREAM* compares the scene with it, since this machine's "
                  "bandwidth drifts between the minutes of one bench run: " + "; ".join(
                      f"{t} thread(s) {min(v):.1f}–{max(v):.1f} GB/s over the scenes"
                      + (f" (the triad at the start: {stream[t]['best_GBs']:.1f})" if t in stream else "")
                      for t, v in sorted(beside.items())) + ". A row without a triad beside it (a "
                  "results file from an older bench) is compared with the start's.\n")
    md.append("")
    # thread scaling
    md.append("### 1 → 2 threads\n")
    srows = []
    for key in sorted({(r["scene"], r["particles"]) for r in thr}):
        one = [r for r in thr if (r["scene"], r["particles"]) == key and r["threads"] == 1]
        two = [r for r in thr if (r["scene"], r["particles"]) == key and r["threads"] == 2]
        if one and two:
            srows.append([key[0], f"{key[1]:,}", f"{one[0]['sec_per_step'] / two[0]['sec_per_step']:.2f}"])
    if 1 in stream and 2 in stream:
        srows.append(["STREAM triad", "3 × 2²⁵", f"{stream[2]['best_GBs'] / stream[1]['best_GBs']:.2f}"])
    md.append(table(["scene", "particles", "speed-up 2 threads / 1 thread"], srows))
    md.append("")

    # The ceiling of a sparse product
    prod = by("product")
    if prod:
        md.append("### The ceiling of a sparse product on this machine\n")
        md.append("`lpm_bench products`: each sparse product of the step alone, at the largest size, beside its "
                  "*local twin*: the same row pointers and values, with the column indices replaced by a monotone "
                  "sweep over the columns, so that x is read once in stream order. Both move the same compulsory "
                  "bytes (values unless the product reads the pattern only, indices, x and y once); the twin has no "
                  "gather, so its GB/s is what a CSR product of that shape reaches here: the ceiling for the "
                  "engine's kernel, measured beside the STREAM figure above. C and Cᵀ hold only ones: C is "
                  "multiplied by its pattern (`multiply_pattern`, 4 B per entry instead of 12) and Cᵀ, two "
                  "entries per row, as pairs (`multiply_pairs`, no row pointers). *values* rows of B, Bᵀ and P "
                  "are the CSR matrices (what the step multiplied by before; P is the matrix form's "
                  "`stress_matrix`); *factored* rows are the step's products where the fused passes below do not apply "
                  "(engine/model/directional.hpp, "
                  "`particle_stress`): the lattice's 4 (2D) or 9 (3D) bond directions make a bond's row of B "
                  "its two ends (Cᵀ) and a code byte, Bᵀ and P a pass over C's pattern with a code byte per "
                  "entry; B and Bᵀ give the CSR product's bits. Their twins sweep those index arrays. *fused* rows "
                  "are the passes the step runs now where the operators allow (engine/model/bond_scatter.hpp): "
                  "*B+C* forms δl = B u and adds it into S = C δl at both ends in one pass over the bonds, "
                  "and *f+Bt* forms the bond force and adds it into F = Bᵀ f; each gives the bits of the products "
                  "it replaces. *f0* is the undamaged bond force f⁰ = −k δl − (T/2) Cᵀ S of a pass over the bonds "
                  "(`InternalForce::undamaged_from_elongations`). *P+hist* (engine/model/stress.hpp, "
                  "`raise_history_from_f0`) is σ⁰ = P f⁰ with the Rankine history in the same pass, as the damage "
                  "phase runs them: the stress kept in registers and a small buffer instead of written out and "
                  "read back; it gives `raise_history`'s bits. It runs with a history above every stress, so no "
                  "3D eigenvalue is computed and the row times its memory traffic. "
                  "They have no twin (sweeping C's or Cᵀ's indices would break the incidence they rely on); "
                  "their bytes count what they read and write once.\n")
        prow = []
        for r in sorted(prod, key=lambda r: (r["dim"], r["threads"], r["operator"])):
            prow.append([f"{r['dim']}D", r["operator"], r.get("kernel", ""), f"{r['particles']:,}", f"{r['nnz'] / r['rows']:.1f}",
                         r["threads"], fmt(r["sec"] * 1e3), fmt(r["GBs"]), pct_stream(r["GBs"], r["threads"]),
                         fmt(r.get("local_GBs")),
                         pct_stream(r["local_GBs"], r["threads"]) if "local_GBs" in r else "–",
                         f"{100 * r['local_sec'] / r['sec']:.0f}%" if "local_sec" in r else "–"])
        md.append(table(["lattice", "product", "kernel", "particles", "entries/row", "threads", "ms", "GB/s", "% STREAM",
                         "twin GB/s", "twin % STREAM", "engine / twin"], prow))
        md.append("")

    # Targets
    md.append("### Targets\n")
    big = [r for r in thr if r["particles"] >= 5e5]
    hot = [(r, 100 * r["GBs"] / stream_of(r)) for r in big if stream_of(r)]
    d2 = [r for r in thr if r["scene"] == "2d_damage" and r["threads"] == 2]
    lines = []
    if hot:
        worst = min(hot, key=lambda x: x[1])
        best = max(hot, key=lambda x: x[1])
        lines.append(f"- Hot path at ≥ 70% of STREAM (10⁶ particles, out of cache): measured "
                     f"{worst[1]:.0f}% ({worst[0]['scene']}, {worst[0]['threads']} thread(s)) to {best[1]:.0f}% "
                     f"({best[0]['scene']}, {best[0]['threads']} thread(s)): "
                     f"**{'met' if worst[1] >= 70 else 'not met' if best[1] < 70 else 'met only in part'}**. "
                     "Per scene (1 thread / 2 threads): " + "; ".join(
                         f"{sc} " + " / ".join(f"{h:.0f}%" for r, h in sorted(hot, key=lambda x: x[0]['threads'])
                                               if r["scene"] == sc)
                         for sc in sorted({r["scene"] for r, _ in hot})) + ".")
    if prod:
        for th in sorted({r["threads"] for r in prod}):
            if th not in stream:
                continue
            tw = [100 * r["local_GBs"] / stream[th]["best_GBs"] for r in prod if r["threads"] == th and "local_GBs" in r]
            en = [100 * r["local_sec"] / r["sec"] for r in prod if r["threads"] == th and "local_sec" in r]
            if not tw:
                continue
            lines.append(f"- Ceiling, {th} thread(s): the local twins of the step's products reach "
                         f"{min(tw):.0f}–{max(tw):.0f}% of the STREAM taken at the start of the run, and the engine's products run at "
                         f"{min(en):.0f}–{max(en):.0f}% of their twins' speed (table above). A target of 70% of "
                         "STREAM is " + ("above" if max(tw) < 70 else "within reach of" if min(tw) >= 70 else
                                          "above some of") + " what a CSR product reaches here with no gather at all.")
    if d2:
        best = max(d2, key=lambda r: r["particle_steps_per_s"])
        big2 = [r for r in d2 if r["particles"] >= 5e5]
        lines.append(f"- 2D with damage ≥ 10 M particle-steps/s on 2 cores: {mps(best['particle_steps_per_s'])} M at "
                     f"{best['particles']:,} particles" +
                     (f", {mps(big2[0]['particle_steps_per_s'])} M at {big2[0]['particles']:,}" if big2 else "") +
                     f": **{'met' if best['particle_steps_per_s'] >= 1e7 else 'not met'}** by the engine" +
                     ("." if best['particle_steps_per_s'] >= 1e7 else " (see the prototypes below for what would meet it)."))
    # The goals of the 3D performance issue: 2 threads, 10^6 particles.
    def at_million(scene):
        r = [t for t in thr if t["scene"] == scene and t["threads"] == 2 and t["particles"] >= 5e5]
        return r[0] if r else None
    d3, d2m = at_million("3d_damage"), at_million("2d_damage")
    if d3:
        pct = 100 * d3["GBs"] / stream_of(d3) if stream_of(d3) else float("nan")
        lines.append(f"- 3D with damage ≥ 10 M particle-steps/s at 10⁶ particles, 2 threads: "
                     f"{mps(d3['particle_steps_per_s'])} M: **{'met' if d3['particle_steps_per_s'] >= 1e7 else 'not met'}**; "
                     f"≥ 60% of STREAM: {pct:.0f}% of the bytes the factored chain must move: "
                     f"**{'met' if pct >= 60 else 'not met'}**.")
        lammps = [p for p in by("peer") if p["ranks"] == 2 and abs(p["particles"] - d3["particles"]) / d3["particles"] < 0.05]
        if lammps:
            ratio = d3["particle_steps_per_s"] / lammps[0]["particle_steps_per_s"]
            lines.append(f"- ≥ 3× LAMMPS peri/pmb on the same 2 cores (3D with damage, 10⁶): {ratio:.1f}×: "
                         f"**{'met' if ratio >= 3 else 'not met'}**.")
    if d2m:
        lines.append(f"- 2D with damage ≥ 25 M particle-steps/s at 10⁶, 2 threads: {mps(d2m['particle_steps_per_s'])} M: "
                     f"**{'met' if d2m['particle_steps_per_s'] >= 2.5e7 else 'not met'}**.")
    su = [r for r in by("setup") if r.get("returncode") == 0 and "before_first_step" in r]
    if su:
        t = statistics.median(r["before_first_step"] for r in su)
        lines.append(f"- Set-up of the 3D compact tension at Dp = 1 mm (850,300 particles) ≤ 3 s: {fmt(t)} s "
                     f"(median of {len(su)}, section below): **{'met' if t <= 3 else 'not met'}**.")
    lines.append("- Whole runs end to end (Kalthoff–Winkler at 0.25 and 0.125 mm, the 3D compact tension at 1 mm to "
                 "1000 µs) and the share of output outside the steps: docs/full_runs.md (`tools/full_runs.py`).")
    md.append("\n".join(lines) + "\n")
    if su:
        md.append("### Set-up\n")
        md.append("`lpm --profile -q run cases/compact_tension.lua " + " ".join(SETUP_CASE) + "` (2 threads), "
                  f"{len(su)} processes: *before the first step* is the time from the start of the script to the "
                  "first time step (everything a user waits for: the body and its notch, the point sets, the "
                  "simulation, its trackers and first output frame); the simulation's own set-up parts are those of "
                  "`--profile` (docs/lua-api.md): the energy calibration of the damage law (`damage_law`) runs on a "
                  "second thread beside the operators and the damage-proof time step (`dt_limit`). Medians; "
                  "min–max in brackets. The first touch of fresh memory is slow on this virtual machine, so "
                  "a process started after a pause can read higher (mostly in `body`, where lpm faults the "
                  "memory of the whole set-up in on both threads before it builds the lattice: docs/memory.md).\n")
        def med(vals):
            vals = [v for v in vals if v is not None]
            return f"{fmt(statistics.median(vals))} ({fmt(min(vals))}–{fmt(max(vals))})" if vals else "–"
        srows = [["before the first step", med([r["before_first_step"] for r in su])],
                 ["lpm.simulation (set-up wall)", med([r.get("simulation") for r in su])]]
        for k in ["operators", "dt_limit", "damage_law", "(waited)", "state"]:
            srows.append([f"  {k}", med([r["parts"].get(k) for r in su])])
        for k in ["body", "remove_particles", "point_set", "crack_tracker"]:
            srows.append([f"lpm call: {k}", med([r["calls"].get(k) for r in su])])
        md.append(table(["part", "seconds"], srows))
        md.append("")
    ba = by("before_after")
    if ba:
        md.append("### Before and after\n")
        label = next((r.get("label") for r in ba if r.get("label")), "")
        md.append("The previous build's bench (`--baseline-bin-dir`" + (f": commit {label}" if label else "") +
                  ") and this one's, in turn (baseline, current, "
                  "baseline, current) in this run, at 10⁶ particles; each cell is the median over both turns of the "
                  "per-turn medians. *Whole set-up run*: wall time of the whole process of the set-up command "
                  "above (set-up, one step, output, exit), 3 processes of each build in turn. Commands: "
                  + ", ".join(sorted({f"`{r['command']}`" for r in [mach] if r.get('command')})) + ".\n")
        brows = []
        for sc in BASELINE_SCENES.split(","):
            for th in (1, 2):
                def turns(build, sc=sc, th=th):
                    return [r["particle_steps_per_s"] for r in ba if r["scene"] == sc and r["threads"] == th and r["build"] == build]
                tb, tc = turns("baseline"), turns("current")
                b = statistics.median(tb) if tb else math.nan
                c = statistics.median(tc) if tc else math.nan
                brows.append([sc, th, mps(b), " / ".join(mps(x) for x in tb), mps(c), " / ".join(mps(x) for x in tc),
                              f"{c / b:.2f}×" if b == b and c == c else "–"])
        md.append("Each turn's figure is listed, so that the spread shows: on this virtual machine two turns of the "
                  "same build can differ by 20% or more, and a ratio inside that spread is no measured change.\n")
        md.append(table(["scene", "threads", "before: M particle-steps/s", "before, per turn", "now", "now, per turn",
                         "now / before"], brows))
        md.append("")
        bs = by("before_after_setup")
        if bs:
            sb = [r["seconds"] for r in bs if r["build"] == "baseline"]
            sn = [r["seconds"] for r in bs if r["build"] == "current"]
            md.append(f"Whole set-up run (3D compact tension, Dp = 1 mm, one step): before {fmt(statistics.median(sb))} s, "
                      f"now {fmt(statistics.median(sn))} s (medians of {len(sb)} and {len(sn)}).\n")

    # Profile
    md.append("## Profile: share of each phase of a step\n")
    md.append("From `Simulation::profile()` (wall time per phase) over the timed repetitions.\n")
    prow = []
    phases = ["predict", "forces", "forces_damage", "correct", "damage", "stability_check"]
    for r in sorted(thr, key=lambda r: (r["scene"], r["particles"], r["threads"])):
        if r["particles"] < 5e4:
            continue
        p = r["profile_share"]
        bp = r["bytes_by_phase"]
        tot = sum(bp.values())
        prow.append([r["scene"], f"{r['particles']:,}", r["threads"]] +
                    [f"{100 * p.get(ph, 0):.1f}% ({100 * bp.get(ph, 0) / tot:.0f}%)" if ph in p else "–" for ph in phases])
    md.append("Each cell: share of the time (share of the bytes of `bytes_per_step`).\n")
    md.append(table(["scene", "particles", "threads"] + phases, prow))
    md.append("")

    # Skips
    sk = by("skip")
    md.append("## Skipping what a scene does not need\n")
    md.append("Each pair differs in one thing; *speed-up* is time(with) / time(without), same run, same size.\n")
    md.append(table(["skip", "particles", "threads", "with", "ms/step", "without", "ms/step", "speed-up"],
                    [[r["skip"], f"{r['particles']:,}", r["threads"], r["with"], fmt(r["sec_per_step_with"] * 1e3),
                      r["without"], fmt(r["sec_per_step_without"] * 1e3), f"{r['speedup']:.2f}×"]
                     for r in sorted(sk, key=lambda r: (r["skip"], r["threads"]))]))
    md.append("")
    md.append("Phases present (`phase_names()`): " + "; ".join(
        sorted({f"{r['skip']}: with = `{r.get('phases_with', '').strip()}`, without = `{r.get('phases_without', '').strip()}`"
                for r in sk if "phases_with" in r and r["threads"] == 1})) + ".\n")

    # Prototypes
    pr = by("prototype")
    acc = by("accuracy")
    md.append(FAR_FIELD_SKIP)
    md.append(DESIGNS_NOT_KEPT)
    md.append("## Prototypes of engine changes (bench/prototypes.hpp; not in the engine)\n")
    md.append("""- **reference**: the engine's step rebuilt on its own operators with Eigen's products (checks the rebuild: equal to the engine to round-off). The former *incremental_damage* prototype (D and `k(1 − D_b)` updated only where the history passed the strength) is now in the engine and in every variant.
- **fused_damage**: the damage phase evaluated at u_{m+1/2} inside the force phase, reusing its `δl = B u` and `S = C δl` (and `Cᵀ S`, and `f = f⁰` while undamaged): 2–3 fewer sparse products per step. Damage is then evaluated at the state whose force it weakens, instead of half a step earlier. The engine has it as the option `damage_at = "midpoint"` (scenes *_damage_midpoint above).
- **float32_operators**: B, Bᵀ, C, Cᵀ, P values in single precision, vectors in double (hand-written CSR kernels); **csr64_operators**: the same kernels in double, to separate the precision from the kernel (the engine has used this kernel since, engine/core/spmv.cpp, on Eigen's own arrays, and now reads C by its pattern and Cᵀ as pairs, which csr64 does not: *csr64* below 1× is that difference; *reference*, with Eigen's products for every operator, shows what the engine's kernels gained).
- **damage_region**: the damage phase limited to a band of ¼ of the body (rows of P, the bonds and particles they need).
- Every prototype multiplies by the CSR B, Bᵀ and P (`stress_matrix`), which the engine now replaces by their factored form (the products table): they all read slower than the engine, and what each shows is its difference from *csr64_operators* or *reference*, not from the engine.
- **stencil**: matrix-free on the full grid: δl, S, the stress and the forces from u and D on the fly with a per-particle bond mask (cuts, missing neighbours), no index arrays and no bond vectors; damage fused at u_{m+1/2}. Its force equals the engine's to round-off (accuracy table).
""")
    prows = []
    for r in sorted(pr, key=lambda r: (r["scene"], r["particles"], r["threads"], r["variant"] != "engine", r["variant"])):
        prows.append([r["scene"], f"{r['particles']:,}", r["threads"], r["variant"], mps(r["particle_steps_per_s"]),
                      f"{r['speedup_vs_engine']:.2f}×", fmt(r["GBs"]) if r.get("GBs") else "–"])
    md.append(table(["scene", "particles", "threads", "variant", "M particle-steps/s", "speed-up vs engine", "GB/s"], prows))
    md.append("")
    if acc:
        md.append("### Accuracy of the prototypes\n")
        truth = [r for r in acc if r["variant"] == "engine"]
        md.append("A 200 × 100 steel plate (Dp = 0.5 mm) with a damaged notch, stretched at 2000 /s, 10 µs "
                  "(bench/lpm_bench.cpp `fracture_scene`): damage grows from the notch. Reference: the engine at "
                  "dt/16 (dt = 0.8 Dp/c_l). *Σ D error* is the relative error of the total damage (a proxy of "
                  "the dissipated energy); *u error* is max |u − u_ref| / max |u_ref|. The engine is first order "
                  "in dt here (damage lags the force by half a step).\n")
        arows = []
        for r in sorted((r for r in acc if "dt_scale" in r), key=lambda r: (r["variant"] != "engine", r["variant"], -r["dt_scale"])):
            arows.append([r["variant"], f"dt × {r['dt_scale']:g}", r["steps"], f"{100 * r['damage_sum_rel_err']:+.2f}%",
                          fmt(r["u_rel_diff"]), f"{int(r['broken'])} / {int(r['broken_ref'])}"])
        md.append(table(["variant", "time step", "steps", "Σ D error", "u error", "particles D ≥ 0.95 / ref"], arows))
        sf = [r for r in acc if r["variant"] == "stencil_force_vs_engine"]
        if sf:
            md.append(f"\nStencil force vs engine force, random u and D on {sf[0]['particles']:,} particles: "
                      f"max relative difference {sf[0]['F_rel_diff']:.2g}.\n")

    # Peer
    peer = by("peer")
    info = (by("peer_info") or [{}])[0]
    md.append("## Against a peer: LAMMPS peridynamics\n")
    if by("peer_skipped"):
        md.append(by("peer_skipped")[0]["reason"] + "\n")
    elif peer:
        md.append(f"LAMMPS {info.get('version', '')} (Debian package), `atom_style peri`, `pair_style peri/pmb` with "
                  "horizon 1.5 a (so each particle has the same 18 neighbours as the LPM 3D lattice), a simple-cubic "
                  "block of the same particle count, `fix nve`; time per step from LAMMPS's own *Loop time* line "
                  "(median of the repetitions). The Debian build has "
                  f"{'the' if info.get('openmp_package') else 'no'} OPENMP package, so the 2-core LAMMPS figure "
                  "is 2 MPI ranks. LPM: the 3D elastic and 3D-with-damage scenes above, from the same run "
                  "(PMB also checks every bond for breakage each step).\n")
        rows_p = []
        for r in sorted(peer, key=lambda r: (r["particles"], r["ranks"])):
            def lpm_ps(scene):
                same = [t for t in thr if t["scene"] == scene and abs(t["particles"] - r["particles"]) / r["particles"] < 0.05
                        and t["threads"] == r["ranks"]]
                return same[0]["particle_steps_per_s"] if same else None
            el, dm, mid = lpm_ps("3d_elastic"), lpm_ps("3d_damage"), lpm_ps("3d_damage_midpoint")
            lam = r["particle_steps_per_s"]
            rows_p.append([f"{r['particles']:,}", f"{r['mode']} ({r['ranks']})", mps(lam),
                           mps(el) if el else "–", mps(dm) if dm else "–", mps(mid) if mid else "–",
                           f"{el / lam:.1f}× / {dm / lam:.1f}×" if el and dm else "–",
                           f"{mid / lam:.1f}×" if mid else "–"])
        md.append(table(["particles", "LAMMPS ranks", "LAMMPS M particle-steps/s", "LPM 3D elastic, same threads",
                         "LPM 3D damage, same threads", "LPM 3D damage at the midpoint", "LPM / LAMMPS (elastic / damage)",
                         "LPM at the midpoint / LAMMPS"], rows_p))
        md.append("")
        md.append("*At the midpoint*: `damage_at = \"midpoint\"`, which evaluates the damage at u_{m+1/2} inside the "
                  "force phase and so does one B u and one C δl per step instead of two; it is an option, not the "
                  "paper's order (Fig. 4), and its crack results differ (the Kalthoff–Winkler study below). The "
                  "3× target is judged on the default order.\n")

    # Convergence
    conv = by("convergence")
    md.append("## Run time against error\n")
    if conv:
        md.append("Problem (bench/lpm_bench_convergence.cpp): the fundamental longitudinal mode of a free–free "
                  "1D-strain column, 2D plane-stress steel with ν = 0.3, L = W = 0.1 m, every particle's y velocity "
                  "held at 0, started from u_x = A cos(πx/L). Closed form f = c_l/(2L), c_l = √(E/(ρ(1−ν²))) = "
                  "5108.7 m/s, the model's longitudinal speed. The frequency is fitted to the zero crossings of the "
                  "left end's mean displacement over 4 periods. Run time on 1 thread, median of the repetitions.\n")
        md.append(figure(plot_convergence, conv, docs_dir, "performance_convergence.png", "error against run time"))
        crow = []
        for r in sorted(conv, key=lambda r: (r["aspect"], r["cells"], r["dt_safety"])):
            crow.append([r["cells"], fmt(r["aspect"]), r["dt_safety"], f"{r['particles']:,}", r["steps"],
                         f"{100 * r['rel_error']:+.3f}%", fmt(r["seconds"])])
        md.append(table(["L/Dp", "W/L", "dt [Dp/c_l]", "particles", "steps", "f error", "run time [s]"], crow))
        md.append("")
        square = [r for r in conv if r["aspect"] == 1]
        for tol in (1e-2, 1e-3):
            md.append(cheapest(f"{100 * tol:g}%", [r for r in square if abs(r["rel_error"]) <= tol],
                               lambda b: f"setting L/Dp = {b['cells']} (Dp = {1e3 * b['Dp']:.3g} mm), "
                                         f"dt = {b['dt_safety']} Dp/c_l: error {100 * b['rel_error']:+.3f}% in "
                                         f"{fmt(b['seconds'])} s.",
                               "not reached by the square column in this sweep."))
        md.append("")
    kw = [r for r in by("kalthoff") if "summary" in r]
    kws = by("kalthoff_skipped")

    def at_of(r):
        return r.get("damage_at", "step_end")
    md.append("### Kalthoff–Winkler\n")
    if kw:
        md.append("`lpm run cases/kalthoff_winkler.lua dp=… dt_safety=… damage_at=…` (90 µs, 2 threads, wall time of the "
                  "whole run including set-up and output), with the case's default regularisation (`energy`: a "
                  "straight band dissipates G_f per unit area, docs/theory.md §5). Errors against the paper's "
                  "references: crack angle 70° and dissipated energy per crack 1766.27 J/m (docs/validation.md, "
                  "which discusses why the angle misses); the column *change* gives the self-convergence of U_d "
                  "from the next coarser Dp. *damage at*: "
                  "`step_end` is the paper's order (Fig. 4, the default), `midpoint` evaluates the damage at "
                  "u_{m+1/2} inside the force phase (`damage_at = 'midpoint'`).\n")
        md.append(figure(plot_kalthoff, kw, docs_dir, "performance_kalthoff.png",
                         "Kalthoff-Winkler error against run time"))
        extra = sorted({(at_of(r), r["command"]) for r in kw if r.get("command") and r["command"] != mach.get("command")})
        for at, cmd in extra:
            md.append(f"Rows with damage at {at} were measured in a separate run, on the same machine: `{cmd}`.\n")
        krows = []
        for r in sorted(kw, key=lambda r: (at_of(r) != "step_end", -r["Dp"], r["dt_safety"])):
            sm = r["summary"]
            a, ud = sm.get("crack_angle_deg"), sm.get("dissipated_energy_per_crack")
            coarser = [q for q in kw if q["dt_safety"] == r["dt_safety"] and q["Dp"] > r["Dp"] and at_of(q) == at_of(r)]
            ch = "–"
            if coarser and ud:
                q = min(coarser, key=lambda q: q["Dp"])
                u0 = q["summary"].get("dissipated_energy_per_crack")
                if u0:
                    ch = f"{100 * (ud - u0) / u0:+.1f}%"
            krows.append([at_of(r), f"{r['Dp'] * 1e3:g}", r["dt_safety"], fmt(r["seconds"]),
                          fmt(a) if a is not None else "–", f"{a - 70:+.1f}°" if a is not None else "–",
                          fmt(ud) if ud is not None else "–",
                          f"{100 * (ud - 1766.27) / 1766.27:+.1f}%" if ud is not None else "–", ch,
                          r["returncode"]])
        md.append(table(["damage at", "Dp [mm]", "dt [Dp/c_l]", "run time [s]", "angle [°]", "vs 70°", "U_d [J/m]",
                         "vs 1766.27", "U_d change from coarser Dp", "exit"], krows))
        md.append("")
        for name, key, tol, ref, unit in (("angle within 5% (3.5°)", "crack_angle_deg", 0.05, 70.0, "rel"),
                                          ("angle within 10% (7°)", "crack_angle_deg", 0.10, 70.0, "rel"),
                                          ("U_d within 5%", "dissipated_energy_per_crack", 0.05, 1766.27, "rel"),
                                          ("U_d within 10%", "dissipated_energy_per_crack", 0.10, 1766.27, "rel"),
                                          ("angle and U_d within 10%", None, 0.10, None, "both")):
            def err(r, key=key, ref=ref, unit=unit):
                if unit == "both":
                    a, u = r["summary"].get("crack_angle_deg"), r["summary"].get("dissipated_energy_per_crack")
                    if a is None or u is None:
                        return math.inf
                    return max(abs(a - 70.0) / 70.0, abs(u - 1766.27) / 1766.27)
                v = r["summary"].get(key)
                if v is None:
                    return math.inf
                return abs(v - ref) if unit == "abs" else abs(v - ref) / ref
            md.append(cheapest(name, [r for r in kw if err(r) <= tol],
                               lambda b: f"Dp = {b['Dp'] * 1e3:g} mm, dt = {b['dt_safety']} Dp/c_l, damage at "
                                         f"{at_of(b)}, {fmt(b['seconds'])} s.",
                               "not reached by any setting of this sweep."))
        md.append("")
    else:
        md.append("Not measured in this run: " + (kws[0]["reason"] if kws else "section not run") +
                  ". The hook is `run_kalthoff` in tools/bench_report.py (runs `lpm run cases/kalthoff_winkler.lua "
                  "dp=... dt_safety=...` for each `--kalthoff-dp` and `--kalthoff-safety`).\n")
    return "\n".join(md) + "\n"


def stability_md(rows, command):
    msgs = [r for r in rows if r.get("kind") == "stability_message"]
    summ = [r for r in rows if r.get("kind") == "stability_summary"]
    md = ["# Stability stress tests\n",
          "Generated by `tools/bench_report.py` from the MESSAGE lines of the stress tests "
          "(tests/engine/dynamics/test_stability.cpp, suite `stress`, built alone as `lpm_bench_stability` and run with "
          f"`-s`); the figures are the ones the tests check. Command: `{command}`.\n",
          "The tests run in CI (`ctest -L stress`). Longer variants are in suite `stress_long` "
          "(`test_engine --test-suite=stress_long --no-skip`).\n",
          """## The bound the tests use

For `ẍ = −ω² x` the predictor–corrector (Eqs. 13–17) is the map
`[x, v] → [(1 − θ²/2) x + Δt (1 − θ²/4) v, −ω² Δt x + (1 − θ²/2) v]`, θ = ωΔt, with determinant 1 and
trace 2 − θ². It conserves `Q = ω² x² + (1 − θ²/4) v²` exactly; summed over the modes of M⁻¹K,
`Q = W + K − Δt²/8 vᵀKv`. With r = Δt/Δt_crit = ω_max Δt / 2, `(1 − r²)(K + W) ≤ Q ≤ K + W`, so
`K + W ≤ Q₀ / (1 − r²)` for all time: the energy error is O((ωΔt)²), bounded, without drift (the scheme
is symplectic). Above r = 1 the top mode grows like |λ|ⁿ, λ + 1/λ = 2 − 4r² (|λ| = 1.33 at r = 1.01).
The limit is computed exactly (dense eigensolver) in the tests.
"""]
    cases = []
    for m in msgs:
        if m["case"] not in cases:
            cases.append(m["case"])
    for c in cases:
        md.append(f"## {c}\n")
        lines = [m["message"] for m in msgs if m["case"] == c and not m["message"].startswith("random seed")]
        seeds = [m["message"] for m in msgs if m["case"] == c and m["message"].startswith("random seed")]
        for l in lines:
            md.append(f"- {l}")
        if seeds:
            md.append(f"- ({', '.join(sorted(set(seeds)))})")
        md.append("")
    if summ:
        s = summ[0]
        md.append("## Result\n")
        md.append(f"Suite `stress` took {s['seconds']:.0f} s on this machine (limit for CI: 3 minutes); exit code "
                  f"{s['returncode']}.\n")
        for l in s["summary"]:
            md.append(f"    {l}")
        md.append("")
    md.append("""## Findings

- Below the limit (0.5–0.99), over 10⁵ steps, Q is conserved to ~10⁻¹¹ relative and K + W stays within the
  bound; with frozen random damage (2D plane strain, 3D) the same holds with the damaged stiffness's limit.
- Just above it (1.01–1.05), the run stops within ~50 steps with an `lpm::Error` naming the step, the time,
  Δt and the limit. With damage on, the growing mode breaks bonds before the check trips, and the message
  prints the stable limit of that *damaged* state, which is larger, so its `dt/limit` can read < 1
  (e.g. 0.61 for a run at 1.01× the undamaged limit); it therefore also prints the undamaged limit,
  where `dt/limit` reads the r the run was started with (checked by the test).
- Fully damaged regions, a body torn into four pieces, isolated particles: no NaN; momentum conserved to
  round-off (10⁻¹² of m Σ|v|), per piece where pieces separate; an isolated particle's velocity does not
  change by a bit.
- Ten times the paper's loading (Kalthoff–Winkler at 165 m/s, Dp = 2 mm): finite, damage in [0, 1] and
  non-decreasing, the plate breaks, the stability check does not trip.
""")
    return "\n".join(md) + "\n"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bin-dir", default="build/bench")
    p.add_argument("--out-dir", default="build/bench")
    p.add_argument("--docs-dir", default="docs")
    p.add_argument("--cases-dir", default="cases")
    p.add_argument("--lpm", default="none")
    p.add_argument("--lammps", default=shutil.which("lmp") or "none")
    p.add_argument("--mpirun", default=shutil.which("mpirun") or "none")
    p.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test of the whole pipeline")
    p.add_argument("--sections", default=",".join(ALL_SECTIONS))
    p.add_argument("--from-results", help="regenerate the reports from this results.jsonl, measure nothing")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--skip-sizes", default="1e5,1e6", help="sizes of the skip and prototype comparisons")
    p.add_argument("--kalthoff-dp", type=float, nargs="*", default=[1e-3, 0.5e-3, 0.25e-3])
    p.add_argument("--kalthoff-safety", type=float, nargs="*", default=[0.4, 0.8, 0.9])
    p.add_argument("--kalthoff-damage-at", nargs="*", default=["step_end", "midpoint"])
    p.add_argument("--baseline-bin-dir", default="none",
                   help="the bench programs of an earlier build: its throughput at 10^6 and its set-up, "
                        "measured in this run beside this build's (docs/performance.md 'Before and after')")
    p.add_argument("--baseline-lpm", default="none", help="that build's lpm (for the set-up)")
    p.add_argument("--baseline-label", default="", help="what the earlier build is (a commit), for the report")
    args = p.parse_args()
    # The bench programs run as lpm runs (scripting/main.cpp, docs/memory.md, docs/threads.md):
    # huge pages and a heap that keeps freed blocks, sleeping OpenMP waiters, unless the
    # caller chose otherwise.
    if "glibc.malloc." not in os.environ.get("GLIBC_TUNABLES", ""):
        ours = "glibc.malloc.hugetlb=1:glibc.malloc.mmap_max=0:glibc.malloc.trim_threshold=1099511627776"
        given = os.environ.get("GLIBC_TUNABLES", "")
        os.environ["GLIBC_TUNABLES"] = given + ":" + ours if given else ours
    if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
        os.environ["OMP_WAIT_POLICY"] = "passive"
    command = "cmake --build build --target bench" if not args.quick else "cmake --build build --target bench (LPM_BENCH_ARGS=--quick)"

    if args.from_results:
        rows = [json.loads(l) for l in open(args.from_results) if l.strip()]
    else:
        sections = args.sections.split(",")
        os.makedirs(args.out_dir, exist_ok=True)
        path = os.path.join(args.out_dir, "results.jsonl")
        rows = JsonlLog(path)
        rows.append(dict(machine_info(), command="/usr/bin/python3 tools/bench_report.py " + " ".join(sys.argv[1:])))
        bench = os.path.join(args.bin_dir, "lpm_bench")
        conv = os.path.join(args.bin_dir, "lpm_bench_convergence")
        reps = ["--reps", str(args.reps)]
        sizes = "2e3,1e4" if args.quick else "1e4,1e5,1e6"
        if args.quick:
            args.kalthoff_dp, args.kalthoff_safety = [2e-3], [0.8]
        rep_s = ["--rep-seconds", "0.05" if args.quick else "0.5"]
        if "stream" in sections:
            rows += run_jsonl([bench, "stream", "--threads", "1,2"])
        if "products" in sections:
            rows += run_jsonl([bench, "products", "--sizes", "2e4" if args.quick else "1e6", "--threads", "1,2",
                               "--reps", "3" if args.quick else "9"])
        if "throughput" in sections:
            rows += run_jsonl([bench, "throughput", "--sizes", sizes, "--threads", "1,2"] + reps + rep_s)
            if True:
                rows += run_jsonl([bench, "throughput", "--scenes", "3d_elastic,2d_damage_midpoint,3d_damage_midpoint",
                               "--sizes", sizes, "--threads", "1,2"] + reps + rep_s)
        if "skips" in sections:
            rows += run_jsonl([bench, "skips", "--sizes", "2e3" if args.quick else args.skip_sizes, "--threads", "1,2"] + reps + rep_s)
        if "prototypes" in sections:
            rows += run_jsonl([bench, "prototypes", "--sizes", "2e3" if args.quick else args.skip_sizes, "--threads", "1,2"] + reps + rep_s)
        if "accuracy" in sections:
            rows += run_jsonl([bench, "accuracy"])
        if "convergence" in sections:
            if args.quick:
                rows += run_jsonl([conv, "--cells", "10,20", "--safety", "0.5,0.9", "--reps", "1"])
            else:
                rows += run_jsonl([conv, "--cells", "10,20,40,80,160", "--safety", "0.2,0.4,0.6,0.8,0.9", "--reps", "3"])
                rows += run_jsonl([conv, "--cells", "40", "--safety", "0.8", "--aspect", "0.25", "--reps", "3"])
                rows += run_jsonl([conv, "--cells", "40", "--safety", "0.8", "--aspect", "2", "--reps", "3"])
        if "peer" in sections:
            rows += run_peer(args, [2e3] if args.quick else [1e4, 1e5, 1e6], 1 if args.quick else args.reps,
                             [r for r in rows if r.get("kind") == "throughput"])
        if "setup" in sections:
            rows += run_setup(args, 1 if args.quick else args.reps)
        if args.baseline_bin_dir != "none" and not args.quick:
            rows += run_baseline(args, bench, reps + rep_s)
        if "kalthoff" in sections:
            rows += run_kalthoff(args)
        if "stability" in sections:
            rows += run_stability(args)
        end = machine_info()
        end["kind"] = "machine_end"
        rows.append(end)
        log(f"wrote {path} ({len(rows)} lines)")
        rows = list(rows)

    os.makedirs(args.docs_dir, exist_ok=True)
    kinds = {r.get("kind") for r in rows}
    if kinds & {"throughput", "stream", "skip", "prototype", "convergence", "peer", "kalthoff"}:
        with open(os.path.join(args.docs_dir, "performance.md"), "w") as f:
            f.write(performance_md(rows, args.docs_dir, command))
        log(f"wrote {os.path.join(args.docs_dir, 'performance.md')}")
    if "stability_summary" in kinds:
        with open(os.path.join(args.docs_dir, "stability.md"), "w") as f:
            f.write(stability_md(rows, command))
        log(f"wrote {os.path.join(args.docs_dir, 'stability.md')}")
    failed = [r for r in rows if r.get("kind") == "stability_summary" and r["returncode"] != 0]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
