#!/usr/bin/python3
"""Runs the paper's four benchmarks and regenerates docs/validation.md whole.

    /usr/bin/python3 tools/validation.py            # paper sizes but KW 0.125 mm (~20 min here)
    /usr/bin/python3 tools/validation.py --full     # adds Kalthoff-Winkler at Dp = 0.125 mm
    /usr/bin/python3 tools/validation.py --quick    # coarse sizes only (minutes)
    /usr/bin/python3 tools/validation.py --report-only   # reuse the runs in build/validation
    /usr/bin/python3 tools/validation.py --calibrated    # section 5: l* from tools/calibrate_lstar.py

Runs go to build/validation/ (HDF5, XDMF, PNG); the report's figures to docs/validation/.
Hand-written observations in tools/validation_notes.md are included verbatim.
Needs Debian's python3-numpy, python3-h5py, python3-matplotlib.
"""
import argparse
import math
import os
import shutil
import subprocess
import sys
import time

import h5py
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RUNS = os.path.join(ROOT, "build", "validation")
FIGS = os.path.join(ROOT, "docs", "validation")
LPM = os.path.join(ROOT, "build", "lpm")


def runs(quick, full):
    """(case, label, parameters) for every run of the report."""
    kw = [0.5e-3] if quick else [0.5e-3, 0.25e-3] + ([0.125e-3] if full else [])
    br = [0.5e-3] if quick else [0.5e-3, 0.25e-3, 0.125e-3]
    out = []
    for dp in kw:
        out.append(("kalthoff_winkler", f"kw_dp{dp*1e3:g}mm", {"dp": dp}))
    for dp in br:
        out.append(("crack_branching", f"br_dp{dp*1e3:g}mm", {"dp": dp}))
    out.append(("john_shah", "js_sweep", {"sweep": 1, "bisections": 1 if quick else 2}))
    for U in (0.304, 1.375, 3.318, 3.993):
        t_end = 500e-6 if U == 0.304 else 1000e-6
        out.append(("compact_tension", f"ct_U{U:g}", {"U": U, "t_end": t_end}))
    for model in ("plane_strain", "3d"):
        out.append(("compact_tension", f"ct_U3.993_{model}", {"U": 3.993, "model": model}))
    return out


CALIBRATION = os.path.join(RUNS, "lstar_calibration.json")


def calibration():
    """Rows of build/validation/lstar_calibration.json (tools/calibrate_lstar.py)."""
    if not os.path.exists(CALIBRATION):
        return []
    import json
    return json.load(open(CALIBRATION))


def cal_runs():
    """(case, label, parameters) of section 5: the benchmarks with l* calibrated on the strip."""
    f = {(r["material"], round(r["dp_mm"], 6)): float(f"{r['factor']:.4g}") for r in calibration() if r["status"] == "calibrated"}
    out = []
    for dp in (0.5e-3, 0.25e-3):
        if ("kw", dp * 1e3) in f:
            out.append(("kalthoff_winkler", f"kw_cal_dp{dp*1e3:g}mm", {"dp": dp, "lstar_factor": f[("kw", dp * 1e3)]}))
    for dp in (0.5e-3, 0.25e-3):
        if ("branching", dp * 1e3) in f:
            out.append(("crack_branching", f"br_cal_dp{dp*1e3:g}mm", {"dp": dp, "lstar_factor": f[("branching", dp * 1e3)]}))
    if ("john_shah", 1.0) in f:
        out.append(("john_shah", "js_cal_sweep", {"sweep": 1, "bisections": 2, "lstar_factor": f[("john_shah", 1.0)]}))
    return out


def run(case, label, params):
    os.makedirs(RUNS, exist_ok=True)
    outfile = os.path.join(RUNS, label + ".h5")
    args = [LPM, "--quiet", "run", os.path.join(ROOT, "cases", case + ".lua")]
    # The report's runs are the paper's rule (l* = lstar_factor x Dp, Eq. 10) unless a run
    # names its regularisation: the cases default to the energy-consistent one.
    params = {"regularization": "paper", **params}
    args += [f"{k}={v}" for k, v in params.items()] + [f"out={outfile}"]
    t0 = time.time()
    print("running", " ".join(args[2:]), flush=True)
    subprocess.run(args, check=True, cwd=RUNS)
    return time.time() - t0


def summary(path):
    with h5py.File(path, "r") as f:
        if "summary" not in f:
            return {}
        return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f["summary"].attrs.items()}


def series(path, name):
    with h5py.File(path, "r") as f:
        s = f["series"]
        return np.array(s["time"]), np.array(s[name]) if name in s else None


def fmt(v, digits=4):
    if isinstance(v, str):
        return v
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(v):
        return "—"
    return f"{v:.{digits}g}"


def band(ok):
    return "yes" if ok else "**no**"


def plot(xlabel, ylabel, curves, path, hline=None, title=None):
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=120)
    for x, y, lab in curves:
        ax.plot(x, y, label=lab, lw=1.2)
    if hline is not None:
        ax.axhline(hline[0], color="k", ls="--", lw=0.8, label=hline[1])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return os.path.relpath(path, os.path.join(ROOT, "docs"))


def copy_pictures(label):
    got = []
    for name in sorted(os.listdir(RUNS)):
        if name.startswith(label + "_damage_") and name.endswith(".png"):
            shutil.copy(os.path.join(RUNS, name), os.path.join(FIGS, name))
            got.append(name)
    return got


def pictures_md(names):
    return " ".join(f"![{n}](validation/{n})" for n in names)


def path(label):
    return os.path.join(RUNS, label + ".h5")


def curve_label(p):
    """Legend of a run's curves: its particle size and l* factor."""
    return f"Dp = {p['dp']*1e3:g} mm, l*/Dp = {p.get('lstar_factor', 1):g}"


def particle_count(label):
    with h5py.File(path(label), "r") as f:
        return int(f.attrs.get("particles", 0))


def balance_dissipation(label):
    """(W_ext - kinetic - strain) at the end per unit depth [J/m]: all damage, from the energy balance."""
    with h5py.File(path(label), "r") as f:
        s = f["series"]
        th = float(f.attrs.get("thickness", float("nan")))
        if "external_work" not in s:
            return float("nan")
        return float(s["external_work"][-1] - s["kinetic_energy"][-1] - s["strain_energy"][-1]) / th


def forward_path(label, name, origin):
    """Length of the polyline through the tip positions at which the tip is farther from the
    origin than ever before: the tracker's path length without its jumps back and forth."""
    with h5py.File(path(label), "r") as f:
        key = f"crack/{name}/tip"
        if key not in f["series"]:
            return float("nan")
        tip = np.array(f["series"][key])
    o = np.array(origin)
    pts, best = [o], 0.0
    for p in tip:
        d = float(np.linalg.norm(p - o))
        if d > best + 1e-12:
            pts.append(p)
            best = d
    return float(np.sum(np.linalg.norm(np.diff(np.array(pts), axis=0), axis=1)))


def kw_section(items, timings, title, tag):
    """Kalthoff-Winkler table, figures and pictures; tag prefixes the figure names."""
    md = [title, "",
          "| Dp [mm] | l*/Dp | particles | run time [s] | angle [°] (65–75) | U_d upper [J/m] (1766.27 ± 10%) | "
          "U_d lower [J/m] | G_f × forward tip path [J/m] (1766.27 ± 10%) | energy balance per crack [J/m] | initiation [µs] (≈25) | max tip speed [m/s] (< 2803) | symmetry error |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ecurves, vcurves, energies = [], [], []
    for label, p in items:
        s = summary(path(label))
        n = particle_count(label)
        ang, ud = float(s.get("crack_angle_deg", float("nan"))), float(s.get("dissipated_energy_per_crack", float("nan")))
        vmax = float(s.get("max_tip_speed", float("nan")))
        fp = 22130 * forward_path(label, "upper", (0.050, 0.125))
        energies.append((p["dp"], ud))
        md.append(f"| {p['dp']*1e3:g} | {p.get('lstar_factor', 1):g} | {n} | {timings.get(label, float('nan')):.0f} | {fmt(ang)} ({band(65 <= ang <= 75)}) | "
                  f"{fmt(ud)} ({band(abs(ud/1766.27-1) <= 0.10)}) | {fmt(s.get('dissipated_energy_lower'))} | "
                  f"{fmt(fp)} ({band(abs(fp/1766.27-1) <= 0.10)}) | {fmt(balance_dissipation(label) / 2)} | "
                  f"{fmt(float(s.get('initiation_time', float('nan')))*1e6)} | {fmt(vmax)} ({band(vmax < 2803)}) | "
                  f"{fmt(s.get('symmetry_error'), 3)} |")
        t, L = series(path(label), "crack/upper/length")
        if L is not None:
            ecurves.append((t * 1e6, 22130 * L, curve_label(p)))
        t, v = series(path(label), "crack/upper/speed")
        if v is not None:
            vcurves.append((t * 1e6, v, curve_label(p)))
    md.append("")
    e = dict(energies)
    if 0.25e-3 in e and 0.125e-3 in e:
        ch = abs(e[0.125e-3] / e[0.25e-3] - 1)
        md.append(f"Change of the dissipated energy from Dp = 0.25 to 0.125 mm: {ch*100:.1f}% "
                  f"(band < 10%: {band(ch < 0.10)}).")
        md.append("")
    if ecurves:
        md.append(f"![KW energy]({plot('t [µs]', 'U_d upper crack [J/m]', ecurves, os.path.join(FIGS, tag + 'kw_energy.png'), (1766.27, '1766.27 J/m'))})")
    if vcurves:
        md.append(f"![KW speed]({plot('t [µs]', 'tip speed [m/s]', vcurves, os.path.join(FIGS, tag + 'kw_speed.png'), (2803, 'c_R = 2803 m/s'))})")
    md.append("")
    for label, p in items:
        md += [f"Damage, Dp = {p['dp']*1e3:g} mm, l*/Dp = {p.get('lstar_factor', 1):g} (25, 45, 64, 90 µs):", "",
               pictures_md(copy_pictures(label)), ""]
    return md


def br_section(items, timings, title, tag):
    md = [title, "",
          "| Dp [mm] | l*/Dp | particles | run time [s] | branched | branching time [µs] (31–34 [D]) | branching x [mm] (60–70) | "
          "branch angle [°] (27 theory, ≈23 [D]) | max tip speed [m/s] (< 1271) | U_d [J/m] (0.34–0.39 at 80 µs [C]) | "
          "energy balance [J/m] | symmetry error |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    ecurves, vcurves = [], []
    for label, p in items:
        s = summary(path(label))
        n = particle_count(label)
        bx = float(s.get("branching_x", float("nan"))) * 1e3
        tb = float(s.get("branching_time", float("nan"))) * 1e6
        ud = float(s.get("dissipated_energy", float("nan")))
        vmax = float(s.get("max_tip_speed", float("nan")))
        md.append(f"| {p['dp']*1e3:g} | {p.get('lstar_factor', 1):g} | {n} | {timings.get(label, float('nan')):.0f} | {fmt(s.get('branched'))} | "
                  f"{fmt(tb)} ({band(31 <= tb <= 34)}) | {fmt(bx)} ({band(60 <= bx <= 70)}) | "
                  f"{fmt(s.get('branch_angle_deg'))} | {fmt(vmax)} ({band(vmax < 1271)}) | {fmt(ud)} ({band(0.34 <= ud <= 0.39)}) | "
                  f"{fmt(balance_dissipation(label))} | "
                  f"{fmt(s.get('symmetry_error'), 3)} |")
        t, e = series(path(label), "dissipated_energy")
        if e is not None:
            ecurves.append((t * 1e6, e, curve_label(p)))
        t, v = series(path(label), "crack/upper/speed")
        if v is not None:
            vcurves.append((t * 1e6, v, curve_label(p)))
    md.append("")
    if ecurves:
        md.append(f"![branching energy]({plot('t [µs]', 'dissipated energy [J/m]', ecurves, os.path.join(FIGS, tag + 'br_energy.png'))})")
    if vcurves:
        md.append(f"![branching speed]({plot('t [µs]', 'upper tip speed [m/s]', vcurves, os.path.join(FIGS, tag + 'br_speed.png'), (1271, '0.6 c_R'))})")
    md.append("")
    for label, p in items:
        md += [f"Damage, Dp = {p['dp']*1e3:g} mm, l*/Dp = {p.get('lstar_factor', 1):g} (30, 40, 60, 80 µs):", "",
               pictures_md(copy_pictures(label)), ""]
    return md


def js_rows(label):
    csv = os.path.join(RUNS, label + "_sweep.csv")
    rows, gt = [], float("nan")
    if os.path.exists(csv):
        for line in open(csv):
            if line.startswith("# gamma_t"):
                gt = float(line.split(",")[1])
            elif line[0].isdigit():
                g, o, a, f = line.strip().split(",")
                rows.append((float(g), o, float(a), float(f)))
    return rows, gt


def js_section(label, p, title, tag, compare=None):
    csv = os.path.join(RUNS, label + "_sweep.csv")
    md = [title, ""]
    if not os.path.exists(csv):
        return md + [f"(no sweep on disk: `{os.path.relpath(csv, ROOT)}`)", ""]
    rows, gt = js_rows(label)
    md += [f"l*/Dp = {p.get('lstar_factor', 1):g}: γ_t = {fmt(gt)} (band 0.70–0.80: {band(0.70 <= gt <= 0.80)}; experiment 0.77, paper's LPM 0.76).", "",
           "| γ | crack origin | initial angle from vertical [°] (LEFM: 22 at 0.5, 30 at 0.72) | peak force [kN/m] | peak force, 50.8 mm [kN] |",
           "|---|---|---|---|---|"]
    for g, o, a, f in rows:
        md.append(f"| {g:.4f} | {o} | {fmt(a)} | {f/1e3:.2f} | {f*0.0508/1e3:.3f} |")
    md.append("")
    curves = [([r[0] for r in rows], [r[3]/1e3 for r in rows], f"LPM, l*/Dp = {p.get('lstar_factor', 1):g}")]
    if compare:
        crow, _ = js_rows(compare[0])
        if crow:
            curves.append(([r[0] for r in crow], [r[3]/1e3 for r in crow], f"LPM, l*/Dp = {compare[1]:g}"))
    md.append(f"![JS peak force]({plot('γ', 'peak force [kN/m]', curves, os.path.join(FIGS, tag + 'js_peak_force.png'))})")
    md.append("")
    return md


def report(plan, timings, cal_plan=()):
    os.makedirs(FIGS, exist_ok=True)
    md = ["# Validation: the paper's four benchmarks", "",
          "Regenerated whole by `/usr/bin/python3 tools/validation.py` "
          f"({time.strftime('%Y-%m-%d')}). Reference values and their status ([C] confirmed, "
          "[P] paper, [D] derived, [U] uncertain) are from `../shared/reference/benchmarks.md`. "
          "Bands are those of the project's issue 4.", "",
          "Every run here uses the paper's rule, `regularization=paper` (l* = lstar_factor × Dp, "
          "Eq. 10). The engine's default is now the energy-consistent regularisation "
          "(docs/theory.md §5), whose benchmark runs are not in this report yet.", ""]
    by_case = {}
    for case, label, params in plan:
        by_case.setdefault(case, []).append((label, params))

    if "kalthoff_winkler" in by_case:
        md += kw_section(by_case["kalthoff_winkler"], timings, "## 1. Kalthoff–Winkler", "")
    if "crack_branching" in by_case:
        md += br_section(by_case["crack_branching"], timings, "## 2. Dynamic crack branching", "")
    if "john_shah" in by_case:
        label, p = by_case["john_shah"][0]
        md += js_section(label, p, "## 3. John–Shah three-point bending", "")

    # --- compact tension ---------------------------------------------------------------------
    if "compact_tension" in by_case:
        md += ["## 4. Dynamic compact tension (geometry reconstructed [U])", "",
               "| run | model | U [m/s] | branched (expected) | branching time [µs] (≈125) | branching radius [mm] | most crossings | peak reaction [kN] | peak load force [kN] | max tip speed [m/s] |",
               "|---|---|---|---|---|---|---|---|---|---|"]
        rcurves, rcurves3 = [], []
        for label, p in by_case["compact_tension"]:
            s = summary(path(label))
            U = p["U"]
            expect = 1 if U > 2 else 0
            br = int(float(s.get("branched", -1)))
            md.append(f"| {label} | {p.get('model', 'plane_stress')} | {U:g} | {br} ({expect}: {band(br == expect)}) | "
                      f"{fmt(float(s.get('branching_time', float('nan')))*1e6)} | {fmt(float(s.get('branching_radius', float('nan')))*1e3)} | "
                      f"{fmt(s.get('max_crossings'))} | {fmt(float(s.get('peak_reaction', float('nan')))/1e3)} | "
                      f"{fmt(float(s.get('peak_load_force', float('nan')))/1e3)} | "
                      f"{fmt(s.get('max_tip_speed'))} |")
            t, r = series(path(label), "reaction/support")
            if r is not None:
                (rcurves3 if U == 3.993 else rcurves).append((t * 1e6, r / 1e3, f"{p.get('model', 'plane_stress')}, U = {U:g}"))
        md.append("")
        if rcurves:
            md.append(f"![CT reactions]({plot('t [µs]', 'reaction Σσ_xx ΔA [kN]', rcurves, os.path.join(FIGS, 'ct_reaction.png'))})")
        if rcurves3:
            md.append(f"![CT 2D/3D]({plot('t [µs]', 'reaction Σσ_xx ΔA [kN]', rcurves3, os.path.join(FIGS, 'ct_reaction_models.png'), title='U = 3.993 m/s')})")
        md.append("")
        for label, p in by_case["compact_tension"]:
            md += [f"Damage, {label}:", "", pictures_md(copy_pictures(label)), ""]

    # --- 5. calibrated l* -----------------------------------------------------------------
    cal = calibration()
    if cal or cal_plan:
        md += ["## 5. With l* calibrated to the strip's G_f", "",
               "`tools/calibrate_lstar.py` bisects `lstar_factor` (l* = factor × Dp) until the pulled strip of "
               "`cases/lib/strip_energy.lua` dissipates G_f × width × thickness (ratio 1 within 2%), keeping "
               "l* < l_ch = 2 G_f E/σ_U² (Eq. 10). This is our procedure, not the paper's: the paper calibrated "
               "l* with three-point bending and Li's method and found l* ~ Dp. The variants rerun the strip at the "
               "calibrated factor (and at factor 1) with half and twice the pull rate, length and width: they show how "
               "well defined the target is (see the notes below). 'band columns': particles with D ≥ 0.95 per column "
               "of the strip; 'partial share': the part of the Eq. 8 bookkeeping of the damage field in particles "
               "with 0 < D < 0.95. Table: `build/validation/lstar_calibration.csv`.", "",
               "| material | Dp [mm] | l_ch [mm] | strip L × W [mm] | ratio at l* = Dp (variants) | factor (max l_ch/Dp) | ratio | "
               "band columns | partial share | KE/diss | ratio over the variants: rate/2, 2 rate, L/2, 2L, W/2, 2W |",
               "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in cal:
            v = r.get("variants", {})
            s1 = r.get("spread_factor1")
            md.append(f"| {r['material']} | {r['dp_mm']:g} | {r['lch_mm']:.3g} | {r['L_mm']:.3g} × {r['W_mm']:.3g} | "
                      f"{fmt(r['ratio_paper_factor1'], 3)}" + (f" ({s1[0]:.2f}–{s1[1]:.2f})" if s1 else "") + " | "
                      f"{r['factor']:.4g} ({r['factor_max']:.3g})"
                      f"{'' if r['status'] == 'calibrated' else ' **' + r['status'] + '**'} | {r['ratio']:.3f} | "
                      f"{r['per_column']:.2f} | {r['partial_share']:.2f} | {r['KE_over_diss']:.2f} | "
                      + ", ".join(f"{x:.2f}" for x in v.values()) + " |")
        md.append("")
        curves = []
        for r in cal:
            ev = sorted(r.get("evaluations", []))
            if ev:
                curves.append(([e[0] for e in ev], [e[1] for e in ev], f"{r['material']}, Dp = {r['dp_mm']:g} mm"))
        if curves:
            fig, ax = plt.subplots(figsize=(6, 3.6), dpi=120)
            for x, y, lab in curves:
                ax.plot(x, y, "o-", ms=3, lw=0.8, label=lab)
            ax.axhline(1, color="k", ls="--", lw=0.8)
            ax.set_xscale("log")
            ax.set_xlabel("lstar_factor = l*/Dp")
            ax.set_ylabel("strip: dissipated / (G_f W t)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(os.path.join(FIGS, "cal_strip_ratio.png"))
            plt.close(fig)
            md += ["![strip ratio against lstar_factor](validation/cal_strip_ratio.png)", ""]
        md.append("")
        by_cal = {}
        for case, label, params in cal_plan:
            by_cal.setdefault(case, []).append((label, params))
        if "kalthoff_winkler" in by_cal:
            md += kw_section(by_cal["kalthoff_winkler"], timings, "### 5.1 Kalthoff–Winkler, calibrated l*", "cal_")
        if "crack_branching" in by_cal:
            md += br_section(by_cal["crack_branching"], timings, "### 5.2 Dynamic crack branching, calibrated l*", "cal_")
        if "john_shah" in by_cal:
            label, p = by_cal["john_shah"][0]
            md += js_section(label, p, "### 5.3 John–Shah, calibrated l*", "cal_", compare=("js_sweep", 1))

    notes = os.path.join(ROOT, "tools", "validation_notes.md")
    if os.path.exists(notes):
        md += [open(notes).read()]
    with open(os.path.join(ROOT, "docs", "validation.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    print("wrote docs/validation.md")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="coarse particle sizes only")
    ap.add_argument("--full", action="store_true", help="add Kalthoff-Winkler at Dp = 0.125 mm")
    ap.add_argument("--report-only", action="store_true", help="reuse existing runs")
    ap.add_argument("--calibrated", action="store_true",
                    help="run only section 5: the benchmarks with the factors of build/validation/lstar_calibration.json")
    ap.add_argument("--only", default="", help="comma-separated case names to run (the report still covers all runs on disk)")
    a = ap.parse_args()
    plan = runs(a.quick, a.full)
    if a.only:
        keep = set(a.only.split(","))
        plan = [r for r in plan if r[0] in keep]
    timings = {}
    tfile = os.path.join(RUNS, "timings.txt")
    if os.path.exists(tfile):
        for line in open(tfile):
            k, v = line.split()
            timings[k] = float(v)
    if a.calibrated:
        plan = cal_runs()
    if not a.report_only:
        for case, label, params in plan:
            timings[label] = run(case, label, params)
            with open(tfile, "w") as f:
                for k, v in timings.items():
                    f.write(f"{k} {v}\n")
    # The report covers every run on disk, also those --only did not repeat.
    on_disk = lambda r: os.path.exists(os.path.join(RUNS, r[1] + ".h5")) or os.path.exists(os.path.join(RUNS, r[1] + "_sweep.csv"))
    report([r for r in runs(a.quick, a.full) if on_disk(r) or r[0] == "john_shah"], timings,
           [r for r in cal_runs() if on_disk(r)])


if __name__ == "__main__":
    sys.exit(main())
