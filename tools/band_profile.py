#!/usr/bin/python3
"""The crack band of a strip run (cases/lib/stable_strip.lua): its width and profile along it.

    band_profile.py FILE.h5 [STRETCHES]

Reads the last damage field of the run file and cuts the strip into STRETCHES (default 8)
equal stretches along the crack (the strip's width W, from the precracked edge). For each it
prints the sum of D across the band, in lattice planes parallel to the band (rows along an
axis; along the diagonal, angle = 45, the planes j - i = const, a/sqrt(2) apart), and the mean
D of each plane that holds damage above 0.01, in order across the band. The band cell's
profile (docs/theory.md §5) compares with a stretch away from the two edges.
"""
import sys

import h5py
import numpy as np


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    stretches = int(sys.argv[2]) if len(sys.argv) > 2 else 8
    with h5py.File(sys.argv[1], "r") as f:
        dp = float(f.attrs["spacing"])
        angle = float(f["summary"].attrs.get("angle", 0.0))
        x = f["particles/reference_position"][:]
        steps = sorted(f["fields"].keys(), key=int)
        if not steps:
            sys.exit(f"{sys.argv[1]}: no damage field (run the strip to its end)")
        D = f[f"fields/{steps[-1]}/damage"][:]
    th = np.radians(angle)
    s = np.cos(th) * x[:, 0] + np.sin(th) * x[:, 1]  # along the crack
    i = np.round(x[:, 0] / dp - 0.5).astype(int)
    j = np.round(x[:, 1] / dp - 0.5).astype(int)
    if abs(angle - 45) < 1e-9:
        plane, pitch = j - i, np.sqrt(2) * dp  # a plane's particles sqrt(2) Dp apart along it
    elif abs(angle) < 1e-9:
        plane, pitch = j, dp
    else:
        sys.exit(f"angle = {angle}: the planes are defined at 0 and 45 degrees only")
    lo, W = s.min(), s.max() - s.min()
    print(f"{sys.argv[1]}: angle {angle:g}, W = {W / dp:.0f} Dp, field {steps[-1]}")
    for b in range(stretches):
        a0, a1 = lo + b * W / stretches, lo + (b + 1) * W / stretches
        m = (s >= a0) & (s < a1 if b < stretches - 1 else s <= a1)
        total = D[m].sum() * pitch / (a1 - a0)
        planes = sorted(set(plane[m & (D > 0.01)]))
        profile = " ".join(f"{D[m & (plane == k)].mean():.2f}" for k in planes)
        print(f"  {(a0 - lo) / dp:5.0f}-{(a1 - lo) / dp:<5.0f} Dp  sum D {total:.3f}  planes: {profile}")


if __name__ == "__main__":
    main()
