#!/usr/bin/env bash
# The tone-curve figure of docs/guide/display.md: scenes/studio.glb and the Damaged Helmet under
# quarry_01 (a hard sun) rendered once each, then written as 8-bit PNGs through each of
# --tonemap clamp, aces and agx (docs/tonemap/NAME-CURVE.png, 320×240). The helmet needs
# ../shared/assets (ASSETS=… overrides it); without it, only the bundled scenes are rendered.
# Usage: scripts/make-tonemap-figure.sh [SPP]   (BIN=… overrides the binary)
set -euo pipefail
cd "$(dirname "$0")/.."
ASSETS=${ASSETS:-../shared/assets}
BIN=${BIN:-target/release/embrace}
SPP=${1:-64}
[ -x "$BIN" ] || cargo build --release
mkdir -p docs/tonemap
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# name, scene, then extra render flags. One render to a partial file; `merge` of that one part
# is the same image, written once per curve (the curves change only the PNG).
figure() {
    local name=$1 scene=$2
    shift 2
    echo "make-tonemap-figure: $name"
    "$BIN" render "$scene" --width 320 --height 240 --spp "$SPP" --partial "$tmp/$name.part" --quiet "$@"
    for curve in clamp aces agx; do
        "$BIN" merge "$tmp/$name.part" -o "docs/tonemap/$name-$curve.png" --tonemap "$curve" --quiet
    done
}

figure studio scenes/studio.glb
if [ -f "$ASSETS/models/DamagedHelmet.glb" ] && [ -f "$ASSETS/hdri/quarry_01_1k.hdr" ]; then
    figure helmet "$ASSETS/models/DamagedHelmet.glb" --env "$ASSETS/hdri/quarry_01_1k.hdr"
else
    echo "make-tonemap-figure: $ASSETS/models/DamagedHelmet.glb or $ASSETS/hdri/quarry_01_1k.hdr is absent; skipping the helmet"
fi
du -ch docs/tonemap/*.png | tail -1
