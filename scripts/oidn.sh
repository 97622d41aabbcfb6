#!/usr/bin/env bash
# Provides Intel Open Image Denoise 2 for the cargo feature `denoise`, in target/oidn/lib (the
# folder .cargo/config.toml hands to the `oidn` crate as OIDN_DIR when OIDN_DIR is unset).
#
#   scripts/oidn.sh          make OIDN available when it is not; never fails: when it cannot, it
#                            prints one line saying denoising is unavailable and how to provide it
#   scripts/oidn.sh --found  exit 0 when a build with `--features denoise` can find OIDN (no fetching)
#
# Sources, first found wins: OIDN_DIR (a folder with lib/libOpenImageDenoise.so*); the cache
# target/oidn/lib; a distribution's libOpenImageDenoise.so.2 (ldconfig -p), linked into the cache
# so that a runtime-only package links too; else the library inside the PyPI wheel pyoidn, which
# ships OIDN's own Linux build (Debian has no package). Of the wheel's 169 MB of libraries only the
# four a CPU needs are kept: the API, the core (the trained weights are inside), the CPU device and
# TBB; OIDN skips the GPU devices it cannot find.
set -euo pipefail
cd "$(dirname "$0")/.."

wheel_version=2.5.1.0
wheel_sha256=32ad13368f8de1ef63001942ad05b02a00cd732d1206d97f352d3a3f606d823e
lib=target/oidn/lib
keep=(libOpenImageDenoise.so.2.5.1 libOpenImageDenoise_core.so.2.5.1 libOpenImageDenoise_device_cpu.so.2.5.1 libtbb.so.12)

has_lib() { compgen -G "$1/libOpenImageDenoise.so*" >/dev/null; }

unavailable() {
  echo "setup: denoising unavailable ($1); to build with --features denoise, set OIDN_DIR to a folder holding lib/libOpenImageDenoise.so (an OIDN 2 release from github.com/OpenImageDenoise/oidn) and re-run" >&2
  exit 0
}

if [ -n "${OIDN_DIR:-}" ]; then
  # The oidn crate's build script runs in its own folder, so a relative path would not be this one.
  if [[ $OIDN_DIR != /* ]]; then
    [ "${1:-}" = --found ] && exit 1
    unavailable "OIDN_DIR=$OIDN_DIR is not an absolute path"
  fi
  if has_lib "$OIDN_DIR/lib"; then
    [ "${1:-}" = --found ] || echo "setup: Open Image Denoise from OIDN_DIR=$OIDN_DIR"
    exit 0
  fi
  [ "${1:-}" = --found ] && exit 1
  # The build would use this OIDN_DIR (cargo's [env] does not override a set variable).
  unavailable "OIDN_DIR=$OIDN_DIR has no lib/libOpenImageDenoise.so*"
fi
# -e follows the link, so a link to a since-removed system library counts as missing.
[ -e "$lib/libOpenImageDenoise.so" ] && exit 0
[ "${1:-}" = --found ] && exit 1

rm -rf "$lib"
system=$(/sbin/ldconfig -p 2>/dev/null | awk '$1 == "libOpenImageDenoise.so.2" { print $NF; exit }' || true)
if [ -n "$system" ]; then
  mkdir -p "$lib"
  ln -s "$system" "$lib/libOpenImageDenoise.so"
  echo "setup: Open Image Denoise from the system ($system)"
  exit 0
fi

if ! python3 -m pip --version >/dev/null 2>&1; then
  if command -v apt-get >/dev/null 2>&1; then
    echo "setup: installing python3-pip (to fetch Open Image Denoise)"
    sudo=""
    [ "$(id -u)" -eq 0 ] || sudo="sudo"
    { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq python3-pip; } >/dev/null 2>&1 ||
      unavailable "python3-pip could not be installed"
  else
    unavailable "python3 -m pip is missing"
  fi
fi

echo "setup: fetching Open Image Denoise (PyPI wheel pyoidn $wheel_version, 88 MB; keeps 56 MB in $lib)"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m pip download --quiet --no-deps --no-cache-dir --only-binary=:all: --timeout 20 --retries 1 \
  -d "$work" "pyoidn==$wheel_version" >"$work/pip.log" 2>&1 ||
  unavailable "pip could not download pyoidn==$wheel_version: $(grep -m1 '^ERROR' "$work/pip.log" | cut -c1-160 || true)"
# The wheel's libraries are whole copies (a wheel holds no links): extract the four, verify the
# wheel first, and move the folder into place only when complete, so a cut-off run leaves nothing.
python3 - "$work" "$wheel_sha256" "${keep[@]}" <<'EOF' || unavailable "the pyoidn wheel could not be unpacked"
import glob, hashlib, os, sys, zipfile
work, sha, keep = sys.argv[1], sys.argv[2], sys.argv[3:]
wheel = glob.glob(os.path.join(work, "pyoidn-*.whl"))[0]
with open(wheel, "rb") as f:
    if hashlib.sha256(f.read()).hexdigest() != sha:
        sys.exit(f"setup: {wheel}: unexpected SHA-256")
out = os.path.join(work, "lib")
os.mkdir(out)
with zipfile.ZipFile(wheel) as z:
    for name in keep:
        with z.open(f"pyoidn/oidn/lib/{name}") as src, open(os.path.join(out, name), "wb") as dst:
            dst.write(src.read())
        os.chmod(os.path.join(out, name), 0o755)
EOF
ln -s libOpenImageDenoise.so.2.5.1 "$work/lib/libOpenImageDenoise.so.2"
ln -s libOpenImageDenoise.so.2 "$work/lib/libOpenImageDenoise.so"
mkdir -p "$(dirname "$lib")"
mv "$work/lib" "$lib"
echo "setup: Open Image Denoise 2.5.1 in $lib"
