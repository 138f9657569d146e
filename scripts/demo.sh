#!/usr/bin/env bash
# Quick start (1): set up, build, and run the main job on the bundled samples.
# Today that is the foundation's job: validate and describe the bundled
# SVBRDF, import a PBR texture set, and write BRDF slice pictures to out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
B=build/cli/biscale
OUT=out/demo
rm -rf "$OUT"
mkdir -p "$OUT"
"$B" svbrdf validate samples/svbrdf/bricks102
"$B" svbrdf info samples/svbrdf/bricks102
"$B" svbrdf slices samples/svbrdf/bricks102 --grid 4 --view 30,0 --degrees --out "$OUT/bricks102_slices"
"$B" svbrdf import-pbr --set samples/ambientcg/Metal049A --size 64x64 --out "$OUT/metal049a"
"$B" svbrdf validate "$OUT/metal049a"
for f in samples/rgl/*.bsdf; do
  name=$(basename "$f" .bsdf)
  "$B" brdf slice --brdf "$f" --view 30,0 --degrees --out "$OUT/$name"
done
echo "demo: pictures in $OUT (slice.png / sheet.png); open them with any image viewer"
