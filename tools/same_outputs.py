#!/usr/bin/python3
"""Compare two lpm run files dataset by dataset and attribute by attribute, bit for bit.

    /usr/bin/python3 tools/same_outputs.py a.h5 b.h5 [more pairs...]
    /usr/bin/python3 tools/same_outputs.py --dirs DIR_A DIR_B    # every *.h5 of DIR_A

The check a change that must not move a result is held to (CONTRIBUTING.md): every
dataset's shape, type and bytes (so -0.0 differs from 0.0), a file of either directory
missing from the other, and every attribute,
except the ones that record the machine, the clock or the build (wall times, dates, the
version string), listed in VOLATILE. Exit status 0 when every pair is identical (1 when there
is nothing to compare).
"""
import sys
from pathlib import Path

import h5py
import numpy as np

# Attributes (and summary datasets) that record when, where and how fast, not what.
VOLATILE = {"wall_seconds", "setup_seconds", "created", "date", "version", "host",
            "command", "threads", "lpm_version", "git", "seconds", "steps_per_second",
            "wall_time", "setup_wall", "particle_steps_per_second"}


def same_value(a, b):
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind in "fciub":  # numbers: the same bytes (-0.0 is not 0.0, NaN payloads count)
        return a.tobytes() == b.tobytes()
    return bool(np.array_equal(a, b))


def compare(path_a, path_b):
    diffs = []
    with h5py.File(path_a, "r") as fa, h5py.File(path_b, "r") as fb:
        names_a, names_b = [], []
        fa.visit(names_a.append)
        fb.visit(names_b.append)
        for name in sorted(set(names_a) ^ set(names_b)):
            diffs.append(f"{name}: only in {'first' if name in names_a else 'second'}")
        for name in [""] + sorted(set(names_a) & set(names_b)):
            oa, ob = (fa[name], fb[name]) if name else (fa, fb)
            if type(oa) is not type(ob):
                diffs.append(f"{name}: a {type(oa).__name__} against a {type(ob).__name__}")
                continue
            if isinstance(oa, h5py.Dataset) and name.split("/")[-1] not in VOLATILE:
                if not same_value(oa[()], ob[()]):
                    diffs.append(f"{name}: values differ")
            keys = (set(oa.attrs) | set(ob.attrs)) - VOLATILE
            for k in sorted(keys):
                if k not in oa.attrs or k not in ob.attrs:
                    diffs.append(f"{name or '/'}@{k}: only in one file")
                elif not same_value(oa.attrs[k], ob.attrs[k]):
                    diffs.append(f"{name or '/'}@{k}: {oa.attrs[k]!r} against {ob.attrs[k]!r}")
    return diffs


def main(argv):
    if len(argv) >= 3 and argv[0] == "--dirs":
        a_dir, b_dir = Path(argv[1]), Path(argv[2])
        names = sorted({p.name for p in a_dir.glob("*.h5")} | {p.name for p in b_dir.glob("*.h5")})
        pairs = [(str(a_dir / n), str(b_dir / n)) for n in names]
    elif argv and len(argv) % 2 == 0:
        pairs = list(zip(argv[0::2], argv[1::2]))
    else:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    if not pairs:
        print("no run files to compare", file=sys.stderr)
        return 1
    bad = 0
    for a, b in pairs:
        missing = [p for p in (a, b) if not Path(p).is_file()]
        if missing:
            print(f"DIFFERENT: {a} {b}\n  missing: {' '.join(missing)}")
            bad += 1
            continue
        diffs = compare(a, b)
        print(f"{'identical' if not diffs else 'DIFFERENT'}: {a} {b}")
        for d in diffs[:20]:
            print("  " + d)
        bad += bool(diffs)
    print(f"{len(pairs) - bad} of {len(pairs)} pairs identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
