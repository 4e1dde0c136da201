#!/usr/bin/env python3
"""Tables and plots from dsh-bench's frame CSVs (run by dsh_bench.py).

Definitions used throughout:
  compositing time = plan + exchange, with the result left distributed (every rank holds
                     its final regions; as in the paper, whose DSH and binary swap both end
                     with the image distributed): the D sweeps, Tables 2-3, auto-D, bounds,
  total            = plan + exchange + gather, with the result gathered to rank 0 (what
                     IceT's icetCompositeImage does for one tile, so IceT is compared on
                     this; for tiled methods dsh::deliver_to moves tiles to rank 0 inside
                     the exchange): the IceT side by side and the error table,
  frame time       = render (max over ranks) + compositing; fps = 1 / frame time.
Times are medians over views and repetitions (and block grids), with min-max ranges
where they matter; every figure is the max over ranks of that frame.
"""
import argparse
import collections
import csv
import math
import os
import statistics as st
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "reference"))

# Network: examples/bench/platforms/make_platforms.py. Compositing one pixel: 1.10 ns on
# this machine (build/bin/dsh-bench-core: over_into_back rgba32f), x 15 on the paper's
# Pentium III-class nodes as simulated.
OVER_NS = 1.10e-9
PAPER = {"latency": 7e-6, "bandwidth": 2e9 / 8, "per_pixel": 15 * OVER_NS}
MODERN = {"latency": 1e-6, "bandwidth": 100e9 / 8, "per_pixel": OVER_NS}


def load(paths):
    rows = []
    for p in paths:
        if not os.path.exists(p):
            continue
        origin = os.path.basename(p).split("-")[0]  # real, paper, modern, error
        for r in csv.DictReader(open(p)):
            r["origin"] = origin
            for k in ("render_s", "plan_s", "exchange_s", "gather_s", "composite_s", "total_s", "bytes_sent_max", "bytes_sent_mean",
                      "pixels_sent_max", "pixels_sent_mean", "pixels_received_max", "messages_max"):
                r[k] = float(r[k])
            r["ranks"] = int(r["ranks"])
            r["result"] = r.get("result") or "gather"
            r["stages"] = int(r["stages"])
            # composite_s (plan + exchange) and total_s (+ gather) are each the max over
            # ranks of that rank's own sum, as IceT's time is the max over ranks of its call.
            r["d"] = eval(r["tiles"].replace("x", "*")) if r["tiles"] else 1
            rows.append(r)
    return rows


def med(rows, key):
    v = [r[key] for r in rows]
    return st.median(v) if v else float("nan")


def key_of(r):
    if r["library"] == "icet":
        return (r["method"], r["wire"])
    tiles = "auto" if r["tiles_requested"] == "auto" else (r["tiles"] if r["method"] in ("dsh-rf", "dsh-sf", "direct") else "-")
    return (r["method"], tiles, r["wire"], r["encoding"])


def distributed(rows):
    return [r for r in rows if r["library"] == "dsh" and r["result"] == "distributed"]


def gathered(rows):
    return [r for r in rows if r["result"] == "gather"]


def group(rows):
    g = collections.defaultdict(list)
    for r in rows:
        g[key_of(r)].append(r)
    return g


def fmt_ms(x):
    return "%.3f" % (x * 1e3)


def dsh_best(g, method="dsh-rf", wire="rgba32f", enc="runs", key="composite_s"):
    cands = [(med(v, key), k) for k, v in g.items() if k[0] == method and k[1] != "auto" and k[2] == wire and k[3] == enc]
    return min(cands) if cands else (float("nan"), None)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--results", required=True)
    p.add_argument("--oracle")
    p.add_argument("--mode", default="full")
    p.add_argument("--csv", nargs="*", default=[])
    p.add_argument("--error-csv", nargs="*", default=[])
    a = p.parse_args()
    res = a.results
    rows = load(a.csv)
    by_origin_n = collections.defaultdict(list)
    for r in rows:
        by_origin_n[(r["origin"], r["ranks"])].append(r)
    out = {}  # name -> markdown text
    headline = []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # --- Figure 7 / Table 3 / Table 2 / Auto-D on each platform ---------------------------
    for origin, label, platform in (("paper", "SimGrid, paper cluster (Myrinet-2000, 2 Gb/s; compute x 15)", PAPER),
                                    ("modern", "SimGrid, modern cluster (100 Gb/s, 1 us)", MODERN),
                                    ("real", "real Open MPI on this 2-core machine (n > 2 oversubscribed)", None)):
        ns = sorted(n for (o, n) in by_origin_n if o == origin)
        if not ns:
            continue
        t2 = ["| n | r_BS % | r_DSH % | f_BS fps | f_DSH fps | speed-up % | DSH D_m | T_BS ms | T_DSH ms (range) | T_radixk ms | T_direct ms |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
        t3_ds = sorted({r["d"] for r in distributed(rows) if r["origin"] == origin and r["method"] in ("dsh-rf", "dsh-sf")
                        and r["tiles_requested"] != "auto"})
        t3 = ["| n | S_BS | " + " | ".join("D=%d RF | D=%d SF" % (d, d) for d in t3_ds) + " |",
              "|---|---|" + "---|---|" * len(t3_ds)]
        ad = ["| n | auto-D picks | D_m (measured best) | T at auto ms | T at D_m ms | time lost % | first frame ms (calibration) |",
              "|---|---|---|---|---|---|---|"]
        lb = ["| n | method | exchange ms | lower bound ms | ratio |", "|---|---|---|---|---|"]
        fig, ax = plt.subplots(figsize=(7, 4.5))
        pix = {"dsh": [], "bs": []}
        for n in ns:
            g = group(distributed(by_origin_n[(origin, n)]))
            bs = g.get(("bswap", "-", "rgba32f", "runs"), [])
            best_t, best_k = dsh_best(g)
            if not bs or best_k is None:
                continue
            dsh_rows = g[best_k]
            T_bs, T_dsh = med(bs, "composite_s"), best_t
            R = med(bs, "render_s")
            f_bs, f_dsh = 1 / (R + T_bs), 1 / (R + T_dsh)
            rk = g.get(("radixk", "-", "rgba32f", "runs"), [])
            dr = [v for k, v in g.items() if k[0] == "direct" and k[2] == "rgba32f" and k[3] == "runs"]
            t2.append("| %d | %.1f | %.1f | %.2f | %.2f | %.1f | %d | %s | %s (%s-%s) | %s | %s |" % (
                n, 100 * T_bs / (R + T_bs), 100 * T_dsh / (R + T_dsh), f_bs, f_dsh, 100 * (f_dsh - f_bs) / f_bs, dsh_rows[0]["d"],
                fmt_ms(T_bs), fmt_ms(T_dsh), fmt_ms(min(r["composite_s"] for r in dsh_rows)),
                fmt_ms(max(r["composite_s"] for r in dsh_rows)), fmt_ms(med(rk, "composite_s")) if rk else "-",
                fmt_ms(med(dr[0], "composite_s")) if dr else "-"))
            cells = []
            for d in t3_ds:
                for m in ("dsh-rf", "dsh-sf"):
                    v = [r for k, rs in g.items() if k[0] == m and k[2] == "rgba32f" and k[3] == "runs" and k[1] != "auto" for r in rs if r["d"] == d]
                    cells.append("%g" % med(v, "stages") if v else "-")
            t3.append("| %d | %g | %s |" % (n, med(bs, "stages"), " | ".join(cells)))
            auto = g.get(("dsh-rf", "auto", "rgba32f", "runs"), [])
            if auto:
                picks = collections.Counter(r["d"] for r in auto).most_common()
                # The first frame of each run calibrates the cost model (ping-pong, over
                # kernel timing) once per communicator: reported apart, not in the median.
                first = [r for r in auto if int(r["view"]) == 0 and int(r["rep"]) == 0]
                steady = [r for r in auto if not (int(r["view"]) == 0 and int(r["rep"]) == 0)] or auto
                T_auto = med(steady, "composite_s")
                ad.append("| %d | %s | %d | %s | %s | %.1f | %s |" % (
                    n, ", ".join("D=%d (%d views)" % pk for pk in picks), dsh_rows[0]["d"], fmt_ms(T_auto), fmt_ms(T_dsh),
                    100 * (T_auto - T_dsh) / T_dsh, fmt_ms(med(first, "composite_s")) if first else "-"))
            if platform:
                for name, rs in (("dsh-rf D=%d" % dsh_rows[0]["d"], dsh_rows), ("bswap", bs)):
                    bound = (med(rs, "messages_max") * platform["latency"] + med(rs, "bytes_sent_max") / platform["bandwidth"]
                             + med(rs, "pixels_received_max") * platform["per_pixel"])
                    lb.append("| %d | %s | %s | %s | %.1f |" % (n, name, fmt_ms(med(rs, "exchange_s")), fmt_ms(bound),
                                                               med(rs, "exchange_s") / bound if bound > 0 else float("nan")))
            # Figure 7: time vs D
            xs, ys = [], []
            for d in sorted({r["d"] for k, rs in g.items() if k[0] == "dsh-rf" and k[1] != "auto" for r in rs}):
                v = [r for k, rs in g.items() if k[0] == "dsh-rf" and k[1] != "auto" and k[2] == "rgba32f" and k[3] == "runs" for r in rs if r["d"] == d]
                if v:
                    xs.append(d)
                    ys.append(med(v, "composite_s") * 1e3)
            line, = ax.plot(xs, ys, "o-", label="DSH-RF n=%d" % n)
            ax.axhline(T_bs * 1e3, color=line.get_color(), ls=":", lw=1)
            pix["dsh"].append((n, med(dsh_rows, "pixels_sent_max")))
            pix["bs"].append((n, med(bs, "pixels_sent_max")))
            if origin == "paper" and n == 64:
                headline.append(("64 simulated ranks, paper cluster: binary swap / DSH-RF at D_m=%d compositing time" % dsh_rows[0]["d"],
                                 "%.2fx (%.2f vs %.2f ms; goal >= 2x, paper: up to 2.2x)" % (T_bs / T_dsh, T_bs * 1e3, T_dsh * 1e3)))
                headline.append(("64 simulated ranks, paper cluster: max pixels sent per rank, DSH-RF / binary swap",
                                 "%.2f (goal <= 0.25, paper: 0.22)" % (med(dsh_rows, "pixels_sent_max") / med(bs, "pixels_sent_max"))))
                if rk:
                    headline.append(("64 simulated ranks, paper cluster: radix-k / DSH-RF compositing time",
                                     "%.2fx (%.2f vs %.2f ms; goal > 1)" % (med(rk, "composite_s") / T_dsh, med(rk, "composite_s") * 1e3, T_dsh * 1e3)))
        ax.set_xscale("log", base=2)
        ax.set_xlabel("D (tiles)")
        ax.set_ylabel("compositing time, ms (dotted: binary swap)")
        ax.set_title("Time vs D (Fig. 7 shape): " + label, fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(res, "fig7-%s.png" % origin), dpi=110)
        plt.close(fig)
        if pix["dsh"]:
            fig, ax = plt.subplots(figsize=(6, 4))
            ax.plot(*zip(*pix["bs"]), "s-", label="binary swap")
            ax.plot(*zip(*pix["dsh"]), "o-", label="DSH-RF at D_m")
            ax.set_xscale("log", base=2)
            ax.set_yscale("log")
            ax.set_xlabel("n (ranks)")
            ax.set_ylabel("max pixels sent per rank")
            ax.set_title("Pixels per rank vs n (Fig. 8 shape): " + label, fontsize=9)
            ax.legend()
            fig.tight_layout()
            fig.savefig(os.path.join(res, "fig8-%s.png" % origin), dpi=110)
            plt.close(fig)
        out["table2-%s" % origin] = "Table 2 shape — %s\n\n" % label + "\n".join(t2)
        out["table3-%s" % origin] = "Table 3 shape (compositing stages, median over views) — %s\n\n" % label + "\n".join(t3)
        out["autod-%s" % origin] = "Auto-D (cost model) against the measured best D — %s\n\n" % label + "\n".join(ad)
        if platform:
            out["bound-%s" % origin] = ("Exchange time against the cost model's lower bound for the same bytes, messages and "
                                        "pixels (max messages x latency + max bytes / bandwidth + max pixels received x "
                                        "compositing time per pixel) — %s\n\n" % label + "\n".join(lb))

    # --- IceT side by side (real MPI) -----------------------------------------------------
    icet_lines = []
    for n in sorted(n for (o, n) in by_origin_n if o == "real"):
        g = group(gathered(by_origin_n[("real", n)]))
        ic = {k: v for k, v in g.items() if len(k) == 2}
        if not ic:
            continue
        note = " (oversubscribed: %d ranks on 2 cores)" % n if n > 2 else ""
        icet_lines += ["", "n = %d%s — total = compositing + gather to rank 0, median (min-max) over %d frames each" % (
            n, note, len(next(iter(ic.values())))), "", "| library | method | format | total ms | bytes sent max/rank |", "|---|---|---|---|---|"]
        entries = []
        for k, v in g.items():
            if len(k) == 2:
                entries.append(("IceT", k[0], k[1], v))
            elif k[3] == "runs" and k[1] != "auto":
                entries.append(("dsh", k[0] + ("" if k[1] == "-" else " " + k[1]), k[2], v))
        for lib, m, w, v in sorted(entries, key=lambda e: med(e[3], "total_s")):
            icet_lines.append("| %s | %s | %s | %s (%s-%s) | %.0f |" % (lib, m, w, fmt_ms(med(v, "total_s")), fmt_ms(min(r["total_s"] for r in v)),
                                                                  fmt_ms(max(r["total_s"] for r in v)), med(v, "bytes_sent_max")))
        best_icet = min((med(v, "total_s"), k) for k, v in ic.items() if k[1] == "float")
        best_dsh = min((med(v, "total_s"), k) for k, v in g.items() if len(k) == 4 and k[2] == "rgba32f" and k[3] == "runs" and k[1] != "auto")
        headline.append(("n = %d real%s: IceT best float (%s) / dsh best rgba32f (%s), total time" % (n, note, best_icet[1][0], " ".join(best_dsh[1][:2])),
                         "%.2fx (%.3f vs %.3f ms; goal >= 1.5x)" % (best_icet[0] / best_dsh[0], best_icet[0] * 1e3, best_dsh[0] * 1e3)))
        nar = [(med(v, "total_s"), k) for k, v in g.items() if len(k) == 4 and k[2] != "rgba32f" and k[1] != "auto"]
        ub = [(med(v, "total_s"), k) for k, v in ic.items() if k[1] == "ubyte"]
        if nar and ub:
            b, u = min(nar), min(ub)
            icet_lines.append("")
            icet_lines.append("Narrow formats, separately: dsh best %s %s %.3f ms vs IceT best ubyte (%s) %.3f ms: %.2fx" % (
                " ".join(b[1][:2]), b[1][2], b[0] * 1e3, u[1][0], u[0] * 1e3, u[0] / b[0]))
    if icet_lines:
        out["icet"] = "dsh and IceT on the identical partial images, in the same mpiexec run, alternating frame by frame\n" + "\n".join(icet_lines)

    # --- Speed against error -----------------------------------------------------------------
    import numpy as np

    if a.oracle and os.path.exists(a.oracle):
        import compare

        oracle = np.load(a.oracle)
        h, w = oracle.shape[:2]
        erows = gathered(load(a.error_csv))
        pts = []
        lines = ["| configuration | early termination | bytes sent max/rank | total ms (to rank 0) | frame ms | max abs error | PSNR dB | 8-bit pixels differing |",
                 "|---|---|---|---|---|---|---|---|"]
        eg = collections.defaultdict(list)
        for r in erows:
            eg[(key_of(r), r["early_termination"])].append(r)
        for (r_key, ert), rs in sorted(eg.items(), key=lambda kv: str(kv[0])):
            if len(r_key) == 2:
                name = "%s_%s.f32" % r_key
                label = "IceT %s %s" % r_key
            else:
                # dsh-bench-frames names the file after the config string, commas as underscores
                name = "%s_%s_%s_%s_%s.f32" % (r_key[0], r_key[1], r_key[2], r_key[3], rs[0]["result"])
                label = "%s %s %s %s" % r_key
            path = os.path.join(res, "view0", "ert-" + ert, name)
            if not os.path.exists(path):
                continue
            img = np.fromfile(path, dtype=np.float32).reshape(h, w, 4)
            c = compare.compare(img, oracle)
            comp = med(rs, "total_s")
            frame = med(rs, "render_s") + comp
            lines.append("| %s | %s | %.0f | %s | %s | %.2e | %.1f | %d |" % (label, ert, med(rs, "bytes_sent_max"), fmt_ms(comp), fmt_ms(frame),
                                                                    c["max_abs_error"], c["psnr_db"], c["pixels_8bit_differ"]))
            pts.append((label + ("" if ert == "off" else " ERT " + ert), comp, c["max_abs_error"], med(rs, "bytes_sent_max")))
        out["error"] = ("Speed against error: view 0 at n = 4 (real MPI, oversubscribed), against the NumPy oracle (float64)\n\n"
                        + "\n".join(lines))
        if pts:
            fig, ax = plt.subplots(figsize=(7.5, 4.8))
            for lbl, t, e, b in pts:
                ax.scatter(max(e, 1e-9), t * 1e3, s=20 + b / 2e4)
                ax.annotate(lbl, (max(e, 1e-9), t * 1e3), fontsize=6)
            front = sorted(pts, key=lambda p_: p_[2])
            best = float("inf")
            pareto = []
            for lbl, t, e, b in front:
                if t < best:
                    pareto.append((max(e, 1e-9), t * 1e3))
                    best = t
            ax.plot(*zip(*pareto), "k--", lw=0.8, label="Pareto front")
            ax.set_xscale("log")
            ax.set_xlabel("max abs error vs oracle")
            ax.set_ylabel("total time to rank 0, ms (marker: bytes)")
            ax.set_title("Speed against error (n = 4, view 0)", fontsize=9)
            ax.legend(fontsize=7)
            fig.tight_layout()
            fig.savefig(os.path.join(res, "pareto.png"), dpi=110)
            plt.close(fig)

    # --- write ---------------------------------------------------------------------------------
    for name, text in out.items():
        open(os.path.join(res, name + ".md"), "w").write(text + "\n")
    with open(os.path.join(res, "README.md"), "w") as f:
        f.write("# dsh-bench results (%s mode)\n\n" % a.mode)
        f.write(__doc__.split("\n", 1)[1] + "\n")
        f.write("## Headline figures (as measured)\n\n| figure | value |\n|---|---|\n")
        for k, v in headline:
            f.write("| %s | %s |\n" % (k, v))
        for name in sorted(out):
            f.write("\n## %s\n\n%s\n" % (name, out[name]))
        f.write("\nPlots: " + ", ".join(sorted(x for x in os.listdir(res) if x.endswith(".png"))) + "\n")


if __name__ == "__main__":
    main()
