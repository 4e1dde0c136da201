#!/usr/bin/env python3
"""Stability of the headline: the IceT / dsh ratios of two independent dsh-bench runs side by side.

usage: compare_runs.py RESULTS_A RESULTS_B [--tolerance 0.10] [--markdown]

Reads each folder's summary-headline.csv (analyze.py) and, for every headline row the two
runs share (platform, size, dataset, n) and each pairing (float; 8-bit from 8-bit partials;
8-bit from float partials), prints both ratios and their relative difference |a - b| / mean.
Exits 0 whatever it finds: it reports, it does not judge (the summary line counts the
ratios outside the tolerance)."""
import argparse
import csv
import math
import os
import sys

PAIRINGS = (("float", "icet_over_dsh_float"), ("8-bit", "icet_over_dsh_8bit"),
            ("8-bit from float", "icet_over_dsh_8bit_from_float"))


def rows(folder):
    path = os.path.join(folder, "summary-headline.csv")
    if not os.path.exists(path):
        sys.exit("compare_runs.py: %s has no summary-headline.csv (run dsh-bench with --results %s first)" % (folder, folder))
    out = {}
    for r in csv.DictReader(open(path)):
        out[(r["platform"], r["size"], r["dataset"], int(r["ranks"]))] = r
    return out


def ratio(r, key):
    try:
        v = float(r.get(key, "nan"))
    except ValueError:
        return float("nan")
    return v


def compare(a, b):
    """[(key, pairing, ratio a, ratio b, relative difference)] for every shared row and pairing."""
    out = []
    for key in sorted(set(a) & set(b), key=lambda k: (("real", "paper", "modern").index(k[0]) if k[0] in ("real", "paper", "modern")
                                                      else 9, k[2], k[1], k[3])):
        for name, field in PAIRINGS:
            x, y = ratio(a[key], field), ratio(b[key], field)
            if math.isnan(x) or math.isnan(y):
                continue
            out.append((key, name, x, y, abs(x - y) / ((x + y) / 2)))
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--tolerance", type=float, default=0.10)
    a = p.parse_args()
    result = compare(rows(a.a), rows(a.b))
    print("| platform | size | dataset | n | pairing | IceT ÷ dsh, run A | run B | difference |")
    print("|---|---|---|---|---|---|---|---|")
    for (plat, size, ds, n), name, x, y, d in result:
        print("| %s | %s | %s | %d | %s | %.3f | %.3f | %s%.1f %%%s |" % (plat, size, ds, n, name, x, y,
                                                                     "**" if d > a.tolerance else "", 100 * d,
                                                                     "**" if d > a.tolerance else ""))
    outside = [r for r in result if r[4] > a.tolerance]
    worst = max((r[4] for r in result), default=float("nan"))
    print("\n%d ratios compared; %d differ by more than %.0f %% (largest %.1f %%)" % (len(result), len(outside), 100 * a.tolerance,
                                                                                   100 * worst))


if __name__ == "__main__":
    main()
