"""Tests of the NumPy oracle on cases with known answers."""
import math
import os
import sys
import time

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import compare  # noqa: E402
import raycast  # noqa: E402

ONE = {"x": 1.0, "y": 1.0, "z": 1.0}


def scene(w=16, h=16, step=1.0, a=0.1, **camera):
    cam = {"projection": "orthographic", "azimuth": 0.0, "elevation": 0.0, "zoom": 1.0}
    cam.update(camera)
    return raycast.load_scene({
        "image": [w, h], "camera": cam, "step": step,
        "transfer_function": {"range": [0.0, 1.0], "points": [[0.0, 1.0, 0.5, 0.25, a], [1.0, 1.0, 0.5, 0.25, a]]},
    })


def test_empty_volume_is_blank():
    s = raycast.load_scene({
        "image": [12, 10], "camera": {"projection": "perspective", "fov": 40}, "step": 0.5,
        "transfer_function": {"range": [0, 1], "points": [[0.0, 1, 1, 1, 0.0], [0.5, 1, 1, 1, 0.0], [1.0, 1, 1, 1, 1.0]]}})
    img = raycast.render(np.zeros((9, 8, 7)), ONE, s)
    assert img.shape == (10, 12, 4)
    assert np.all(img == 0)


def test_constant_box_opacity_is_one_minus_power_of_k():
    # Looking along +y through a constant box: ray (x, z) meets the samples
    # y = t_0 + k * step with 0 <= y <= ny - 1, so its opacity is 1 - (1 - a')^k.
    ny, a, step = 11, 0.1, 1.0
    img = raycast.render(np.full((6, ny, 6), 0.5), ONE, scene(w=32, h=32, step=step, a=a, zoom=1.5))
    alpha = img[..., 3]
    hit = alpha > 0
    assert hit.sum() > 20
    k = ny  # orthographic along y from outside: t_0 on the y = 0 face, samples y = 0, 1, ..., 10
    want = 1 - (1 - a) ** k
    assert np.allclose(alpha[hit], want, rtol=0, atol=1e-12)
    # Colour is premultiplied: r = 1 * alpha, g = 0.5 * alpha.
    assert np.allclose(img[..., 0][hit], alpha[hit], atol=1e-12)
    assert np.allclose(img[..., 1][hit], 0.5 * alpha[hit], atol=1e-12)


def test_opacity_correction_makes_the_step_irrelevant_for_a_constant_box():
    # Opacity per unit length is fixed: halving the step doubles the samples and corrects a.
    vol = np.full((5, 17, 5), 0.5)
    full = raycast.render(vol, ONE, scene(w=8, h=8, step=1.0, a=0.05, zoom=1.4))[..., 3]
    half = raycast.render(vol, ONE, scene(w=8, h=8, step=0.5, a=0.05, zoom=1.4))[..., 3]
    hit = full > 0
    # 17 samples at step 1 (16 unit steps + 1) vs 33 at step 0.5: 1-(1-a)^17 vs 1-(1-a)^(33/2).
    assert np.allclose(full[hit], 1 - 0.95 ** 17, atol=1e-12)
    assert np.allclose(half[hit], 1 - 0.95 ** 16.5, atol=1e-12)


def test_trilinear_is_exact_on_linear_fields():
    vol = np.fromfunction(lambda z, y, x: 0.5 * x + 2 * y - z + 3, (4, 5, 6))
    u = np.array([[0.0, 0.0, 0.0], [5.0, 4.0, 3.0], [1.25, 2.5, 0.75], [4.999, 0.001, 2.5]])
    want = 0.5 * u[:, 0] + 2 * u[:, 1] - u[:, 2] + 3
    assert np.allclose(raycast.trilinear(vol, u), want, atol=1e-12)


def test_nan_volume_is_an_error(tmp_path):
    vol = np.zeros((4, 4, 4), dtype=np.float32)
    vol[1, 2, 3] = np.nan
    np.save(tmp_path / "v.npy", vol)
    with pytest.raises(raycast.SceneError, match=r"voxel \(z=1, y=2, x=3\) is nan"):
        raycast.load_volume(str(tmp_path / "v.npy"))


def test_bad_scenes_are_errors():
    with pytest.raises(raycast.SceneError, match="missing 'camera'"):
        raycast.load_scene({"image": [4, 4], "transfer_function": {"range": [0, 1], "points": [[0, 0, 0, 0, 0]]}})
    with pytest.raises(raycast.SceneError, match="ascending"):
        raycast.load_scene({"image": [4, 4], "camera": {}, "transfer_function": {"range": [0, 1], "points": [[1, 0, 0, 0, 0], [0, 0, 0, 0, 0]]}})


def test_formats_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    vol = rng.integers(0, 200, size=(5, 6, 7)).astype(np.int16)
    np.save(tmp_path / "v.npy", vol)
    np.savez_compressed(tmp_path / "v.npz", volume=vol)
    nib = pytest.importorskip("nibabel")
    nib.save(nib.Nifti1Image(np.transpose(vol, (2, 1, 0)), np.diag([0.5, 0.75, 2.0, 1.0])), str(tmp_path / "v.nii.gz"))
    for name in ("v.npy", "v.npz", "v.nii.gz"):
        got, spacing = raycast.load_volume(str(tmp_path / name))
        assert np.array_equal(got, vol.astype(np.float64)), name
    assert raycast.load_volume(str(tmp_path / "v.nii.gz"))[1] == {"x": 0.5, "y": 0.75, "z": 2.0}


def test_compare_reports_errors_psnr_and_8bit_differences():
    a = np.zeros((4, 4, 4))
    b = a.copy()
    b[1, 2] = [0.5, 0.5, 0.5, 0.5]
    r = compare.compare(a, b)
    assert r["max_abs_error"] == 0.5
    assert r["pixels_8bit_differ"] == 1 and r["max_8bit_difference"] == 128
    assert math.isclose(r["rmse"], math.sqrt(4 * 0.25 / 64))
    assert compare.compare(a, a)["psnr_db"] == float("inf")


def test_256_squared_of_128_cubed_renders():
    # The README quotes the time this takes (printed here with -s); no timed assertion.
    rng = np.random.default_rng(3)
    vol = rng.random((128, 128, 128))
    s = raycast.load_scene({
        "image": [256, 256], "camera": {"azimuth": 30, "elevation": 20}, "step": 0.5,
        "transfer_function": {"range": [0, 1], "points": [[0, 0, 0, 0, 0], [0.6, 1, 0.5, 0.2, 0.0], [1.0, 1, 1, 1, 0.2]]}})
    start = time.perf_counter()
    img = raycast.render(vol, ONE, s)
    seconds = time.perf_counter() - start
    print("256x256 of 128^3: %.1f s" % seconds)
    assert img.shape == (256, 256, 4) and img[..., 3].max() > 0.5


# --- isosurfaces: first hits against analytic surfaces ----------------------------
def iso_scene(w, h, step, **camera):
    s = scene(w, h, step, **camera)
    s["isosurface"] = {"colour": [1.0, 0.5, 0.25]}
    return s


def depth_to_t(img, vol_shape, spacing, s):
    """The ray distance t of each pixel's depth (raycast.render_isosurface's mapping inverted)."""
    nz, ny, nx = vol_shape
    e = [(nx - 1) * spacing["x"], (ny - 1) * spacing["y"], (nz - 1) * spacing["z"]]
    r = 0.5 * math.sqrt(sum(v * v for v in e))
    cam = raycast.orbit_camera([0, 0, 0], e, s["image"][0], s["image"][1], s["camera"])
    c = [0.5 * v for v in e]
    dist = math.sqrt(sum((c[i] - cam["eye"][i]) ** 2 for i in range(3)))
    return img[..., 3] * (2 * r) + (dist - r), cam


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_isosurface_of_a_sphere_is_hit_within_one_step(projection):
    # f = R - |p - c| (a distance field), iso 0: the sphere of radius R. The
    # first sample at or inside it lies within one step behind the exact
    # ray-sphere intersection (plus the trilinear field's departure from the
    # sphere, < 0.05 voxel at R = 9).
    n, R, step = 25, 9.0, 0.5
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    c = (n - 1) / 2
    vol = R - np.sqrt((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2)
    s = iso_scene(40, 40, step, projection=projection, azimuth=25.0, elevation=15.0, zoom=1.2)
    img = raycast.render_isosurface(vol, ONE, s, 0.0)
    t, cam = depth_to_t(img, vol.shape, ONE, s)
    o, d = raycast.camera_rays(cam, 40, 40)
    oc = o - c
    b = np.sum(oc * d, axis=1)
    disc = b * b - (np.sum(oc * oc, axis=1) - R * R)
    hit = (disc > 0).reshape(40, 40)
    t_exact = (-b - np.sqrt(np.maximum(disc, 0))).reshape(40, 40)
    drawn = img[..., 3] < 1
    # Rays that graze the sphere may miss every sample inside it; all others hit.
    deep = (disc > 1.0).reshape(40, 40)
    assert drawn[deep].all() and not drawn[~hit].any()
    # Away from grazing rays (where a small departure of the field moves the
    # hit far along the ray) the depth is exact to within one step.
    facing = drawn & (disc > (0.5 * R) ** 2).reshape(40, 40)
    assert facing.sum() > 100
    err = t[facing] - t_exact[facing]
    assert err.min() >= -0.05 and err.max() <= step + 0.05, (err.min(), err.max())
    assert np.all(img[~drawn] == [0, 0, 0, 1])


def test_isosurface_lambert_shading_of_a_plane():
    # f = x (a plane facing -x), viewed head on from -x (azimuth -90): N . L = 1
    # everywhere, so colour = isosurface.colour exactly; tilted by 60 degrees
    # of elevation, |N . L| = cos 60 = 1/2 and colour x (0.2 + 0.8 / 2).
    n = 17
    vol = np.broadcast_to(np.arange(n, dtype=np.float64)[None, None, :], (n, n, n)).copy()
    for elevation, shade in ((0.0, 1.0), (60.0, 0.6)):
        s = iso_scene(24, 24, 0.5, azimuth=-90.0, elevation=elevation, zoom=2.0)
        img = raycast.render_isosurface(vol, ONE, s, 8.0)
        drawn = img[..., 3] < 1
        assert drawn.mean() > 0.5
        np.testing.assert_allclose(img[drawn][:, :3], np.broadcast_to(np.array([1.0, 0.5, 0.25]) * shade, (int(drawn.sum()), 3)),
                                   rtol=1e-12)
