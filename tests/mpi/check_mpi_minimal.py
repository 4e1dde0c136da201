#!/usr/bin/env python3
"""Runs examples/03-mpi-minimal (dsh-mpi-minimal) at n = 3 in a fresh folder
and checks composite.ppm: every pixel against a front-to-back composite in
double of the three squares it draws (rounded to nearest), so the example's
padded frame buffer and bounding-rect view are shown to give the right image.
usage: check_mpi_minimal.py MPIEXEC DSH_MPI_MINIMAL"""
import pathlib
import subprocess
import sys
import tempfile

import numpy as np


def expected(n: int, width: int = 256, height: int = 256) -> np.ndarray:
    rgb = np.ones((height, width, 3))  # the white background, behind everything
    for rank in reversed(range(n)):  # back to front: rank 0 is in front
        x0, y0 = 20 + 160 * rank // n, 30 + 120 * rank // n
        colour = np.array([rank % 3 == 0, rank % 3 == 1, rank % 3 == 2], float) * 0.6
        square = rgb[y0:y0 + 100, x0:x0 + 100]
        square[...] = colour + (1 - 0.6) * square
    return np.floor(rgb * 255 + 0.5).astype(np.uint8)


def main(mpiexec: str, program: str, n: int = 3) -> None:
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run([mpiexec, "-n", str(n), program], cwd=d, capture_output=True, text=True, timeout=300)
        print(r.stdout, r.stderr, sep="")
        assert r.returncode == 0, r.returncode
        data = pathlib.Path(d, "composite.ppm").read_bytes()
    header = b"P6 256 256 255\n"
    assert data.startswith(header), data[:20]
    image = np.frombuffer(data[len(header):], np.uint8).reshape(256, 256, 3)
    want = expected(n)
    wrong = np.argwhere(np.abs(image.astype(int) - want).max(axis=2) > 0)
    assert len(wrong) == 0, f"{len(wrong)} pixels differ, first (y, x) {tuple(wrong[0])}: {image[tuple(wrong[0])]} vs {want[tuple(wrong[0])]}"
    print(f"check_mpi_minimal: all {256 * 256} pixels of composite.ppm as expected at n = {n}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
