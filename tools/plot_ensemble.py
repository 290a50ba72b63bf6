#!/usr/bin/python3
"""Box plots of an ensemble's summary values (lpm ensemble writes DIR/ensemble.h5).

usage: /usr/bin/python3 tools/plot_ensemble.py DIR/ensemble.h5 [out.png]

One panel per summary value: the runs' values as points over a box (quartiles, whiskers at
1.5 IQR), the mean and its 95% interval as a bar beside it.
"""
import math
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    path = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) > 2 else path[: -len(".h5")] + ".png"
    with h5py.File(path, "r") as f:
        keys = sorted(f["values"].keys())
        data = {k: (f["values"][k][:].ravel(), dict(f["values"][k].attrs)) for k in keys}
        seeds = f["seeds"][:].ravel()
    keys = [k for k in keys if np.isfinite(data[k][0]).any()]
    if not keys:
        sys.exit("no finite summary values in " + path)
    cols = min(4, len(keys))
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
    for ax, k in zip(axes.ravel(), keys):
        v, a = data[k]
        finite = v[np.isfinite(v)]
        ax.boxplot(finite, positions=[0], widths=0.5, showfliers=False)
        jitter = np.linspace(-0.15, 0.15, len(finite)) if len(finite) > 1 else [0]
        ax.plot(jitter, finite, "o", ms=3, alpha=0.6)
        if np.isfinite(a.get("ci95_low", np.nan)):
            ax.errorbar([0.6], [a["mean"]], yerr=[[a["mean"] - a["ci95_low"]], [a["ci95_high"] - a["mean"]]],
                        fmt="s", color="k", capsize=4, label="mean, 95% CI")
        ax.set_xticks([0, 0.6], ["runs", "mean"])
        ax.set_xlim(-0.6, 1.0)
        ax.set_title(k, fontsize=9)
        ax.tick_params(labelsize=8)
    for ax in axes.ravel()[len(keys):]:
        ax.axis("off")
    fig.suptitle(f"{path}: {len(seeds)} seeds", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
