#!/usr/bin/env bash
# Installs the system packages embrace needs to build and test, when they are missing:
# Embree (headers + library), libclang for bindgen, pkg-config, and a TTF font for chart labels;
# then Intel Open Image Denoise for the cargo feature `denoise` (scripts/oidn.sh, which never fails);
# then the Python module's virtual environment, target/python-venv (python3-venv and python3-pip
# when missing; maturin, numpy, pytest, and matplotlib for the example when PyPI has it).
set -euo pipefail
packages=(libembree-dev libclang-dev pkg-config fonts-dejavu-core)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install a current Rust toolchain (https://rustup.rs) and re-run" >&2
  exit 1
fi
"$(dirname "$0")/oidn.sh"

# The Python module's build and test tools (`make python`, docs/guide/python.md).
venv="$(cd "$(dirname "$0")/.." && pwd)/target/python-venv"
if ! python3 -c "import venv, ensurepip" >/dev/null 2>&1; then
  echo "setup: installing python3-venv python3-pip"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq python3-venv python3-pip
fi
if ! "$venv/bin/python" -c "import numpy, pytest" >/dev/null 2>&1 || ! [ -x "$venv/bin/maturin" ]; then
  echo "setup: making $venv (maturin, numpy, pytest)"
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q --disable-pip-version-check "maturin>=1.5,<2" numpy pytest
  "$venv/bin/pip" install -q --disable-pip-version-check matplotlib \
    || echo "setup: matplotlib did not install; only examples/python needs it" >&2
fi
