#!/usr/bin/env python3
"""Data for the demo: a real head CT, or a built-in phantom when it cannot be had.

    python3 reference/demo_data.py OUT_DIR      -> OUT_DIR/head.npy, OUT_DIR/head.json (spacing, source)

The CT is Cranium.inv3 from Debian's invesalius-examples package (GPL-2): a
tar.gz holding main.plist (shape, spacing) and matrix.dat (int16
little-endian, z, y, x), fetched with `apt-get download` and unpacked with
`dpkg -x`, so nothing is installed. Without it (no apt, no network) this
writes an analytic head phantom (skull shell, soft tissue, brain, ventricles
in Hounsfield units) and says so.
"""
import glob
import json
import os
import plistlib
import subprocess
import sys
import tarfile
import tempfile

import numpy as np


def fetch_cranium(cache):
    os.makedirs(cache, exist_ok=True)
    debs = glob.glob(os.path.join(cache, "invesalius-examples_*.deb"))
    if not debs:
        subprocess.run(["apt-get", "download", "invesalius-examples"], cwd=cache, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=600)
        debs = glob.glob(os.path.join(cache, "invesalius-examples_*.deb"))
    root = os.path.join(cache, "deb")
    subprocess.run(["dpkg", "-x", debs[0], root], check=True, timeout=600)
    inv3 = glob.glob(os.path.join(root, "**", "Cranium.inv3"), recursive=True)[0]
    with tempfile.TemporaryDirectory() as tmp:
        with tarfile.open(inv3, "r:gz") as t:
            t.extractall(tmp, filter="data") if hasattr(tarfile, "data_filter") else t.extractall(tmp)
        plist = glob.glob(os.path.join(tmp, "**", "main.plist"), recursive=True)[0]
        meta = plistlib.load(open(plist, "rb"))
        m = meta["matrix"]
        data = np.fromfile(os.path.join(os.path.dirname(plist), m["filename"]), dtype="<" + np.dtype(m["dtype"]).str[1:])
        vol = data.reshape(m["shape"])
    sx, sy, sz = (float(v) for v in meta["spacing"])
    return vol, {"x": sx, "y": sy, "z": sz}, "Debian invesalius-examples: Cranium.inv3 (%s, %s)" % (meta.get("name", "CT"), meta.get("modality", ""))


def phantom(n=96):
    """An analytic head: soft tissue ellipsoid, 6 mm skull, brain, two ventricles (HU)."""
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    c = (n - 1) / 2.0
    r = np.sqrt(((x - c) / (0.42 * n)) ** 2 + ((y - c) / (0.47 * n)) ** 2 + ((z - c) / (0.45 * n)) ** 2)
    vol = np.full((n, n, n), -1000.0)
    vol[r < 1.0] = 40.0                      # scalp / soft tissue
    vol[(r < 0.95) & (r >= 0.87)] = 1200.0   # skull
    vol[r < 0.87] = 30.0                     # brain
    for side in (-1, 1):
        rv = np.sqrt(((x - c - side * 0.08 * n) / (0.05 * n)) ** 2 + ((y - c) / (0.15 * n)) ** 2 + ((z - c - 0.05 * n) / (0.08 * n)) ** 2)
        vol[rv < 1.0] = 5.0                  # ventricles
    return vol.astype(np.int16), {"x": 2.0, "y": 2.0, "z": 2.0}, "built-in analytic head phantom (the CT could not be fetched)"


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/data"
    os.makedirs(out, exist_ok=True)
    try:
        vol, spacing, source = fetch_cranium(os.path.join(out, "cache"))
    except Exception as e:  # noqa: BLE001 - any failure means: use the phantom
        print("demo_data: could not fetch the invesalius-examples CT (%s); using the built-in phantom" % e)
        vol, spacing, source = phantom()
    np.save(os.path.join(out, "head.npy"), np.ascontiguousarray(vol))
    json.dump({"spacing": spacing, "source": source, "shape_zyx": list(vol.shape)}, open(os.path.join(out, "head.json"), "w"))
    print("demo_data: %s, %s voxels (z, y, x), spacing %s -> %s" % (source, "x".join(map(str, vol.shape)), spacing,
                                                                   os.path.join(out, "head.npy")))


if __name__ == "__main__":
    main()
