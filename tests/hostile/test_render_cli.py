"""dsh-render on hostile scenes, volumes and options (issue 10): image sizes
past int, sample steps that overflow or never end, duplicate keys, 1e400,
JSON nested 100k deep, wrong types, .npy headers that claim more than the
file holds or name complex/bool dtypes or impossible shapes, NIfTI files
that niftilib cannot read, --orbit 0 and malformed grids; then generated
scenes and volumes. Each run ends in a result or one "dsh-render: error: ..."
line, never a signal, a hang, niftilib's messages or gigabytes of memory.
See hostile_cli.py for the seeds and the soak.
"""
import gzip
import json
import os
import random
import struct
import zipfile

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
    ('{"camera": ' + '{"a": ' * 100000 + "1" + "}" * 100000 + "}", ["nested deeper than 64 levels", "(at camera.a.a"]),
])
def test_render_bad_scene_text(volume, tmp_path, text, words):
    expect_error(render(volume / "v.npy", write(tmp_path / "s.json", text), tmp_path / "out", n=2), "dsh-render", *words)


def npy_bytes(descr, shape, data=b"", fortran=False, version=1, header_extra=""):
    header = "{'descr': %s, 'fortran_order': %s, 'shape': %s, %s}" % (
        descr if descr.startswith("[") else repr(descr), fortran, shape, header_extra)
    pad = 64 - (10 + len(header) + 1) % 64 if version == 1 else 64 - (12 + len(header) + 1) % 64
    header += " " * (pad % 64) + "\n"
    size = struct.pack("<H", len(header)) if version == 1 else struct.pack("<I", len(header))
    return b"\x93NUMPY" + bytes([version, 0]) + size + header.encode("latin1") + data


@needs_render
@pytest.mark.parametrize("name,content,words", [
    # Before: 3.9 GB allocated per rank, then "truncated data" (or bad_alloc under a limit).
    ("claim.npy", npy_bytes("<f4", "(1000, 1000, 1000)", b"\0" * 128), ["truncated data", "4000000000 bytes", "only 128"]),
    # Before: "no dtype".
    ("complex.npy", npy_bytes("<c8", "(4, 4, 4)", b"\0" * 512), ["unsupported dtype complex64 ('<c8')"]),
    ("bool.npy", npy_bytes("|b1", "(4, 4, 4)", b"\0" * 64), ["unsupported dtype bool ('|b1')"]),
    # Before: "stoll".
    ("shape.npy", npy_bytes("<f4", "(99999999999999999999, 4, 4)", b"\0" * 64), ["shape (99999999999999999999, 4, 4) is too large"]),
    ("product.npy", npy_bytes("<f8", "(4294967296, 4294967296, 4)", b"\0" * 64), ["is too large"]),
])
def test_render_bad_npy(volume, tmp_path, name, content, words):
    (tmp_path / name).write_bytes(content)
    r = render(tmp_path / name, volume / "good.json", tmp_path / "out", n=2, memory=GIB)
    expect_error(r, "dsh-render", "volume = ", *words)


@needs_render
def test_render_bad_npz_claims_no_memory(volume, tmp_path):
    with zipfile.ZipFile(tmp_path / "v.npz", "w") as z:
        z.writestr("volume.npy", npy_bytes("<f4", "(1000, 1000, 1000)", b"\0" * 128))
    r = render(tmp_path / "v.npz", volume / "good.json", tmp_path / "out", n=2, memory=GIB)
    expect_error(r, "dsh-render", "truncated data", "4000000000 bytes")


@needs_render
@pytest.mark.parametrize("name", ["claims.nii", "claims.nii.gz"])
def test_render_bad_nifti_claims_no_memory(volume, tmp_path, name):
    # Found by fuzz_nifti (tests/fuzz): a header claiming 1000^3 float voxels
    # over 128 bytes of data. Before: niftilib's loader allocated the 4 GB the
    # header claims before reading (under this 1 GiB limit: "cannot read as
    # NIfTI"; the fuzzer's: an out-of-memory crash).
    nib = pytest.importorskip("nibabel")
    hdr = nib.Nifti1Header()
    hdr.set_data_shape((1000, 1000, 1000))
    hdr.set_data_dtype(np.float32)
    hdr["vox_offset"] = 352
    content = hdr.binaryblock + b"\0" * 4 + b"\0" * 128
    (tmp_path / name).write_bytes(gzip.compress(content) if name.endswith(".gz") else content)
    r = render(tmp_path / name, volume / "good.json", tmp_path / "out", n=2, memory=GIB)
    expect_error(r, "dsh-render", "truncated data", "1000 x 1000 x 1000 voxels of 4 bytes")


@needs_render
@pytest.mark.parametrize("name,content", [("missing.nii.gz", None), ("trunc.nii.gz", b"\x1f\x8b\x08\x00garbage"),
                                          ("short.nii", b"\0" * 100)])
def test_render_nifti_errors_are_one_line(volume, tmp_path, name, content):
    # Before: niftilib's "** ERROR (nifti_image_read): ..." on every rank, then dsh-render's line.
    if content is not None:
        (tmp_path / name).write_bytes(content)
    r = render(tmp_path / name, volume / "good.json", tmp_path / "out", n=2)
    expect_error(r, "dsh-render", "volume = ")
    assert not [l for l in r.stderr.splitlines() if "nifti" in l.lower() and not l.startswith("dsh-render:")], r.stderr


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


DTYPES = ["<f4", "<f8", "|u1", "|i1", "<i2", "<u2", "<i4", "<u4", "<c8", "<c16", "|b1", ">f4", "<f2", "<i8", "|O",
          "<U4", "|S3", "<M8[s]", "[('a', '<f4')]", "=f4", "f4", "<q", "<f99999999999999999999"]


@needs_render
@pytest.mark.parametrize("case", range(16 * SOAK))
def test_render_generated_volumes(tmp_path, volume, case):
    rng = random.Random(SEED * 1000 + 900 + case)
    descr = rng.choice(DTYPES)
    shape = tuple(rng.choice([0, 1, 2, 3, 5, rng.randint(2, 9), 2 ** 31, 2 ** 62, 10 ** 20]) for _ in range(3))
    if rng.random() < 0.5:
        shape = tuple(rng.randint(2, 9) for _ in range(3))
    shape_text = rng.choice([repr(shape), repr(shape[:2]), repr(shape + (2,)), "(%d, %d, %d,)" % shape, "()"])
    count = shape[0] * shape[1] * shape[2] if all(s < 64 for s in shape) else 16
    itemsize = {"<f8": 8, "<c8": 8, "<c16": 16, "<i8": 8, "<q": 8, "<u2": 2, "<i2": 2, "<f2": 2}.get(descr, 4)
    data = bytes(rng.randrange(256) for _ in range(count * itemsize))
    if rng.random() < 0.3:
        data = data[:rng.randint(0, len(data))]
    content = npy_bytes(descr, shape_text, data, fortran=rng.random() < 0.1, version=rng.choice([1, 1, 2, 3]))
    if rng.random() < 0.15:  # a corrupt header length or magic
        pos = rng.randrange(min(len(content), 12))
        content = content[:pos] + bytes([rng.randrange(256)]) + content[pos + 1:]
    if rng.random() < 0.1:
        content = content[:rng.randint(0, len(content))]
    (tmp_path / "v.npy").write_bytes(content)
    r = render(tmp_path / "v.npy", volume / "good.json", tmp_path / "out", n=1 + case % 2, memory=GIB)
    expect_clean_exit(r, "dsh-render")
