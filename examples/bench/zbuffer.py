#!/usr/bin/env python3
"""Depth compositing, dsh against IceT's z-buffer mode, from a fresh clone: builds what it needs, runs
dsh-bench-zbuffer-icet (examples/bench/bench_zbuffer.cpp) and prints its tables.

    python3 examples/bench/zbuffer.py [--ranks 2,4] [--smpi 8,64] [--platform modern] [--views 4]
                                      [--size 512] [--formats float,ubyte,ubyte24] [--methods LIST]
                                      [--icet-strategies LIST] [--results results/zbuffer]

1. IceT from its source (../shared/third_party, as dsh-bench does: icet_build.py) natively and, with
   --smpi, for SimGrid; dsh's build/ configured with it (DSH_ICET_ROOT) and build-smpi/ likewise;
2. the demo's head CT (reference/demo_data.py: Debian invesalius-examples, or its phantom, said so)
   and the scene examples/bench/zbuffer-head-scene.json (its bone, HU >= 300, 512 x 512, or
   --size x --size) with the CT's spacing;
3. real MPI at each --ranks n (beyond 2 the ranks share 2 cores: contended, and labelled so) and
   SimGrid at each --smpi n on --platform (simulated time), the block grid and interleaved slabs
   (2 z slabs per rank, or 1 where the CT has too few z intervals), float and 8-bit colour (with
   float depth, and with 24-bit depth on the wire: dsh only), one run at a time. Each run's output
   and CSV go to --results, named PLATFORM-nN-DECOMPOSITION (and -SIZE unless 512).
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import dsh_bench  # noqa: E402  (its build paths, IceT source, platforms and run())
import icet_build  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranks", default="2,4", help="real MPI rank counts (default: %(default)s)")
    p.add_argument("--smpi", default="", help="SimGrid rank counts, e.g. 8,64 (default: none)")
    p.add_argument("--platform", default="modern", choices=sorted(dsh_bench.CLUSTERS))
    p.add_argument("--decompose", default="grid,interleaved", help="decompositions (default: %(default)s)")
    p.add_argument("--views", type=int, default=4)
    p.add_argument("--frames", type=int, default=4)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--size", type=int, default=512, help="image width and height (default: %(default)s)")
    p.add_argument("--formats", default="float,ubyte,ubyte24", help="dsh-bench-zbuffer --formats (default: %(default)s)")
    p.add_argument("--methods", default=None, help="dsh-bench-zbuffer --methods (default: its own)")
    p.add_argument("--icet-strategies", default=None, help="dsh-bench-zbuffer --icet-strategies (default: its own)")
    p.add_argument("--results", default=os.path.join(ROOT, "results", "zbuffer"))
    p.add_argument("--icet-src", default=dsh_bench.DEFAULT_ICET)
    a = p.parse_args()
    os.makedirs(a.results, exist_ok=True)
    log = os.path.join(a.results, "commands.log")
    run = lambda cmd, **kw: dsh_bench.run(cmd, log=log, **kw)  # noqa: E731
    smpi = [int(v) for v in a.smpi.split(",") if v]
    if not os.path.exists(a.icet_src):
        sys.exit("zbuffer.py: IceT's source %s is missing (--icet-src)" % a.icet_src)
    icet = icet_build.ensure(a.icet_src, "native", dsh_bench.ICET_CACHE, run)
    run(["cmake", "-S", ROOT, "-B", dsh_bench.BUILD, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
         "-DPython3_EXECUTABLE=" + sys.executable, "-DDSH_ICET_ROOT=" + icet])
    run(["cmake", "--build", dsh_bench.BUILD, "--target", "dsh-bench-zbuffer-icet"])
    if smpi:
        icet_smpi = icet_build.ensure(a.icet_src, "smpi", dsh_bench.ICET_CACHE, run)
        run(["cmake", "-S", ROOT, "-B", dsh_bench.BUILD_SMPI, "-G", "Ninja", "-DDSH_SMPI=ON", "-DCMAKE_CXX_COMPILER=smpicxx",
             "-DCMAKE_BUILD_TYPE=Release", "-DDSH_ICET_ROOT=" + icet_smpi])
        run(["cmake", "--build", dsh_bench.BUILD_SMPI, "--target", "dsh-bench-zbuffer-icet"])
    data = os.path.join(ROOT, ".cache", "demo-data")
    if not os.path.exists(os.path.join(data, "head.npy")):
        subprocess.run([sys.executable, os.path.join(ROOT, "reference", "demo_data.py"), data], check=True)
    meta = json.load(open(os.path.join(data, "head.json")))
    scene = dict(json.load(open(os.path.join(HERE, "zbuffer-head-scene.json"))), spacing=meta["spacing"])
    scene["image"] = [a.size, a.size]
    suffix = "" if a.size == 512 else "-%d" % a.size
    scene_path = os.path.join(a.results, "scene%s.json" % suffix)
    json.dump(scene, open(scene_path, "w"), indent=1)
    print("zbuffer.py: %s, %s voxels; results in %s" % (meta["source"], "x".join(map(str, meta["shape_zyx"])), a.results))
    args = ["--volume", os.path.join(data, "head.npy"), "--scene", scene_path, "--views", str(a.views),
            "--frames", str(a.frames), "--rounds", str(a.rounds), "--formats", a.formats]
    if a.methods:
        args += ["--methods", a.methods]
    if a.icet_strategies:
        args += ["--icet-strategies", a.icet_strategies]
    runs = [("real", n) for n in (int(v) for v in a.ranks.split(",") if v)] + [(a.platform, n) for n in smpi]
    for plat, n in runs:
        for decompose in a.decompose.split(","):
            name = "%s-n%d-%s%s" % (plat, n, decompose, suffix)
            extra = args + ["--decompose", decompose, "--csv", os.path.join(a.results, name + ".csv")]
            if decompose == "interleaved":  # 2 slabs per rank, 1 where the CT's z intervals allow no more
                slabs = min(2, (meta["shape_zyx"][0] - 1) // n)
                if slabs < 1:
                    print("zbuffer.py: %s skipped: %d ranks need more z slabs than the CT's %d intervals"
                          % (name, n, meta["shape_zyx"][0] - 1))
                    continue
                extra += ["--slabs", str(slabs)]
            if plat == "real":
                cmd = ["mpiexec", "--bind-to", "none", "-n", str(n), os.path.join(dsh_bench.BUILD, "bin", "dsh-bench-zbuffer-icet"),
                       *extra]
                env = {}  # dsh_bench.MPI_ENV sets OMP_NUM_THREADS=1
            else:
                xml, hosts, compute = dsh_bench.CLUSTERS[plat]
                libs = icet_build.libraries(icet_smpi)
                extra += ["--label", "SimGrid:%s-platform:simulated-time" % plat]  # smpirun re-splits arguments at spaces
                cmd = ["smpirun", "-np", str(n), "-platform", os.path.join(dsh_bench.PLATFORMS, xml), "-hostfile",
                       os.path.join(dsh_bench.PLATFORMS, hosts), *dsh_bench.smpi_config(compute),
                       "--cfg=smpi/privatize-libs:" + ";".join(libs), "--log=root.thres:critical",
                       os.path.join(dsh_bench.BUILD_SMPI, "bin", "dsh-bench-zbuffer-icet"), *extra]
                env = {"LD_LIBRARY_PATH": os.path.dirname(libs[0])}
            r = run(cmd, env=env)
            open(os.path.join(a.results, name + ".txt"), "w").write(r.stdout)
            print(r.stdout, end="", flush=True)


if __name__ == "__main__":
    main()
