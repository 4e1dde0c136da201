#!/usr/bin/env python3
"""What the pixel check (options.check_pixels, on by default) costs a frame, from a fresh clone:
builds dsh-bench-frames, runs it on real Open MPI with every configuration twice, checked and
unchecked (":unchecked"), in the same run, and prints checked / unchecked per configuration.

    python3 examples/bench/pixel_check.py [--ranks 2] [--sizes 512,2048] [--views 8] [--reps 100]
                                          [--runs 2] [--results results/pixel-check]

The whole-body CT of ../shared/data (as dsh-bench reads it), dsh-bench's scene at each size, the
block grid 1x1x2 at n = 2 (the front and back halves). Per view each configuration and its
unchecked twin share a block (dsh-bench-frames --pairs): after a warm-up they take turns frame by
frame, --reps frames each (at sizes above 512, --reps x (512 / size)^2, at least 20), on the same
partial, so the host's drift falls on both alike; the cost is the median over views of the ratio
of their medians. (Blocks of their own, as dsh-bench runs them, put 0.75-1.4 between a checked
block and its unchecked twin on the 2-core VM shared with other jobs, too coarse for a cost of a
few per cent.) Two or more --runs show the spread from run to run. Frames are dsh's frame times (composite: steps 1-5 of the
compositor, the most of any rank; total: the whole call) and its compute (seconds not blocked in
MPI; the mean over ranks). Output: the table, and each run's CSV under --results.
"""
import argparse
import csv
import json
import os
import statistics
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import dsh_bench  # noqa: E402  (its build path, CT, scene and run())

CONFIGS = [("float", "dsh-rf,8x8,rgba32f,runs"),            # float partials, wire and result
           ("8-bit", "dsh-rf,2x2,rgba8,runs,gather,rgba8,rgba8")]  # rgba8 partials: the native 8-bit path
FIELDS = [("composite", "composite_s"), ("total", "total_s"), ("compute", "compute_mean_s")]


def unchecked(config):
    method, tiles, wire, encoding, *rest = config.split(",")
    return ",".join([method, tiles, wire, encoding + ":unchecked", *rest])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranks", type=int, default=2, help="real MPI ranks (beyond 2 they share 2 cores; default %(default)s)")
    p.add_argument("--sizes", default="512,2048", help="image sizes (default: %(default)s)")
    p.add_argument("--views", type=int, default=8)
    p.add_argument("--reps", type=int, default=100, help="recorded frames per block (default: %(default)s)")
    p.add_argument("--runs", type=int, default=2, help="independent runs (default: %(default)s)")
    p.add_argument("--ct", default=dsh_bench.DEFAULT_CT)
    p.add_argument("--results", default=os.path.join(ROOT, "results", "pixel-check"))
    a = p.parse_args()
    os.makedirs(a.results, exist_ok=True)
    log = os.path.join(a.results, "commands.log")
    run = lambda cmd: dsh_bench.run(cmd, log=log)  # noqa: E731
    run(["cmake", "-S", ROOT, "-B", dsh_bench.BUILD, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
         "-DPython3_EXECUTABLE=" + sys.executable])
    run(["cmake", "--build", dsh_bench.BUILD, "--target", "dsh-bench-frames"])
    import numpy as np
    ct = os.path.join(a.results, "ct.npy")
    if not os.path.exists(ct):
        with np.load(a.ct) as z:
            np.save(ct, np.ascontiguousarray(z[list(z.keys())[0]]))
    configs = []
    for _, c in CONFIGS:
        configs += [c, unchecked(c)]
    rows = []
    for size in (int(s) for s in a.sizes.split(",")):
        scene = dict(dsh_bench.SCENE, image=[size, size])
        scene_path = os.path.join(a.results, "scene-%d.json" % size)
        json.dump(scene, open(scene_path, "w"), indent=1)
        reps = a.reps if size <= 512 else max(20, round(a.reps * (512 / size) ** 2))
        for r in range(1, a.runs + 1):
            out = os.path.join(a.results, "n%d-%d-run%d.csv" % (a.ranks, size, r))
            dsh_bench.say("%d x %d, run %d of %d: %s" % (size, size, r, a.runs, out))
            run(["mpiexec", "--bind-to", "none", "-n", str(a.ranks), os.path.join(dsh_bench.BUILD, "bin", "dsh-bench-frames"),
                 "--volume", ct, "--scene", scene_path, "--views", str(a.views), "--reps", str(reps), "--pairs",
                 "--grids", "1x1x2" if a.ranks == 2 else "all", "--configs", ";".join(configs), "--csv", out])
            frames = [f for f in csv.DictReader(open(out)) if f["library"] == "dsh"]
            per_view = {}  # (grid, view) -> config -> its frames
            for f in frames:
                per_view.setdefault((f["grid"], f["view"]), {}).setdefault(f["config"], []).append(f)
            for i, (label, _) in enumerate(CONFIGS):
                checked, plain = str(2 * i), str(2 * i + 1)  # the CSV's config column is the index in --configs
                row = {"size": size, "run": r, "config": label}
                for name, field in FIELDS:
                    def med(fs):
                        return statistics.median(float(f[field]) for f in fs)
                    ratios = [med(v[checked]) / med(v[plain]) for v in per_view.values() if checked in v and plain in v]
                    row[name] = statistics.median(ratios)
                    row[name + "_ms"] = statistics.median(float(f[field]) for f in frames if f["config"] == plain) * 1e3
                    row[name + "_range"] = (min(ratios), max(ratios))
                rows.append(row)
    print("\nThe pixel check's cost, checked / unchecked: the median over views of each view's ratio of "
          "medians (real Open MPI, n = %d%s; %d views, --reps %d, checked and unchecked frames taking turns)" %
          (a.ranks, "" if a.ranks <= 2 else ", contended: the ranks share 2 cores", a.views, a.reps))
    print("| size | run | configuration | unchecked composite ms | composite | total | compute (mean rank) |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        print("| %d² | %d | %s | %.3f | %s | %s | %s |" % (
            row["size"], row["run"], row["config"], row["composite_ms"],
            *("%.3f (views %.2f–%.2f)" % (row[n], *row[n + "_range"]) for n, _ in FIELDS)))


if __name__ == "__main__":
    main()
