#!/usr/bin/env python3
"""An independent, deliberately plain implementation of the DSH planning rules.

It follows the rules of the receiver-first (RF) and sender-first (SF) schemes
word for word — lists, min/max with keys, no precomputed orders — so that it
can check dsh::plan::dsh (tests/cli compares the two on random layouts).

With unordered=True (--unordered), the rules for a commutative operator (the
z-buffer): any two ranks of S may pair, not only neighbours in W.

usage: dsh_plan.py LAYOUT.json --tiles TXxTY [--scheme rf|sf] [--unordered]   (prints the schedule as JSON)
"""
import argparse
import json
import sys


def area(r):
    return 0 if r is None else max(0, r[2] - r[0]) * max(0, r[3] - r[1])


def intersect(a, b):
    r = [max(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), min(a[3], b[3])]
    return r if r[2] > r[0] and r[3] > r[1] else None


def unite(a, b):
    if a is None:
        return b
    if b is None:
        return a
    return [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]


def plan(layout, tx, ty, scheme="rf", unordered=False):
    """Returns (tasks, owners) as lists of dicts in dsh-plan's JSON form."""
    width, height = layout["screen"]
    ranks = layout["ranks"]
    order = [r["order"] for r in ranks]
    xs = [i * width // tx for i in range(tx + 1)]
    ys = [j * height // ty for j in range(ty + 1)]
    tight = "tight_tiles" in layout
    tasks, owners = [], []
    for j in range(ty):
        for i in range(tx):
            d = j * tx + i
            tile = [xs[i], ys[j], xs[i + 1], ys[j + 1]]
            bounds = {}
            for q, r in enumerate(ranks):
                if tight:
                    for tr in r.get("tile_rects", []):
                        if tr["tile"] == d:
                            bounds[q] = list(tr["rect"])
                elif r["rect"] is not None:
                    b = intersect(r["rect"], tile)
                    if b is not None:
                        bounds[q] = b
            w = sorted(bounds, key=lambda q: order[q])  # W: front to back
            stage = 0

            def merge(sender, receiver):  # sender -> receiver; both leave S, the sender leaves W
                tasks.append({"tile": d, "stage": stage, "src": sender, "dst": receiver,
                              "rect": list(bounds[sender]), "src_in_front": order[sender] < order[receiver]})
                bounds[receiver] = unite(bounds[receiver], bounds[sender])
                s.remove(sender)
                s.remove(receiver)
                w.remove(sender)

            while len(w) > 1:
                s = list(w)
                while s:
                    if scheme == "rf":
                        first = max(s, key=lambda q: (area(bounds[q]), -order[q]))
                    else:
                        first = min(s, key=lambda q: (area(bounds[q]), order[q]))
                    if unordered:
                        # The partner: the smallest (RF) or largest (SF) other rank
                        # of S whose rect overlaps first's, else of all of S;
                        # ties go to the larger visibility position.
                        others = [q for q in s if q != first]
                        if not others:
                            s.remove(first)
                            continue
                        touching = [q for q in others if intersect(bounds[q], bounds[first]) is not None]
                        pool = touching or others
                        if scheme == "rf":
                            merge(min(pool, key=lambda q: (area(bounds[q]), -order[q])), first)
                        else:
                            merge(first, max(pool, key=lambda q: (area(bounds[q]), order[q])))
                        continue
                    k = w.index(first)
                    candidates = []  # front neighbour first
                    if k > 0 and w[k - 1] in s:
                        candidates.append(w[k - 1])
                    if k + 1 < len(w) and w[k + 1] in s:
                        candidates.append(w[k + 1])
                    if not candidates:
                        s.remove(first)
                        continue
                    if scheme == "rf":
                        receiver = first
                        sender = min(candidates, key=lambda q: (area(bounds[q]), candidates.index(q)))
                    else:
                        sender = first
                        receiver = max(candidates, key=lambda q: (area(bounds[q]), -candidates.index(q)))
                    merge(sender, receiver)
                stage += 1
            if w:
                owners.append({"rect": tile, "owner": w[0]})
    return tasks, owners


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("layout")
    p.add_argument("--tiles", default="1x1")
    p.add_argument("--scheme", choices=["rf", "sf"], default="rf")
    p.add_argument("--unordered", action="store_true", help="the rules for a commutative operator (the z-buffer)")
    a = p.parse_args()
    tx, ty = (int(v) for v in a.tiles.split("x"))
    with open(a.layout) as f:
        layout = json.load(f)
    tasks, owners = plan(layout, tx, ty, a.scheme, a.unordered)
    out = {"method": "dsh-" + a.scheme, "tiles": [tx, ty], "tasks": tasks, "owners": owners}
    if a.unordered:
        out["ordered"] = False
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
