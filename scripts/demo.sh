#!/usr/bin/env bash
# Quick start (1): set up, build, and run the main job on the bundled samples.
# Steps: validate and describe the bundled SVBRDF, import a PBR texture set,
# write BRDF slice pictures, make the ink chart and Vernier scales, and capture
# the chart in the virtual lab and reconstruct every tile's BRDF, build the
# gamut, map one BRDF and then every pixel of a small SVBRDF, write its
# print files and a report of the run, all in out/demo/.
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
"$B" --seed 1 chart ink --randomize --control base:0,0,0,0:4 --control white:0,0,0,7:4 --out "$OUT/chart"
"$B" chart vernier --out "$OUT/vernier"
"$B" --seed 1 capture --rig samples/rig/demo_rig.json --chart "$OUT/chart/chart.json" --out "$OUT/session"
# f0 of the virtual inks' metallic base coat: this rig's one view cannot
# determine it (--f0 shared reports how wide a range of f0 fits as well).
"$B" reconstruct --session "$OUT/session" --chart "$OUT/chart/chart.json" --f0 0.661 --out "$OUT/measurements"
# The basis size N_m from the data (--terms auto, the default; --terms 6 is
# the paper's fixed size), here among 4 to 8 terms to keep the demo short:
# every mapping step's cost grows with N_m (its normal equations with its
# square), and the default range goes up to 16.
"$B" gamut build --measurements "$OUT/measurements" --terms-range 4..8 --out "$OUT/inks.gamut"
"$B" gamut info "$OUT/inks.gamut"
"$B" gamut plot "$OUT/inks.gamut" --out "$OUT/gamut_plots"
# One BRDF onto one printable bi-scale patch with the new gamut.
"$B" map patch --brdf '{"model":"cook-torrance","kd":[0.08,0.04,0.02],"ks":0.4,"alpha":0.3,"f0":0.661}' \
  --gamut "$OUT/inks.gamut" --out "$OUT/patch"
# Every pixel of an 8 x 8 medallion (the bundled design sampled coarser: a
# brushed, anisotropic metal with swirling tangents on a glossy ground; at
# this size the bumps' samples fall on their flat points) through the three
# stages of 'biscale map' (BRDFs, shading frames, the whole surface), then
# the printers' files of that surface. One sweep over the whole surface's
# 2 x 2 blocks, not the default's until they stop gaining, to keep the demo
# short: the first sweep brings most of the gain.
"$B" svbrdf design --size 8x8 --out "$OUT/medallion8"
"$B" map --svbrdf "$OUT/medallion8" --gamut "$OUT/inks.gamut" --sweeps 1 --out "$OUT/map"
"$B" print --surface "$OUT/map" --gamut "$OUT/inks.gamut" --out "$OUT/print"
# One page about it all: the print's predicted appearance beside its input
# under two point lights and the bundled environment map, every stage's
# errors, the gamut, the print files.
"$B" report "$OUT/map" --print "$OUT/print" --light point:30,0 --light point:60,210 \
  --light env:samples/env/courtyard.exr --degrees --out "$OUT/report"
echo "demo: open $OUT/report/report.html in a browser (the whole run on one page)"
echo "demo: pictures in $OUT (slice.png, sheet.png, chart/preview.png, session/preview.png, measurements/contact_sheet.png, gamut_plots/gamut.png, gamut_plots/basis.png, gamut_plots/basis_sizes.png, patch/slices.png, map/stage3/error_printed.png, print/preview.png; chart/chart.tif, print/print.stl and print/inks.tif are printer files); open them with any image viewer"
