#!/usr/bin/python3
"""Regenerates docs/kirsch_convergence.png and the Kirsch table of docs/verification.md.

Runs the verification test "plate with a hole against Kirsch" of the engine test binary
(tests/engine/matrix/test_static_solver.cpp), which writes one CSV row per resolution, then plots
the errors against Dp / R on log axes with a first-order reference slope.

    /usr/bin/python3 tools/kirsch_figure.py [--build build] [--max-m 128] [--csv out.csv]

--max-m sets the finest resolution R = (m + 1/2) Dp (m = 4, 8, ... up to it; 128 takes a few
minutes and ~5 GB). With --csv and no binary run (--no-run) it only replots an existing CSV.
"""
import argparse
import csv
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(build, max_m, csv_path):
    binary = os.path.join(build, "tests", "test_engine")
    if not os.path.exists(binary):
        sys.exit(f"{binary} not found: build the test_engine target first")
    env = dict(os.environ, LPM_KIRSCH_MAX_M=str(max_m), LPM_KIRSCH_CSV=csv_path)
    subprocess.run([binary, "--test-suite=verification", "--test-case=plate with a hole*"],
                   env=env, check=True)


def read(csv_path):
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def table(d):
    lines = ["| m | Dp/R | particles | nearest σ_xx/σ∞ | Kirsch there | error | layer-2 error "
             "| error at 1.2 R | extrapolated σ_max/σ∞ | error | max over particles | field RMS error | time [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for i in range(len(d["m"])):
        lines.append(
            f"| {int(d['m'][i])} | {d['dp_over_R'][i]:.4f} | {int(d['particles'][i])} "
            f"| {d['nearest'][i]:.3f} | {d['nearest_kirsch'][i]:.3f} "
            f"| {d['nearest'][i] / d['nearest_kirsch'][i] - 1:+.1%} | {d['layer2_error'][i]:+.2%} "
            f"| {d['error_1_2R'][i]:+.2%} "
            f"| {d['extrapolated'][i]:.4f} | {d['extrapolated'][i] / 3 - 1:+.2%} "
            f"| {d['maximum'][i]:.3f} | {d['field_rms'][i]:.2e} | {d['seconds'][i]:.1f} |")
    return "\n".join(lines)


def plot(d, png):
    h = d["dp_over_R"]
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    ax.loglog(h, np.abs(d["extrapolated"] / 3 - 1), "o-", label="|SCF − 3| / 3, extrapolated to the edge")
    ax.loglog(h, np.abs(d["error_1_2R"]), "s-", label="|σ_xx / σ_Kirsch − 1| on the ligament at 1.2 R")
    ax.loglog(h, np.abs(d["layer2_error"]), "d--", label="|σ_xx / σ_Kirsch − 1|, third particle from the edge")
    ax.loglog(h, d["field_rms"], "^-", label="RMS of (σ − σ_Kirsch)/σ∞, 1.25 R ≤ r ≤ 2 R")
    ax.loglog(h, np.abs(d["nearest"] / d["nearest_kirsch"] - 1), "x--",
              label="|σ_xx / σ_Kirsch − 1|, particle nearest the edge")
    ref = d["field_rms"][0] * h / h[0]
    ax.loglog(h, ref, "k:", label="first order")
    ax.set_xlabel("Dp / R")
    ax.set_ylabel("relative error")
    ax.set_title("Plate with a hole, plane stress, ν = 0.2: LPM vs Kirsch")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    fig.legend(*ax.get_legend_handles_labels(), fontsize=7.5, loc="lower center", ncol=2, frameon=False)
    fig.savefig(png, dpi=130)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--build", default=os.path.join(ROOT, "build"))
    p.add_argument("--max-m", type=int, default=64)
    p.add_argument("--csv", default=os.path.join(ROOT, "build", "kirsch.csv"))
    p.add_argument("--png", default=os.path.join(ROOT, "docs", "kirsch_convergence.png"))
    p.add_argument("--no-run", action="store_true", help="replot an existing CSV")
    a = p.parse_args()
    if not a.no_run:
        run(a.build, a.max_m, a.csv)
    d = read(a.csv)
    plot(d, a.png)
    print(table(d))
    print(f"\nwrote {a.png}")


if __name__ == "__main__":
    main()
