#!/usr/bin/python3
"""Plot the time series of an lpm output file: one PNG per group of /series.

    plot_series.py FILE.h5 [OUTDIR]

The datasets directly in /series (the energies) share one plot; each subgroup gets its own
(crack/<name>: speed, length and tip; reaction: every reaction). Within a plot, width-1
series of one unit share a panel and every wider series (a crack tip) has a panel of its
own. Time is shown in microseconds. PNGs go to OUTDIR (default: beside FILE) as
<stem>_<group>.png, and their paths are printed. Reads files of runs still going or
stopped mid-way: series are cut to the length they all have. Layout: docs/output.md.
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def unit_of(name, dataset):
    """The dataset's "unit" attribute, else a guess from its name (SI)."""
    unit = dataset.attrs.get("unit")
    if unit is not None:
        return unit.decode() if isinstance(unit, bytes) else str(unit)
    leaf = name.rsplit("/", 1)[-1]
    if "energy" in leaf or "work" in leaf:
        return "J"
    if "speed" in leaf or "velocity" in leaf:
        return "m/s"
    if leaf in ("length", "tip", "distance"):
        return "m"
    if name.startswith("reaction/"):
        return "N"
    return ""


def series_groups(series):
    """{group path relative to /series ('' for /series itself): [(name, dataset)]}."""
    groups = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and name != "time":
            group = name.rsplit("/", 1)[0] if "/" in name else ""
            groups.setdefault(group, []).append((name, obj))

    series.visititems(visit)
    return groups


def panels_of(entries):
    """[(unit, [(label, dataset name, column or None)])]: one panel per unit of the width-1
    series, then one per wider series."""
    by_unit, wide = {}, []
    for name, dataset in entries:
        leaf = name.rsplit("/", 1)[-1]
        unit = unit_of(name, dataset)
        if dataset.ndim == 1:
            by_unit.setdefault(unit, []).append((leaf, name, None))
        else:
            axes = "xyz" if dataset.shape[1] <= 3 else [str(c) for c in range(dataset.shape[1])]
            wide.append((unit, [(f"{leaf} {axes[c]}", name, c) for c in range(dataset.shape[1])]))
    return list(by_unit.items()) + wide


def plot_group(series, group, entries, time_us, n, outdir):
    panels = panels_of(entries)
    units = {unit for unit, _ in panels}
    title = group if group else ("energies" if units == {"J"} else "series")
    fig, axes = plt.subplots(len(panels), 1, sharex=True, squeeze=False,
                             figsize=(8, 2.2 + 2.3 * len(panels)))
    for ax, (unit, lines) in zip(axes[:, 0], panels):
        for label, name, column in lines:
            data = series[name]
            values = data[:n] if column is None else data[:n, column]
            ax.plot(time_us, values, label=label)
        ax.set_ylabel(f"[{unit}]" if unit else "")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1, 0].set_xlabel("time [\u00b5s]")
    stem = os.path.splitext(os.path.basename(series.file.filename))[0]
    fig.suptitle(f"{stem}: {title}")
    fig.tight_layout()
    out = os.path.join(outdir, f"{stem}_{title.replace('/', '_')}.png")
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def main(argv):
    if len(argv) not in (2, 3):
        print("usage: " + __doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    filename = argv[1]
    outdir = argv[2] if len(argv) == 3 else (os.path.dirname(filename) or ".")
    os.makedirs(outdir, exist_ok=True)
    with h5py.File(filename, "r") as f:
        if "series/time" not in f:
            print(f"{filename}: no /series/time, nothing to plot", file=sys.stderr)
            return 1
        series = f["series"]
        groups = series_groups(series)
        # A run killed inside an append may leave one series a row longer than the others.
        n = min([series["time"].shape[0]] + [d.shape[0] for e in groups.values() for _, d in e])
        if n == 0:
            print(f"{filename}: the series are empty, nothing to plot", file=sys.stderr)
            return 1
        time_us = np.asarray(series["time"][:n]) * 1e6
        for group in sorted(groups):
            print(plot_group(series, group, groups[group], time_us, n, outdir))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
