#!/usr/bin/env bash
# Regenerates docs/env-filter/{nearest,bilinear}.png: a 40×30 crop of the bundled studio scene's
# background where its sky meets its dark horizon band (scenes/sky.hdr, 512×256: about 7 pixels
# a texel at 400×300 and 40°), rendered with each --env-filter and enlarged 4× without smoothing.
# Needs ImageMagick's convert.
#
# Usage: scripts/env-filter-crops.sh     (FEATURES="--no-default-features --features obvhs" without Embree)
set -euo pipefail
cd "$(dirname "$0")/.."
FEATURES=${FEATURES:---features obvhs}
# shellcheck disable=SC2086 # FEATURES is a list of cargo flags
cargo build --release $FEATURES --bin embrace
command -v convert >/dev/null || { echo "needs ImageMagick's convert" >&2; exit 1; }
work=target/env-filter
mkdir -p "$work" docs/env-filter
for filter in nearest bilinear; do
  ./target/release/embrace render scenes/studio.glb --width 400 --height 300 --spp 16 \
    --env-filter "$filter" -o "$work/$filter.exr" --png "$work/$filter.png" --quiet
  convert "$work/$filter.png" -crop 40x30+0+30 +repage -filter point -resize 400% "docs/env-filter/$filter.png"
done
echo "wrote docs/env-filter/nearest.png and docs/env-filter/bilinear.png"
