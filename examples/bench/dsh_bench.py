#!/usr/bin/env python3
"""dsh-bench: the paper's experiments reproduced, IceT side by side, SimGrid to 1024 ranks, speed against error.

One command; figures, never pass/fail.

    build/bin/dsh-bench [--quick] [--results DIR] [--ct FILE] [--no-icet] [--no-smpi]

Input: the real 269x512x512 whole-body CT in ../shared/data (stops with a clear
message if it is missing). Partial images: dsh-render's ray caster at 512x512, views
15 degrees apart around the body axis, block grids with at most a factor 2 between
axes (every such assignment of the factors to the axes, as the paper did).

Runs (each a subprocess, progress printed):
  real   Open MPI here, n = 2 and 4 (n = 4 shares 2 cores: oversubscribed), every method,
         D = 1 ... 1024, wire formats and encodings; with IceT (Debian's paraview,
         extracted, not installed) in the same mpiexec run, alternating frame by frame;
         n = 8 (oversubscribed) for the IceT comparison.
  paper  SimGrid, the paper's cluster (Myrinet-2000, 2 Gb/s, Pentium III-class compute:
         measured compute x 15), n = 8 ... 1024.
  modern SimGrid, 100 Gb/s, 1 us, compute as measured, n = 64, 256, 1024.
  error  view 0 of every wire format / encoding and early-termination threshold against
         the NumPy oracle.
The D sweeps and the SimGrid runs leave the image distributed (compositing time, as in the
paper); the IceT side by side and the error runs gather it to rank 0 (total time, as IceT's
icetCompositeImage does), with dsh's gather reshaping (dsh::deliver_to).
Compute under SimGrid is measured (smpi/simulate-computation) and communication simulated.
Writes RESULTS/*.csv (raw frames), RESULTS/*.md (tables) and RESULTS/*.png (plots),
and RESULTS/README.md with the headline figures.
"""
import argparse
import glob
import json
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
BUILD = os.path.join(ROOT, "build")
BUILD_SMPI = os.path.join(ROOT, "build-smpi")
PLATFORMS = os.path.join(HERE, "platforms")
DEFAULT_CT = os.path.normpath(os.path.join(ROOT, "..", "shared", "data", "ct_whole_body_269x512x512_int16.npz"))
MPI_ENV = dict(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1",
               PRTE_MCA_rmaps_default_mapping_policy=":oversubscribe", OMP_NUM_THREADS="1")

SCENE = {"image": [512, 512], "camera": {"projection": "orthographic", "azimuth": 0, "elevation": 10, "zoom": 1.0},
         "transfer_function": {"range": [-1024, 3071], "points": [
             [0, 0, 0, 0, 0], [0.22, 0.8, 0.5, 0.4, 0.0], [0.26, 0.9, 0.6, 0.5, 0.015],
             [0.33, 1.0, 0.95, 0.85, 0.25], [1, 1, 1, 1, 0.9]]},
         "step": 1.0, "background": [0, 0, 0], "spacing": {"x": 0.9765625, "y": 0.9765625, "z": 2.5}}

START = time.time()


def say(msg):
    print("[%6.1f s] %s" % (time.time() - START, msg), flush=True)


def run(cmd, env=None, cwd=None, log=None):
    e = dict(os.environ, **MPI_ENV, **(env or {}))
    t0 = time.time()
    r = subprocess.run(cmd, env=e, cwd=cwd, capture_output=True, text=True)
    if log:
        with open(log, "a") as f:
            f.write("$ %s\n%s%s(%.1f s, exit %d)\n" % (" ".join(cmd), r.stdout, r.stderr, time.time() - t0, r.returncode))
    if r.returncode != 0:
        raise RuntimeError("command failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), r.stderr[-3000:]))
    return r


def configs(methods_d, wires=(("rgba32f", "runs"),), extra=(), result="distributed"):
    """Config strings for dsh-bench-frames. result: "distributed" (the image ends spread over
    the ranks, as in the paper: compositing time) or "gather" (to rank 0, as IceT: total time)."""
    out = []
    for m, tiles in methods_d:
        for w, enc in wires:
            out.append("%s,%s,%s,%s,%s" % (m, tiles, w, enc, result))
    return ";".join(out + list(extra))


def icet_rivals(quick):
    """dsh configurations gathered to rank 0, for the side-by-side with IceT (which gathers)."""
    items = [("dsh-rf", "1x1"), ("dsh-rf", "2x2"), ("dsh-rf", "8x8"), ("dsh-sf", "2x2"), ("bswap", "-"), ("radixk", "-"),
             ("tree", "-"), ("direct", "8x8")]
    if quick:
        items = [("dsh-rf", "2x2"), ("dsh-rf", "8x8"), ("bswap", "-")]
    narrow = [("rgba16f", "runs"), ("rgba8", "runs")]
    return configs(items, result="gather") + ";" + configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8")], narrow, result="gather")


def d_sweep(ds, n):
    """DSH RF and SF at every D in ds (tiles sqrt(D) x sqrt(D)), the baselines, and auto-D."""
    items = []
    for d in ds:
        side = int(round(d ** 0.5))
        items += [("dsh-rf", "%dx%d" % (side, side)), ("dsh-sf", "%dx%d" % (side, side))]
    side = 8 if n <= 64 else 32
    items += [("bswap", "-"), ("radixk", "-"), ("tree", "-"), ("direct", "%dx%d" % (side, side)), ("dsh-rf", "auto")]
    return items


def ensure_icet(cache, log):
    """IceT from Debian's paraview + paraview-dev, unpacked (not installed); its usr/ or None."""
    root = os.path.join(cache, "icet")
    usr = os.path.join(root, "usr")
    if os.path.exists(os.path.join(usr, "include", "paraview-5.11", "vtkicet", "src", "include", "IceT.h")):
        return usr
    os.makedirs(root, exist_ok=True)
    try:
        run(["apt-get", "download", "paraview", "paraview-dev"], cwd=root, log=log)
        for deb in glob.glob(os.path.join(root, "*.deb")):
            run(["dpkg", "-x", deb, root], log=log)
            os.remove(deb)
        return usr
    except Exception as e:  # noqa: BLE001
        say("IceT could not be fetched (%s); the IceT comparison is skipped" % str(e).splitlines()[0])
        return None


def build(icet_usr, smpi, log):
    say("building (native%s%s)" % (", IceT" if icet_usr else "", ", SimGrid" if smpi else ""))
    cfg = ["cmake", "-S", ROOT, "-B", BUILD, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
           "-DPython3_EXECUTABLE=" + sys.executable]
    if icet_usr:
        cfg.append("-DDSH_ICET_ROOT=" + icet_usr)
    run(cfg, log=log)
    targets = ["dsh-bench-frames"] + (["dsh-bench-icet"] if icet_usr else [])
    run(["cmake", "--build", BUILD, "--target", *targets], log=log)
    if smpi:
        run(["cmake", "-S", ROOT, "-B", BUILD_SMPI, "-G", "Ninja", "-DDSH_SMPI=ON", "-DCMAKE_CXX_COMPILER=smpicxx",
             "-DCMAKE_BUILD_TYPE=Release"], log=log)
        run(["cmake", "--build", BUILD_SMPI, "--target", "dsh-bench-frames"], log=log)


def frames_real(n, binary, args, log):
    return run(["mpiexec", "--bind-to", "none", "-n", str(n), binary, *args], log=log)


def frames_smpi(n, platform, hosts, compute, args, log, tmp):
    cmd = ["smpirun", "-np", str(n), "-platform", os.path.join(PLATFORMS, platform), "-hostfile",
           os.path.join(PLATFORMS, hosts), "--cfg=smpi/host-speed:1Gf",
           "--cfg=smpi/simulate-computation:" + ("yes" if compute else "no"), "--cfg=smpi/coll-selector:mpich",
           "--log=root.thres:critical", os.path.join(BUILD_SMPI, "bin", "dsh-bench-frames"), *args, "--no-dup"]
    return run(cmd, env={"TMPDIR": tmp}, log=log)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="about 2 minutes: fewer views, ranks and configurations")
    p.add_argument("--results", default=os.path.join(ROOT, "results"))
    p.add_argument("--ct", default=DEFAULT_CT)
    p.add_argument("--no-icet", action="store_true")
    p.add_argument("--no-smpi", action="store_true")
    a = p.parse_args()
    if not os.path.exists(a.ct):
        sys.exit("dsh-bench: the whole-body CT %s is missing. The benchmarks need the real 269x512x512 CT "
                 "(../shared/data/ct_whole_body_269x512x512_int16.npz); give its path with --ct." % a.ct)
    res = a.results
    cache = os.path.join(res, "cache")
    os.makedirs(cache, exist_ok=True)
    log = os.path.join(res, "commands.log")
    open(log, "w").close()
    say("results in %s (%s mode); commands and their output go to %s" % (res, "quick" if a.quick else "full", log))

    import numpy as np

    ct_npy = os.path.join(cache, "ct.npy")
    if not os.path.exists(ct_npy):
        say("converting the CT to .npy (a cache, so each rank reads only its z-slab)")
        with np.load(a.ct) as z:
            np.save(ct_npy, np.ascontiguousarray(z[list(z.keys())[0]]))
    scene_path = os.path.join(cache, "scene.json")
    json.dump(SCENE, open(scene_path, "w"), indent=1)

    icet_usr = None if a.no_icet else ensure_icet(cache, log)
    smpi = not a.no_smpi and shutil.which("smpirun") is not None
    build(icet_usr, smpi, log)
    icet_bin = os.path.join(BUILD, "bin", "dsh-bench-icet")
    frames_bin = os.path.join(BUILD, "bin", "dsh-bench-frames")
    have_icet = icet_usr is not None and os.path.exists(icet_bin)
    real_bin = icet_bin if have_icet else frames_bin
    tmp = os.path.join(cache, "smpi-tmp")
    os.makedirs(tmp, exist_ok=True)

    q = a.quick
    views_real = 4 if q else 24
    reps_real = 2 if q else 5
    csvs = []

    # 1. Real MPI: the D sweep, wire formats and encodings, IceT side by side.
    ds = [16, 64] if q else [1, 4, 16, 64, 256, 1024]
    wires = [("rgba32f", "runs"), ("rgba32f", "raw"), ("rgba16f", "runs"), ("rgba16f", "raw"), ("rgba8", "runs"), ("rgba8", "raw")]
    for n in [2, 4]:
        sweep = configs(d_sweep(ds, n))
        formats = configs([("dsh-rf", "8x8"), ("bswap", "-"), ("radixk", "-")], wires[1:] if not q else [wires[2]])
        out = os.path.join(res, "real-n%d.csv" % n)
        say("real MPI n = %d%s: %d views x %d reps, IceT %s" % (n, " (oversubscribed: 4 ranks on 2 cores)" if n > 2 else "",
                                                            views_real, reps_real, "alternating" if have_icet else "not available"))
        rivals = (";" + icet_rivals(q)) if have_icet else ""
        frames_real(n, real_bin, ["--volume", ct_npy, "--scene", scene_path, "--views", str(views_real), "--reps", str(reps_real),
                                  "--configs", sweep + ";" + formats + rivals, "--csv", out] + (["--icet"] if have_icet else []), log)
        csvs.append(out)
    if have_icet and not q:
        n = 8
        out = os.path.join(res, "real-n8-icet.csv")
        say("real MPI n = 8 (oversubscribed: 8 ranks on 2 cores), dsh best candidates and IceT")
        frames_real(n, real_bin, ["--volume", ct_npy, "--scene", scene_path, "--views", str(views_real), "--reps", str(reps_real),
                                  "--configs", configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8"), ("dsh-rf", "16x16"), ("radixk", "-"),
                                                        ("bswap", "-"), ("tree", "-")], result="gather"),
                                  "--csv", out, "--icet", "--grids", "2x2x2"], log)
        csvs.append(out)

    # 2. SimGrid: the paper's cluster and a modern one.
    if smpi:
        paper_ns = [64] if q else [8, 16, 32, 64, 128, 256, 1024]
        for n in paper_ns:
            big = n >= 128
            views = 2 if q else (8 if big else 24)
            grids = "4x4x4" if q else ({128: "4x4x8", 256: "8x8x4", 1024: "8x8x16"}.get(n, "all"))
            sweep_ds = [16, 64, 256] if q else ([64, 256, 1024] if big else ds)
            items = d_sweep(sweep_ds, n)
            if big:  # SF only at D = 256, to stay in the time budget
                items = [it for it in items if not (it[0] == "dsh-sf" and it[1] != "16x16")]
            out = os.path.join(res, "paper-n%d.csv" % n)
            say("SimGrid, paper cluster, n = %d: %d views, grids %s, %d configurations" % (n, views, grids, len(items)))
            frames_smpi(n, "paper-myrinet2000.xml", "hosts-paper.txt", True,
                        ["--volume", ct_npy, "--scene", scene_path, "--views", str(views), "--reps", "1", "--grids", grids,
                         "--configs", configs(items), "--csv", out], log, tmp)
            csvs.append(out)
        if not q:
            for n in [64, 256, 1024]:
                grids = {64: "4x4x4", 256: "8x8x4", 1024: "8x8x16"}[n]
                items = [("dsh-rf", "8x8"), ("dsh-rf", "16x16"), ("dsh-rf", "32x32"), ("bswap", "-"), ("radixk", "-"), ("dsh-rf", "auto")]
                out = os.path.join(res, "modern-n%d.csv" % n)
                say("SimGrid, modern cluster, n = %d: 8 views, grid %s" % (n, grids))
                frames_smpi(n, "modern-100g.xml", "hosts-modern.txt", True,
                            ["--volume", ct_npy, "--scene", scene_path, "--views", "8", "--reps", "1", "--grids", grids,
                             "--configs", configs(items), "--csv", out], log, tmp)
                csvs.append(out)

    # 3. Speed against error: view 0 against the NumPy oracle.
    say("speed against error: view 0 of every wire format, encoding and early-termination threshold, n = 4")
    err_dir = os.path.join(res, "view0")
    shutil.rmtree(err_dir, ignore_errors=True)
    err_configs = configs([("dsh-rf", "8x8")], wires, result="gather")  # the image on rank 0, against the oracle
    err_csvs = []
    for t in ["off", "0.999", "0.99", "0.9"]:
        d = os.path.join(err_dir, "ert-" + t)
        out = os.path.join(res, "error-ert-%s.csv" % t)
        args = ["--volume", ct_npy, "--scene", scene_path, "--views", "1", "--reps", "3", "--grids", "2x1x2",
                "--configs", err_configs if t == "off" else configs([("dsh-rf", "8x8")], result="gather"), "--csv", out,
                "--save-view0", d]
        if t != "off":
            args += ["--early-termination", t]
        if t == "off" and have_icet:
            args += ["--icet"]
        frames_real(4, real_bin if t == "off" else frames_bin, args, log)
        err_csvs.append(out)
    oracle = os.path.join(cache, "oracle-view0.npy")
    if not os.path.exists(oracle):
        say("NumPy oracle for view 0 (512x512, whole CT; about a minute)")
        run([sys.executable, os.path.join(ROOT, "reference", "raycast.py"), "--volume", ct_npy, "--scene", scene_path,
             "--out", oracle], log=log)

    say("tables and plots")
    run([sys.executable, os.path.join(HERE, "analyze.py"), "--results", res, "--oracle", oracle,
         "--mode", "quick" if q else "full"] + ["--csv"] + csvs + ["--error-csv"] + err_csvs, log=log)
    print(open(os.path.join(res, "README.md")).read())
    say("done: %s" % res)


if __name__ == "__main__":
    main()
