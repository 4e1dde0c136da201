#!/usr/bin/env bash
# Installs what dsh needs and is missing (Debian packages, then PyPI packages).
# Safe to rerun: it only installs what is not there. Runs as root or via sudo.
set -euo pipefail

APT_PACKAGES=(cmake ninja-build g++ pkg-config python3 python3-pip libglm-dev catch2 librapidcheck-dev
              nlohmann-json3-dev libcli11-dev libgmp-dev libopenmpi-dev openmpi-bin libsimgrid-dev
              libzip-dev libnifti2-dev libpng-dev zlib1g-dev
              clang-14 libclang-rt-14-dev chromium chromium-driver)
# import name:PyPI name
PY_MODULES=(pytest:pytest numpy:numpy PIL:pillow nibabel:nibabel matplotlib:matplotlib selenium:selenium jsonschema:jsonschema)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${APT_PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then missing+=("$p"); fi
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

PYTHON="$(command -v python3)"
for entry in "${PY_MODULES[@]}"; do
  module="${entry%%:*}" package="${entry##*:}"
  if ! "$PYTHON" -c "import $module" 2>/dev/null; then
    echo "setup: installing Python package $package for $PYTHON"
    "$PYTHON" -m pip install --quiet --root-user-action=ignore "$package" 2>/dev/null ||
      "$PYTHON" -m pip install --quiet --root-user-action=ignore --break-system-packages "$package"
  fi
done
