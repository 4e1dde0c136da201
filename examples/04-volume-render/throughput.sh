#!/usr/bin/env bash
# Rendering throughput of dsh-render on the 269x512x512 whole-body CT in
# ../shared/data at 512x512: one rank, one and two threads, with and without
# empty-space skipping (ESS) and early ray termination (ERT, 0.99).
# Prints grid samples (taken + skipped) and rays per second per thread.
#   examples/04-volume-render/throughput.sh [CT.npz]
set -euo pipefail
cd "$(dirname "$0")/../.."
CT=${1:-../shared/data/ct_whole_body_269x512x512_int16.npz}
[ -f "$CT" ] || { echo "throughput: $CT is missing (the whole-body CT lives in ../shared/data)"; exit 2; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
mkdir -p out/throughput
cat > out/throughput/scene.json <<'JSON'
{"image": [512, 512], "camera": {"projection": "orthographic", "azimuth": 30, "elevation": 10, "zoom": 1.0},
 "transfer_function": {"range": [-1024, 3071], "points": [[0, 0, 0, 0, 0], [0.22, 0.8, 0.5, 0.4, 0.0],
   [0.26, 0.9, 0.6, 0.5, 0.015], [0.33, 1.0, 0.95, 0.85, 0.25], [1, 1, 1, 1, 0.9]]},
 "step": 1.0, "background": [0, 0, 0], "spacing": {"x": 0.9765625, "y": 0.9765625, "z": 2.5}}
JSON
printf "| threads | ESS | ERT | render s | taken samples | skipped samples | samples/s/thread | rays/s/thread |\n|---|---|---|---|---|---|---|---|\n"
for threads in 1 2; do
  for opts in "" "--no-skip" "--early-termination 0.99" "--no-skip --early-termination 0.99"; do
    mpiexec --bind-to none -n 1 build/bin/dsh-render --volume "$CT" --scene out/throughput/scene.json --out out/throughput/run \
      --threads "$threads" --orbit 3 $opts > /dev/null
    python3 - "$threads" "$opts" <<'PY'
import json, sys
s = json.load(open("out/throughput/run/stats.json"))
t, o = sys.argv[1], sys.argv[2]
print("| %s | %s | %s | %.3f | %d | %d | %.3g | %.3g |" % (t, "off" if "--no-skip" in o else "on",
      "0.99" if "early" in o else "off", s["render_seconds_mean"], s["samples"] / s["views"],
      s["skipped_samples"] / s["views"], s["samples_per_second_per_thread"], s["rays_per_second_per_thread"]))
PY
  done
done
