#!/usr/bin/env bash
# run.sh BUILD_DIR SECONDS [TARGET...] — builds dsh's libFuzzer targets with
# Clang in BUILD_DIR, writes their seeds (make_seeds, make_seeds.py) into
# BUILD_DIR/corpus/<target> (kept between runs, so a rerun goes on from what
# the last one found) and runs each target for SECONDS. Prints one line per
# target (executions, coverage, corpus); exits 1 if any target found a crash,
# a sanitizer report, a leak, an out-of-memory or a timeout, whose input is
# then in BUILD_DIR/findings/ (reproduce: BUILD_DIR/fuzz_<target> FILE).
# ctest runs it for a few seconds per target; .ci/fuzz is the longer soak.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="$1" seconds="$2"
shift 2
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(layout_json schedule_json scene_json npy npz nifti wire)
cxx="${DSH_FUZZ_CXX:-clang++-14}"
command -v "$cxx" >/dev/null || { echo "run.sh: $cxx not found (.ci/setup.sh installs clang-14 and libclang-rt-14-dev)" >&2; exit 2; }
mkdir -p "$build"
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" > "$build/configure.log" 2>&1 ||
    { cat "$build/configure.log" >&2; exit 2; }
fi
cmake --build "$build" --target make_seeds "${targets[@]/#/fuzz_}"
mkdir -p "$build/corpus" "$build/findings" "$build/logs"
"$build/make_seeds" "$build/corpus" > /dev/null
python3 "$here/make_seeds.py" "$build/corpus" > /dev/null
failed=0
for t in "${targets[@]}"; do
  mkdir -p "$build/corpus/$t"
  log="$build/logs/$t.log"
  # -timeout: one input taking 10 s is a finding (a hang); -malloc_limit_mb:
  # so is one allocation past 1 GiB (inputs here are at most a few KiB).
  if "$build/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=1024 \
      -print_final_stats=1 -artifact_prefix="$build/findings/$t-" "$build/corpus/$t" > "$log" 2>&1; then
    status=clean
  else
    status="FOUND SOMETHING (input in $build/findings/, log $log)"
    failed=1
  fi
  runs=$(grep -o '^stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]* ft: [0-9]* corp: [0-9]*/[0-9a-zA-Z]*' "$log" | tail -1 || echo "")
  printf 'fuzz_%-14s %9s executions in %ss, %s: %s\n' "$t" "$runs" "$seconds" "${cov:-no coverage line}" "$status"
  if [ "$status" != clean ]; then grep -v '^\*\* ERROR\|^++ WARNING' "$log" | tail -40 >&2; fi
done
exit $failed
