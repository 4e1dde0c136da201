"""dsh-render against the NumPy oracle (reference/raycast.py).

For a synthetic volume and a real MR template (MNI152 2009a from the nilearn
wheel on PyPI), n in {1, 2, 3, 4, 8} ranks and every method:
  * rgba32f on the wire: max |dsh-render - oracle| <= 1e-5 on every channel;
  * rgba16f and rgba8: within the documented bound (docs/numerics.md);
  * the 8-bit PNG equals the oracle's 8-bit picture except pixels off by 1.
Mixed scenes (--mode mixed: an opaque isosurface inside the translucent,
shaded volume, the ray stopping at the surface; ordered over on the block
grid): within 1e-5 of the oracle for every method, n in {1, 2, 4, 8}.
Also: empty-space skipping changes no bit, early termination's error stays
below 1 - threshold, .npy/.npz/.nii.gz give the same image, and a volume
with NaN is a clear error.  Environment: DSH_RENDER (binary), DSH_TEST_DATA
(the cache .ci/fetch-test-data.sh fills; this test never downloads), MPIEXEC.
"""
import json
import math
import os
import subprocess

import numpy as np
import pytest

from render_env import DSH_RENDER, ENV, METHODS, MPIEXEC, RANKS, mni_path, synthetic_volume
import compare  # noqa: E402  (reference/, on the path through render_env)
import raycast  # noqa: E402


def render(volume, scene_path, out, n, method="dsh-rf", wire="rgba32f", extra=()):
    cmd = [MPIEXEC, "-n", str(n), DSH_RENDER, "--volume", str(volume), "--scene", str(scene_path), "--method", method,
           "--wire", wire, "--tiles", "4x3", "--out", str(out), *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, env=ENV, timeout=300)
    return r


def rendered(volume, scene_path, out, n, **kw):
    r = render(volume, scene_path, out, n, **kw)
    assert r.returncode == 0, r.stderr
    return np.load(os.path.join(out, "image.npy")).astype(np.float64), json.load(open(os.path.join(out, "stats.json")))


# --- documented bounds (docs/numerics.md; dsh::composite_error_bound) -------
U = 2.0 ** -24
GAMMA3 = 3 * U / (1 - 3 * U)
D_OP = 2 * 1.01 * (GAMMA3 + 2.0 ** -149)                  # one over in float
D_WIRE = {"rgba32f": 0.0,
          "rgba16f": 2 * 1.01 * (2.0 ** -11 + 2.0 ** -25),  # one quantization to binary16
          "rgba8": 2 * 1.01 * (2.0 ** -23 + 2.0 ** -24 + 0.5 / 255 * (1 + 2.0 ** -24))}


def bound(n, sends, wire):
    """Per-channel bound on |dsh-render - oracle|: n float-rounded segments, n - 1 overs, at most
    `sends` quantizations to the wire format of one pixel (stats.json: max_sends_per_pixel)."""
    return (1 + D_OP) ** (n - 1) * (1 + D_WIRE[wire]) ** sends - 1 + 2 * n * U + 1e-12


# --- volumes and scenes -------------------------------------------------------
@pytest.fixture(scope="session")
def synthetic(tmp_path_factory):
    d = tmp_path_factory.mktemp("synthetic")
    vol = synthetic_volume()
    np.save(d / "vol.npy", vol)
    scene = {"image": [64, 48], "camera": {"projection": "orthographic", "azimuth": 30, "elevation": 20, "zoom": 1.2},
             "transfer_function": {"range": [0, 120], "points": [[0, 0, 0, 0, 0], [0.3, 0.2, 0.4, 1.0, 0.0],
                                                                  [0.5, 1, 0.5, 0.2, 0.15], [1, 1, 1, 1, 0.6]]},
             "step": 0.5, "background": [0.1, 0.1, 0.1], "spacing": {"x": 1.0, "y": 0.9, "z": 1.5}}
    json.dump(scene, open(d / "scene.json", "w"))
    ref = raycast.render(vol.astype(np.float64), scene["spacing"], raycast.load_scene(scene))
    return dict(dir=d, volume=d / "vol.npy", scene=d / "scene.json", ref=ref, data=vol, bg=scene["background"])


@pytest.fixture(scope="session")
def mni(tmp_path_factory):
    """The MNI152 template (render_env.mni_path)."""
    path = mni_path()
    d = tmp_path_factory.mktemp("mni")
    scene = {"image": [56, 64], "camera": {"projection": "perspective", "azimuth": 60, "elevation": 15, "fov": 35, "zoom": 1.1},
             "transfer_function": {"range": [0, 255], "points": [[0, 0, 0, 0, 0], [0.25, 0.9, 0.6, 0.5, 0.0],
                                                                  [0.45, 0.9, 0.7, 0.6, 0.05], [1, 1, 1, 1, 0.5]]},
             "step": 1.0, "background": [0, 0, 0]}
    json.dump(scene, open(d / "scene.json", "w"))
    vol, spacing = raycast.load_volume(path)
    ref = raycast.render(vol, spacing, raycast.load_scene(scene))
    return dict(dir=d, volume=path, scene=d / "scene.json", ref=ref, bg=scene["background"])


# --- the pixel-exact tests ------------------------------------------------------
@pytest.mark.parametrize("n", RANKS)
@pytest.mark.parametrize("method", METHODS)
def test_synthetic_rgba32f_within_1e_5(synthetic, tmp_path, n, method):
    img, stats = rendered(synthetic["volume"], synthetic["scene"], tmp_path, n, method=method)
    err = np.abs(img - synthetic["ref"]).max(axis=(0, 1))
    assert err.max() <= 1e-5, err
    assert err.max() <= bound(n, stats["max_sends_per_pixel"], "rgba32f")
    png = np.asarray(__import__("PIL.Image", fromlist=["Image"]).open(tmp_path / "image.png").convert("RGB")).astype(int)
    assert np.abs(png - raycast.to_8bit(synthetic["ref"], synthetic["bg"]).astype(int)).max() <= 1


@pytest.mark.parametrize("n", RANKS)
@pytest.mark.parametrize("method", METHODS)
def test_mni152_rgba32f_within_1e_5(mni, tmp_path, n, method):
    img, stats = rendered(mni["volume"], mni["scene"], tmp_path, n, method=method)
    err = np.abs(img - mni["ref"]).max()
    assert err <= 1e-5, err
    assert mni["ref"][..., 3].max() > 0.5  # the head is there
    png = np.asarray(__import__("PIL.Image", fromlist=["Image"]).open(tmp_path / "image.png").convert("RGB")).astype(int)
    assert np.abs(png - raycast.to_8bit(mni["ref"], mni["bg"]).astype(int)).max() <= 1


# --- shaded volumes (scene "shading": true: each sample's colour lit) ---------------
@pytest.fixture(scope="session")
def shaded(synthetic, tmp_path_factory):
    d = tmp_path_factory.mktemp("shaded")
    scene = dict(json.load(open(synthetic["scene"])), shading=True)
    json.dump(scene, open(d / "scene.json", "w"))
    ref = raycast.render(synthetic["data"].astype(np.float64), scene["spacing"], raycast.load_scene(scene))
    return dict(synthetic, scene=d / "scene.json", ref=ref)


@pytest.mark.parametrize("n", [1, 3, 8])
@pytest.mark.parametrize("method", METHODS)
def test_shaded_synthetic_within_1e_5(shaded, synthetic, tmp_path, n, method):
    img, stats = rendered(shaded["volume"], shaded["scene"], tmp_path, n, method=method)
    err = np.abs(img - shaded["ref"]).max()
    assert err <= 1e-5 and err <= bound(n, stats["max_sends_per_pixel"], "rgba32f"), err
    # The lighting is there: colour changes, opacity does not.
    assert np.abs(shaded["ref"][..., :3] - synthetic["ref"][..., :3]).max() > 0.05
    assert np.array_equal(shaded["ref"][..., 3], synthetic["ref"][..., 3])


# --- mixed scenes: an opaque isosurface inside the translucent volume -------------
@pytest.fixture(scope="session")
def mixed(synthetic, tmp_path_factory):
    d = tmp_path_factory.mktemp("mixed")
    scene = dict(json.load(open(synthetic["scene"])), shading=True, isosurface={"value": 50, "colour": [0.9, 0.3, 0.2]})
    json.dump(scene, open(d / "scene.json", "w"))
    ref = raycast.render(synthetic["data"].astype(np.float64), scene["spacing"], raycast.load_scene(scene), iso=50.0)
    return dict(synthetic, scene=d / "scene.json", ref=ref)


@pytest.mark.parametrize("n", [1, 2, 4, 8])
@pytest.mark.parametrize("method", METHODS)
def test_mixed_scene_within_1e_5(mixed, shaded, tmp_path, n, method):
    img, stats = rendered(mixed["volume"], mixed["scene"], tmp_path, n, method=method, extra=["--mode", "mixed"])
    err = np.abs(img - mixed["ref"]).max()
    assert err <= 1e-5 and err <= bound(n, stats["max_sends_per_pixel"], "rgba32f"), err
    assert stats["mode"] == "mixed"
    # The surface is there: opaque where it is hit, and the volume in front of it is not.
    opaque = mixed["ref"][..., 3] > 1 - 1e-12
    assert 0.03 < opaque.mean() < 0.8 and (shaded["ref"][..., 3][opaque] < 1 - 1e-6).any()
    assert np.abs(mixed["ref"] - shaded["ref"]).max() > 0.1


def test_mixed_scene_needs_the_block_grid_and_a_value(mixed, synthetic, tmp_path):
    r = render(mixed["volume"], mixed["scene"], tmp_path / "a", 2, extra=["--mode", "mixed", "--decompose", "interleaved"])
    assert r.returncode == 2 and "--decompose" in r.stderr, r.stderr
    r = render(synthetic["volume"], synthetic["scene"], tmp_path / "b", 2, extra=["--mode", "mixed"])
    assert r.returncode == 2 and "--iso VALUE" in r.stderr, r.stderr


def test_shaded_mni152_within_1e_5(mni, tmp_path):
    scene = dict(json.load(open(mni["scene"])), shading=True)
    json.dump(scene, open(tmp_path / "scene.json", "w"))
    vol, spacing = raycast.load_volume(mni["volume"])
    ref = raycast.render(vol, spacing, raycast.load_scene(scene))
    img, _ = rendered(mni["volume"], tmp_path / "scene.json", tmp_path / "out", 4)
    assert np.abs(img - ref).max() <= 1e-5


@pytest.mark.parametrize("wire", ["rgba16f", "rgba8"])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("n", [3, 8])
def test_narrow_wire_formats_within_their_bound(synthetic, tmp_path, wire, method, n):
    img, stats = rendered(synthetic["volume"], synthetic["scene"], tmp_path, n, method=method, wire=wire)
    err = np.abs(img - synthetic["ref"]).max()
    b = bound(n, stats["max_sends_per_pixel"], wire)
    assert err <= b, (err, b)


# --- options and formats ----------------------------------------------------------
def test_empty_space_skipping_changes_no_bit(synthetic, tmp_path):
    a, sa = rendered(synthetic["volume"], synthetic["scene"], tmp_path / "skip", 4)
    b, sb = rendered(synthetic["volume"], synthetic["scene"], tmp_path / "noskip", 4, extra=["--no-skip"])
    assert np.array_equal(a, b)
    assert sa["skipped_samples"] > 0 and sb["skipped_samples"] == 0
    assert sa["samples"] + sa["skipped_samples"] == sb["samples"]


def test_early_termination_error_is_bounded_and_reported(synthetic, tmp_path):
    # Per segment, stopping at opacity T drops at most (1 - T) of what is behind it.
    img, stats = rendered(synthetic["volume"], synthetic["scene"], tmp_path, 1, extra=["--early-termination", "0.9"])
    err = np.abs(img - synthetic["ref"]).max()
    assert stats["early_termination"] == 0.9
    assert err <= 0.1 + 1e-6


def test_volume_formats_give_the_same_image(synthetic, tmp_path):
    nib = pytest.importorskip("nibabel")
    vol = synthetic["data"]
    np.savez_compressed(tmp_path / "v.npz", volume=vol)
    affine = np.diag([1.0, 0.9, 1.5, 1.0])
    nib.save(nib.Nifti1Image(np.transpose(vol, (2, 1, 0)), affine), str(tmp_path / "v.nii.gz"))
    # Uncompressed and big-endian (read row by row, swapped); below, int16
    # with a scale against the same values as float32.
    nib.save(nib.Nifti1Image(np.transpose(vol, (2, 1, 0)), affine), str(tmp_path / "v.nii"))
    big = nib.Nifti1Image(np.transpose(vol, (2, 1, 0)).astype(">f4"), affine, header=nib.Nifti1Header(endianness=">"))
    nib.save(big, str(tmp_path / "big.nii.gz"))
    base, _ = rendered(synthetic["volume"], synthetic["scene"], tmp_path / "npy", 2)
    for name in ("v.npz", "v.nii.gz", "v.nii", "big.nii.gz"):
        img, _ = rendered(tmp_path / name, synthetic["scene"], tmp_path / name.replace(".", "_"), 2)
        assert np.array_equal(img, base), name
    halves = np.round(vol * 2)
    np.save(tmp_path / "halves.npy", (halves / 2).astype(np.float32))
    scaled = nib.Nifti1Image(np.transpose(halves, (2, 1, 0)).astype(np.int16), affine)
    scaled.header.set_slope_inter(0.5, 0.0)
    nib.save(scaled, str(tmp_path / "scaled.nii"))
    a, _ = rendered(tmp_path / "halves.npy", synthetic["scene"], tmp_path / "halves", 2)
    b, _ = rendered(tmp_path / "scaled.nii", synthetic["scene"], tmp_path / "scaled", 2)
    assert np.array_equal(a, b)


def test_nan_volume_is_a_clear_error(synthetic, tmp_path):
    vol = synthetic["data"].copy()
    vol[7, 5, 3] = np.nan
    np.save(tmp_path / "nan.npy", vol)
    r = render(tmp_path / "nan.npy", synthetic["scene"], tmp_path / "out", 4)
    assert r.returncode == 2
    assert "voxel (z=7, y=5, x=3) is not a finite number" in r.stderr, r.stderr
    assert not os.path.exists(tmp_path / "out" / "image.png")
    with pytest.raises(raycast.SceneError, match=r"voxel \(z=7, y=5, x=3\)"):
        raycast.load_volume(str(tmp_path / "nan.npy"))


def test_bad_scene_is_a_clear_error(synthetic, tmp_path):
    scene = json.load(open(synthetic["scene"]))
    scene["transfer_function"]["points"][1][4] = 1.5
    json.dump(scene, open(tmp_path / "bad.json", "w"))
    r = render(synthetic["volume"], tmp_path / "bad.json", tmp_path / "out", 2)
    assert r.returncode == 2
    assert "transfer_function.points[1]" in r.stderr and "[0, 1]" in r.stderr, r.stderr


def test_orbit_reports_averages(synthetic, tmp_path):
    img, stats = rendered(synthetic["volume"], synthetic["scene"], tmp_path, 2, extra=["--orbit", "3"])
    assert stats["views"] == 3 and len(stats["compositing"]) == 3
    assert stats["fps"] > 0 and len(stats["render_seconds_per_rank"]) == 2
    assert np.abs(img - synthetic["ref"]).max() <= 1e-5  # the first view is the scene's


def test_long_faint_accumulation_10k_samples(tmp_path):
    # A 4 x 4 x 5001 column seen from above: 10001 samples of opacity 1e-5 per ray, over 4 ranks.
    col = np.full((5001, 4, 4), 0.5, dtype=np.float32)
    np.save(tmp_path / "col.npy", col)
    a_voxel = 1 - (1 - 1e-5) ** 2
    scene = {"image": [8, 8], "camera": {"azimuth": 0, "elevation": 90, "zoom": 400.0},
             "transfer_function": {"range": [0, 1], "points": [[0, 1, 1, 1, a_voxel], [1, 1, 1, 1, a_voxel]]}, "step": 0.5}
    json.dump(scene, open(tmp_path / "s.json", "w"))
    img, stats = rendered(tmp_path / "col.npy", tmp_path / "s.json", tmp_path / "out", 4, extra=["--grid", "1x1x4"])
    ref = raycast.render(col.astype(np.float64), {"x": 1, "y": 1, "z": 1}, raycast.load_scene(scene))
    hit = ref[..., 3] > 0
    assert hit.sum() > 0 and stats["samples"] == 10001 * hit.sum()
    exact = 1 - (1 - 1e-5) ** 10001
    assert np.abs(ref[..., 3][hit] - exact).max() < 1e-12
    assert np.abs(img - ref).max() <= bound(4, stats["max_sends_per_pixel"], "rgba32f")


def test_near_opaque_samples(synthetic, tmp_path):
    # Opacity per sample 1 - 1e-7 ... 0.999: rays saturate within a few samples.
    for a in (0.999, 1 - 1e-5, 1 - 1e-7):
        scene = json.load(open(synthetic["scene"]))
        scene["transfer_function"]["points"] = [[0, 0.2, 0.4, 1.0, a], [1, 1, 0.5, 0.2, a]]
        json.dump(scene, open(tmp_path / "s.json", "w"))
        img, stats = rendered(synthetic["volume"], tmp_path / "s.json", tmp_path / "out", 8)
        ref = raycast.render(synthetic["data"].astype(np.float64), scene["spacing"], raycast.load_scene(scene))
        assert np.abs(img - ref).max() <= bound(8, stats["max_sends_per_pixel"], "rgba32f"), a
