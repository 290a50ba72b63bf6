#!/usr/bin/python3
"""Whole runs of the benchmark cases, end to end: regenerates docs/full_runs.md.

Each run is one new `lpm --profile run CASE ...` process on 2 threads (a user's run: set-up,
every step, the output file, snapshots, the summary, exit), timed by its wall clock. lpm's
own profile (docs/lua-api.md, `--profile`) splits it into the set-up before the first step,
the phases of the step, and the rest: output, snapshots, Lua callbacks, process start and
exit. The goals (RUNS below) are lpm's performance goals for whole runs: the output and
everything else outside the steps at most 5% of a Kalthoff-Winkler run at 0.25 mm, and two
large runs end to end in 5 and 20 minutes on this 2-core machine.

  /usr/bin/python3 tools/full_runs.py --lpm build/lpm --cases-dir cases --docs-dir docs \
      [--bench build/bench/lpm_bench] [--out build/full_runs.jsonl] [--runs kw_0.25,kw_0.125,ct3d_1]
      [--update]   (measure only --runs again, keeping the other rows of --out)
  /usr/bin/python3 tools/full_runs.py --from-results build/full_runs.jsonl --docs-dir docs
"""
import argparse
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

# name, case file, parameters, what the goal bounds ("wall" seconds or the "outside" share)
RUNS = {
    "kw_0.25": ("kalthoff_winkler.lua", ["dp=0.25e-3"], ("outside", 0.05),
                "Kalthoff–Winkler at Dp = 0.25 mm, 90 µs"),
    "kw_0.125": ("kalthoff_winkler.lua", ["dp=0.125e-3"], ("wall", 300.0),
                 "Kalthoff–Winkler at Dp = 0.125 mm, 90 µs"),
    "ct3d_1": ("compact_tension.lua", ["model=3d", "U=3.993", "dp=1e-3", "t_end=1000e-6"], ("wall", 1200.0),
               "compact tension in 3D at Dp = 1 mm, U = 3.993 m/s, 1000 µs"),
}
SUMMARY_KEYS = {
    "kalthoff_winkler.lua": ["crack_angle_deg", "dissipated_energy_per_crack", "max_tip_speed"],
    "compact_tension.lua": ["branched", "branching_time", "dissipated_energy", "max_tip_speed"],
}


def log(msg):
    print(f"[full_runs] {msg}", file=sys.stderr, flush=True)


def parse_profile(text):
    """The numbers of `lpm --profile`'s report (scripting/interpreter.cpp, simulation_bindings.cpp)."""
    out = {"calls": {}, "phases": {}, "summary": {}}
    in_phases = False
    for line in text.splitlines():
        m = re.match(r"\s+before the first step\s+([0-9.]+) s", line)
        if m:
            out["before_first_step"] = float(m.group(1))
        m = re.match(r"profile of simulation \d+ \(at step (\d+), (\d+) particles, ([0-9.]+) s timed\)", line)
        if m:
            out["steps"], out["particles"], out["timed"] = int(m.group(1)), int(m.group(2)), float(m.group(3))
            in_phases = True
            continue
        if in_phases:
            m = re.match(r"\s+([a-z_]+)\s+([0-9.]+) s\s+[0-9.]+%$", line)
            if m:
                out["phases"][m.group(1)] = float(m.group(2))
                continue
            in_phases = False
        m = re.match(r"\s+([a-z_]+)\s+([0-9.]+) s\s+[0-9.]+%\s+x(\d+)$", line)
        if m:
            out["calls"][m.group(1)] = float(m.group(2))
        m = re.match(r"\s+(\w+) = (\S+)$", line)
        if m:
            try:
                out["summary"][m.group(1)] = float(m.group(2))
            except ValueError:
                out["summary"][m.group(1)] = m.group(2)
    return out


def stream_gbs(bench):
    """A STREAM triad on 2 threads (bench/stream.hpp), best GB/s, or None without the bench."""
    if not bench or not os.path.exists(bench):
        return None
    out = subprocess.run([bench, "stream", "--threads", "2"], stdout=subprocess.PIPE, text=True).stdout
    rows = [json.loads(l) for l in out.splitlines() if l.startswith("{")]
    return rows[0]["best_GBs"] if rows else None


def run_one(lpm, cases_dir, name, bench):
    case, params, _, _ = RUNS[name]
    outdir = tempfile.mkdtemp(prefix="lpm_full_")
    env = dict(os.environ, OMP_NUM_THREADS="2")
    cmd = [lpm, "--profile", "run", os.path.join(cases_dir, case)] + params
    log(" ".join(cmd))
    stream_before = stream_gbs(bench)
    t0 = time.time()
    # Apart: the summary is on stdout (buffered), the profile on stderr, and one pipe for
    # both could cut a line of one with the other.
    proc = subprocess.run(cmd + [f"out={os.path.join(outdir, 'run.h5')}"], cwd=outdir, env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wall = time.time() - t0
    shutil.rmtree(outdir, ignore_errors=True)
    row = dict(parse_profile(proc.stderr + "\n" + proc.stdout), kind="full_run", name=name, wall=wall,
               returncode=proc.returncode, command="lpm --profile run cases/" + case + " " + " ".join(params),
               stream_before=stream_before, stream_after=stream_gbs(bench), commit=commit(),
               date=datetime.datetime.now().isoformat(timespec="seconds"))
    if proc.returncode:
        row["output_tail"] = proc.stdout[-400:] + proc.stderr[-800:]
    log(f"{name}: {wall:.1f} s wall, exit {proc.returncode}")
    return row


def commit():
    """HEAD, with "+changes" when engine, scripting or cases differ from it (what lpm was built from may)."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], stdout=subprocess.PIPE, text=True,
                              cwd=here).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "engine", "scripting", "cases", "CMakeLists.txt"],
                               stdout=subprocess.PIPE, text=True, cwd=os.path.join(here, "..")).stdout.strip()
        return head + ("+changes" if dirty else "")
    except OSError:
        return ""


def fmt(x, digits=3):
    if isinstance(x, str):
        return x
    if x is None or x != x:
        return "–"
    return f"{x:.{digits}g}"


def report(rows):
    meta = next((r for r in rows if r.get("kind") == "full_runs_machine"), {})
    runs = [r for r in rows if r.get("kind") == "full_run"]
    lines = ["# Whole runs, end to end", "",
             "Generated by `tools/full_runs.py` (" + meta.get("date", "") + ", commit " + meta.get("commit", "") +
             f", {meta.get('cores', '?')} cores, `OMP_NUM_THREADS=2`); regenerate with", "",
             "    /usr/bin/python3 tools/full_runs.py --lpm build/lpm --cases-dir cases --docs-dir docs", "",
             "Each run is one new `lpm --profile run` process: set-up, every step, the output file (fields, "
             "series, XDMF sidecar), the PNG snapshots, the summary and exit, timed by its wall clock. "
             "*Set-up* is lpm's *before the first step* (from the start of the script; it includes creating "
             "the run file with its first series row and frame); *steps* is the sum of the step's phases "
             "(`--profile`), crack tracking included; *outside the steps* is the rest of the wall time: the "
             "later frames and series rows, snapshots, Lua callbacks between steps, the summary, and the "
             "process's start and exit. The throughput is particles × steps over the steps' time. One "
             "process each: on this virtual machine two runs of the same command can differ by 20% "
             "(docs/performance.md).", "",
             "*STREAM* is a 2-thread triad (`lpm_bench stream`, best GB/s) just before and just after the run: "
             "this machine's memory bandwidth drifts by up to 2× between hours, and the steps are bound by it.", "",
             "| run | particles | steps | wall [s] | set-up [s] | steps [s] | M particle-steps/s in the steps "
             "| crack tracking [s] | outside the steps [s] | outside / wall | STREAM before / after [GB/s] | exit "
             "| commit, date |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    goals = []
    for r in runs:
        timed = r.get("timed", float("nan"))
        setup = r.get("before_first_step", float("nan"))
        outside = r["wall"] - setup - timed
        rate = r.get("particles", 0) * r.get("steps", 0) / timed / 1e6 if timed == timed and timed > 0 else float("nan")
        lines.append(f"| {RUNS[r['name']][3]} | {r.get('particles', 0):,} | {r.get('steps', 0)} | {fmt(r['wall'])} "
                     f"| {fmt(setup)} | {fmt(timed)} | {fmt(rate)} | {fmt(r['phases'].get('crack_tracking'))} "
                     f"| {fmt(outside)} | {100 * outside / r['wall']:.1f}% "
                     f"| {fmt(r.get('stream_before'))} / {fmt(r.get('stream_after'))} | {r['returncode']} "
                     f"| {r.get('commit', meta.get('commit', ''))}, {r.get('date', meta.get('date', ''))} |")
        what, bound = RUNS[r["name"]][2]
        failed = "**not met** (the run failed)" if r["returncode"] else None
        if what == "wall":
            verdict = failed or ("**met**" if r["wall"] <= bound else "**not met**")
            goals.append(f"- {RUNS[r['name']][3]} end to end in ≤ {bound / 60:g} min: {r['wall'] / 60:.1f} min: {verdict}.")
            continue
        tracking = r["phases"].get("crack_tracking", 0.0)
        share = (outside + tracking) / r["wall"]
        verdict = failed or ("**met**" if share <= bound else "**not met**")
        goals.append(f"- Output, trackers and everything else outside the steps ≤ {100 * bound:g}% of a full run "
                     f"({RUNS[r['name']][3]}): {100 * share:.1f}% ({fmt(outside)} s outside the steps and "
                     f"{fmt(tracking)} s of crack tracking inside them, of {fmt(r['wall'])} s; the set-up's "
                     f"{fmt(setup)} s not counted): {verdict}.")
    lines += ["", "Commands (each with `out=` a scratch file):", ""]
    lines += [f"- `{r['command']}`" for r in runs]
    lines += ["", "## Goals", ""] + goals
    lines += ["", "## What the runs computed", "",
              "The case's own summary (docs/validation.md discusses these against the references).", ""]
    for r in runs:
        keys = SUMMARY_KEYS.get(RUNS[r["name"]][0], [])
        lines.append(f"- {RUNS[r['name']][3]}: " + ", ".join(f"{k} = {fmt(r['summary'].get(k), 5)}" for k in keys) + ".")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lpm", default="build/lpm")
    ap.add_argument("--cases-dir", default="cases")
    ap.add_argument("--docs-dir", default="docs")
    ap.add_argument("--out", default="build/full_runs.jsonl")
    ap.add_argument("--runs", default=",".join(RUNS))
    ap.add_argument("--bench", default="build/bench/lpm_bench", help="for the STREAM triad beside each run")
    ap.add_argument("--from-results")
    ap.add_argument("--update", action="store_true", help="keep --out's rows of the runs not in --runs")
    a = ap.parse_args()
    if a.from_results:
        rows = [json.loads(l) for l in open(a.from_results) if l.strip()]
    else:
        lpm, cases = os.path.abspath(a.lpm), os.path.abspath(a.cases_dir)
        names = a.runs.split(",")
        for name in names:
            if name not in RUNS:
                sys.exit(f"unknown run {name}: one of {', '.join(RUNS)}")
        kept = []
        if a.update and os.path.exists(a.out):
            old = [json.loads(l) for l in open(a.out) if l.strip()]
            old_meta = next((r for r in old if r.get("kind") == "full_runs_machine"), {})
            kept = [dict({"commit": old_meta.get("commit", ""), "date": old_meta.get("date", "")}, **r)
                    for r in old if r.get("kind") == "full_run" and r["name"] not in names]
        rows = [{"kind": "full_runs_machine", "date": datetime.datetime.now().isoformat(timespec="seconds"),
                 "cores": os.cpu_count(), "commit": commit()}]
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        by_name = {r["name"]: r for r in kept}
        for name in names:
            by_name[name] = run_one(lpm, cases, name, os.path.abspath(a.bench))
            with open(a.out, "w") as f:  # after each run, so a stopped session keeps what it measured
                for r in rows + [by_name[n] for n in RUNS if n in by_name]:
                    f.write(json.dumps(r) + "\n")
        rows += [by_name[n] for n in RUNS if n in by_name]
    path = os.path.join(a.docs_dir, "full_runs.md")
    with open(path, "w") as f:
        f.write(report(rows))
    log(f"wrote {path}")
    return 1 if any(r.get("returncode") for r in rows if r.get("kind") == "full_run") else 0


if __name__ == "__main__":
    sys.exit(main())
