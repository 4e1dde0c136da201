#!/usr/bin/env python3
"""make_seeds.py DIR — writes the seed inputs of the fuzz targets whose files
come from users: small but real .npy, .npz and NIfTI volumes (written by
NumPy and nibabel, as users' files are) and scene JSON files in DIR/npy,
DIR/npz, DIR/nifti and DIR/scene_json. make_seeds (C++) writes the rest."""
import gzip
import io
import json
import pathlib
import sys

import nibabel
import numpy as np


def main(out: pathlib.Path) -> None:
    rng = np.random.default_rng(7)
    for sub in ("npy", "npz", "nifti", "scene_json"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    written = 0
    for i, dtype in enumerate(("<f4", "<f8", "u1", "i1", "<i2", "<u2", "<i4", "<u4")):
        shape = ((3, 4, 5), (1, 1, 1), (2, 9, 3), (0, 2, 2))[i % 4]
        a = (rng.random(shape) * 100).astype(dtype)
        buf = io.BytesIO()
        np.save(buf, a)
        (out / "npy" / f"seed-{dtype.strip('<')}.npy").write_bytes(buf.getvalue())
        with open(out / "npz" / f"seed-{dtype.strip('<')}.npz", "wb") as f:
            (np.savez_compressed if i % 2 else np.savez)(f, volume=a)
        written += 2
    for i, dtype in enumerate((np.float32, np.int16, np.uint8, np.float64)):
        a = (rng.random((5, 4, 3)) * 50).astype(dtype)
        img = nibabel.Nifti1Image(a, np.diag([0.5, 0.7, 1.2, 1.0]))
        if i == 1:
            img.header.set_slope_inter(2.0, -10.0)
        data = img.to_bytes()
        (out / "nifti" / f"seed-{i}.nii").write_bytes(gzip.compress(data) if i == 2 else data)
        written += 1
    scenes = [
        {"image": [64, 48], "camera": {"projection": "orthographic", "azimuth": 30, "elevation": 20, "zoom": 1.0},
         "transfer_function": {"range": [0, 100], "points": [[0, 0, 0, 0, 0], [0.5, 1, 0.5, 0.2, 0.1], [1, 1, 1, 1, 0.8]]},
         "step": 0.5, "background": [0.1, 0.1, 0.2]},
        {"image": [32, 32], "camera": {"projection": "perspective", "azimuth": -45, "fov": 40, "zoom": 1.5},
         "transfer_function": {"range": [-1000, 2000], "points": [[0.2, 0, 0, 0, 0], [0.9, 1, 1, 1, 1]]},
         "spacing": {"x": 0.7, "y": 0.7, "z": 1.25}},
    ]
    for i, s in enumerate(scenes):
        (out / "scene_json" / f"seed-{i}.json").write_text(json.dumps(s, indent=1))
        written += 1
    print(f"make_seeds.py: {written} seeds in {out}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: make_seeds.py DIR")
    main(pathlib.Path(sys.argv[1]))
