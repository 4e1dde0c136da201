#!/usr/bin/env python3
"""Compares two premultiplied RGBA images (.npy, H x W x 4).

    python3 reference/compare.py A.npy B.npy [--background R,G,B] [--json]

Prints the max abs error (over all pixels and channels), the RMSE, the PSNR
(peak 1.0) and how many pixels of the 8-bit images (each composited over the
background, rounded to nearest) differ, and by how much at most.
"""
import argparse
import json
import math
import sys

import numpy as np

sys.path.insert(0, __import__("os").path.dirname(__import__("os").path.abspath(__file__)))
from raycast import to_8bit  # noqa: E402


def compare(a, b, background=(0.0, 0.0, 0.0)):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError("shapes differ: %s vs %s" % (a.shape, b.shape))
    diff = np.abs(a - b)
    mse = float(np.mean(diff ** 2))
    a8, b8 = to_8bit(a, background).astype(np.int32), to_8bit(b, background).astype(np.int32)
    d8 = np.abs(a8 - b8).max(axis=2)
    return {
        "max_abs_error": float(diff.max()) if diff.size else 0.0,
        "max_abs_error_per_channel": [float(diff[..., c].max()) for c in range(diff.shape[-1])],
        "rmse": math.sqrt(mse),
        "psnr_db": float("inf") if mse == 0 else 10.0 * math.log10(1.0 / mse),
        "pixels_8bit_differ": int(np.count_nonzero(d8)),
        "max_8bit_difference": int(d8.max()) if d8.size else 0,
        "pixels": int(d8.size),
    }


def main():
    p = argparse.ArgumentParser(description="Compare two premultiplied RGBA images.")
    p.add_argument("a")
    p.add_argument("b")
    p.add_argument("--background", default="0,0,0")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    r = compare(np.load(args.a), np.load(args.b), [float(v) for v in args.background.split(",")])
    if args.json:
        print(json.dumps(r))
    else:
        print("max abs error   %.3e  (r g b a: %s)" % (r["max_abs_error"], " ".join("%.2e" % v for v in r["max_abs_error_per_channel"])))
        print("RMSE            %.3e" % r["rmse"])
        print("PSNR            %.2f dB" % r["psnr_db"])
        print("8-bit pixels    %d of %d differ (at most by %d)" % (r["pixels_8bit_differ"], r["pixels"], r["max_8bit_difference"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
