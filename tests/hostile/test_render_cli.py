"""dsh-render on hostile scenes and options (issue 10): image sizes past
int, sample steps that overflow or never end, duplicate keys, 1e400, JSON
nested 100k deep, wrong types, --orbit 0 and malformed grids; then
generated scenes. Each run ends in a result or one "dsh-render: error: ..."
line, never a signal or a hang. See hostile_cli.py for the seeds and the soak.
"""
import json
import os
import random

import numpy as np
import pytest

from hostile_cli import DSH_RENDER, GIB, SEED, SOAK, expect_clean_exit, expect_error, hostile_text, render, write

needs_render = pytest.mark.skipif(not os.path.exists(DSH_RENDER), reason="dsh-render not built")


GOOD_SCENE = {"image": [16, 12], "camera": {"projection": "orthographic", "azimuth": 30, "elevation": 20, "zoom": 1.0},
              "transfer_function": {"range": [0, 30], "points": [[0, 0, 0, 0, 0], [1, 1, 1, 1, 0.5]]},
              "step": 0.5, "background": [0.1, 0.1, 0.1]}


@pytest.fixture(scope="module")
def volume(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile-volume")
    z, y, x = np.mgrid[0:12, 0:10, 0:8].astype(np.float32)
    np.save(d / "v.npy", x + y + z)
    write(d / "good.json", GOOD_SCENE)
    return d


def scene_with(**changes):
    s = json.loads(json.dumps(GOOD_SCENE))
    s.update(changes)
    return s


@needs_render
@pytest.mark.parametrize("changes,words", [
    # Before: wrapped to 64 and rendered.
    ({"image": [2 ** 32 + 64, 12]}, ["image = [4294967360,12]", "integers from 1 to 2147483647"]),
    # Before: an empty image with exit 0 (undefined double -> int64 conversion).
    ({"step": 1e-300}, ["step = 1e-300", "at most 1048576 samples per ray"]),
    ({"spacing": {"x": 1e-300, "y": 1, "z": 1}}, ["step = 0.5", "smallest voxel spacing 1e-300", "at most 1048576 samples per ray"]),
    # Before: minutes of rendering.
    ({"step": 1e-6}, ["step = 1e-06", "at most 1048576 samples per ray"]),
    ({"spacing": {"x": 1e308, "y": 1e308, "z": 1e308}}, ["step = 0.5", "samples per ray"]),
    ({"spacing": [1, 1, 1]}, ["spacing = [1,1,1]", "expected {"]),
    # Before: "[json.exception.type_error.302] type must be string, but is number".
    ({"camera": {"projection": 5}}, ["camera.projection = 5", "orthographic"]),
    ({"background": ["a", 0, 0]}, ['background = ["a",0,0]', "numbers"]),
])
def test_render_bad_scenes(volume, tmp_path, changes, words):
    r = render(volume / "v.npy", write(tmp_path / "s.json", scene_with(**changes)), tmp_path / "out", timeout=60)
    expect_error(r, "dsh-render", *words)
    assert not (tmp_path / "out").exists()


@needs_render
@pytest.mark.parametrize("text,words", [
    (json.dumps(GOOD_SCENE)[:-1] + ', "step": 0.25}', ["s.json: step: duplicate key"]),
    # Before: "[json.exception.out_of_range.406] number overflow parsing '1e400'".
    (json.dumps(GOOD_SCENE).replace('"step": 0.5', '"step": 1e400'), ["number overflow parsing '1e400'", "in step"]),
    # Before: SIGSEGV.
    (json.dumps(GOOD_SCENE)[:-1] + ', "spacing": ' + "[" * 100000 + "]" * 100000 + "}", ["nested deeper than 64 levels"]),
    ('{"image": ' + "[" * 100000 + "]" * 100000 + "}", ["nested deeper than 64 levels"]),
])
def test_render_bad_scene_text(volume, tmp_path, text, words):
    expect_error(render(volume / "v.npy", write(tmp_path / "s.json", text), tmp_path / "out", n=2), "dsh-render", *words)


@needs_render
def test_render_options(volume, tmp_path):
    # Before: wrote a 0x0 image.npy and stats.json, then failed on the PNG.
    r = render(volume / "v.npy", volume / "good.json", tmp_path / "out", extra=["--orbit", "0"])
    expect_error(r, "dsh-render", "--orbit = 0", "at least 1 view")
    assert not (tmp_path / "out").exists()
    # Before: accepted (the trailing 'x' was ignored).
    expect_error(render(volume / "v.npy", volume / "good.json", tmp_path / "out", n=1, extra=["--grid", "1x1x1x"]),
                 "dsh-render", "--grid = 1x1x1x")
    expect_error(render(volume / "v.npy", volume / "good.json", tmp_path / "out", n=1, tiles="1x1x"),
                 "dsh-render", "--tiles = 1x1x")
    # Before: "--grid = 3x1x1: more blocks than voxel intervals", though no --grid was given.
    np.save(tmp_path / "v3.npy", np.ones((3, 3, 3), np.float32))
    line = expect_error(render(tmp_path / "v3.npy", volume / "good.json", tmp_path / "out", n=3), "dsh-render",
                        "ranks = 3", "3x3x3 voxel volume")
    assert "--grid" not in line


# --- generated scenes and volumes -----------------------------------------------------
@needs_render
@pytest.mark.parametrize("case", range(16 * SOAK))
def test_render_generated_scenes(volume, tmp_path, case):
    rng = random.Random(SEED * 1000 + 500 + case)
    base = scene_with(image=[rng.randint(1, 24), rng.randint(1, 24)])
    text = hostile_text(rng, base)
    # A hostile number in "image" that still parses as a huge valid size is an
    # allocation-failure case (issue 10 item 3, not checked here).
    try:
        img = json.loads(text).get("image") if text.strip().startswith("{") else None
    except (ValueError, AttributeError):
        img = None
    if isinstance(img, list) and any(isinstance(v, int) and 4096 < v <= 2 ** 31 - 1 for v in img):
        pytest.skip("huge valid image size")
    r = render(volume / "v.npy", write(tmp_path / "s.json", text), tmp_path / "out", n=1 + case % 2, timeout=120)
    expect_clean_exit(r, "dsh-render")
