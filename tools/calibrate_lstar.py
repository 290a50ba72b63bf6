#!/usr/bin/python3
"""Calibrates lstar_factor (l* = factor x Dp) so that the pulled strip of
cases/lib/strip_energy.lua dissipates G_f per unit crack area (ratio 1 within --tol).

    /usr/bin/python3 tools/calibrate_lstar.py --material kw --dp 0.5e-3
    /usr/bin/python3 tools/calibrate_lstar.py --standard     # KW 0.5/0.25, JS 1, branching 0.5/0.25 mm

Bisection in log(factor) between 1 (the paper) and 0.98 l_ch/Dp (Eq. 10 needs
l* < l_ch = 2 G_f E / sigma_U^2; the engine refuses larger l*). If the ratio is still above 1
at the upper end, the calibration is impossible and is reported as such (with the lowest
ratio reached). At the calibrated factor (and at factor 1) the strip is rerun at half and
twice its pull rate, length and width, to show how well defined the target is.

This is our procedure, not the paper's: the paper calibrated l* with three-point bending
tests and Li's method (Section 2.2). Results are merged into
build/validation/lstar_calibration.json and .csv (one row per material and Dp).
Runs build/lpm with nice -n 10, one at a time.
"""
import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LPM = os.path.join(ROOT, "build", "lpm")
STRIP = os.path.join(ROOT, "cases", "lib", "strip_energy.lua")
OUT = os.path.join(ROOT, "build", "validation")
MATERIALS = {  # E, sigma_U, G_f (as in the strip script and benchmarks.md)
    "kw": (190e9, 1.9e9, 22130),
    "branching": (32e9, 4.5e6, 3),
    "john_shah": (28e9, 8e6, 22),
    "ct": (36e9, 3.8e6, 65),
}
STANDARD = [("kw", 0.5e-3), ("kw", 0.25e-3), ("john_shah", 1e-3), ("branching", 0.5e-3), ("branching", 0.25e-3)]


def lch(material):
    E, s, gf = MATERIALS[material]
    return 2 * gf * E / s ** 2


def strip(material, dp, factor, **extra):
    """Runs the strip once; returns the numbers of its output lines."""
    args = ["nice", "-n", "10", LPM, "--quiet", "run", STRIP, f"material={material}", f"dp={dp}",
            f"lstar_factor={factor:.6g}"] + [f"{k}={v}" for k, v in extra.items()]
    r = subprocess.run(args, capture_output=True, text=True, cwd=OUT)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{r.stderr}")
    text = r.stdout
    out = {"factor": factor}
    for key in ("ratio", "KE/diss", "SE/diss", "pred", "partial", "diss/pred", "L", "W"):
        m = re.search(r"(?<![\w/])" + re.escape(key) + r"=([-+0-9.eE]+|nan|inf)", text)
        out[key] = float(m.group(1)) if m else float("nan")
    m = re.search(r"per column: ([0-9.]+)", text)
    out["per_column"] = float(m.group(1)) if m else float("nan")
    return out


def calibrate(material, dp, tol=0.02, max_iter=14, log=print):
    fmax = 0.98 * lch(material) / dp
    evals = []

    def ev(f):
        r = strip(material, dp, f)
        evals.append(r)
        log(f"  {material} dp={dp*1e3:g} mm factor={f:.4g}: ratio={r['ratio']:.4f} "
            f"(band columns {r['per_column']:.2f}, partial share {r['partial']:.2f}, KE/diss {r['KE/diss']:.2f})")
        return r

    lo, hi = 1.0, fmax
    rlo = ev(lo)
    if rlo["ratio"] < 1:  # already below G_f at the paper's l* (not expected)
        hi, lo = lo, 0.05
        rlo = ev(lo)
    rhi = ev(hi)
    best = min(evals, key=lambda r: abs(r["ratio"] - 1))
    status = "calibrated" if abs(best["ratio"] - 1) <= tol else ""
    if not status and rhi["ratio"] > 1 and rlo["ratio"] > 1:
        status = "impossible"
    elif not status:
        for _ in range(max_iter):
            f = math.sqrt(lo * hi)
            r = ev(f)
            if abs(r["ratio"] - 1) <= tol:
                break
            if r["ratio"] > 1:
                lo = f
            else:
                hi = f
        best = min(evals, key=lambda r: abs(r["ratio"] - 1))
        status = "calibrated" if abs(best["ratio"] - 1) <= tol else "not within tol (ratio jumps)"
    row = {"material": material, "dp_mm": dp * 1e3, "lch_mm": lch(material) * 1e3,
           "factor_max": fmax / 0.98, "status": status, "factor": best["factor"],
           "ratio": best["ratio"], "per_column": best["per_column"], "partial_share": best["partial"],
           "KE_over_diss": best["KE/diss"], "L_mm": best["L"], "W_mm": best["W"],
           "ratio_paper_factor1": evals[0]["ratio"] if evals[0]["factor"] == 1.0 else float("nan"),
           "evaluations": [(e["factor"], e["ratio"]) for e in evals]}
    # How well defined is the target? The strip at half and twice the pull rate, length and
    # width, at the calibrated factor and at the paper's factor 1.
    row["variants"] = variants(material, dp, best["factor"], best["L"], best["W"])
    row["variants_factor1"] = variants(material, dp, 1.0, best["L"], best["W"])
    row["ratio_half_rate"] = row["variants"]["rate/2"]
    row["ratio_double_L"] = row["variants"]["2L"]
    v, v1 = list(row["variants"].values()), list(row["variants_factor1"].values())
    row["spread"] = [min(v), max(v)]
    row["spread_factor1"] = [min(v1), max(v1)]
    log(f"  -> {status}: factor {row['factor']:.4g}, ratio {row['ratio']:.4f}; variants "
        + ", ".join(f"{k} {x:.3f}" for k, x in row["variants"].items())
        + f"; at factor 1: {min(v1):.3f}-{max(v1):.3f}")
    return row


def variants(material, dp, factor, L_mm, W_mm):
    out = {}
    for name, extra in (("rate/2", {"rate": 0.5}), ("2 rate", {"rate": 2}),
                        ("L/2", {"L": 0.5 * L_mm * 1e-3}), ("2L", {"L": 2 * L_mm * 1e-3}),
                        ("W/2", {"W": 0.5 * W_mm * 1e-3}), ("2W", {"W": 2 * W_mm * 1e-3})):
        out[name] = strip(material, dp, factor, **extra)["ratio"]
    return out


def save(rows):
    os.makedirs(OUT, exist_ok=True)
    path = os.path.join(OUT, "lstar_calibration.json")
    table = {}
    if os.path.exists(path):
        for r in json.load(open(path)):
            table[(r["material"], r["dp_mm"])] = r
    for r in rows:
        table[(r["material"], r["dp_mm"])] = r
    out = sorted(table.values(), key=lambda r: (r["material"], -r["dp_mm"]))
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    keys = ["material", "dp_mm", "lch_mm", "factor_max", "status", "factor", "ratio", "ratio_paper_factor1",
            "per_column", "partial_share", "KE_over_diss", "ratio_half_rate", "ratio_double_L", "spread", "spread_factor1",
            "L_mm", "W_mm"]
    with open(os.path.join(OUT, "lstar_calibration.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in out:
            w.writerow([f"{r[k]:.4g}" if isinstance(r.get(k), float)
                        else "-".join(f"{x:.3g}" for x in r[k]) if isinstance(r.get(k), list) else r.get(k) for k in keys])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--material", choices=sorted(MATERIALS))
    ap.add_argument("--dp", type=float, help="particle spacing [m]")
    ap.add_argument("--standard", action="store_true", help="the set used in docs/validation.md")
    ap.add_argument("--tol", type=float, default=0.02)
    ap.add_argument("--variants-only", action="store_true",
                    help="keep the stored factors; only (re)compute the rate/length/width variants")
    a = ap.parse_args()
    todo = STANDARD if a.standard else [(a.material, a.dp)]
    if not todo[0][0] or not todo[0][1]:
        ap.error("give --material and --dp, or --standard")
    if a.variants_only:
        stored = {(r["material"], r["dp_mm"]): r for r in json.load(open(os.path.join(OUT, "lstar_calibration.json")))}
        rows = []
        for m, dp in todo:
            r = stored[(m, dp * 1e3)]
            r["variants"] = variants(m, dp, r["factor"], r["L_mm"], r["W_mm"])
            r["variants_factor1"] = variants(m, dp, 1.0, r["L_mm"], r["W_mm"])
            r["ratio_half_rate"], r["ratio_double_L"] = r["variants"]["rate/2"], r["variants"]["2L"]
            v, v1 = list(r["variants"].values()), list(r["variants_factor1"].values())
            r["spread"], r["spread_factor1"] = [min(v), max(v)], [min(v1), max(v1)]
            print(f"  {m} dp={dp*1e3:g} mm factor {r['factor']:.4g}: " + ", ".join(f"{k} {x:.3f}" for k, x in r["variants"].items())
                  + f"; at factor 1: " + ", ".join(f"{k} {x:.3f}" for k, x in r["variants_factor1"].items()))
            rows.append(r)
    else:
        rows = [calibrate(m, dp, a.tol) for m, dp in todo]
    out = save(rows)
    print(f"{'material':10} {'Dp [mm]':>8} {'factor':>8} {'ratio':>7} {'status'}")
    for r in out:
        print(f"{r['material']:10} {r['dp_mm']:8g} {r['factor']:8.4g} {r['ratio']:7.4f} {r['status']}")


if __name__ == "__main__":
    sys.exit(main())
