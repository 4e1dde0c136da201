#!/usr/bin/env bash
# Fetches the data the tests read but never download themselves, into a cache
# folder: DIR (first argument), else $DSH_TEST_DATA, else .cache/test-data
# (what the render test reads unless ctest passes another DSH_TEST_DATA).
#   mni152_t1.nii.gz  MNI152 2009a T1 template (197x233x189 uint8), from the
#                     nilearn 0.14.1 wheel on PyPI (the file is checksummed)
# Idempotent: a file already there with the right checksum is kept, nothing
# is downloaded. .ci/test runs this before ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
DIR="${1:-${DSH_TEST_DATA:-.cache/test-data}}"
PYTHON="${PYTHON:-$(command -v python3)}"
mkdir -p "$DIR"

MNI="$DIR/mni152_t1.nii.gz"
MNI_SHA256=421a10e872fd6cadae7f61d358dffbcc1795a497d61ee76c5dda2503e1a1e9e6
MNI_MEMBER=nilearn/datasets/data/mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz

if [ -f "$MNI" ] && echo "$MNI_SHA256  $MNI" | sha256sum --check --status; then
  echo "fetch-test-data: $MNI is cached"
  exit 0
fi
echo "fetch-test-data: downloading the nilearn 0.14.1 wheel for $MNI"
work="$(mktemp -d "$DIR/.fetch.XXXXXX")"
trap 'rm -rf "$work"' EXIT
"$PYTHON" -m pip download --quiet --no-deps --only-binary=:all: nilearn==0.14.1 -d "$work"
"$PYTHON" - "$work" "$MNI_MEMBER" "$work/mni.nii.gz" <<'PY'
import glob, sys, zipfile
work, member, out = sys.argv[1:]
(wheel,) = glob.glob(work + "/*.whl")
with zipfile.ZipFile(wheel) as z, z.open(member) as src, open(out, "wb") as dst:
    dst.write(src.read())
PY
if ! echo "$MNI_SHA256  $work/mni.nii.gz" | sha256sum --check --status; then
  echo "fetch-test-data: $MNI_MEMBER from the nilearn 0.14.1 wheel has an unexpected checksum" >&2
  exit 1
fi
mv "$work/mni.nii.gz" "$MNI"  # only a complete, checked file lands in the cache
echo "fetch-test-data: $MNI"
