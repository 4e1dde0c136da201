#!/usr/bin/env python3
"""Two builds of dsh-bench-frames on the same simulated frames, A and B in turn, one at a time.

usage: ab_builds.py --a BUILD_A/bin/dsh-bench-frames --b BUILD_B/bin/dsh-bench-frames
                    --platform paper|modern --ranks N [--grids G] [--views V] [--reps R]
                    [--rounds R] [--pairs P] --configs "C1;C2;..." --out DIR
                    [--volume results/cache/ct.npy] [--scene results/cache/scene.json]

A change to the engine is measured against the commit before it: build both with SimGrid's
compiler (cmake -S CHECKOUT -B CHECKOUT/build-smpi -G Ninja -DDSH_SMPI=ON
-DCMAKE_CXX_COMPILER=smpicxx -DCMAKE_BUILD_TYPE=Release, then --target dsh-bench-frames),
then run this. Each pair runs A, then B, with the SimGrid settings of dsh-bench
(dsh_bench.smpi_config: simulated compute is the host CPU time each rank measured, so
nothing else may run beside it), the same volume, scene, grid and configurations. The
volume and scene are the ones dsh-bench caches (run build/bin/dsh-bench once, or with
--dry-run, to make them). Prints per configuration (in --configs order) the median over
steady frames of the max over ranks of each phase for A and B, A ÷ B of the total, and
each run's median total, so that the spread between runs shows beside the difference.
Raw CSVs and logs stay in DIR."""
import argparse
import collections
import csv
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import dsh_bench  # noqa: E402

PHASES = (("total_s", "total"), ("plan_s", "plan"), ("metadata_s", "metadata"), ("planning_s", "planning"),
          ("exchange_s", "exchange"), ("gather_s", "gather"))


def run_one(binary, a, csv_path, log_path):
    xml, hosts, compute = dsh_bench.CLUSTERS[a.platform]
    tmp = os.path.join(a.out, "smpi-tmp")
    os.makedirs(tmp, exist_ok=True)
    cmd = ["smpirun", "-np", str(a.ranks), "-platform", os.path.join(dsh_bench.PLATFORMS, xml), "-hostfile",
           os.path.join(dsh_bench.PLATFORMS, hosts), *dsh_bench.smpi_config(compute), "--log=root.thres:critical",
           binary, "--volume", a.volume, "--scene", a.scene, "--views", str(a.views), "--reps", str(a.reps),
           "--grids", a.grids, "--rounds", str(a.rounds), "--no-dup", "--configs", a.configs, "--csv", csv_path]
    start = time.time()
    with open(log_path, "w") as log:
        rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ, TMPDIR=tmp)).returncode
    if rc != 0:
        sys.exit("ab_builds.py: %s exited %d (its output: %s)" % (binary, rc, log_path))
    return time.time() - start


def steady_rows(path):
    """{config index: [row]} of dsh's recorded steady frames (not the first after another view)."""
    out = collections.defaultdict(list)
    for r in csv.DictReader(open(path)):
        if r["library"] == "dsh" and r.get("layout_changed", "0") != "1":
            out[int(r["config"])].append(r)
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--a", required=True, help="dsh-bench-frames built with smpicxx: the baseline")
    p.add_argument("--b", required=True, help="dsh-bench-frames built with smpicxx: the change")
    p.add_argument("--platform", choices=sorted(dsh_bench.CLUSTERS), required=True)
    p.add_argument("--ranks", type=int, required=True)
    p.add_argument("--grids", help="block grid (default: dsh-bench's for the rank count)")
    p.add_argument("--views", type=int, default=2)
    p.add_argument("--reps", type=int, default=4)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--pairs", type=int, default=2, help="A, B pairs run (default 2)")
    p.add_argument("--configs", required=True, help="dsh-bench-frames --configs")
    p.add_argument("--volume", default=os.path.join(dsh_bench.ROOT, "results", "cache", "ct.npy"))
    p.add_argument("--scene", default=os.path.join(dsh_bench.ROOT, "results", "cache", "scene.json"))
    p.add_argument("--out", required=True, help="folder for the raw CSVs and logs")
    a = p.parse_args()
    a.grids = a.grids or dsh_bench.GRID.get(a.ranks)
    if not a.grids:
        sys.exit("ab_builds.py: --grids is needed for %d ranks" % a.ranks)
    for what, path in (("--a", a.a), ("--b", a.b), ("--volume", a.volume), ("--scene", a.scene)):
        if not os.path.exists(path):
            sys.exit("ab_builds.py: %s %s does not exist" % (what, path))
    os.makedirs(a.out, exist_ok=True)
    runs = {"A": [], "B": []}
    for i in range(a.pairs):
        for side, binary in (("A", a.a), ("B", a.b)):
            csv_path = os.path.join(a.out, "%s-%d.csv" % (side, i))
            s = run_one(binary, a, csv_path, os.path.join(a.out, "%s-%d.log" % (side, i)))
            print("%s run %d: %.0f s" % (side, i + 1, s), file=sys.stderr)
            runs[side].append(steady_rows(csv_path))
    names = a.configs.split(";")
    print("| configuration | build | frames | " + " | ".join(h + " ms" for _, h in PHASES) + " | metadata bytes max |")
    print("|---|---|---|" + "---|" * len(PHASES) + "---|")
    for c, name in enumerate(names):
        med = {}
        for side in ("A", "B"):
            rows = [r for run in runs[side] for r in run.get(c, [])]
            if not rows:
                continue
            m = {k: statistics.median(float(r[k]) for r in rows) for k, _ in PHASES}
            m["bytes"] = statistics.median(float(r["metadata_bytes_max"]) for r in rows)
            med[side] = m
            print("| %s | %s | %d | %s | %.0f |" % (name, side, len(rows),
                                                    " | ".join("%.3f" % (1e3 * m[k]) for k, _ in PHASES), m["bytes"]))
        if len(med) == 2:
            per_run = {side: ", ".join("%.3f" % (1e3 * statistics.median(float(r["total_s"]) for r in run[c]))
                                       for run in runs[side] if run.get(c)) for side in ("A", "B")}
            print("| | **A ÷ B %.3f** | | runs' totals: A %s; B %s |%s" % (
                med["A"]["total_s"] / med["B"]["total_s"], per_run["A"], per_run["B"], " |" * len(PHASES)))


if __name__ == "__main__":
    main()
