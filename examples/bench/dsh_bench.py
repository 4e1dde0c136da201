#!/usr/bin/env python3
"""dsh-bench: the paper's experiments reproduced, IceT side by side to 1024 simulated ranks, speed against error.

One command; figures, never pass/fail.

    build/bin/dsh-bench [--quick] [--snapshot [DIR]] [--results DIR] [--ct FILE] [--head-ct DIR]
                        [--icet-src FILE|DIR] [--no-icet] [--no-smpi] [--only PHASES] [--reuse]
                        [--ranks N,...] [--jobs N] [--dry-run]

Input: the real 269x512x512 whole-body CT in ../shared/data (stops with a clear message if
it is missing) and, as a second dataset, the 108x256x256 head CT .ci/demo renders (Debian's
invesalius-examples, Cranium.inv3, fetched with reference/demo_data.py and not installed;
skipped, saying so, when only the demo's phantom can be had). Partial images: dsh-render's
ray caster, views 15 degrees apart around the body axis, block grids with at most a factor 2
between axes. Every view is rendered once and every configuration, dsh's and IceT's,
composites the same partial images in turn (so a 3840x2160 view costs one render for all
of them).

IceT: built from source (--icet-src, default ../shared/third_party/icet-088aa5a.tar.gz when
present) with mpicc for real MPI and smpicc for SimGrid, once, into .cache/icet/ (see
icet_build.py: the SimGrid build shares dsh's communicator instead of duplicating it). When
the source is absent it says so and skips IceT under SimGrid; real MPI then falls back to
Debian's paraview packages (apt-get download, unpacked, not installed).

Phases (--only takes a comma list; default all):
  real    Open MPI, n = 2 and 4 (n = 4 oversubscribed on 2 cores): every method, D = 1..1024,
          wire formats and encodings, and IceT in the same mpiexec run, alternating frame by
          frame, view 0 of every gathered image saved for the errors against the NumPy
          oracle; n = 8 (oversubscribed) dsh against IceT.
  paper   SimGrid, the paper's cluster (Myrinet-2000, 2 Gb/s, compute measured x 15),
          n = 8 ... 1024, 512x512: a D sweep with the image left distributed (the paper's
          protocol), and, in a second run, dsh gathered to rank 0 against IceT's strategies
          (bswap, radixk, radixkr, tree, automatic; float, ubyte rounded before the timer
          beside dsh's rgba8 partials, and ubyte-from-float rounded inside it beside dsh's
          float partials with an rgba8 result).
  modern  the same on a 100 Gb/s, 1 us cluster, compute as measured.
  head    the head CT, both clusters: D sweep at n = 64, 256, 1024, dsh against IceT at 64 and 256.
  sizes   1920x1080 and 2048x2048 on both clusters and 3840x2160 on the modern one at
          n = 64, 256, 1024: dsh (gathered, and the paper's protocol beside it) against IceT.
Each configuration's frames of a view run as one block (its warm-up, then its recorded frames),
the blocks in an order shuffled per view (bench_frames.cpp, block_order). The full run, one
SimGrid job at a time, outlasts a session (--dry-run estimates it): split it with --only,
--ranks and --reuse. docs/benchmarks.md, "Time taken", has each run's measured time.
  error   view 0 of every wire format, encoding and early-termination threshold against the
          NumPy oracle (n = 4, real MPI).
Compute under SimGrid is measured (smpi/simulate-computation) for both libraries alike, and
communication simulated. Every run also calibrates (ping-pong, over kernel) for the
alpha-beta-gamma floor (analyze.py). Real-MPI runs go one at a time; SimGrid runs --jobs at a
time (default 1: a simulated rank's compute is the CPU time it measured, and a second
simulation beside it inflates that through memory contention).

Writes RESULTS/*.csv (raw frames, git-ignored), RESULTS/runs.json (every run's command,
commit, date and wall time), tables, summaries and plots (analyze.py), and with --snapshot
copies the small part (tables, summary CSVs, plots, a README with date, machine type and
commit) to DIR (default docs/benchmarks) for committing.
"""
import argparse
import concurrent.futures
import datetime
import glob
import json
import os
import platform as pyplatform
import resource
import shlex
import signal
import shutil
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import icet_build  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(HERE))
BUILD = os.path.join(ROOT, "build")
BUILD_SMPI = os.path.join(ROOT, "build-smpi")
PLATFORMS = os.path.join(HERE, "platforms")
DEFAULT_CT = os.path.normpath(os.path.join(ROOT, "..", "shared", "data", "ct_whole_body_269x512x512_int16.npz"))
DEFAULT_ICET = os.path.normpath(os.path.join(ROOT, "..", "shared", "third_party", "icet-088aa5a.tar.gz"))
ICET_CACHE = os.path.join(ROOT, ".cache", "icet")
MPI_ENV = dict(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1",
               PRTE_MCA_rmaps_default_mapping_policy=":oversubscribe", OMP_NUM_THREADS="1")
PHASES = ["real", "paper", "modern", "head", "sizes", "error"]


# The SimGrid configuration of every simulated run, both libraries alike. smpi/test: SMPI
# injects smpi/test seconds (default 1e-4, growing while nothing completes) into every MPI_Test,
# and its MPI_Waitsome waits for one request and then calls test() on every other pending one,
# so a Waitsome over k pending receives costs up to (k - 1) x 0.1 ms of simulated time, which
# no real MPI spends (a test is ~0.1 us). dsh waits with MPI_Waitsome, IceT with MPI_Waitany:
# at n = 16 on the modern cluster dsh's point-to-point gather took 1.5 ms instead of 0.17 and
# its binary swap 1.74 ms against IceT's 0.41, while IceT's own times did not move with the
# setting (docs/benchmarks.md, "SimGrid's MPI_Waitsome"). 1e-7: the cost of a real test.
# Since dsh waits with MPI_Waitany under SimGrid (dsh/mpi/chunked.hpp: SimGrid's MPI_Waitsome
# also leaks, docs/benchmarks.md "SimGrid's MPI_Waitsome leaks"), neither library calls a test
# there; the setting stays for programs that do.
def smpi_config(compute):
    return ["--cfg=smpi/host-speed:1Gf", "--cfg=smpi/simulate-computation:" + ("yes" if compute else "no"),
            "--cfg=smpi/coll-selector:mpich", "--cfg=smpi/test:1e-7"]


CLUSTERS = {"paper": ("paper-myrinet2000.xml", "hosts-paper.txt", True),
            "modern": ("modern-100g.xml", "hosts-modern.txt", True)}
GRID = {8: "2x2x2", 16: "2x2x4", 32: "2x4x4", 64: "4x4x4", 128: "4x4x8", 256: "8x8x4", 512: "8x8x8", 1024: "8x8x16"}

SCENE = {"image": [512, 512], "camera": {"projection": "orthographic", "azimuth": 0, "elevation": 10, "zoom": 1.0},
         "transfer_function": {"range": [-1024, 3071], "points": [
             [0, 0, 0, 0, 0], [0.22, 0.8, 0.5, 0.4, 0.0], [0.26, 0.9, 0.6, 0.5, 0.015],
             [0.33, 1.0, 0.95, 0.85, 0.25], [1, 1, 1, 1, 0.9]]},
         "step": 1.0, "background": [0, 0, 0], "spacing": {"x": 0.9765625, "y": 0.9765625, "z": 2.5}}

START = time.time()


def cpu_busy_s():
    """The whole machine's busy CPU seconds so far (/proc/stat: user, nice, system, irq, softirq;
    not idle, iowait or steal), and this process's with its waited-for children (getrusage): the
    difference between two readings is the CPU time other work took meanwhile. None where
    /proc/stat is missing."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        busy = sum(int(x) for x in fields[1:4] + fields[6:8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None
    ours = sum(getattr(resource.getrusage(who), k) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
               for k in ("ru_utime", "ru_stime"))
    return busy, ours


START_CPU = cpu_busy_s()


def say(msg):
    print("[%6.1f s] %s" % (time.time() - START, msg), flush=True)


def run(cmd, env=None, cwd=None, log=None, limit_s=None):
    """Runs cmd; the result has stdout, stderr, returncode, cpu_s (user + system seconds of the
    command and the processes it waited for: a SimGrid run's single-core time, whatever the load)
    and rss_gb (the largest resident set of it and those processes: a SimGrid run's memory).
    With limit_s, a command still running after limit_s seconds is killed with everything it
    started and reported as failed (a hang shows as that, not as a benchmark that never ends)."""
    e = dict(os.environ, **MPI_ENV, **(env or {}))
    t0 = time.time()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        p = subprocess.Popen(cmd, env=e, cwd=cwd, stdout=out, stderr=err, text=True, start_new_session=limit_s is not None)
        timed_out = False
        try:
            while True:
                pid, status, usage = os.wait4(p.pid, 0 if limit_s is None else os.WNOHANG)
                if pid:
                    break
                if time.time() - t0 > limit_s:
                    timed_out = True
                    os.killpg(p.pid, signal.SIGKILL)
                    _, status, usage = os.wait4(p.pid, 0)
                    break
                time.sleep(0.1)  # a run's wall time is measured around this: wake often
        except KeyboardInterrupt:  # its own session does not get the terminal's ^C: pass it on
            if limit_s is not None:
                os.killpg(p.pid, signal.SIGKILL)
            raise
        p.returncode = os.waitstatus_to_exitcode(status)
        if timed_out:
            err.write("\ndsh-bench: killed after %.0f s, past its limit of %.0f s (a hang?)\n" % (time.time() - t0, limit_s))
        out.seek(0)
        err.seek(0)
        r = subprocess.CompletedProcess(cmd, p.returncode, out.read(), err.read())
    r.cpu_s = usage.ru_utime + usage.ru_stime
    r.rss_gb = usage.ru_maxrss / 2 ** 20  # kB on Linux
    if log:
        with open(log, "a") as f:
            f.write("$ %s%s\n%s%s(%.1f s, exit %d)\n" % ("".join("%s=%s " % kv for kv in (env or {}).items()), " ".join(cmd),
                                                      r.stdout, r.stderr, time.time() - t0, r.returncode))
    if r.returncode != 0:
        e = RuntimeError("command failed (%d): %s\n%s" % (r.returncode, " ".join(cmd), (r.stdout + r.stderr)[-3000:]))
        # SIGKILL: the kernel's OOM killer, unless this function killed it for its time
        e.killed = not timed_out and (r.returncode in (137, -9) or "Killed" in r.stdout + r.stderr)
        e.rss_gb = r.rss_gb
        raise e
    return r


def git(*args):
    try:
        return subprocess.run(["git", "-C", ROOT, *args], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


# What a run measures: the library, the benchmark programs, IceT's build and the build files
# (not this script, whose runs' commands --reuse compares, nor the analysis).
MEASURED = ["include", "cmake", "CMakeLists.txt", "examples/CMakeLists.txt", "examples/bench/CMakeLists.txt",
            "examples/bench/platforms", "examples/bench/icet_build.py", "examples/bench/*.cpp", "examples/bench/*.hpp"]


def commit_measured():
    """HEAD's short hash, with "+dirty" when the files a run measures (MEASURED) differ from it."""
    head = git("rev-parse", "--short", "HEAD") or "unknown"
    return head + ("+dirty" if git("status", "--porcelain", "--untracked-files=no", "--", *MEASURED) else "")


def code_measured(commit):
    """The last commit at or before `commit` that changed what a run measures: runs recorded at
    commits that differ only in docs, analysis or the --archive (the parts of a full run made
    in several sessions) measured the same code. `commit` itself where git cannot tell."""
    base, dirty = (commit[:-len("+dirty")], "+dirty") if commit.endswith("+dirty") else (commit, "")
    return (git("log", "-1", "--format=%h", base, "--", *MEASURED) or base) + dirty


# --archive: the runs a full run has made so far, kept where git can carry them between sessions
# (RESULTS is git-ignored, and a session's checkout may be new): each run's CSV compressed
# (lzma), its calibration and its runs.json entry. Runs that save view 0's images (the real
# n = 2 and 4 runs, for the errors against the oracle: 4 MB an image) are not archived: rerun
# them (about 8 minutes together) in the session that writes the snapshot.
def archive_copy(entry, src, dst, to_archive):
    """A run's CSV (lzma-compressed in the archive) and its calibration, from folder src to dst."""
    import lzma

    csv_src = os.path.join(src, entry["csv"] + ("" if to_archive else ".xz"))
    csv_dst = os.path.join(dst, entry["csv"] + (".xz" if to_archive else ""))
    with (open(csv_src, "rb") if to_archive else lzma.open(csv_src, "rb")) as f, \
            (lzma.open(csv_dst, "wb", preset=9) if to_archive else open(csv_dst, "wb")) as out:
        shutil.copyfileobj(f, out)
    if entry.get("calibration") and os.path.exists(os.path.join(src, entry["calibration"])):
        shutil.copy(os.path.join(src, entry["calibration"]), os.path.join(dst, entry["calibration"]))


def archive_store(archive, res, name, entry):
    os.makedirs(archive, exist_ok=True)
    archive_copy(entry, res, archive, to_archive=True)
    path = os.path.join(archive, "runs.json")
    kept = json.load(open(path)) if os.path.exists(path) else {}
    kept[name] = entry
    json.dump(dict(sorted(kept.items())), open(path, "w"), indent=1)


def archive_restore(archive, res, manifest):
    """Puts the archived runs into RESULTS (those RESULTS lacks, or holds with another command):
    --reuse then keeps each whose command is this run's. Returns their names."""
    path = os.path.join(archive, "runs.json")
    if not os.path.exists(path):
        return []
    restored = []
    for name, entry in json.load(open(path)).items():
        here = manifest.get(name)
        if here and here.get("command") == entry["command"] and os.path.exists(os.path.join(res, here["csv"])):
            continue
        if not os.path.exists(os.path.join(archive, entry["csv"] + ".xz")):
            continue
        archive_copy(entry, archive, res, to_archive=False)
        manifest[name] = entry
        restored.append(name)
    return restored


def machine_type():
    """For example "2-core Debian 12 x86-64 VM" (cores, OS, architecture, virtual or not)."""
    os_name = pyplatform.system()
    try:
        rel = dict(line.rstrip("\n").split("=", 1) for line in open("/etc/os-release") if "=" in line)
        os_name = "%s %s" % (rel.get("NAME", "").strip('"').split()[0], rel.get("VERSION_ID", "").strip('"'))
    except OSError:
        pass
    try:
        virtual = " hypervisor" in open("/proc/cpuinfo").read()
    except OSError:
        virtual = False
    return "%d-core %s %s%s" % (os.cpu_count() or 1, os_name, pyplatform.machine().replace("_", "-"), " VM" if virtual else "")


def configs(items, wires=(("rgba32f", "runs"),), result="distributed", final=None):
    """Config strings for dsh-bench-frames: method,tiles,wire,encoding,result[,final format[,input format]]."""
    out = []
    for m, tiles in items:
        for w, enc in wires:
            out.append("%s,%s,%s,%s,%s%s" % (m, tiles, w, enc, result, "," + final if final else ""))
    return ";".join(out)


def d_sweep(ds, n):
    """DSH RF and SF at every D in ds (tiles sqrt(D) x sqrt(D)), the baselines, and auto-D."""
    items = []
    for d in ds:
        side = int(round(d ** 0.5))
        items += [("dsh-rf", "%dx%d" % (side, side)), ("dsh-sf", "%dx%d" % (side, side))]
    side = 8 if n <= 64 else 32
    items += [("bswap", "-"), ("radixk", "-"), ("tree", "-"), ("direct", "%dx%d" % (side, side)), ("dsh-rf", "auto")]
    return items


def versus(n, quick, sweep=False):
    """dsh gathered to rank 0, as icetCompositeImage does; the first is the reference image of the
    correctness check (every gathered image, IceT's too, is compared with it). 8-bit results:
    composited in float and rounded once (rgba32f wire), or an 8-bit wire at every stage."""
    big = 32 if n >= 128 else 16
    direct = 8 if n <= 64 else 32
    # 8x8:tight: the same with options.tight_tiles (off by default), for what tight rects cost and save
    floats = [("dsh-rf", "8x8"), ("dsh-rf", "8x8:tight"), ("dsh-rf", "1x1"), ("dsh-rf", "2x2"), ("dsh-rf", "4x4"), ("dsh-rf", "%dx%d" % (big, big)),
              ("dsh-sf", "2x2"), ("bswap", "-"), ("radixk", "-"), ("tree", "-"), ("direct", "%dx%d" % (direct, direct))]
    # 8-bit partials (rounded before the timer, as IceT's ubyte and a GL readback): ",rgba8" after the final format
    eight = [configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8")], result="gather", final="rgba8"),
             configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8"), ("bswap", "-")], [("rgba8", "runs")], result="gather", final="rgba8"),
             configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8"), ("bswap", "-")], [("rgba8", "runs"), ("rgba32f", "runs")],
                     result="gather", final="rgba8,rgba8")]
    if n >= 1024:  # each frame of each costs seconds of real time to simulate here: the slowest and the redundant out
        floats = [f for f in floats if f not in (("dsh-rf", "1x1"), ("dsh-sf", "2x2"), ("tree", "-"))]
    if quick:  # 8x8 in 8 bits too: on the modern cluster at n = 64 it beat 2x2 by 15 % (docs/benchmarks.md)
        floats = [("dsh-rf", "8x8"), ("dsh-rf", "2x2"), ("bswap", "-"), ("radixk", "-")]
        eight = [configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8")], result="gather", final="rgba8"),
                 configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8"), ("bswap", "-")], [("rgba8", "runs")], result="gather",
                         final="rgba8"),
                 configs([("dsh-rf", "2x2"), ("dsh-rf", "8x8"), ("bswap", "-")], [("rgba8", "runs")], result="gather",
                         final="rgba8,rgba8")]
    # the paper's protocol beside it (result distributed), for the D shape and the bounds at this size
    dist = [configs([("dsh-rf", "4x4"), ("dsh-rf", "16x16"), ("bswap", "-"), ("radixk", "-")])] if sweep else []
    return ";".join([configs(floats, result="gather")] + eight + dist)


# The full run's budget: sized for 45 minutes of wall time on a 2-core VM with --jobs 2, it takes
# about 95 since each configuration got a warm-up frame (the measured wall time of every run goes
# to RESULTS/runs.json and the snapshot's README).
# SimGrid runs one simulated cluster per process on one core; an IceT frame at 1024
# simulated ranks costs 5-10 s of real time at 512x512, and the render of a view at
# 3840x2160 about as long, so the big sizes get few views and a reduced set of configurations.
BIG_N = (64, 256, 1024)


def icet_strategies(n, size):
    """IceT's strategies of a run: all five, or without automatic (which is radixkr) where a frame of
    each costs 5-20 s of real time to simulate (1024 ranks, 3840x2160)."""
    return "bswap,radixk,radixkr,tree" + (",automatic" if n < 1024 and size != "3840x2160" else "")


def grid_count(n, grids):
    """How many block grids bench_frames composites: "all" = every x*y*z = n with at most a factor 2."""
    if grids != "all":
        return 1
    count = sum(1 for x in range(1, n + 1) for y in range(1, n // x + 1) if n % (x * y) == 0
                and max(x, y, n // (x * y)) <= 2 * min(x, y, n // (x * y)))
    return max(count, 1)


def estimate_cpu_s(spec):
    """A SimGrid run's CPU seconds, from a model fitted to the 53 SimGrid runs of the full run of
    6c8afee (2026-12-18, 2-core VM; within 0.73-1.38x of each, median 0.95): 3 s to start; per view
    and grid a render of 5.0 s per million pixels (0.4 of it for the head CT); per recorded or
    warm-up frame (views x rounds x (reps + warm-up) per grid, plus the reference's frame per view) of a dsh configuration
    0.148 s x (n / 64)^1.35 + 0.61 s per million pixels, of an IceT one
    0.095 s x (n / 64)^2.05 + 0.015 s per million pixels. Real-MPI runs: their measured wall time
    on an idle VM, roughly."""
    args = spec["args"]
    value = lambda flag, default: args[args.index(flag) + 1] if flag in args else default  # noqa: E731
    if spec["platform"] == "real":
        return {2: 71.0, 4: 88.0, 8: 41.0}.get(spec["n"], 90.0) * (0.4 + 0.6 * int(value("--rounds", "1")))
    w, h = (int(v) for v in spec["size"].split("x"))
    mpix = w * h / 1e6
    views, reps, rounds = int(value("--views", "1")), int(value("--reps", "1")), int(value("--rounds", "1"))
    warmup = int(value("--warmup", "1"))
    frames = views * rounds * (reps + warmup)  # bench_frames' blocks: warm-up and recorded frames per configuration, view and grid
    grids = grid_count(spec["n"], value("--grids", "all"))
    dsh_configs = len(value("--configs", "").split(";"))
    colours = len(value("--icet-colors", "float,ubyte,ubyte-from-float").split(","))
    icet_configs = len(value("--icet-strategies", "bswap,radixk,radixkr,tree,automatic").split(",")) * colours if "--icet" in args else 0
    dsh_frame = 0.148 * (spec["n"] / 64) ** 1.35 + 0.61 * mpix
    icet_frame = 0.095 * (spec["n"] / 64) ** 2.05 + 0.015 * mpix
    render = 5.0 * mpix * (0.4 if spec["dataset"] == "ct-head" else 1.0)
    return 3 + grids * views * (render + dsh_frame) + grids * frames * (dsh_configs * dsh_frame + icet_configs * icet_frame)


def next_fitting(queue, running_mems, jobs, limit, mem=lambda s: s["mem_gb"]):
    """The scheduling rule of run_simgrid and estimate_wall_s: the first queued run that may start
    beside the running ones (their memories given): any run when none runs, else while fewer than
    `jobs` run and the memories fit within `limit` together. None if none may."""
    for s in queue:
        if not running_mems or (len(running_mems) < max(1, jobs) and sum(running_mems) + mem(s) <= limit):
            return s
    return None


def estimate_wall_s(specs, jobs, limit):
    """run_simgrid's schedule replayed on the estimates: real runs one after another, then SimGrid
    runs `jobs` at a time within the memory limit, the biggest first."""
    wall = sum(s["est_cpu_s"] for s in specs if s["platform"] == "real")
    queue = sorted([s for s in specs if s["platform"] != "real"], key=lambda s: -s["mem_gb"])
    running, now = [], 0.0  # (end time, mem)
    while queue or running:
        spec = next_fitting(queue, [m for _, m in running], jobs, limit)
        if spec:
            queue.remove(spec)
            running.append((now + spec["est_cpu_s"], spec["mem_gb"]))
            continue
        running.sort()
        now = running.pop(0)[0]
    return wall + now


def run_simgrid(specs, jobs, limit, execute):
    """Runs execute(spec) for every SimGrid run, `jobs` at a time, the biggest estimate first, as
    long as their estimated memory (mem_gb) fits within `limit` together (a run that does not fit
    waits for the others). The estimate can be low (paper 2048x2048 at n = 256 with IceT: 3.3 GB
    estimated, 16.0 measured): a run killed (an exception with .killed, the OOM killer) while
    another ran beside it goes again, alone, once. Returns the other exceptions raised."""
    queue = sorted(specs, key=lambda s: -s["mem_gb"])
    running, failures, cv = {}, [], threading.Condition()
    shared = set()  # the runs that had another beside them at some time
    mem = lambda s: limit if s.get("alone") else s["mem_gb"]

    def worker(spec):
        retry = False
        try:
            execute(spec)
        except Exception as e:  # noqa: BLE001 - reported by the caller, after the other runs
            retry = getattr(e, "killed", False) and spec["name"] in shared and not spec.get("alone")
            if retry:
                say("%s: killed at %.1f GB beside another run (estimated %.1f GB); it goes again, alone" % (
                    spec["name"], getattr(e, "rss_gb", float("nan")), spec["mem_gb"]))
            else:
                failures.append(e)
        with cv:
            del running[spec["name"]]
            if retry:
                queue.insert(0, dict(spec, alone=True))
            cv.notify_all()

    threads = []
    with cv:
        while not failures:
            if not queue:  # a run killed beside another may still come back
                if not running:
                    break
                cv.wait()
                continue
            spec = next_fitting(queue, list(running.values()), jobs, limit, mem)
            if spec is None:
                cv.wait()
                continue
            queue.remove(spec)
            running[spec["name"]] = mem(spec)
            if len(running) > 1:
                shared.update(running)
            threads.append(threading.Thread(target=worker, args=(spec,)))
            threads[-1].start()
    for th in threads:
        th.join()
    return failures


# Rounds of each view's blocks in the runs of dsh against IceT (bench_frames --rounds): the host's
# slow spells move whole blocks, so a configuration's frames are spread over the run in 3 blocks
# per view rather than 1. Eight runs of one modern n = 16 command each way (2026-12-24, idle VM;
# docs/benchmarks.md, "Rounds against the host's slow spells"): the standard deviation of IceT ÷ dsh
# went from 0.144 to 0.077 in float and from 0.095 to 0.059 in 8-bit (0.053 to 0.069 from float partials). Not where a frame costs seconds of real
# time to simulate (n >= 1024, sizes above 512x512): 3 rounds would take 1.8x as long.
# --rounds overrides it (1: the protocol before, one block of 4 frames per view).
VERSUS_ROUNDS = 3


def versus_rounds(n, size="512x512", rounds=VERSUS_ROUNDS):
    return rounds if n < 1024 and size == "512x512" else 1


def versus_reps(n, size="512x512", quick=False, rounds=VERSUS_ROUNDS):
    """Recorded frames per block in the SimGrid runs of dsh against IceT: a simulated frame's
    compute is measured CPU time, which varies by 10-40 % from frame to frame at n = 16 and 64
    (two --quick runs of b2a1c30 with one recorded frame per block: 16 of 33 headline ratios
    moved by more than 10 %); the median of 4 per view is steadier. 2 where a frame costs
    seconds of real time to simulate (n >= 1024, 3840x2160). A quick run, with one or two
    views, records 6 per block at 2048x2048 and 3840x2160 (two quick runs of 8d26130 with 4
    and 2: 11 of 33 ratios moved by more than 10 %, the most at those sizes, 12-40 %)."""
    if quick and size != "512x512":
        return 6
    if versus_rounds(n, size, rounds) > 1:
        return 2  # per block: rounds of 2 frames
    return 2 if n >= 1024 or size == "3840x2160" else 4


def plan_runs(a, have_icet_real, have_icet_smpi):
    """Every run as a dict: name, platform, n, binary, args (without --csv/--calibrate), size, dataset,
    mem_gb (its estimated resident memory: SimGrid runs every simulated rank in one process)."""
    q = a.quick
    runs = []

    def add(name, plat, n, binary, views, reps, grids, cfg, icet, size="512x512", dataset="ct-body", extra=(), view0=False,
            rounds=1):
        volume, scene_file = a.volumes[dataset], a.scene_for(size, dataset)
        args = ["--volume", volume, "--scene", scene_file, "--views", str(views), "--reps", str(reps), "--grids", grids,
                "--configs", cfg] + (["--rounds", str(rounds)] if rounds > 1 else []) + (["--icet"] if icet else []) + list(extra)
        if view0:  # every gathered image of view 0, for the errors against the NumPy oracle (analyze.py)
            args += ["--save-view0", os.path.join(a.results, "view0", name)]
        w, h = (int(v) for v in size.split("x"))
        # measured at 1024 ranks (IceT's and dsh's buffers, the privatized libraries): 4.9 GB at 512x512, 14 GB at 3840x2160
        # in one run, but 16.5 GB resident at 3840x2160 in the first full run (killed for memory beside a 2048x2048
        # n = 256 run): hence the 1.25 margin
        mem = 0.5 if plat == "real" else 1.25 * (0.3 + n / 1024 * (4.6 + 1.13 * w * h / 1e6))
        runs.append(dict(name=name, platform=plat, n=n, binary=binary, args=args, size=size, dataset=dataset, mem_gb=round(mem, 1),
                         view0="view0/" + name if view0 else None))

    if "real" in a.only:
        ds = [16, 64] if q else [1, 4, 16, 64, 256, 1024]
        wires = [("rgba32f", "runs"), ("rgba32f", "raw"), ("rgba16f", "runs"), ("rgba16f", "raw"), ("rgba8", "runs"), ("rgba8", "raw")]
        for n in [2, 4]:
            sweep = configs(d_sweep(ds, n))
            formats = configs([("dsh-rf", "8x8"), ("bswap", "-"), ("radixk", "-")], wires[1:] if not q else [wires[2]])
            cfg = ";".join([versus(n, q), sweep, formats])
            add("real-512x512-n%d" % n, "real", n, "icet" if have_icet_real else "frames", 4 if q else 8, 2, "all",
                cfg, have_icet_real, view0=True, rounds=versus_rounds(n, rounds=a.rounds))
        if have_icet_real and not q:
            add("real-512x512-n8", "real", 8, "icet", 12, 2, "2x2x2", versus(8, False), True)
    icet_bin = "icet" if have_icet_smpi else "frames"
    for plat in ("paper", "modern"):
        if plat not in a.only or not a.smpi:
            continue
        # 512x512, the whole-body CT: the paper's protocol (D sweep, result distributed) and dsh
        # against IceT (gathered to rank 0), each on the same views
        for n in ([16, 64] if q else [8, 16, 32, 64, 128, 256, 1024]):
            big = n >= 128
            views = 2 if q else {256: 4, 1024: 2}.get(n, 8 if big else 12)
            grids = GRID[n] if (q or big) else "all"
            sweep_ds = [16, 64, 256] if q else ([16, 64, 256, 1024] if big else [1, 4, 16, 64, 256, 1024])
            items = d_sweep(sweep_ds, n)
            if big:  # SF only at D = 256, to stay in the time budget
                items = [it for it in items if not (it[0] == "dsh-sf" and it[1] != "16x16")]
            add("%s-512x512-n%d-sweep" % (plat, n), plat, n, "frames", views, 1, grids, configs(items), False, extra=["--no-dup"])
            # quick: 4 views (two quick runs of 8d26130 with 2: ratios at n = 16 and 64 moved by up to 20 %)
            add("%s-512x512-n%d-icet" % (plat, n), plat, n, icet_bin, 4 if q else {1024: 2, 256: 2}.get(n, 6),
                versus_reps(n, rounds=a.rounds), GRID[n] if (q or big) else "all", versus(n, q), have_icet_smpi,
                extra=["--no-dup", "--icet-strategies", icet_strategies(n, "512x512")], rounds=versus_rounds(n, rounds=a.rounds))
    if "head" in a.only and a.smpi and "ct-head" in a.volumes:
        # the second dataset, the same protocol at n = 64, 256, 1024 (quick: 64)
        for plat in ("paper", "modern"):
            for n in ([64] if q else list(BIG_N)):
                views = 2 if q or n >= 256 else 6
                add("%s-512x512-n%d-head-sweep" % (plat, n), plat, n, "frames", views, 1, GRID[n],
                    configs(d_sweep([16, 64, 256], n)), False, dataset="ct-head", extra=["--no-dup"])
                if n < 1024:  # against IceT at 64 and 256: at 1024 ~5 CPU-minutes more than the budget has
                    add("%s-512x512-n%d-head-icet" % (plat, n), plat, n, icet_bin, 4 if q else 2, versus_reps(n, rounds=a.rounds), GRID[n],
                        versus(n, True),
                        have_icet_smpi, dataset="ct-head", extra=["--no-dup", "--icet-strategies", icet_strategies(n, "512x512")],
                        rounds=versus_rounds(n, rounds=a.rounds))
    if "sizes" in a.only and a.smpi:
        # image sizes users have: each view rendered once, every configuration composites it
        for plat in ("paper", "modern"):
            for size in ("1920x1080", "2048x2048") + (("3840x2160",) if plat == "modern" else ()):
                for n in ([64] if q else list(BIG_N)):
                    if size == "1920x1080" and q:  # 2048x2048 and 3840x2160 bracket it in a quick run
                        continue
                    four_k = size == "3840x2160"
                    add("%s-%s-n%d-icet" % (plat, size, n), plat, n, icet_bin, 1 if (n >= 1024 or four_k) else 2,
                        versus_reps(n, size, q), GRID[n],
                        versus(n, True, sweep=not four_k), have_icet_smpi, size=size,
                        extra=["--no-dup", "--icet-strategies", icet_strategies(n, size)])
    return runs


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a few minutes: fewer views, ranks and configurations")
    p.add_argument("--results", default=os.path.join(ROOT, "results"), help="raw results and tables (default: results/)")
    p.add_argument("--ct", default=DEFAULT_CT, help="the whole-body CT (.npz)")
    p.add_argument("--icet-src", default=DEFAULT_ICET, help="IceT's source: a folder or an archive (default: %(default)s)")
    p.add_argument("--no-icet", action="store_true", help="dsh only")
    p.add_argument("--no-smpi", action="store_true", help="no SimGrid runs")
    p.add_argument("--head-ct", default=None,
                   help="folder with head.npy and head.json (reference/demo_data.py's output; default: the demo's out/data "
                        "when present, else fetched into RESULTS/cache/head)")
    p.add_argument("--only", default=None, help="comma list of phases: " + ",".join(PHASES) + " (default: all)")
    p.add_argument("--ranks", default=None,
                   help="comma list of n: only the runs of the phases at these rank counts (e.g. 256; default: all)")
    p.add_argument("--rounds", type=int, default=VERSUS_ROUNDS,
                   help="rounds of each view's blocks in the runs against IceT at 512x512, n < 1024 (default %d; 1: one block "
                        "of 4 frames per view, the protocol before)" % VERSUS_ROUNDS)
    p.add_argument("--jobs", type=int, default=1,
                   help="SimGrid runs at a time, within --memory (default 1: a rank's simulated compute is the CPU time it "
                        "measured, which a second simulation beside it inflates through memory contention; ratios of record "
                        "come from runs made one at a time)")
    p.add_argument("--memory", type=float, default=None,
                   help="GB the SimGrid runs at a time may take together (default: 80 %% of the memory, e.g. 19 of 24)")
    p.add_argument("--dry-run", action="store_true", help="list the runs and exit")
    p.add_argument("--reuse", action="store_true", help="keep runs already in RESULTS/runs.json with the same command")
    p.add_argument("--archive", default=None,
                   help="keep every run made (its CSV compressed, its calibration and runs.json entry) in DIR as well, and with "
                        "--reuse restore the runs DIR holds first: a full run split across sessions whose checkouts are new, "
                        "committed as it goes (docs/benchmarks.md, \"A full run across sessions\"); the runs that save view 0 "
                        "(real n = 2 and 4) are not kept")
    p.add_argument("--snapshot", nargs="?", const=os.path.join(ROOT, "docs", "benchmarks"), default=None,
                   help="copy tables, summaries and plots to DIR (default docs/benchmarks) for committing")
    p.add_argument("--machine", default=None, help="machine type for the snapshot (default: detected, e.g. %s)" % machine_type())
    a = p.parse_args()
    a.only = set((a.only or ",".join(PHASES)).split(","))
    try:
        a.ranks = None if a.ranks is None else {int(x) for x in a.ranks.split(",")}
    except ValueError:
        sys.exit("dsh-bench: --ranks %s: expected a comma list of rank counts, e.g. 64,256" % a.ranks)
    if a.rounds < 1:
        sys.exit("dsh-bench: --rounds %d: must be at least 1" % a.rounds)
    unknown = a.only - set(PHASES)
    if unknown:
        sys.exit("dsh-bench: unknown phase(s) %s; phases: %s" % (", ".join(sorted(unknown)), ", ".join(PHASES)))
    if not os.path.exists(a.ct):
        sys.exit("dsh-bench: the whole-body CT %s is missing. The benchmarks need the real 269x512x512 CT "
                 "(../shared/data/ct_whole_body_269x512x512_int16.npz); give its path with --ct." % a.ct)
    res = a.results = os.path.abspath(a.results)
    a.archive = os.path.abspath(a.archive) if a.archive else None
    cache = os.path.join(res, "cache")
    log = os.path.join(res, "commands.log")
    dry = a.dry_run  # a dry run lists the runs and writes, fetches and builds nothing
    if not dry:
        os.makedirs(cache, exist_ok=True)
        open(log, "a").close()
    manifest_path = os.path.join(res, "runs.json")
    manifest = json.load(open(manifest_path)) if os.path.exists(manifest_path) else {}
    manifest.pop("_total", None)
    say("results in %s (%s mode, phases %s); commands and their output go to %s" % (
        res, "quick" if a.quick else "full", ",".join(x for x in PHASES if x in a.only), log))

    import numpy as np

    a.ct_npy = os.path.join(cache, "ct.npy")
    if not os.path.exists(a.ct_npy) and not dry:
        say("converting the CT to .npy (a cache, so each rank reads only its z-slab)")
        with np.load(a.ct) as z:
            np.save(a.ct_npy, np.ascontiguousarray(z[list(z.keys())[0]]))
    a.scene_path = os.path.join(cache, "scene.json")
    if not dry:
        json.dump(SCENE, open(a.scene_path, "w"), indent=1)
    a.volumes, spacings = {"ct-body": a.ct_npy}, {"ct-body": SCENE["spacing"]}
    if "head" in a.only and dry:
        a.volumes["ct-head"], spacings["ct-head"] = os.path.join(cache, "head", "head.npy"), SCENE["spacing"]
    elif "head" in a.only:
        head = ensure_head(a, cache, log)
        if head:
            a.volumes["ct-head"], spacings["ct-head"] = head

    def scene_for(size, dataset="ct-body"):
        if size == "512x512" and dataset == "ct-body":
            return a.scene_path
        w, h = (int(v) for v in size.split("x"))
        path = os.path.join(cache, "scene-%s%s.json" % (size, "" if dataset == "ct-body" else "-" + dataset))
        if not dry:
            json.dump(dict(SCENE, image=[w, h], spacing=spacings[dataset]), open(path, "w"), indent=1)
        return path
    a.scene_for = scene_for

    # IceT: from source, natively and for SimGrid; else Debian's paraview for real MPI only.
    a.smpi = not a.no_smpi and shutil.which("smpirun") is not None
    icet_native = icet_smpi = None
    if dry:
        # What a real run would build: IceT from its source natively and under
        # SimGrid (else Debian's paraview, real MPI only).
        have_src = os.path.exists(a.icet_src)
        have_icet_real, have_icet_smpi = not a.no_icet, not a.no_icet and a.smpi and have_src
        say("would build dsh%s into %s%s" % (" and IceT (%s)" % ("from " + a.icet_src if have_src else "Debian's paraview")
                                             if not a.no_icet else "", BUILD,
                                             " and, for SimGrid, %s" % BUILD_SMPI if a.smpi else ""))
    elif not a.no_icet:
        if os.path.exists(a.icet_src):
            try:
                say("IceT from %s (built once into %s)" % (a.icet_src, ICET_CACHE))
                icet_native = icet_build.ensure(a.icet_src, "native", ICET_CACHE, lambda c: run(c, log=log))
                if a.smpi:
                    icet_smpi = icet_build.ensure(a.icet_src, "smpi", ICET_CACHE, lambda c: run(c, log=log))
            except RuntimeError as e:
                say("IceT could not be built from %s: %s" % (a.icet_src, str(e).splitlines()[0]))
        else:
            say("IceT source %s is ABSENT: IceT under SimGrid is skipped (give it with --icet-src FILE|DIR); "
                "real MPI falls back to Debian's paraview packages" % a.icet_src)
        if icet_native is None:
            icet_native = ensure_paraview(cache, log)

    if not dry:
        build(icet_native, icet_smpi if a.smpi else None, a.smpi, log)
        have_icet_real = icet_native is not None and os.path.exists(os.path.join(BUILD, "bin", "dsh-bench-icet"))
        have_icet_smpi = icet_smpi is not None and os.path.exists(os.path.join(BUILD_SMPI, "bin", "dsh-bench-icet"))
        if a.smpi and not have_icet_smpi and not a.no_icet:
            say("no IceT under SimGrid in this run: the SimGrid tables have dsh only")
    tmp = os.path.join(cache, "smpi-tmp")
    if not dry:
        os.makedirs(tmp, exist_ok=True)
    commit = commit_measured()
    if a.archive and a.reuse and not dry:
        restored = archive_restore(a.archive, res, manifest)
        if restored:
            say("restored %d runs from the archive %s" % (len(restored), a.archive))
    elif a.archive and a.reuse and os.path.exists(os.path.join(a.archive, "runs.json")):
        say("would restore the runs the archive %s holds (%d)" % (a.archive, len(json.load(open(os.path.join(a.archive, "runs.json"))))))

    specs = plan_runs(a, have_icet_real, have_icet_smpi)
    if a.ranks is not None:
        specs = [r for r in specs if r["n"] in a.ranks]
        if not specs:
            sys.exit("dsh-bench: no run of phases %s has n in --ranks %s" % (",".join(sorted(a.only)), ",".join(map(str, sorted(a.ranks)))))
    limit = a.memory or 0.8 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30
    for s in specs:
        s["est_cpu_s"] = round(estimate_cpu_s(s), 1)
    if a.dry_run:
        for s in specs:
            say("would run %s (n = %d, %s, %s, ~%.1f GB, ~%.0f CPU s)" % (s["name"], s["n"], s["size"], s["dataset"], s["mem_gb"],
                                                                         s["est_cpu_s"]))
        extra = (120 if "error" in a.only else 0) + 90  # error runs and the oracle; tables and plots
        say("estimated: %.0f CPU-minutes of SimGrid; about %.0f minutes of wall time with --jobs %d on an idle machine "
            "(a model fitted to measured runs; see estimate_cpu_s)" % (
                sum(s["est_cpu_s"] for s in specs if s["platform"] != "real") / 60,
                (estimate_wall_s(specs, a.jobs, limit) + extra) / 60, a.jobs))
        return
    lock = threading.Lock()
    kept = []

    def execute(spec):
        name = spec["name"]
        csv = os.path.join(res, name + ".csv")
        cal = os.path.join(res, name + "-calibration.json")
        args = spec["args"] + ["--csv", csv, "--calibrate", cal]
        if spec["platform"] == "real":
            binary = os.path.join(BUILD, "bin", "dsh-bench-" + spec["binary"])
            cmd = ["mpiexec", "--bind-to", "none", "-n", str(spec["n"]), binary, *args]
            env = {}
        else:
            xml, hosts, compute = CLUSTERS[spec["platform"]]
            binary = os.path.join(BUILD_SMPI, "bin", "dsh-bench-" + spec["binary"])
            cmd = ["smpirun", "-np", str(spec["n"]), "-platform", os.path.join(PLATFORMS, xml), "-hostfile",
                   os.path.join(PLATFORMS, hosts), *smpi_config(compute)]
            env = {"TMPDIR": os.path.join(tmp, name)}  # its own: SimGrid copies the privatized libraries there per rank
            os.makedirs(env["TMPDIR"], exist_ok=True)
            if spec["binary"] == "icet":  # each simulated rank its own copy of IceT's globals
                libs = icet_build.libraries(icet_smpi)
                cmd.append("--cfg=smpi/privatize-libs:" + ";".join(libs))
                env["LD_LIBRARY_PATH"] = os.path.dirname(libs[0])
            cmd += ["--log=root.thres:critical", binary, *args]
        text = " ".join(["%s=%s" % kv for kv in sorted(env.items())] + [shlex.join(cmd)])
        old = manifest.get(name)
        if a.reuse and old and old.get("command") == text and os.path.exists(csv):
            say("%s: kept from %s (commit %s)" % (name, old["date"], old["commit"]))
            with lock:
                kept.append(name)
            return
        say("%s: n = %d, %s, %s, %s" % (name, spec["n"], spec["size"], spec["dataset"],
                                        "dsh and IceT" if "--icet" in args else "dsh"))
        t0, load0 = time.time(), os.getloadavg()[0]
        # 20 times its estimate, at least 30 minutes: real n = 4 once hung for good (design.md)
        r = run(cmd, env=env, log=log, limit_s=max(1800.0, 20.0 * spec.get("est_cpu_s", 0.0)))
        wall, load1 = time.time() - t0, os.getloadavg()[0]
        check = [line for line in r.stdout.splitlines() if line.startswith("check:")]
        with lock:
            manifest[name] = dict(spec, args=None, csv=os.path.basename(csv), calibration=os.path.basename(cal), command=text,
                                  commit=commit, date=datetime.date.today().isoformat(), wall_s=round(wall, 1),
                                  cpu_s=round(r.cpu_s, 1), rss_gb=round(r.rss_gb, 1),
                                  load=[round(load0, 2), round(load1, 2)], check=check[0] if check else "")
            json.dump(manifest, open(manifest_path, "w"), indent=1)
            if a.archive and not spec.get("view0"):
                archive_store(a.archive, res, name, manifest[name])
        say("%s: %.0f s (cpu %.0f s, %.1f GB)%s" % (name, wall, r.cpu_s, r.rss_gb, ("; " + check[0][:160] + " ...") if check else ""))

    # Real MPI alone (its times are real), then SimGrid a.jobs at a time (run_simgrid).
    for spec in [s for s in specs if s["platform"] == "real"]:
        execute(spec)
    if any(s["view0"] for s in specs):
        ensure_oracle(a, cache, log)
    failures = run_simgrid([s for s in specs if s["platform"] != "real"], a.jobs, limit, execute)
    if failures:
        raise failures[0]
    manifest["_total"] = dict(wall_s=round(time.time() - START, 1), jobs=a.jobs, mode="quick" if a.quick else "full", kept=len(kept))
    now_cpu = cpu_busy_s()
    if START_CPU and now_cpu:  # CPU seconds the machine spent on anything but this command and its children
        manifest["_total"]["other_cpu_s"] = round(max(0.0, (now_cpu[0] - START_CPU[0]) - (now_cpu[1] - START_CPU[1])), 1)
    json.dump(manifest, open(manifest_path, "w"), indent=1)

    if "error" in a.only:
        error_phase(a, res, cache, have_icet_real, log, manifest, manifest_path, commit)

    say("tables and plots")
    run([sys.executable, os.path.join(HERE, "analyze.py"), "--results", res, "--mode", "quick" if a.quick else "full"], log=log)
    if a.snapshot:
        snapshot(res, a.snapshot, a.machine or machine_type(), " ".join(["build/bin/dsh-bench"] + sys.argv[1:]), a.quick,
                 a.archive)
    print(open(os.path.join(res, "README.md")).read())
    say("done: %s" % res)


def error_phase(a, res, cache, have_icet_real, log, manifest, manifest_path, commit):
    """Speed against error: view 0 against the NumPy oracle, n = 4."""
    say("speed against error: view 0 of every wire format, encoding and early-termination threshold, n = 4")
    wires = [("rgba32f", "runs"), ("rgba32f", "raw"), ("rgba16f", "runs"), ("rgba16f", "raw"), ("rgba8", "runs"), ("rgba8", "raw")]
    err_dir = os.path.join(res, "view0")  # beside the real runs' view0/real-*, which stay
    for old in glob.glob(os.path.join(err_dir, "ert-*")):
        shutil.rmtree(old, ignore_errors=True)
    err_configs = ";".join([configs([("dsh-rf", "8x8")], wires, result="gather"),
                            configs([("dsh-rf", "8x8")], [("rgba32f", "runs"), ("rgba8", "runs")], result="gather", final="rgba8")])
    t0 = time.time()
    for t in ["off", "0.999", "0.99", "0.9"]:
        d = os.path.join(err_dir, "ert-" + t)
        out = os.path.join(res, "error-ert-%s.csv" % t)
        args = ["--volume", a.ct_npy, "--scene", a.scene_path, "--views", "1", "--reps", "3", "--grids", "2x1x2",
                "--configs", err_configs if t == "off" else configs([("dsh-rf", "8x8")], result="gather"), "--csv", out,
                "--save-view0", d]
        if t != "off":
            args += ["--early-termination", t]
        icet = t == "off" and have_icet_real
        binary = os.path.join(BUILD, "bin", "dsh-bench-icet" if icet else "dsh-bench-frames")
        cmd = ["mpiexec", "--bind-to", "none", "-n", "4", binary, *args] + (["--icet"] if icet else [])
        run(cmd, log=log)
        manifest["error-ert-" + t] = dict(name="error-ert-" + t, platform="error", n=4, size="512x512", dataset="ct-body",
                                          csv=os.path.basename(out), command=shlex.join(cmd), commit=commit,
                                          date=datetime.date.today().isoformat(), wall_s=None)
    ensure_oracle(a, cache, log)
    manifest["error-ert-off"]["wall_s"] = round(time.time() - t0, 1)
    json.dump(manifest, open(manifest_path, "w"), indent=1)


def ensure_oracle(a, cache, log):
    """The NumPy oracle's image of view 0 (512x512, the whole-body CT), computed once."""
    oracle = os.path.join(cache, "oracle-view0.npy")
    if not os.path.exists(oracle):
        say("NumPy oracle for view 0 (512x512, whole CT; about a minute)")
        run([sys.executable, os.path.join(ROOT, "reference", "raycast.py"), "--volume", a.ct_npy, "--scene", a.scene_path,
             "--out", oracle], log=log)


def ensure_head(a, cache, log):
    """The second dataset: the head CT .ci/demo renders (Debian's invesalius-examples, Cranium.inv3),
    as (path of its .npy, its spacing), or None, said, when only the demo's phantom could be had."""
    folder = a.head_ct or (os.path.join(ROOT, "out", "data") if os.path.exists(os.path.join(ROOT, "out", "data", "head.npy"))
                           else os.path.join(cache, "head"))
    npy, meta_path = os.path.join(folder, "head.npy"), os.path.join(folder, "head.json")
    if not (os.path.exists(npy) and os.path.exists(meta_path)):
        say("fetching the head CT (reference/demo_data.py: Debian's invesalius-examples, not installed) into %s" % folder)
        run([sys.executable, os.path.join(ROOT, "reference", "demo_data.py"), folder], log=log)
    meta = json.load(open(meta_path))
    if "phantom" in meta.get("source", ""):
        say("the head CT could not be fetched (%s has only the demo's phantom): the second dataset is SKIPPED" % folder)
        return None
    say("second dataset: %s, %s voxels (z, y, x)" % (meta["source"], "x".join(map(str, meta["shape_zyx"]))))
    return npy, meta["spacing"]


def ensure_paraview(cache, log):
    """IceT from Debian's paraview + paraview-dev, unpacked (not installed): its usr/ or None."""
    root = os.path.join(cache, "icet-paraview")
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
        say("IceT could not be fetched either (%s); the IceT comparison is skipped" % str(e).splitlines()[0])
        return None


def build(icet_native, icet_smpi, smpi, log):
    say("building (native%s%s)" % (", IceT" if icet_native else "", ", SimGrid" + (" with IceT" if icet_smpi else "") if smpi else ""))
    cfg = ["cmake", "-S", ROOT, "-B", BUILD, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release", "-DPython3_EXECUTABLE=" + sys.executable,
           "-DDSH_ICET_ROOT=" + (icet_native or "")]
    run(cfg, log=log)
    targets = ["dsh-bench-frames", "dsh-bench-zbuffer"] + (["dsh-bench-icet", "dsh-bench-zbuffer-icet"] if icet_native else [])
    run(["cmake", "--build", BUILD, "--target", *targets], log=log)
    if smpi:
        run(["cmake", "-S", ROOT, "-B", BUILD_SMPI, "-G", "Ninja", "-DDSH_SMPI=ON", "-DCMAKE_CXX_COMPILER=smpicxx",
             "-DCMAKE_BUILD_TYPE=Release", "-DDSH_ICET_ROOT=" + (icet_smpi or "")], log=log)
        run(["cmake", "--build", BUILD_SMPI, "--target", "dsh-bench-frames", "dsh-bench-zbuffer",
             *(["dsh-bench-icet", "dsh-bench-zbuffer-icet"] if icet_smpi else [])], log=log)


def snapshot(res, dest, machine, command, quick, archive=None):
    """The small, committed part of a run: tables, summary CSVs, plots and a README saying what
    was measured (date, machine type, commit, commands and their wall times). Raw frames stay in RESULTS."""
    os.makedirs(dest, exist_ok=True)
    for old in glob.glob(os.path.join(dest, "*")):
        if os.path.isfile(old) and old.rsplit(".", 1)[-1] in ("md", "csv", "png"):
            os.remove(old)
    manifest = json.load(open(os.path.join(res, "runs.json")))
    total = manifest.pop("_total", {})
    keep = [f for f in os.listdir(res) if f.endswith(".png") or f.startswith("summary") and f.endswith(".csv")
            or (f.endswith(".md") and f != "README.md")]
    for f in sorted(keep):
        shutil.copy(os.path.join(res, f), os.path.join(dest, f))
    commits = sorted({code_measured(m["commit"]) for m in manifest.values()})
    dates = sorted({m["date"] for m in manifest.values()})
    loads = [x for m in manifest.values() for x in (m.get("load") or [])]
    cores = os.cpu_count() or 1
    lines = ["# dsh-bench snapshot", ""]
    if quick or any("+dirty" in c for c in commits) or len(commits) > 1:
        lines += ["> **Development snapshot, not the figures of record**: %s. Regenerate with `build/bin/dsh-bench "
                  "--snapshot` on a clean checkout of one commit." % "; ".join(
                      x for x in ["a `--quick` run" if quick else "", "commits %s" % ", ".join(commits) if len(commits) > 1 else "",
                                  "uncommitted changes" if any("+dirty" in c for c in commits) else ""] if x), ""]
    other = total.get("other_cpu_s")
    if other is not None:  # measured: other work's CPU seconds while the command ran (contended above 5 % of the machine)
        share = other / max(total.get("wall_s", 0) * cores, 1e-9)
        if share > 0.05:
            lines += ["> **Contended**: other work took %.0f CPU seconds while the command ran (%.0f %% of %d cores); "
                      "real-MPI times and the compute measured under SimGrid are slowed by it." % (other, 100 * share, cores), ""]
        else:
            lines += ["Other work took %.0f CPU seconds while the command ran (%.1f %% of %d cores; /proc/stat against "
                      "the command's own CPU time)." % (other, 100 * share, cores), ""]
    elif loads and max(loads) > cores + 0.5:  # not measured (an older runs.json): the load average, which also
        # counts the oversubscribed real-MPI runs' own ranks and lags a minute behind
        lines += ["> **Contended**: the 1-minute load average reached %.1f on %d cores during these runs; real-MPI times "
                  "and the compute measured under SimGrid are slowed by the other work (see the runs table)." % (max(loads), cores), ""]
    lines += ["Written by `%s` on %s. Machine type: %s. Commit measured: %s." % (
                 command, datetime.date.today().isoformat(), machine, ", ".join(commits)),
              "Runs made %s%s. %s" % (
                 " to ".join([dates[0], dates[-1]] if len(dates) > 1 else dates),
                 ("; the whole command took %.1f minutes of wall time with --jobs %s%s" % (
                     total["wall_s"] / 60, total.get("jobs"),
                     " (%d runs kept from earlier commands by --reuse not counted)" % total["kept"] if total.get("kept") else ""))
                 if total.get("wall_s") else "",
                 ("The raw per-frame CSVs of every run but those saving view 0 are in `%s` (lzma-compressed, with their "
                  "runs.json); the rest stay in `results/` (git-ignored): rerun the command for yours." % os.path.relpath(archive, ROOT))
                 if archive else "The raw per-frame CSVs stay in `results/` (git-ignored); rerun the command for yours."), ""]
    body = open(os.path.join(res, "README.md")).read().split("\n", 1)[1]
    lines.append(body)
    order = sorted(manifest, key=lambda k: (manifest[k]["platform"], manifest[k].get("dataset", ""), manifest[k]["size"],
                                            manifest[k]["n"], k))
    lines += ["", "## Runs", "",
              "Each run's command is in [runs.md](runs.md). Load: the 1-minute load average before and after the run; "
              "other work sharing the cores contends real-MPI times, while SimGrid's simulated times feel it only "
              "through measured compute.", "",
              "| run | n | size | dataset | wall s | cpu s | peak GB | load | commit | date |", "|---|---|---|---|---|---|---|---|---|---|"]
    cmds = ["# dsh-bench runs of this snapshot", "", "Every command `%s` ran, exactly, in a checkout at `%s` (elsewhere, "
            "replace that prefix; SimGrid's privatize-libs wants absolute paths). Rerunning `%s` redoes them all." % (
                command, ROOT, command), ""]
    for name in order:
        m = manifest[name]
        lines.append("| %s | %d | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            name, m["n"], m["size"], m.get("dataset", "ct-body"), m["wall_s"] if m["wall_s"] is not None else "-",
            m.get("cpu_s", "-"), m.get("rss_gb", "-"),
            "/".join("%.1f" % x for x in m["load"]) if m.get("load") else "-", m["commit"], m["date"]))
        cmds += ["## " + name, "", "```sh", m["command"], "```", ""]
    open(os.path.join(dest, "runs.md"), "w").write("\n".join(cmds))
    open(os.path.join(dest, "README.md"), "w").write("\n".join(lines) + "\n")
    size = sum(os.path.getsize(os.path.join(dest, f)) for f in os.listdir(dest) if os.path.isfile(os.path.join(dest, f)))
    say("snapshot in %s (%d files, %.0f KB)" % (dest, len(keep) + 2, size / 1024))


if __name__ == "__main__":
    main()
