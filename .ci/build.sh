#!/usr/bin/env bash
# Configures and builds dsh (Release) into build/; tools land in build/bin.
# With arguments, builds only those targets (e.g. .ci/build.sh dsh-render dsh-plan).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DDSH_BUILD_TESTS=ON -DDSH_BUILD_EXAMPLES=ON \
      -DPython3_EXECUTABLE="$(command -v python3)" > build.configure.log 2>&1 || { cat build.configure.log; exit 1; }
cmake --build build ${1:+--target "$@"}
