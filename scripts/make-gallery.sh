#!/usr/bin/env bash
# The gallery (docs/guide/gallery.md): four sample models of ../shared/assets under its HDR maps, rendered to
# 400×300 PNGs in docs/gallery/. Skips (exit 0, with a message) when the assets are absent.
# Usage: scripts/make-gallery.sh [SPP]   (ASSETS=… and BIN=… override the folders)
set -euo pipefail
cd "$(dirname "$0")/.."
ASSETS=${ASSETS:-../shared/assets}
BIN=${BIN:-target/release/embrace}
SPP=${1:-96}
if [ ! -d "$ASSETS/models" ] || [ ! -d "$ASSETS/hdri" ]; then
    echo "make-gallery: $ASSETS/models or $ASSETS/hdri is absent; skipping the gallery"
    exit 0
fi
[ -x "$BIN" ] || cargo build --release
mkdir -p docs/gallery
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# name, model, map, extra flags
shot() {
    local name=$1 model=$2 map=$3
    shift 3
    echo "make-gallery: $name"
    "$BIN" render "$ASSETS/models/$model" --env "$ASSETS/hdri/$map" --width 400 --height 300 \
        --spp "$SPP" -o "$tmp/$name.exr" --png "docs/gallery/$name.png" "$@"
}

start=$(date +%s)
shot damaged-helmet DamagedHelmet.glb venice_sunset_1k.hdr
shot suzanne Suzanne/Suzanne.gltf blouberg_sunrise_2_1k.hdr
shot engine 2CylinderEngine/2CylinderEngine.gltf blender_studio_1k.hdr
shot metal-rough-spheres MetalRoughSpheresNoTextures/MetalRoughSpheresNoTextures.gltf quarry_01_1k.hdr
echo "make-gallery: done in $(($(date +%s) - start)) s; $(du -ch docs/gallery/*.png | tail -1 | cut -f1) of PNG"
