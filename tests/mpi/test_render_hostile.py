"""dsh-render under hostile conditions (issue 10), at 3 real ranks.

* --tiles auto --cost-model: the tiling comes from the given model, not from
  timings, so two identical runs choose the same tiling and write the same
  image, bit for bit; a malformed model is one clear error.
* A rank that cannot allocate its partial image (rank 1 under `ulimit -v`,
  through mpiexec's MPMD syntax) makes every rank stop with the same error
  instead of leaving the others waiting in the compositor.
Environment: DSH_RENDER (binary), MPIEXEC.
"""
import json
import os
import subprocess

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DSH_RENDER = os.environ.get("DSH_RENDER", os.path.join(ROOT, "build", "bin", "dsh-render"))
MPIEXEC = os.environ.get("MPIEXEC", "mpiexec")
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
MODEL = "2e-06,1e-10,2e-09,1e-07"


def scene(path, width, height, zoom=1.2, azimuth=30, elevation=20):
    json.dump({"image": [width, height],
               "camera": {"projection": "orthographic", "azimuth": azimuth, "elevation": elevation, "zoom": zoom},
               "transfer_function": {"range": [0, 40], "points": [[0, 0, 0, 0, 0], [0.5, 1, 0.5, 0.2, 0.2],
                                                                  [1, 1, 1, 1, 0.6]]},
               "step": 0.5, "background": [0.1, 0.1, 0.1]}, open(path, "w"))
    return path


@pytest.fixture(scope="module")
def volume(tmp_path_factory):
    d = tmp_path_factory.mktemp("hostile-render")
    z, y, x = np.mgrid[0:24, 20:0:-1, 0:18].astype(np.float32)
    np.save(d / "vol.npy", (x + y + z).astype(np.float32))
    return d


def run(args, timeout=120):
    return subprocess.run([MPIEXEC, *args], capture_output=True, text=True, env=ENV, timeout=timeout)


def test_cost_model_makes_auto_tiles_reproducible(volume):
    sc = scene(volume / "scene.json", 96, 80)
    runs = []
    for k in range(2):
        out = volume / f"auto{k}"
        r = run(["-n", "3", DSH_RENDER, "--volume", str(volume / "vol.npy"), "--scene", str(sc), "--tiles", "auto",
                 "--cost-model", MODEL, "--out", str(out)])
        assert r.returncode == 0, r.stderr
        stats = json.load(open(out / "stats.json"))
        runs.append(([frame["tiles"] for frame in stats["compositing"]], (out / "image.npy").read_bytes()))
    assert runs[0][0] == runs[1][0], "the two runs chose different tilings"
    assert runs[0][1] == runs[1][1], "the two runs wrote different images"


@pytest.mark.parametrize("model, words", [("1e-6,2", "expected 4 numbers separated by ','"),
                                          ("1e-6,x,0,0", "expected 4 numbers separated by ','"),
                                          ("1e-6,-1,0,0", "options.cost_model = -1: every parameter must be finite")])
def test_bad_cost_model_is_one_error(volume, model, words):
    sc = scene(volume / "scene.json", 32, 24)
    r = run(["-n", "3", DSH_RENDER, "--volume", str(volume / "vol.npy"), "--scene", str(sc), "--tiles", "auto",
             "--cost-model", model, "--out", str(volume / "bad")])
    assert r.returncode == 2
    lines = [line for line in r.stderr.splitlines() if "dsh-render: error" in line]
    assert len(lines) == 1 and words in lines[0], r.stderr


def test_cost_model_needs_auto_tiles(volume):
    sc = scene(volume / "scene.json", 32, 24)
    r = run(["-n", "2", DSH_RENDER, "--volume", str(volume / "vol.npy"), "--scene", str(sc), "--tiles", "4x4",
             "--cost-model", MODEL, "--out", str(volume / "bad")])
    assert r.returncode == 2 and "--cost-model" in r.stderr and "applies only with --tiles auto" in r.stderr


def test_partial_image_out_of_memory_on_one_rank(volume):
    # Zoomed so that the middle block (rank 1) fills the 5000^2 screen: its
    # 400 MB partial image cannot be allocated in 300 MB of address space,
    # while ranks 0 and 2 see (almost) nothing of theirs and finish quickly.
    sc = scene(volume / "big.json", 5000, 5000, zoom=8, azimuth=0, elevation=0)
    args = ["--volume", str(volume / "vol.npy"), "--scene", str(sc), "--grid", "3x1x1", "--out", str(volume / "oom")]
    limited = ["sh", "-c", 'ulimit -v 300000 && exec "$@"', "sh", DSH_RENDER, *args]
    r = run(["-n", "1", DSH_RENDER, *args, ":", "-n", "1", *limited, ":", "-n", "1", DSH_RENDER, *args], timeout=100)
    assert r.returncode != 0
    assert "dsh-render: error: rank 1: partial image: out of memory" in r.stderr, r.stderr
    assert not (volume / "oom" / "image.npy").exists()
