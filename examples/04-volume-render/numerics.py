#!/usr/bin/env python3
"""The ray-casting hard cases of docs/numerics.md, measured with dsh-render.

    python3 examples/04-volume-render/numerics.py [--ranks 4]

1. Long faint accumulation: rays of about 10^4 samples of opacity 1e-5 each,
   split over the ranks, against the oracle and 1 - (1 - 1e-5)^k.
2. Saturation with early ray termination: a volume that saturates (a dense ball inside faint fog) rendered by
dsh-render with early termination at T = 0.9, 0.99, 0.999, 0.9999 and off,
against the NumPy oracle without termination. Stopping one ray segment at
opacity T drops at most (1 - T) of what lies behind it; with n segments along
a ray the error is at most (1 - T) / T. Prints a markdown table.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "reference"))
import compare  # noqa: E402
import raycast  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranks", type=int, default=4)
    p.add_argument("--render", default=os.path.join(ROOT, "build", "bin", "dsh-render"))
    a = p.parse_args()
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
    def run(tmp, volume, scene_file, extra=()):
        out = os.path.join(tmp, "o")
        subprocess.run(["mpiexec", "-n", str(a.ranks), a.render, "--volume", volume, "--scene", scene_file, "--out", out,
                        *extra], check=True, env=env, capture_output=True)
        return np.load(os.path.join(out, "image.npy")).astype(np.float64), json.load(open(os.path.join(out, "stats.json")))

    with tempfile.TemporaryDirectory() as tmp:
        # 1. A 4 x 4 x 5001 column seen from above: about 10^4 samples at step 0.5.
        col = np.full((5001, 4, 4), 0.5, dtype=np.float32)
        np.save(os.path.join(tmp, "col.npy"), col)
        a_voxel = 1 - (1 - 1e-5) ** 2  # corrected for step 0.5 this is 1e-5 per sample
        faint = {"image": [8, 8], "camera": {"azimuth": 0, "elevation": 90, "zoom": 400.0},
                 "transfer_function": {"range": [0, 1], "points": [[0, 1, 1, 1, a_voxel], [1, 1, 1, 1, a_voxel]]}, "step": 0.5}
        json.dump(faint, open(os.path.join(tmp, "faint.json"), "w"))
        img, st = run(tmp, os.path.join(tmp, "col.npy"), os.path.join(tmp, "faint.json"), ["--grid", "1x1x%d" % a.ranks])
        ref = raycast.render(col.astype(np.float64), {"x": 1, "y": 1, "z": 1}, raycast.load_scene(faint))
        hit = ref[..., 3] > 0
        k = st["samples"] / max(1, int(hit.sum()))  # samples per ray, over all ranks
        exact = 1 - (1 - 1e-5) ** round(k)
        print("Long faint accumulation: %.0f samples per ray of opacity 1e-5, %d ranks along the ray" % (k, a.ranks))
        print("| | alpha | error vs 1 - (1 - 1e-5)^k |\n|---|---|---|")
        print("| exact | %.9f | - |" % exact)
        print("| oracle (float64) | %.9f | %.2e |" % (ref[..., 3][hit].max(), abs(ref[..., 3][hit] - exact).max()))
        print("| dsh-render (segments in double, stored float, composited in float) | %.9f | %.2e |" % (
            img[..., 3][hit].max(), abs(img[..., 3][hit] - exact).max()))
        acc = np.float32(0)
        for _ in range(int(round(k))):
            acc = np.float32(acc + np.float32(1 - acc) * np.float32(1e-5))
        print("| one float32 accumulation along the ray (what a float renderer does) | %.9f | %.2e |\n" % (acc, abs(float(acc) - exact)))

        # 2. Saturation.
        z, y, x = np.mgrid[0:64, 0:64, 0:64].astype(np.float64)
        r = np.sqrt((x - 31.5) ** 2 + (y - 31.5) ** 2 + (z - 31.5) ** 2)
        vol = np.where(r < 22, 1.0, 0.15).astype(np.float32)
        np.save(os.path.join(tmp, "v.npy"), vol)
        scene = {"image": [96, 96], "camera": {"azimuth": 20, "elevation": 15, "zoom": 1.3},
                 "transfer_function": {"range": [0, 1], "points": [[0, 0.3, 0.5, 1.0, 0.0], [0.15, 0.3, 0.5, 1.0, 0.01],
                                                                   [1.0, 1.0, 0.6, 0.2, 0.4]]},
                 "step": 0.5}
        json.dump(scene, open(os.path.join(tmp, "s.json"), "w"))
        ref = raycast.render(vol.astype(np.float64), {"x": 1, "y": 1, "z": 1}, raycast.load_scene(scene))
        print("Saturation with early ray termination (%d ranks)" % a.ranks)
        print("| early termination T | max abs error vs oracle | bound (1-T)/T | taken samples | render s |")
        print("|---|---|---|---|---|")
        for t in [None, 0.9999, 0.999, 0.99, 0.9]:
            out = os.path.join(tmp, "o")
            cmd = ["mpiexec", "-n", str(a.ranks), a.render, "--volume", os.path.join(tmp, "v.npy"), "--scene",
                   os.path.join(tmp, "s.json"), "--out", out, "--orbit", "1"]
            if t is not None:
                cmd += ["--early-termination", str(t)]
            subprocess.run(cmd, check=True, env=env, capture_output=True)
            img = np.load(os.path.join(out, "image.npy")).astype(np.float64)
            st = json.load(open(os.path.join(out, "stats.json")))
            err = compare.compare(img, ref)["max_abs_error"]
            print("| %s | %.2e | %s | %d | %.3f |" % ("off" if t is None else t, err,
                  "-" if t is None else "%.2e" % ((1 - t) / t), st["samples"], st["render_seconds_mean"]))


if __name__ == "__main__":
    main()
