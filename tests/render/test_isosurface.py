"""dsh-render --mode isosurface against the NumPy oracle (reference/raycast.py).

Opaque first hits composited by depth (dsh::mpi::zbuffer_compositor): for a
synthetic volume (orthographic) and the MNI152 template (perspective), every
method, n in {1, 2, 3, 4, 8}, the block grid and interleaved slabs (rank q
holds every n-th z slab, so its pieces interleave along rays with the other
ranks'): the composite's colour and depth equal the oracle's, rounded to
float32, bit for bit. With 8-bit colour (--wire rgb8z32f, and rgb8z24's
24-bit fixed-point depth on the wire): the colour is the oracle's rounded to
the nearest of 255 levels, and the depth the oracle's exactly (float depth)
or within half a 24-bit step plus the float's rounding (rgb8z24; no two
surfaces lie within a step of each other here, so no pixel takes another
surface's colour). Also: empty-space skipping changes no bit, the depth
channel is the far pixel exactly where nothing is hit, and the mode's
misuses are clear errors. Environment as tests/render/test_render.py.
"""
import json
import os
import subprocess

import numpy as np
import pytest

from render_env import DSH_RENDER, ENV, METHODS, MPIEXEC, RANKS, mni_path, synthetic_volume
import raycast  # noqa: E402  (reference/, on the path through render_env)


def render(case, out, n, method="dsh-rf", decompose="grid", extra=(), mode="isosurface", tiles="4x3"):
    cmd = [MPIEXEC, "-n", str(n), DSH_RENDER, "--volume", str(case["volume"]), "--scene", str(case["scene"]),
           "--mode", mode, "--method", method, "--decompose", decompose, "--tiles", tiles, "--validate",
           "--out", str(out), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=300)


def rendered(case, out, n, **kw):
    r = render(case, out, n, **kw)
    assert r.returncode == 0, r.stderr
    return np.load(os.path.join(out, "image.npy")), json.load(open(os.path.join(out, "stats.json")))


@pytest.fixture(scope="session")
def synthetic(tmp_path_factory):
    d = tmp_path_factory.mktemp("iso-synthetic")
    vol = synthetic_volume()
    np.save(d / "vol.npy", vol)
    scene = {"image": [64, 48], "camera": {"projection": "orthographic", "azimuth": 30, "elevation": 20, "zoom": 1.2},
             "transfer_function": {"range": [0, 120], "points": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 0.6]]},
             "step": 0.5, "background": [0.1, 0.1, 0.1], "spacing": {"x": 1.0, "y": 0.9, "z": 1.5},
             "isosurface": {"value": 30, "colour": [0.9, 0.7, 0.5]}}
    json.dump(scene, open(d / "scene.json", "w"))
    ref = raycast.render_isosurface(vol.astype(np.float64), scene["spacing"], raycast.load_scene(scene), 30.0)
    return dict(volume=d / "vol.npy", scene=d / "scene.json", ref=ref.astype(np.float32))


@pytest.fixture(scope="session")
def mni(tmp_path_factory):
    """The MNI152 template (render_env.mni_path)."""
    path = mni_path()
    d = tmp_path_factory.mktemp("iso-mni")
    scene = {"image": [56, 64], "camera": {"projection": "perspective", "azimuth": 60, "elevation": 15, "fov": 35, "zoom": 1.1},
             "transfer_function": {"range": [0, 255], "points": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 0.5]]},
             "step": 1.0, "background": [0, 0, 0], "isosurface": {"value": 80}}
    json.dump(scene, open(d / "scene.json", "w"))
    vol, spacing = raycast.load_volume(path)
    ref = raycast.render_isosurface(vol, spacing, raycast.load_scene(scene), 80.0)
    return dict(volume=path, scene=d / "scene.json", ref=ref.astype(np.float32))


def assert_exact(img, ref):
    assert img.shape == ref.shape and img.dtype == np.float32
    differ = (img != ref).any(axis=2)
    assert not differ.any(), "%d pixels differ, first at %s: %s vs oracle %s" % (
        differ.sum(), np.argwhere(differ)[0], img[tuple(np.argwhere(differ)[0])], ref[tuple(np.argwhere(differ)[0])])


@pytest.mark.parametrize("decompose", ["grid", "interleaved"])
@pytest.mark.parametrize("n", RANKS)
@pytest.mark.parametrize("method", METHODS)
def test_synthetic_equals_the_oracle_exactly(synthetic, tmp_path, method, n, decompose):
    img, stats = rendered(synthetic, tmp_path, n, method=method, decompose=decompose)
    assert 0.1 < (synthetic["ref"][..., 3] < 1).mean() < 0.9  # a surface, and background around it
    assert_exact(img, synthetic["ref"])
    assert stats["mode"] == "isosurface" and stats["decompose"] == decompose
    assert stats["compositing"][0]["wire"] == "rgbz32f"


@pytest.mark.parametrize("n", [1, 3, 4, 8])
@pytest.mark.parametrize("method", METHODS)
def test_mni152_interleaved_equals_the_oracle_exactly(mni, tmp_path, method, n):
    img, _ = rendered(mni, tmp_path, n, method=method, decompose="interleaved")
    assert (mni["ref"][..., 3] < 1).mean() > 0.2  # the head is there
    assert_exact(img, mni["ref"])


@pytest.mark.parametrize("wire", ["rgb8z32f", "rgb8z24"])
@pytest.mark.parametrize("decompose", ["grid", "interleaved"])
@pytest.mark.parametrize("n", [1, 3, 4])
@pytest.mark.parametrize("method", METHODS)
def test_8bit_colour_and_24bit_depth_within_their_bounds(synthetic, tmp_path, method, n, decompose, wire):
    img, stats = rendered(synthetic, tmp_path, n, method=method, decompose=decompose, extra=["--wire", wire])
    ref = synthetic["ref"]
    assert stats["compositing"][0]["wire"] == wire
    colour = (np.rint(np.clip(ref[..., :3], 0, 1) * 255) / 255).astype(np.float32)
    assert np.array_equal(img[..., :3], colour)
    if wire == "rgb8z32f":
        assert np.array_equal(img[..., 3], ref[..., 3])
    else:
        step = 1.0 / (2**24 - 1)
        err = np.abs(img[..., 3].astype(np.float64) - ref[..., 3].astype(np.float64))
        assert err.max() <= step / 2 + 2**-25, err.max()  # half a step, plus the read-back float's rounding
        assert np.array_equal(img[..., 3] == 1, ref[..., 3] == 1)  # the far plane exactly where nothing is hit


def test_interleaved_pieces_overlap_along_rays(synthetic, tmp_path):
    # What makes depth necessary: with interleaved slabs every rank's rect
    # is (nearly) the whole projection, so the ranks' rects overlap heavily.
    _, stats = rendered(synthetic, tmp_path, 4, decompose="interleaved", extra=["--slabs", "3"])
    assert stats["grid"] == [1, 1, 12]
    comp = stats["compositing"][0]
    assert comp["pixels_received"]["max"] > 0


def test_skipping_and_slab_count_change_no_bit(synthetic, tmp_path):
    a, _ = rendered(synthetic, tmp_path / "a", 3, decompose="interleaved", extra=["--slabs", "4"])
    b, _ = rendered(synthetic, tmp_path / "b", 3, decompose="interleaved", extra=["--slabs", "1", "--no-skip"])
    assert np.array_equal(a, b)


def test_png_shows_the_background_where_nothing_is_hit(synthetic, tmp_path):
    img, _ = rendered(synthetic, tmp_path, 2)
    png = np.asarray(__import__("PIL.Image", fromlist=["Image"]).open(tmp_path / "image.png").convert("RGB")).astype(int)
    far = img[..., 3] == 1
    assert np.all(img[far][:, :3] == 0)
    assert np.all(png[far] == round(0.1 * 255))
    assert np.all(np.abs(png[~far] - np.rint(np.clip(img[~far][:, :3], 0, 1) * 255)) == 0)


def test_interleaved_volume_is_a_clear_error(synthetic, tmp_path):
    r = render(synthetic, tmp_path, 2, decompose="interleaved", mode="volume")
    assert r.returncode == 2 and "--decompose" in r.stderr and "needs --mode isosurface" in r.stderr, r.stderr


@pytest.mark.parametrize("kw,words", [
    (dict(extra=["--wire", "rgba8"]), ["--wire", "rgbz32f", "rgb8z24"]),
    (dict(extra=["--slabs", "50"], decompose="interleaved"), ["--slabs", "voxel intervals along z"]),
    (dict(tiles="auto"), ["--tiles", "fixed tile grid"]),
    (dict(extra=["--iso", "nan"]), ["--iso", "finite"]),
])
def test_misuse_is_a_clear_error(synthetic, tmp_path, kw, words):
    r = render(synthetic, tmp_path, 2, **kw)
    assert r.returncode == 2, r.stderr
    for w in words:
        assert w in r.stderr, r.stderr


def test_isosurface_needs_a_value(synthetic, tmp_path):
    scene = json.load(open(synthetic["scene"]))
    del scene["isosurface"]["value"]
    json.dump(scene, open(tmp_path / "scene.json", "w"))
    r = render(dict(synthetic, scene=tmp_path / "scene.json"), tmp_path / "out", 2)
    assert r.returncode == 2 and "--iso VALUE" in r.stderr, r.stderr
