#!/usr/bin/env python3
"""Tables, summaries and plots from dsh-bench's frame CSVs (run by dsh_bench.py).

    python3 examples/bench/analyze.py --results DIR [--mode full|quick]

Reads DIR/runs.json (every run: its CSV, platform, ranks, image size, calibration) and writes
into DIR: markdown tables, summary CSVs (one row per configuration and run, medians over
frames), PNG plots, and README.md with the headline figures.

Definitions used throughout:
  compositing time = plan + exchange, the result left distributed (every rank holds its final
                     regions, as in the paper): the D sweeps, Tables 2-3, auto-D,
  total            = plan + exchange + gather to rank 0, what IceT's icetCompositeImage does
                     for one tile: the dsh-IceT tables and the error table,
  floor            = the alpha-beta-gamma floor of the frame (below),
  frame time       = render (max over ranks) + compositing; fps = 1 / frame time.
Times are medians over frames (views, repetitions, block grids), each frame's time the max
over ranks. Ratios "A / B" are A's median time over B's, from the same run (same frames).

The alpha-beta-gamma floor of a frame of p ranks, for a wire of b bytes per pixel and a
result of b_f bytes per pixel:
    ceil(log2 p) * alpha + N (p - 1) / p * (b * beta + gamma) + [gathered] A (p - 1) / p * b_f * beta
with A the active pixels (alpha > 0) of the composite and N = (sum over ranks of each partial
image's active pixels - A) / (p - 1). When every partial covers the same A pixels, N = A and
this is the literature's floor; in general N (p - 1) / p is the average over ranks of the
pixels that must be received and composited (a pixel covered by c ranks needs c - 1 transfers
and overs), so the compositing term is a true lower bound on the busiest rank. The gather
term is what one port must take in when the other ranks hold (p - 1) / p of the image; the sum
is the model's floor (a perfect overlap of compositing and gather could at best reach the
larger term). alpha (latency, host to host) and beta (seconds per byte) come from the
platform file for SimGrid (the link's latency twice, as SimGrid charges both ends; SimGrid's
default MPI factors, which make messages slower than the links alone, are left on) and from
the run's ping-pong calibration for real MPI; gamma from the run's own timing of the rgba32f
over kernel (dsh::mpi::calibrate_cost_model; under SimGrid simulated time, so x 15 on the
paper cluster).
"""
import argparse
import collections
import csv
import json
import math
import os
import re
import statistics as st
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "reference"))
PLATFORMS = os.path.join(HERE, "platforms")
PLATFORM_FILES = {"paper": "paper-myrinet2000.xml", "modern": "modern-100g.xml"}
LABEL = {"paper": "SimGrid, paper cluster (Myrinet-2000, 2 Gb/s, 7 us; compute x 15)",
         "modern": "SimGrid, modern cluster (100 Gb/s, 1 us; compute as measured)",
         "real": "real Open MPI, one 2-core VM (n > 2 oversubscribed)"}
BYTES = {"rgba32f": 16, "rgba16f": 8, "rgba8": 4, "float": 16, "ubyte": 4, "ubyte-from-float": 4}
NUM = ("render_s", "plan_s", "exchange_s", "gather_s", "composite_s", "total_s", "bytes_sent_max", "bytes_sent_mean",
       "pixels_sent_max", "pixels_sent_mean", "pixels_received_max", "messages_max", "active_sum", "active_max",
       "active_composite", "diff_vs_dsh", "metadata_s", "planning_s", "metadata_bytes_max", "metadata_bytes_mean",
       "bytes_copied_max", "bytes_copied_mean", "plan_reused", "compute_root_s", "compute_busiest_other_s",
       "compute_mean_s")
# Columns the compositor's statistics gain with issue 11 (absent from older CSVs: shown as "-").
OPTIONAL = ("metadata_s", "planning_s", "metadata_bytes_max", "metadata_bytes_mean", "bytes_copied_max", "bytes_copied_mean",
            "plan_reused", "compute_root_s", "compute_busiest_other_s", "compute_mean_s")


def write_rows(path, rows, float_format):
    """rows (dicts with the same keys) as a CSV file, floats in float_format."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: ((float_format % v) if isinstance(v, float) else v) for k, v in r.items()})

def platform_network(name):
    """alpha (s, host to host) and beta (s/byte) of a SimGrid cluster file."""
    text = open(os.path.join(PLATFORMS, PLATFORM_FILES[name])).read()
    units = {"Gbps": 1e9, "Mbps": 1e6, "kbps": 1e3, "bps": 1.0, "us": 1e-6, "ms": 1e-3, "ns": 1e-9, "s": 1.0}

    def value(attr):
        v, u = re.search(r'\b%s="([0-9.]+)([A-Za-z]+)"' % attr, text).groups()
        return float(v) * units[u]
    return 2 * value("lat"), 8.0 / value("bw")


def load(res):
    manifest = json.load(open(os.path.join(res, "runs.json")))
    rows = []
    manifest.pop("_total", None)
    for name, m in manifest.items():
        path = os.path.join(res, m["csv"])
        if not os.path.exists(path) or m["platform"] == "error":
            continue
        cal_path = os.path.join(res, m.get("calibration") or "")
        cal = json.load(open(cal_path)) if m.get("calibration") and os.path.exists(cal_path) else {}
        if m["platform"] in PLATFORM_FILES:
            alpha, beta = platform_network(m["platform"])
        else:
            alpha, beta = cal.get("latency_s", float("nan")), cal.get("seconds_per_byte", float("nan"))
        gamma = cal.get("seconds_per_pixel", float("nan"))
        for r in csv.DictReader(open(path)):
            for k in NUM:
                r[k] = float(r[k]) if r.get(k) not in (None, "", "nan", "-") else float("nan")
            r["ranks"] = int(r["ranks"])
            r["stages"] = int(r["stages"])
            r["d"] = eval(r["tiles"].replace("x", "*")) if r["tiles"] else 1
            r.update(run=name, platform=m["platform"], size=m["size"], dataset=m.get("dataset", "ct-body"), alpha=alpha,
                     beta=beta, gamma=gamma)
            r["floor_s"] = floor(r)
            r["bound_s"] = schedule_bound(r)
            r["measured_s"] = r["total_s"] if r["result"] == "gather" else r["composite_s"]
            r["ratio"] = r["measured_s"] / r["floor_s"] if r["floor_s"] > 0 else float("nan")
            rows.append(r)
    return manifest, rows


def floor(r):
    p = r["ranks"]
    A, S = r["active_composite"], r["active_sum"]
    per_rank = max(S - A, 0.0) / p  # = N (p - 1) / p
    t = math.ceil(math.log2(p)) * r["alpha"] + per_rank * (BYTES[r["wire"]] * r["beta"] + r["gamma"])
    if r["result"] == "gather":
        t += A * (p - 1) / p * BYTES[r["final_format"]] * r["beta"]
    return t


def schedule_bound(r):
    """The exchange's own bound: its busiest rank's messages x alpha + bytes sent x beta + pixels
    received x gamma (dsh rows; IceT reports no message or pixel counts)."""
    if r["library"] != "dsh" or math.isnan(r["messages_max"]):
        return float("nan")
    return r["messages_max"] * r["alpha"] + r["bytes_sent_max"] * r["beta"] + r["pixels_received_max"] * r["gamma"]


def med(rows, key):
    v = [r[key] for r in rows if not math.isnan(r[key])]
    return st.median(v) if v else float("nan")


def input_format(r):
    """The partial a row's frame started from: rgba32f, or rgba8 rounded before the timer (IceT's
    "ubyte"; runs before the column existed: dsh rgba32f, IceT ubyte rgba8)."""
    if r.get("input_format"):
        return r["input_format"]
    return "rgba8" if r["library"] == "icet" and r["wire"] == "ubyte" else "rgba32f"


def config_key(r):
    """What a row measured: library, method, tiles, wire, encoding, result, final format, input format."""
    if r["library"] == "icet":
        return ("icet", r["method"], "-", r["wire"], "active", "gather", r["final_format"], input_format(r))
    tiles = "auto" if r["tiles_requested"] == "auto" else (r["tiles"] if r["method"] in ("dsh-rf", "dsh-sf", "direct") else "-")
    if ":" in r["tiles_requested"]:  # "8x8:tight": options.tight_tiles set, not the default
        tiles += r["tiles_requested"][r["tiles_requested"].index(":"):]
    return ("dsh", r["method"], tiles, r["wire"], r["encoding"], r["result"], r["final_format"], input_format(r))


def distributed_key(method, tiles="-"):
    """config_key of a D sweep's dsh row (rgba32f wire and partials, active runs, result distributed):
    the one place the lookups of the paper's tables spell it."""
    return ("dsh", method, tiles, "rgba32f", "runs", "distributed", "-", "rgba32f")


def label(k):
    lib, method, tiles, wire, enc, result, final, inp = k
    if lib == "icet":
        return "IceT %s %s" % (method.replace("icet-", ""), wire)
    fmt = wire if final in ("-", wire) else "%s wire, %s result" % (wire, final)
    return "%s%s %s%s%s" % (method, "" if tiles == "-" else " " + tiles, fmt, "" if enc == "runs" else " " + enc,
                            "" if inp == "rgba32f" else ", %s partials" % inp)


def group(rows, key=config_key):
    g = collections.defaultdict(list)
    for r in rows:
        g[key(r)].append(r)
    return g


def ms(x):
    return "%.3f" % (x * 1e3) if not math.isnan(x) else "-"


def sig(x, digits=3):
    return ("%%.%dg" % digits) % x if not math.isnan(x) else "-"


def best(g, pred, key="measured_s"):
    cands = [(med(v, key), k) for k, v in g.items() if pred(k) and k[2] != "auto"]
    cands = [c for c in cands if not math.isnan(c[0])]
    return min(cands) if cands else (float("nan"), None)


def is_dsh_float(k):
    return k[0] == "dsh" and k[5] == "gather" and k[6] == "rgba32f" and k[3] == "rgba32f" and k[4] == "runs" and k[7] == "rgba32f"


def is_dsh_8bit(k):
    """An 8-bit result from 8-bit partials (rounded before the timer, as IceT's "ubyte")."""
    return k[0] == "dsh" and k[5] == "gather" and k[6] == "rgba8" and k[7] == "rgba8"


def is_dsh_8bit_from_float(k):
    """An 8-bit result from float partials (rounded inside the timer, as IceT's "ubyte-from-float")."""
    return k[0] == "dsh" and k[5] == "gather" and k[6] == "rgba8" and k[7] == "rgba32f"


def is_icet(color):
    return lambda k: k[0] == "icet" and k[3] == color


_ORACLE = {}


def oracle_error(res, manifest, rows):
    """Max abs error and PSNR against the NumPy oracle of view 0 of a configuration's gathered
    image (rows: one configuration's rows of one run that saved view 0), or None."""
    r = rows[0]
    m = manifest.get(r["run"], {})
    oracle_path = os.path.join(res, "cache", "oracle-view0.npy")
    if not m.get("view0") or not os.path.exists(oracle_path) or r["size"] != "512x512" or r["dataset"] != "ct-body":
        return None
    if r["library"] == "icet":
        name = "%s_%s.f32" % (r["method"], r["wire"])
    else:
        name = "_".join([r["method"], r["tiles_requested"], r["wire"], r["encoding"], "gather"]
                        + ([r["final_format"]] if r["final_format"] != "rgba32f" else [])) + ".f32"
    path = os.path.join(res, m["view0"], name)
    if not os.path.exists(path):
        return None
    import numpy as np
    import compare

    if "oracle" not in _ORACLE:
        _ORACLE["oracle"] = np.load(oracle_path)
    oracle = _ORACLE["oracle"]
    img = np.fromfile(path, dtype=np.float32).reshape(oracle.shape[0], oracle.shape[1], 4)
    c = compare.compare(img, oracle)
    return c["max_abs_error"], c["psnr_db"]


def err_text(e):
    return "%.1e (%.0f dB)" % e if e else "-"


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--results", required=True)
    p.add_argument("--mode", default="full")
    a = p.parse_args()
    res = a.results
    manifest, rows = load(res)
    # Frames whose layout changed (a moving camera: planned and compiled afresh) are kept
    # apart from the steady frames every table's medians are of.
    changed = collections.defaultdict(list)  # (platform, size, dataset, n) -> rows
    for r in rows:
        if r.get("layout_changed") == "1":
            changed[(r["platform"], r["size"], r["dataset"], r["ranks"])].append(r)
    rows = [r for r in rows if r.get("layout_changed") != "1"]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = {}  # table name -> markdown
    headline = []  # rows of the headline table
    summary = []

    by = collections.defaultdict(list)  # (platform, size, dataset, n) -> rows
    for r in rows:
        by[(r["platform"], r["size"], r["dataset"], r["ranks"])].append(r)

    # --- summary.csv: one row per configuration and run ------------------------------------
    for (plat, size, ds, n), rs in sorted(by.items()):
        for run, rr in sorted(group(rs, lambda r: r["run"]).items()):
            for k, v in sorted(group(rr).items()):
                summary.append(dict(platform=plat, size=size, dataset=ds, ranks=n, run=run, library=k[0], method=k[1], tiles=k[2],
                                    wire=k[3], encoding=k[4], result=k[5], final_format=k[6], frames=len(v),
                                    time_ms=med(v, "measured_s") * 1e3, time_min_ms=min(x["measured_s"] for x in v) * 1e3,
                                    time_max_ms=max(x["measured_s"] for x in v) * 1e3, plan_ms=med(v, "plan_s") * 1e3,
                                    exchange_ms=med(v, "exchange_s") * 1e3, gather_ms=med(v, "gather_s") * 1e3,
                                    metadata_ms=med(v, "metadata_s") * 1e3, planning_ms=med(v, "planning_s") * 1e3,
                                    metadata_bytes_max=med(v, "metadata_bytes_max"), bytes_copied_max=med(v, "bytes_copied_max"),
                                    plan_reused=med(v, "plan_reused"), schedule_bound_ms=med(v, "bound_s") * 1e3,
                                    exchange_over_bound=med(v, "exchange_s") / med(v, "bound_s"),
                                    floor_ms=med(v, "floor_s") * 1e3, ratio_to_floor=med(v, "ratio"),
                                    bytes_sent_max=med(v, "bytes_sent_max"), pixels_sent_max=med(v, "pixels_sent_max"),
                                    messages_max=med(v, "messages_max"), stages=med(v, "stages") if k[0] == "dsh" else float("nan"),
                                    tiles_used=v[0]["tiles"], active_composite=med(v, "active_composite"),
                                    active_sum=med(v, "active_sum"),
                                    max_diff_vs_dsh=max((x["diff_vs_dsh"] for x in v if not math.isnan(x["diff_vs_dsh"])),
                                                        default=float("nan")),
                                    alpha_s=v[0]["alpha"], beta_s_per_byte=v[0]["beta"], gamma_s_per_pixel=v[0]["gamma"]))
    if summary:
        write_rows(os.path.join(res, "summary.csv"), summary, "%.4g")

    # --- dsh against IceT: every gathered configuration, per platform and size -------------
    head_rows = []
    for plat in ("real", "paper", "modern"):
        for size in sorted({k[1] for k in by if k[0] == plat}, key=lambda s: eval(s.replace("x", "*"))):
            for ds in sorted({k[2] for k in by if k[0] == plat and k[1] == size}):
                lines = []
                series = collections.defaultdict(list)  # plot label -> [(n, ms)]
                floors = {"float": [], "8-bit": []}
                for n in sorted(k[3] for k in by if k[:3] == (plat, size, ds)):
                    g = group([r for r in by[(plat, size, ds, n)] if r["result"] == "gather"])
                    if not g:
                        continue
                    nframes = max(len(v) for v in g.values())
                    lines += ["", "### n = %d%s" % (n, " (oversubscribed: %d ranks on 2 cores)" % n if plat == "real" and n > 2 else ""),
                              "", "Total time to rank 0, median (min-max) over %d frames; floor and ratio as defined in the README; "
                              "max abs difference from dsh-rf 8x8's rgba32f image over every frame." % nframes, "",
                              "| library | configuration | total ms | dsh: plan / exchange / gather ms | floor ms | ÷ floor | "
                              "bytes sent max/rank | max abs diff |", "|---|---|---|---|---|---|---|---|"]
                    for k, v in sorted(g.items(), key=lambda kv: med(kv[1], "measured_s")):
                        phases = "-" if k[0] == "icet" else " / ".join(ms(med(v, f)) for f in ("plan_s", "exchange_s", "gather_s"))
                        lines.append("| %s | %s | %s (%s-%s) | %s | %s | %s | %.0f | %s |" % (
                            "IceT" if k[0] == "icet" else "dsh", label(k), ms(med(v, "measured_s")),
                            ms(min(x["measured_s"] for x in v)), ms(max(x["measured_s"] for x in v)), phases, ms(med(v, "floor_s")),
                            sig(med(v, "ratio")), med(v, "bytes_sent_max"),
                            sig(max((x["diff_vs_dsh"] for x in v if not math.isnan(x["diff_vs_dsh"])), default=float("nan")), 2)))
                        if k[0] == "icet":
                            series[("IceT " + k[1].replace("icet-", ""), k[3])].append((n, med(v, "measured_s") * 1e3))
                    for m in ("dsh-rf", "dsh-sf", "bswap", "radixk", "tree", "direct"):
                        t, k = best(g, lambda k_, m=m: is_dsh_float(k_) and k_[1] == m)
                        if k:
                            series[("dsh " + m, "float")].append((n, t * 1e3))
                    t, k = best(g, lambda k_: is_dsh_8bit(k_) or is_dsh_8bit_from_float(k_))
                    if k:
                        series[("dsh best 8-bit result", "ubyte")].append((n, t * 1e3))
                    fl = [v for k, v in g.items() if is_dsh_float(k)]
                    if fl:
                        floors["float"].append((n, med(fl[0], "floor_s") * 1e3))
                    f8 = [v for k, v in g.items() if k[0] == "icet" and k[3].startswith("ubyte")]
                    if f8:
                        floors["8-bit"].append((n, med(f8[0], "floor_s") * 1e3))
                    # headline: best of each side, same run
                    dsh_f, kd = best(g, is_dsh_float)
                    ice_f, ki = best(g, is_icet("float"))
                    dsh_8, kd8 = best(g, is_dsh_8bit)
                    ice_8, ki8 = best(g, is_icet("ubyte"))
                    dsh_f8, kf8 = best(g, is_dsh_8bit_from_float)
                    ice_f8, kif8 = best(g, is_icet("ubyte-from-float"))
                    if kd and ki:
                        errs = {c: oracle_error(res, manifest, g[k_]) if k_ else None
                                for c, k_ in (("dsh_float", kd), ("icet_float", ki), ("dsh_8bit", kd8), ("icet_ubyte", ki8))}
                        dshp = {f: med(g[kd], f + "_s") * 1e3 for f in ("plan", "exchange", "gather")}
                        dsh8 = {f: med(g[kd8], f + "_s") * 1e3 if kd8 else float("nan") for f in ("plan", "exchange", "gather")}

                        gc = group(changed.get((plat, size, ds, n), []))

                        def moved(k_):  # the same configuration's frames with a changed layout, ms
                            return med(gc[k_], "measured_s") * 1e3 if k_ in gc else float("nan")

                        def compute(k_, tag):  # root / busiest other / mean compute, ms
                            return {tag + "_compute_" + f + "_ms": med(g[k_], "compute_%s_s" % f) * 1e3 if k_ else float("nan")
                                    for f in ("root", "busiest_other", "mean")}
                        head_rows.append(dict(platform=plat, size=size, dataset=ds, ranks=n, dsh_float=label(kd), dsh_float_ms=dsh_f * 1e3,
                                              dsh_float_plan_ms=dshp["plan"], dsh_float_exchange_ms=dshp["exchange"],
                                              dsh_float_gather_ms=dshp["gather"],
                                              dsh_float_bytes_max=med(g[kd], "bytes_sent_max"),
                                              icet_float_bytes_max=med(g[ki], "bytes_sent_max"),
                                              dsh_8bit_plan_ms=dsh8["plan"], dsh_8bit_exchange_ms=dsh8["exchange"],
                                              dsh_8bit_gather_ms=dsh8["gather"],
                                              dsh_8bit_bytes_max=med(g[kd8], "bytes_sent_max") if kd8 else float("nan"),
                                              icet_ubyte_bytes_max=med(g[ki8], "bytes_sent_max") if ki8 else float("nan"),
                                              **{c + "_error": (e[0] if e else float("nan")) for c, e in errs.items()},
                                              **{c + "_psnr_db": (e[1] if e else float("nan")) for c, e in errs.items()},
                                              icet_float=label(ki), icet_float_ms=ice_f * 1e3, icet_over_dsh_float=ice_f / dsh_f,
                                              floor_float_ms=med(g[kd], "floor_s") * 1e3,
                                              dsh_8bit=label(kd8) if kd8 else "-", dsh_8bit_ms=dsh_8 * 1e3,
                                              icet_ubyte=label(ki8) if ki8 else "-", icet_ubyte_ms=ice_8 * 1e3,
                                              icet_over_dsh_8bit=ice_8 / dsh_8 if kd8 and ki8 else float("nan"),
                                              floor_8bit_ms=med(g[ki8], "floor_s") * 1e3 if ki8 else float("nan"),
                                              dsh_8bit_from_float=label(kf8) if kf8 else "-", dsh_8bit_from_float_ms=dsh_f8 * 1e3,
                                              icet_ubyte_from_float=label(kif8) if kif8 else "-",
                                              icet_ubyte_from_float_ms=ice_f8 * 1e3,
                                              icet_over_dsh_8bit_from_float=ice_f8 / dsh_f8 if kf8 and kif8 else float("nan"),
                                              dsh_float_changed_ms=moved(kd), dsh_8bit_changed_ms=moved(kd8),
                                              **compute(kd, "dsh_float"), **compute(ki, "icet_float"),
                                              **compute(kd8, "dsh_8bit"), **compute(ki8, "icet_ubyte"),
                                              frames=len(g[kd])))
                if not lines:
                    continue
                tag = "%s-%s%s" % (plat, size, "" if ds == "ct-body" else "-" + ds)
                out["versus-" + tag] = ("dsh and IceT on the identical partial images, same run, same frames — %s, %s, %s\n" % (
                    LABEL[plat], size, ds) + "\n".join(lines))
                if len({n for s_ in series.values() for n, _ in s_}) >= 2:
                    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=True)
                    for ax, colour, fkey in ((axes[0], "float", "float"), (axes[1], "ubyte", "8-bit")):
                        for (name, c), pts in sorted(series.items()):
                            if c != colour:
                                continue
                            pts.sort()
                            ax.plot(*zip(*pts), ("s--" if name.startswith("IceT") else "o-"), label=name, lw=1.2, ms=4)
                        if floors[fkey]:
                            ax.plot(*zip(*sorted(floors[fkey])), "k:", lw=1.5, label="α-β-γ floor")
                        ax.set_xscale("log", base=2)
                        ax.set_yscale("log")
                        ax.set_xlabel("n (ranks)")
                        ax.set_title("%s result (total to rank 0)" % ("float" if colour == "float" else "8-bit"), fontsize=9)
                        ax.legend(fontsize=6.5, ncol=2)
                        ax.grid(True, which="both", lw=0.3, alpha=0.5)
                    axes[0].set_ylabel("time per frame, ms (median)")
                    fig.suptitle("Time vs n, dsh and IceT: %s, %s" % (LABEL[plat], size), fontsize=9)
                    fig.tight_layout()
                    fig.savefig(os.path.join(res, "time-vs-n-%s.png" % tag), dpi=100)
                    plt.close(fig)
    if head_rows:
        write_rows(os.path.join(res, "summary-headline.csv"), head_rows, "%.6g")
        order = {"real": 0, "paper": 1, "modern": 2}
        head_rows.sort(key=lambda h: (order[h["platform"]], h["dataset"], eval(h["size"].replace("x", "*")), h["ranks"]))
        tf = ["| platform | size | dataset | n | dsh best, float result | ms (plan / exchange / gather) | changed layout ms | "
              "IceT best float | ms | **IceT ÷ dsh** | floor ms | dsh ÷ floor | error dsh / IceT | frames |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        t8 = ["| platform | size | dataset | n | dsh best, 8-bit result | ms | changed layout ms | IceT best ubyte | ms | "
              "**IceT ÷ dsh** | floor ms | error dsh / IceT |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        t8f = ["| platform | size | dataset | n | dsh best, float partials, 8-bit result | ms | IceT best ubyte from float | ms | "
               "**IceT ÷ dsh** |", "|---|---|---|---|---|---|---|---|---|"]
        tc = ["| platform | size | dataset | n | dsh float: root / busiest other / mean ms | root ÷ busiest | "
              "IceT float | dsh 8-bit | root ÷ busiest | IceT ubyte |", "|---|---|---|---|---|---|---|---|---|---|"]
        wins = []
        for h in head_rows:
            def c3(tag):
                return " / ".join(sig(h[tag + "_compute_%s_ms" % f]) for f in ("root", "busiest_other", "mean"))

            def rb(tag):
                return sig(h[tag + "_compute_root_ms"] / h[tag + "_compute_busiest_other_ms"]) \
                    if h[tag + "_compute_busiest_other_ms"] > 0 else "-"
            tc.append("| %s | %s | %s | %d | %s | %s | %s | %s | %s | %s |" % (
                h["platform"], h["size"], h["dataset"], h["ranks"], c3("dsh_float"), rb("dsh_float"), c3("icet_float"),
                c3("dsh_8bit"), rb("dsh_8bit"), c3("icet_ubyte")))
            t8f.append("| %s | %s | %s | %d | %s | %s | %s | %s | **%s** |" % (
                h["platform"], h["size"], h["dataset"], h["ranks"], h["dsh_8bit_from_float"], ms(h["dsh_8bit_from_float_ms"] / 1e3),
                h["icet_ubyte_from_float"], ms(h["icet_ubyte_from_float_ms"] / 1e3), sig(h["icet_over_dsh_8bit_from_float"])))
            errs_f = "%s / %s" % (err_text((h["dsh_float_error"], h["dsh_float_psnr_db"]) if not math.isnan(h["dsh_float_error"]) else None),
                                  err_text((h["icet_float_error"], h["icet_float_psnr_db"]) if not math.isnan(h["icet_float_error"]) else None))
            errs_8 = "%s / %s" % (err_text((h["dsh_8bit_error"], h["dsh_8bit_psnr_db"]) if not math.isnan(h["dsh_8bit_error"]) else None),
                                  err_text((h["icet_ubyte_error"], h["icet_ubyte_psnr_db"]) if not math.isnan(h["icet_ubyte_error"]) else None))
            tf.append("| %s | %s | %s | %d | %s | %.3f (%.3f / %.3f / %.3f) | %s | %s | %.3f | **%.2f** | %.3f | %s | %s | %d |" % (
                h["platform"], h["size"], h["dataset"], h["ranks"], h["dsh_float"], h["dsh_float_ms"], h["dsh_float_plan_ms"],
                h["dsh_float_exchange_ms"], h["dsh_float_gather_ms"], ms(h["dsh_float_changed_ms"] / 1e3), h["icet_float"], h["icet_float_ms"], h["icet_over_dsh_float"],
                h["floor_float_ms"], sig(h["dsh_float_ms"] / h["floor_float_ms"]), errs_f, h["frames"]))
            t8.append("| %s | %s | %s | %d | %s | %s | %s | %s | %s | **%s** | %s | %s |" % (
                h["platform"], h["size"], h["dataset"], h["ranks"], h["dsh_8bit"], ms(h["dsh_8bit_ms"] / 1e3),
                ms(h["dsh_8bit_changed_ms"] / 1e3), h["icet_ubyte"],
                ms(h["icet_ubyte_ms"] / 1e3), sig(h["icet_over_dsh_8bit"]), ms(h["floor_8bit_ms"] / 1e3), errs_8))
            for kind, key, ikey in (("float", "float", "icet_float"), ("8-bit", "8bit", "icet_ubyte")):
                ratio = h["icet_over_dsh_" + key]
                if not math.isnan(ratio) and ratio < 1:
                    wins.append("- %s, %s, %s, n = %d, %s result: %s is %.2f× faster than dsh's best, %s (dsh: plan %.3f, "
                                "exchange %.3f, gather %.3f ms; bytes sent by the busiest rank: dsh %.0f, IceT %.0f)." % (
                                    h["platform"], h["size"], h["dataset"], h["ranks"], kind, h[ikey], 1 / ratio, h["dsh_" + key],
                                    h["dsh_%s_plan_ms" % key], h["dsh_%s_exchange_ms" % key], h["dsh_%s_gather_ms" % key],
                                    h["dsh_%s_bytes_max" % key], h[ikey + "_bytes_max"]))
            ratio = h["icet_over_dsh_8bit_from_float"]
            if not math.isnan(ratio) and ratio < 1:
                wins.append("- %s, %s, %s, n = %d, 8-bit result from float partials: %s is %.2f× faster than dsh's best, %s." % (
                    h["platform"], h["size"], h["dataset"], h["ranks"], h["icet_ubyte_from_float"], 1 / ratio,
                    h["dsh_8bit_from_float"]))
        out["headline"] = ("dsh against IceT, best configuration of each, measured in the same run on the same frames "
                           "(total time to rank 0; IceT ÷ dsh > 1: dsh faster, < 1: IceT faster; \"changed layout\": the same "
                           "dsh configuration's first frame after another view, when it plans and compiles afresh, as a "
                           "moving camera's frames do; the others are steady frames). Errors: max abs (PSNR) "
                           "against the NumPy oracle, view 0, for the real-MPI runs (whole-body CT, 512x512).\n\n"
                           "## Float result (dsh rgba32f, IceT float)\n\n" + "\n".join(tf)
                           + "\n\n## 8-bit result from 8-bit partials (dsh rgba8 partials, IceT ubyte; both rounded before "
                           "the timer, as a GL readback gives them)\n\n" + "\n".join(t8)
                           + "\n\n## 8-bit result from float partials (dsh rgba32f partials, IceT ubyte-from-float; both "
                           "round inside the timer)\n\n" + "\n".join(t8f)
                           + "\n\n## Compute per rank: the root, the busiest other rank, the mean\n\n"
                           "Medians over the frames of the configurations above. dsh: a rank's frame less the seconds it "
                           "spent blocked in MPI (collectives, waiting for messages), bookkeeping included; IceT: the sum of "
                           "its own timers of the phases that work on pixels (buffer read and write, compress, interlace, "
                           "blend), so IceT's figures leave out its bookkeeping. Under SimGrid a rank's compute is the host "
                           "CPU time it measured.\n\n" + "\n".join(tc)
                           + "\n\n## Where IceT wins\n\n" + ("\n".join(wins) if wins else "Nowhere in this run."))
        headline = head_rows

    # --- Paper's tables and figures from the D sweeps (result distributed) -----------------
    combos = sorted({k[:3] for k in by}, key=lambda c: (("paper", "modern", "real").index(c[0]), c[2], eval(c[1].replace("x", "*"))))
    for plat, size, ds in combos:
        ns = sorted(k[3] for k in by if k[:3] == (plat, size, ds))
        dist = {n: [r for r in by[(plat, size, ds, n)] if r["library"] == "dsh" and r["result"] == "distributed"] for n in ns}
        ns = [n for n in ns if dist[n]]
        if not ns:
            continue
        tag = plat + ("" if size == "512x512" else "-" + size) + ("" if ds == "ct-body" else "-" + ds)
        where = "%s, %s, %s" % (LABEL[plat], size, ds)
        t2 = ["| n | r_BS % | r_DSH % | f_BS fps | f_DSH fps | speed-up % | DSH D_m | T_BS ms | T_DSH ms (range) | T_radixk ms | T_direct ms |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
        t3_ds = sorted({r["d"] for n in ns for r in dist[n] if r["method"] in ("dsh-rf", "dsh-sf") and r["tiles_requested"] != "auto"})
        t3 = ["| n | S_BS | " + " | ".join("D=%d RF | D=%d SF" % (d, d) for d in t3_ds) + " |", "|---|---|" + "---|---|" * len(t3_ds)]
        ad = ["| n | auto-D picks | D_m (measured best) | T at auto ms | T at D_m ms | time lost % | first frame ms (calibration) |",
              "|---|---|---|---|---|---|---|"]
        lb = ["| n | method | compositing ms | exchange ms | schedule bound ms | exchange ÷ schedule bound | α-β-γ floor ms | "
              "compositing ÷ floor |", "|---|---|---|---|---|---|---|---|"]
        fig, ax = plt.subplots(figsize=(7, 4.5))
        pix = {"dsh": [], "bs": []}
        for n in ns:
            g = group(dist[n])
            bs = g.get(distributed_key("bswap"), [])
            best_t, best_k = best(g, lambda k: k[1] == "dsh-rf" and k[3] == "rgba32f" and k[4] == "runs", key="composite_s")
            if not bs or best_k is None:
                continue
            dsh_rows = g[best_k]
            T_bs, T_dsh = med(bs, "composite_s"), best_t
            R = med(bs, "render_s")
            f_bs, f_dsh = 1 / (R + T_bs), 1 / (R + T_dsh)
            rk = g.get(distributed_key("radixk"), [])
            dr = [v for k, v in g.items() if k[1] == "direct" and k[3] == "rgba32f" and k[4] == "runs"]
            t2.append("| %d | %.1f | %.1f | %.2f | %.2f | %.1f | %d | %s | %s (%s-%s) | %s | %s |" % (
                n, 100 * T_bs / (R + T_bs), 100 * T_dsh / (R + T_dsh), f_bs, f_dsh, 100 * (f_dsh - f_bs) / f_bs, dsh_rows[0]["d"],
                ms(T_bs), ms(T_dsh), ms(min(r["composite_s"] for r in dsh_rows)), ms(max(r["composite_s"] for r in dsh_rows)),
                ms(med(rk, "composite_s")) if rk else "-", ms(med(dr[0], "composite_s")) if dr else "-"))
            cells = []
            for d in t3_ds:
                for m in ("dsh-rf", "dsh-sf"):
                    v = [r for k, rs in g.items() if k[1] == m and k[3] == "rgba32f" and k[4] == "runs" and k[2] != "auto" for r in rs
                         if r["d"] == d]
                    cells.append("%g" % med(v, "stages") if v else "-")
            t3.append("| %d | %g | %s |" % (n, med(bs, "stages"), " | ".join(cells)))
            auto = g.get(distributed_key("dsh-rf", "auto"), [])
            if auto:
                picks = collections.Counter(r["d"] for r in auto).most_common()
                # the first frame of each run calibrates the cost model: reported apart
                first = [r for r in auto if int(r["view"]) == 0 and int(r["rep"]) == 0]
                steady = [r for r in auto if not (int(r["view"]) == 0 and int(r["rep"]) == 0)] or auto
                T_auto = med(steady, "composite_s")
                ad.append("| %d | %s | %d | %s | %s | %.1f | %s |" % (
                    n, ", ".join("D=%d (%d frames)" % pk for pk in picks), dsh_rows[0]["d"], ms(T_auto), ms(T_dsh),
                    100 * (T_auto - T_dsh) / T_dsh, ms(med(first, "composite_s")) if first else "-"))
            for name, rs in (("dsh-rf D=%d" % dsh_rows[0]["d"], dsh_rows), ("bswap", bs)):
                a_, b_, c_ = rs[0]["alpha"], rs[0]["beta"], rs[0]["gamma"]
                bound = (med(rs, "messages_max") * a_ + med(rs, "bytes_sent_max") * b_ + med(rs, "pixels_received_max") * c_)
                lb.append("| %d | %s | %s | %s | %s | %s | %s | %s |" % (
                    n, name, ms(med(rs, "composite_s")), ms(med(rs, "exchange_s")), ms(bound),
                    sig(med(rs, "exchange_s") / bound) if bound > 0 else "-", ms(med(rs, "floor_s")), sig(med(rs, "ratio"))))
            xs, ys = [], []
            for d in sorted({r["d"] for k, rs in g.items() if k[1] == "dsh-rf" and k[2] != "auto" and ":" not in k[2] for r in rs}):
                v = [r for k, rs in g.items() if k[1] == "dsh-rf" and k[2] != "auto" and ":" not in k[2] and k[3] == "rgba32f" and k[4] == "runs" for r in rs
                     if r["d"] == d]
                if v:
                    xs.append(d)
                    ys.append(med(v, "composite_s") * 1e3)
            line, = ax.plot(xs, ys, "o-", label="DSH-RF n=%d" % n)
            ax.axhline(T_bs * 1e3, color=line.get_color(), ls=":", lw=1)
            pix["dsh"].append((n, med(dsh_rows, "pixels_sent_max")))
            pix["bs"].append((n, med(bs, "pixels_sent_max")))
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("D (tiles)")
        ax.set_ylabel("compositing time, ms (dotted: binary swap)")
        ax.set_title("Time vs D (Fig. 7 shape): " + where, fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(res, "time-vs-D-%s.png" % tag), dpi=100)
        plt.close(fig)
        if len(pix["dsh"]) >= 2:
            fig, ax = plt.subplots(figsize=(6, 4))
            ax.plot(*zip(*pix["bs"]), "s-", label="binary swap")
            ax.plot(*zip(*pix["dsh"]), "o-", label="DSH-RF at D_m")
            ax.set_xscale("log", base=2)
            ax.set_yscale("log")
            ax.set_xlabel("n (ranks)")
            ax.set_ylabel("max pixels sent per rank")
            ax.set_title("Pixels per rank vs n (Fig. 8 shape): " + where, fontsize=9)
            ax.legend()
            fig.tight_layout()
            fig.savefig(os.path.join(res, "pixels-vs-n-%s.png" % tag), dpi=100)
            plt.close(fig)
        out["table2-%s" % tag] = "Table 2 shape (result distributed) — %s\n\n" % where + "\n".join(t2)
        out["table3-%s" % tag] = "Table 3 shape (compositing stages, median over frames) — %s\n\n" % where + "\n".join(t3)
        if len(ad) > 2:
            out["autod-%s" % tag] = "Auto-D (cost model) against the measured best D — %s\n\n" % where + "\n".join(ad)
        out["bounds-%s" % tag] = (
            "Against the bounds — %s, result distributed. Schedule bound: the exchange's own max messages x alpha "
            "+ max bytes x beta + max pixels received x gamma. α-β-γ floor: as defined in the README.\n\n" % where + "\n".join(lb))

    # --- Speed against error ---------------------------------------------------------------
    import numpy as np

    oracle_path = os.path.join(res, "cache", "oracle-view0.npy")
    err = [m for m in manifest.values() if m["platform"] == "error" and os.path.exists(os.path.join(res, m["csv"]))]
    if err and os.path.exists(oracle_path):
        import compare

        oracle = np.load(oracle_path)
        h, w = oracle.shape[:2]
        erows = []
        for m in err:
            for r in csv.DictReader(open(os.path.join(res, m["csv"]))):
                r["total_s"], r["render_s"], r["bytes_sent_max"] = float(r["total_s"]), float(r["render_s"]), float(r["bytes_sent_max"])
                r["tiles_requested"] = r["tiles_requested"]
                erows.append(r)
        lines = ["| configuration | early termination | bytes sent max/rank | total ms (to rank 0) | frame ms | max abs error | PSNR dB | "
                 "8-bit pixels differing |", "|---|---|---|---|---|---|---|---|"]
        eg = collections.defaultdict(list)
        for r in erows:
            eg[(r["library"], r["config"], r["method"], r["tiles_requested"], r["wire"], r["encoding"], r["final_format"],
                r["early_termination"])].append(r)
        pts = []
        for (lib, cfg, method, tiles, wire, enc, final, ert), rs in sorted(eg.items()):
            if lib == "icet":
                name, lbl = "%s_%s.f32" % (method, wire), "IceT %s %s" % (method.replace("icet-", ""), wire)
            else:
                parts = [method, tiles, wire, enc, "gather"] + ([final] if final not in ("rgba32f", "-") else [])
                name = "_".join(parts) + ".f32"
                lbl = "%s %s %s%s %s" % (method, tiles, wire, "" if final in ("rgba32f", "-") else "→" + final, enc)
            path = os.path.join(res, "view0", "ert-" + ert, name)
            if not os.path.exists(path):
                continue
            img = np.fromfile(path, dtype=np.float32).reshape(h, w, 4)
            c = compare.compare(img, oracle)
            comp = st.median(r["total_s"] for r in rs)
            frame = st.median(r["render_s"] for r in rs) + comp
            lines.append("| %s | %s | %.0f | %s | %s | %.2e | %.1f | %d |" % (lbl, ert, st.median(r["bytes_sent_max"] for r in rs), ms(comp),
                                                                       ms(frame), c["max_abs_error"], c["psnr_db"], c["pixels_8bit_differ"]))
            pts.append((lbl + ("" if ert == "off" else " ERT " + ert), comp, c["max_abs_error"], st.median(r["bytes_sent_max"] for r in rs)))
        out["error"] = ("Speed against error: view 0 at n = 4 (real MPI, oversubscribed), against the NumPy oracle (float64)\n\n"
                        + "\n".join(lines))
        if pts:
            fig, ax = plt.subplots(figsize=(7.5, 4.8))
            for lbl, t_, e, b in pts:
                ax.scatter(max(e, 1e-9), t_ * 1e3, s=20 + b / 2e4)
                ax.annotate(lbl, (max(e, 1e-9), t_ * 1e3), fontsize=6)
            front, best_t, pareto = sorted(pts, key=lambda p_: p_[2]), float("inf"), []
            for lbl, t_, e, b in front:
                if t_ < best_t:
                    pareto.append((max(e, 1e-9), t_ * 1e3))
                    best_t = t_
            ax.plot(*zip(*pareto), "k--", lw=0.8, label="Pareto front")
            ax.set_xscale("log")
            ax.set_xlabel("max abs error vs oracle")
            ax.set_ylabel("total time to rank 0, ms (marker: bytes)")
            ax.set_title("Speed against error (n = 4, view 0, real MPI)", fontsize=9)
            ax.legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(os.path.join(res, "speed-vs-error.png"), dpi=100)
            plt.close(fig)

    # --- Per-frame overhead against issue 11's targets (512x512, ct-body, result distributed) ---
    ov = ["| platform | n | configuration | plan ms (metadata / planning) | exchange ms | compositing ms | "
          "plan ÷ compositing | exchange ÷ schedule bound | metadata bytes max | bytes copied max |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    targets = []
    for plat in ("paper", "modern"):
        for n in sorted(k[3] for k in by if k[:3] == (plat, "512x512", "ct-body")):
            g = group([r for r in by[(plat, "512x512", "ct-body", n)] if r["library"] == "dsh" and r["result"] == "distributed"
                       and r["wire"] == "rgba32f" and r["encoding"] == "runs"])
            if not g:
                continue
            fixed = [k for k in g if k[2] != "auto"]
            t_dm, k_dm = best(g, lambda k: k[1] == "dsh-rf", key="composite_s")
            t_dsh, k_dsh = best(g, lambda k: k[1] in ("dsh-rf", "dsh-sf"), key="composite_s")
            t_other, k_other = best(g, lambda k: k[1] not in ("dsh-rf", "dsh-sf"), key="composite_s")
            shown = [k for k in fixed if (k[1] == "dsh-rf" and k[2] == "8x8") or k[1] in ("bswap", "direct")]
            shown += [k_dm] if k_dm and k_dm not in shown else []
            for k in sorted(shown, key=lambda k_: med(g[k_], "composite_s")):
                v = g[k]
                comp, plan, ex, bound = (med(v, f) for f in ("composite_s", "plan_s", "exchange_s", "bound_s"))
                ov.append("| %s | %d | %s%s | %s (%s / %s) | %s | %s | %.0f %% | %s | %s | %s |" % (
                    plat, n, label(k), " (D_m)" if k == k_dm else "", ms(plan), ms(med(v, "metadata_s")), ms(med(v, "planning_s")),
                    ms(ex), ms(comp), 100 * plan / comp, sig(ex / bound) if bound > 0 else "-",
                    sig(med(v, "metadata_bytes_max")), sig(med(v, "bytes_copied_max"))))
            bs = g.get(distributed_key("bswap"))
            if bs and k_dm:
                targets.append("- %s n = %d: binary swap ÷ DSH-RF at D_m (%s) = **%.2f** (target ≥ 2 on the paper cluster); "
                               "plan ÷ compositing at D_m %.0f %% (target ≤ 10 %%); exchange ÷ schedule bound %s (target ≤ 2); "
                               "fastest DSH %s %s ms, fastest other %s %s ms (%s)." % (
                                   plat, n, k_dm[2], med(bs, "composite_s") / t_dm, 100 * med(g[k_dm], "plan_s") / t_dm,
                                   sig(med(g[k_dm], "exchange_s") / med(g[k_dm], "bound_s")), label(k_dsh), ms(t_dsh),
                                   label(k_other) if k_other else "-", ms(t_other),
                                   "DSH faster" if t_dsh < t_other else "**other faster**"))
    if len(ov) > 2:
        out["overhead"] = ("Per-frame overhead: the table and the targets of the overhead issue (SimGrid, 512x512, ct-body, "
                           "result distributed, medians over frames of the max over ranks)\n\n" + "\n".join(ov)
                           + "\n\n## Against the targets\n\n" + "\n".join(targets))

    # --- Per-phase columns (issue 11): every configuration, per platform, size and dataset -----
    for (plat, size, ds) in sorted({k[:3] for k in by}):
        lines = []
        for n in sorted(k[3] for k in by if k[:3] == (plat, size, ds)):
            g = group(by[(plat, size, ds, n)])
            lines += ["", "### n = %d" % n, "",
                      "| configuration | result | time ms | plan ms (metadata / planning) | exchange ms | gather ms | "
                      "metadata bytes max | bytes copied max | plan reused | schedule bound ms | exchange ÷ bound | "
                      "α-β-γ floor ms | time ÷ floor |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
            for k, v in sorted(g.items(), key=lambda kv: (kv[0][5], med(kv[1], "measured_s"))):
                sub = " / ".join(ms(med(v, f)) for f in ("metadata_s", "planning_s"))
                bound = med(v, "bound_s")
                lines.append("| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
                    label(k), k[5], ms(med(v, "measured_s")),
                    "-" if k[0] == "icet" else "%s (%s)" % (ms(med(v, "plan_s")), sub),
                    "-" if k[0] == "icet" else ms(med(v, "exchange_s")), "-" if k[0] == "icet" or k[5] != "gather" else ms(med(v, "gather_s")),
                    sig(med(v, "metadata_bytes_max")), sig(med(v, "bytes_copied_max")), sig(med(v, "plan_reused")),
                    ms(bound), sig(med(v, "exchange_s") / bound) if bound > 0 else "-", ms(med(v, "floor_s")), sig(med(v, "ratio"))))
        tag = "%s-%s%s" % (plat, size, "" if ds == "ct-body" else "-" + ds)
        out["phases-" + tag] = (
            "Per-phase times, metadata, copies and both bounds — %s, %s, %s\n\n" % (LABEL.get(plat, plat), size, ds)
            + "Medians over frames of the max over ranks. time: compositing (result distributed) or total to rank 0 "
              "(gathered). plan = metadata + planning where the compositor reports them apart (\"-\": not reported by "
              "this build). Schedule bound: the exchange's busiest rank's messages × α + bytes sent × β + pixels "
              "received × γ. α-β-γ floor: as defined in the README.\n" + "\n".join(lines))

    # --- Speed against error under SimGrid: every gathered configuration, per platform and size -
    for (plat, size, ds) in sorted({k[:3] for k in by if k[0] != "real"}):
        ns = sorted(k[3] for k in by if k[:3] == (plat, size, ds))
        panels = [n for n in ns if any(r["result"] == "gather" for r in by[(plat, size, ds, n)])][-3:]
        if not panels:
            continue
        fig, axes = plt.subplots(1, len(panels), figsize=(max(7.0, 4.4 * len(panels)), 4.6), squeeze=False)
        for ax, n in zip(axes[0], panels):
            g = group([r for r in by[(plat, size, ds, n)] if r["result"] == "gather"])
            pts = []
            for k, v in g.items():
                d = max((x["diff_vs_dsh"] for x in v if not math.isnan(x["diff_vs_dsh"])), default=float("nan"))
                if not math.isnan(d):
                    pts.append((max(d, 1e-9), med(v, "measured_s") * 1e3, label(k)))
            for d, t_, lbl in pts:
                ax.scatter(d, t_, marker="s" if lbl.startswith("IceT") else "o", s=18)
                ax.annotate(lbl, (d, t_), fontsize=5.5)
            front, best_t = [], float("inf")
            for d, t_, _ in sorted(pts):
                if t_ < best_t:
                    front.append((d, t_))
                    best_t = t_
            if front:
                ax.plot(*zip(*front), "k--", lw=0.8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_title("n = %d" % n, fontsize=8)
            ax.set_xlabel("max abs difference from dsh's rgba32f image (1e-9: identical)", fontsize=7)
            ax.grid(True, which="both", lw=0.3, alpha=0.5)
        axes[0][0].set_ylabel("total time to rank 0, ms")
        fig.suptitle("Speed against error (dashed: Pareto front)\n%s, %s, %s" % (LABEL[plat], size, ds), fontsize=9)
        fig.tight_layout()
        tag = "%s-%s%s" % (plat, size, "" if ds == "ct-body" else "-" + ds)
        fig.savefig(os.path.join(res, "speed-vs-error-%s.png" % tag), dpi=90)
        plt.close(fig)

    # --- write -------------------------------------------------------------------------------
    for old in os.listdir(res):  # tables of an earlier analysis that this one did not write
        if old.endswith(".md") and old != "README.md" and old[:-3] not in out:
            os.remove(os.path.join(res, old))
    for name, text in out.items():
        open(os.path.join(res, name + ".md"), "w").write("# " + text.split("\n", 1)[0] + "\n" + text.split("\n", 1)[1] + "\n")
    pngs = sorted(x for x in os.listdir(res) if x.endswith(".png"))
    with open(os.path.join(res, "README.md"), "w") as f:
        f.write("# dsh-bench results (%s mode)\n\n" % a.mode)
        f.write("Definitions (from `examples/bench/analyze.py`):\n\n```\n" + __doc__.split("Definitions used throughout:\n", 1)[1] + "```\n\n")
        if "headline" in out:
            f.write("## Headline: dsh against IceT\n\n" + out["headline"] + "\n\n")
        f.write("## Tables\n\n" + "".join("- [%s](%s.md)\n" % (n, n) for n in sorted(out)) + "\n")
        f.write("## Plots\n\n" + "".join("- [%s](%s)\n" % (x, x) for x in pngs) + "\n")
        f.write("Summaries: [summary.csv](summary.csv) (every configuration of every run, medians)"
                + (", [summary-headline.csv](summary-headline.csv)" if headline else "") + ".\n")


if __name__ == "__main__":
    main()
