"""What the render tests share: the programs, the environment and the test data."""
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "reference"))

DSH_RENDER = os.environ.get("DSH_RENDER", os.path.join(ROOT, "build", "bin", "dsh-render"))
MPIEXEC = os.environ.get("MPIEXEC", "mpiexec")
DATA = os.environ.get("DSH_TEST_DATA", os.path.join(ROOT, ".cache", "test-data"))
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
METHODS = ["dsh-rf", "dsh-sf", "bswap", "radixk", "direct", "tree"]
RANKS = [1, 2, 3, 4, 8]


def mni_path():
    """The MNI152 2009a T1 template (197x233x189 uint8), from the nilearn 0.14.1 wheel on PyPI,
    fetched beforehand by .ci/fetch-test-data.sh: a missing file fails the test (never downloaded here)."""
    path = os.path.join(DATA, "mni152_t1.nii.gz")
    if not os.path.exists(path):
        pytest.fail("%s is missing; this test never downloads. Fetch it first with\n    %s %s\n"
                    "(.ci/test does this before ctest)" % (path, os.path.join(ROOT, ".ci", "fetch-test-data.sh"), DATA),
                    pytrace=False)
    return path


def synthetic_volume():
    """A 40 x 36 x 32 float32 volume: a Gaussian blob plus a ripple."""
    import numpy as np

    z, y, x = np.mgrid[0:40, 0:36, 0:32].astype(np.float64)
    vol = np.exp(-(((x - 15) / 9) ** 2 + ((y - 18) / 10) ** 2 + ((z - 20) / 12) ** 2)) * 100 + 20 * np.sin(x / 3) * np.cos(y / 4)
    return vol.astype(np.float32)
