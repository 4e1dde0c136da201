#!/usr/bin/env python3
"""The README's main job: a real head CT through the whole pipeline.

    python3 examples/04-volume-render/demo.py [--ranks 4] [--out out]

1. reference/demo_data.py fetches the head CT (Debian invesalius-examples) or
   falls back to a phantom, saying so;
2. mpiexec -n RANKS build/bin/dsh-render renders it at 512x512 with DSH-RF,
   8x8 tiles, rgba32f on the wire, each sample lit (the scene's "shading")
   -> out/demo.png (and out/demo/, out/schedule.svg);
3. a reduced-size check renders 128x128 both with dsh-render and with the
   NumPy oracle (reference/raycast.py) and compares them;
4. the bone surface (HU >= 300) as an opaque isosurface on interleaved z
   slabs (rank q holds every n-th slab), composited by depth
   (dsh::mpi::zbuffer_compositor) -> out/demo-isosurface.png, with a 128x128
   check that must equal the oracle bit for bit;
5. prints a table of render time, compositing time, bytes sent and the error.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "reference"))


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ranks", type=int, default=4)
    p.add_argument("--out", default=os.path.join(ROOT, "out"))
    p.add_argument("--render", default=os.path.join(ROOT, "build", "bin", "dsh-render"))
    a = p.parse_args()
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    data = os.path.join(a.out, "data")
    subprocess.run([sys.executable, os.path.join(ROOT, "reference", "demo_data.py"), data], check=True)
    meta = json.load(open(os.path.join(data, "head.json")))
    volume = os.path.join(data, "head.npy")

    scene = {"image": [512, 512],
             "camera": {"projection": "perspective", "azimuth": 180, "elevation": 10, "fov": 30, "zoom": 1.35},
             "transfer_function": {"range": [-1024, 3071], "points": [
                 [0, 0, 0, 0, 0], [0.215, 0.9, 0.6, 0.5, 0.0], [0.245, 0.95, 0.7, 0.6, 0.03], [0.30, 0.95, 0.7, 0.6, 0.03],
                 [0.36, 1.0, 0.97, 0.9, 0.6], [1, 1, 1, 1, 0.95]]},
             "step": 0.5, "background": [0.05, 0.05, 0.08], "spacing": meta["spacing"], "shading": True}
    os.makedirs(a.out, exist_ok=True)
    scene_path = os.path.join(a.out, "demo-scene.json")
    json.dump(scene, open(scene_path, "w"), indent=1)

    def render(scene_file, out_dir, extra=("--wire", "rgba32f")):
        cmd = ["mpiexec", "--bind-to", "none", "-n", str(a.ranks), a.render, "--volume", volume, "--scene", scene_file, "--method", "dsh-rf",
               "--tiles", "8x8", "--out", out_dir, *extra]
        r = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit("demo: dsh-render failed:\n" + r.stderr)
        return json.load(open(os.path.join(out_dir, "stats.json")))

    # Four views 15 degrees apart (the first is the picture); times are their means.
    full = render(scene_path, os.path.join(a.out, "demo"),
                  ["--wire", "rgba32f", "--svg", os.path.join(a.out, "schedule.svg"), "--orbit", "4"])
    shutil.copyfile(os.path.join(a.out, "demo", "image.png"), os.path.join(a.out, "demo.png"))

    # Reduced-size check against the oracle.
    small = dict(scene, image=[128, 128])
    small_path = os.path.join(a.out, "demo-check-scene.json")
    json.dump(small, open(small_path, "w"), indent=1)
    check = render(small_path, os.path.join(a.out, "demo-check"))
    import numpy as np
    import compare
    import raycast

    vol, _ = raycast.load_volume(volume)
    ref = raycast.render(vol, scene["spacing"], raycast.load_scene(small))
    np.save(os.path.join(a.out, "demo-check", "oracle.npy"), ref)
    got = np.load(os.path.join(a.out, "demo-check", "image.npy")).astype(np.float64)
    c = compare.compare(got, ref, scene["background"])

    # The bone as an opaque surface on interleaved slabs, composited by depth.
    iso_scene = dict(scene, isosurface={"value": 300, "colour": [0.95, 0.9, 0.8]})
    iso_path = os.path.join(a.out, "demo-isosurface-scene.json")
    json.dump(iso_scene, open(iso_path, "w"), indent=1)
    iso_args = ["--mode", "isosurface", "--decompose", "interleaved"]
    iso = render(iso_path, os.path.join(a.out, "demo-isosurface"), iso_args + ["--orbit", "4"])
    shutil.copyfile(os.path.join(a.out, "demo-isosurface", "image.png"), os.path.join(a.out, "demo-isosurface.png"))
    iso_small = dict(iso_scene, image=[128, 128])
    iso_small_path = os.path.join(a.out, "demo-isosurface-check-scene.json")
    json.dump(iso_small, open(iso_small_path, "w"), indent=1)
    render(iso_small_path, os.path.join(a.out, "demo-isosurface-check"), iso_args)
    iso_ref = raycast.render_isosurface(vol, scene["spacing"], raycast.load_scene(iso_small), 300.0).astype(np.float32)
    iso_got = np.load(os.path.join(a.out, "demo-isosurface-check", "image.npy"))
    iso_differ = int((iso_got != iso_ref).any(axis=2).sum())
    iso_comp = iso["compositing"][-1]

    comp = full["compositing"][-1]
    rows = [
        ("volume", "%s, %s voxels" % (meta["source"], "x".join(map(str, meta["shape_zyx"])))),
        ("ranks x threads", "%d x %d (grid %s)" % (full["ranks"], full["threads_per_rank"], "x".join(map(str, full["grid"])))),
        ("render time (max over ranks, mean of 4 views)", "%.3f s" % full["render_seconds_mean"]),
        ("compositing time (DSH-RF, 8x8 tiles; last view's parts)", "%.2f ms (plan %.2f, exchange %.2f, gather %.2f)" % (
            full["composite_seconds_mean"] * 1e3, comp["seconds"]["plan"]["max"] * 1e3,
            comp["seconds"]["exchange"]["max"] * 1e3, comp["seconds"]["gather"]["max"] * 1e3)),
        ("bytes sent per rank (max / mean)", "%d / %d in %d stages" % (comp["bytes_sent"]["max"], comp["bytes_sent"]["mean"], comp["stages"])),
        ("frames per second", "%.2f" % full["fps"]),
        ("samples per second per rank thread", "%.3g (%d taken, %d skipped as empty)" % (
            full["samples_per_second_per_thread"], full["samples"], full["skipped_samples"])),
        ("error vs oracle (128x128 check)", "max abs %.2e, PSNR %.1f dB, %d of %d 8-bit pixels differ (by <= %d)" % (
            c["max_abs_error"], c["psnr_db"], c["pixels_8bit_differ"], c["pixels"], c["max_8bit_difference"])),
        ("bone isosurface (HU >= 300), interleaved slabs", "grid %s, render %.3f s, z-buffer compositing %.2f ms, "
         "busiest rank sent %d bytes" % ("x".join(map(str, iso["grid"])), iso["render_seconds_mean"],
                                        iso["composite_seconds_mean"] * 1e3, iso_comp["bytes_sent"]["max"])),
        ("isosurface vs oracle (128x128 check)", "%d of %d pixels differ (colour + depth, bit for bit)" % (
            iso_differ, iso_ref.shape[0] * iso_ref.shape[1])),
    ]
    width = max(len(k) for k, _ in rows)
    print("\n".join("%-*s  %s" % (width, k, v) for k, v in rows))
    print("wrote %s, %s, %s and %s" % (os.path.join(a.out, "demo.png"), os.path.join(a.out, "demo-isosurface.png"),
                                      os.path.join(a.out, "schedule.svg"), os.path.join(a.out, "demo", "stats.json")))
    if c["max_abs_error"] > 1e-5:
        sys.exit("demo: the render differs from the oracle by more than 1e-5")
    if iso_differ:
        sys.exit("demo: the isosurface differs from the oracle in %d pixels" % iso_differ)


if __name__ == "__main__":
    main()
