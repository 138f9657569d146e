#!/usr/bin/env bash
# End-to-end checks of the biscale program: exit codes (0 ok, 1 failure,
# 2 usage), one-line errors, and the files each command writes.
# Usage: test_cli.sh BISCALE SAMPLES_DIR [ARTIFACTS_DIR]
# (ARTIFACTS_DIR keeps a screenshot of a report, as a real browser shows it.)
set -uo pipefail
BISCALE=$1
SAMPLES=$(cd "$2" && pwd)
ARTIFACTS=${3:-}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
passed=0
failed=0

# expect CODE DESCRIPTION -- COMMAND...: runs COMMAND, checks its exit code,
# keeps stdout in $WORK/out and stderr in $WORK/err, and its wall time in
# $WORK/times (the slowest are listed at the end).
expect() {
  local code=$1 what=$2
  shift 3
  local start=$EPOCHREALTIME
  "$@" >"$WORK/out" 2>"$WORK/err"
  local got=$?
  awk -v end="$EPOCHREALTIME" -v start="$start" -v what="$what" 'BEGIN { printf "%.1f %s\n", end - start, what }' >>"$WORK/times"
  if [[ $got -eq $code ]]; then
    passed=$((passed + 1))
  else
    failed=$((failed + 1))
    echo "FAIL: $what: exit $got, expected $code"
    sed 's/^/  stderr: /' "$WORK/err" | head -5
  fi
}
# check DESCRIPTION CONDITION...: a test condition on the last outputs.
check() {
  local what=$1
  shift
  if "$@"; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAIL: $what"; fi
}
one_line_stderr() { [[ $(wc -l <"$WORK/err") -eq 1 ]]; }
stderr_has() { grep -q -- "$1" "$WORK/err"; }
stdout_has() { grep -q -- "$1" "$WORK/out"; }

CT='{"model":"cook-torrance","kd":[0.1,0.2,0.3],"ks":0.5,"alpha":0.2,"f0":0.9}'

expect 0 "version" -- "$BISCALE" version
check "version prints the version" stdout_has "biscale 0.1.0"
COMMANDS=("" "brdf" "brdf eval" "brdf slice" "brdf error" "brdf bake" "svbrdf" "svbrdf info" "svbrdf validate" \
  "svbrdf import-pbr" "svbrdf slices" "svbrdf design" "chart" "chart ink" "chart vernier" "register" "capture" "cameras" "calibrate" \
  "calibrate response" "calibrate camera" "calibrate pose" "reconstruct" "gamut build" "gamut info" "gamut query" "gamut plot" "map" "map patch" "print" "render" "report")
for cmd in "${COMMANDS[@]}"; do
  # shellcheck disable=SC2086
  expect 0 "help of '$cmd'" -- "$BISCALE" $cmd --help
  check "help of '$cmd' prints usage" stdout_has "Usage:"
done

# Usage errors: exit 2, one line naming the problem.
expect 2 "no command" -- "$BISCALE"
check "no command: one line" one_line_stderr
expect 2 "unknown option" -- "$BISCALE" brdf eval --brdf "$CT" --at 0,0,0,0 --bogus
check "unknown option: one line" one_line_stderr
check "unknown option: points at help" stderr_has "biscale brdf eval --help"
expect 2 "malformed --at" -- "$BISCALE" brdf eval --brdf "$CT" --at 0,0,0
check "malformed --at: says what is expected" stderr_has "expected 4 comma-separated numbers"
expect 2 "theta below the horizon" -- "$BISCALE" brdf eval --brdf "$CT" --at 100,0,0,0 --degrees
check "theta below the horizon: explained" stderr_has "outside the upper hemisphere"
expect 2 "an options struct's own limit is a usage error too" -- "$BISCALE" map patch --brdf "$CT" --gamut "$SAMPLES/gamut/virtual_inks.gamut" --out "$WORK/mp_bad" --step-phi 1000
check "step-phi beyond the error grid: explained" stderr_has "step directions per theta row"
expect 2 "chart ink: no levels" -- "$BISCALE" chart ink --out "$WORK/ci_bad" --levels 0
expect 2 "chart vernier: no resolution" -- "$BISCALE" chart vernier --out "$WORK/cv_bad" --dpi 0
check "refused charts wrote nothing" test ! -e "$WORK/ci_bad" -a ! -e "$WORK/cv_bad" -a ! -e "$WORK/mp_bad"

# Every numeric option of every command, walked with values out of any range
# (not numbers, not finite, fractions for integers, overflow, and what its
# declared range excludes: below and above "in [LO - HI]"): exit 2 and one
# line each.
walked=0
for cmd in "${COMMANDS[@]}"; do
  # shellcheck disable=SC2086
  while read -r opt type lo hi; do
    values=(nan inf -inf 1e999 abc)
    [[ $type == *:POSITIVE* ]] && values+=(0 -1)
    [[ $type == *NONNEGATIVE* || $type == UINT* ]] && values+=(-1)
    [[ $type == *INT* ]] && values+=(1.5 99999999999999999999)
    [[ -n $lo ]] && values+=("$(awk -v v="$lo" 'BEGIN { print v - 1 }')" "$(awk -v v="$hi" 'BEGIN { print v + 1 }')")
    for v in "${values[@]}"; do
      walked=$((walked + 1))
      expect 2 "$cmd $opt $v" -- timeout 20 "$BISCALE" $cmd "$opt" "$v"
      check "$cmd $opt $v: one line" one_line_stderr
    done
  done < <("$BISCALE" $cmd --help |
    sed -En 's/^ *(-[a-z],)?(--[a-z0-9-]+) ((INT|UINT|FLOAT)[^ ]*)( in \[([^ ]+) - ([^]]+)\])?.*/\2 \3 \6 \7/p')
done
check "the walk reached the numeric options ($walked values)" test "$walked" -gt 450

# Options whose range only their options struct's validate() knows, each
# given to a command line that is otherwise valid (so that parsing passes and
# the value reaches validate()): exit 2, one line, nothing written.
while IFS='|' read -r base opt bad; do
  for v in $bad; do
    walked=$((walked + 1))
    rm -rf "$WORK/walk_out"
    # shellcheck disable=SC2086
    expect 2 "$base $opt $v" -- timeout 60 "$BISCALE" $base "$opt" "$v"
    check "$base $opt $v: one line" one_line_stderr
    check "$base $opt $v: nothing written" test ! -e "$WORK/walk_out"
  done
done <<WALK
gamut build --measurements $WORK/none --out $WORK/walk_out|--terms|0 17 1.5 nan autox
gamut build --measurements $WORK/none --out $WORK/walk_out|--terms-range|0..3 3..17 5..3 4-16 abc
chart ink --out $WORK/walk_out|--levels|0 1 257
chart ink --out $WORK/walk_out|--tile-px|0 1 4097
chart ink --out $WORK/walk_out|--inset-px|-1 10
chart ink --out $WORK/walk_out|--dpi|0 -1 100001
chart ink --out $WORK/walk_out|--marker-px|0 23 4097
chart vernier --out $WORK/walk_out|--marks|0 1001
chart vernier --out $WORK/walk_out|--dpi|0 -1
chart vernier --out $WORK/walk_out|--colour-interval-px|0 1
chart vernier --out $WORK/walk_out|--bar-px|0 10
chart vernier --out $WORK/walk_out|--ridge-mm|0 -1
calibrate response --images $SAMPLES/none.png --exposures 0.01 --out $WORK/walk_out|--levels|8 4097
calibrate response --images $SAMPLES/none.png --exposures 0.01 --out $WORK/walk_out|--smoothness|-1
WALK

# Failures: exit 1, one line naming the file or field.
expect 1 "missing BRDF file" -- "$BISCALE" brdf eval --brdf "$WORK/none.bsdf" --at 0,0,0,0
check "missing BRDF file: one line" one_line_stderr
check "missing BRDF file: names it" stderr_has "none.bsdf: cannot open file"
expect 1 "bad model parameter" -- "$BISCALE" brdf eval --brdf '{"model":"lambertian","albedo":2}' --at 0,0,0,0
check "bad model parameter: names it" stderr_has "albedo\[R\] = 2 is outside \[0, 1\]"

# brdf eval: the Cook-Torrance value at normal incidence and view, by hand:
# kd/pi + ks D F G / 4 with D = 1/(pi 0.04), F = 0.9, G = 1.
expect 0 "brdf eval" -- "$BISCALE" brdf eval --brdf "$CT" --at 0,0,0,0
expected=$(awk 'BEGIN { pi = 3.14159265358979; printf "%.5g", 0.1 / pi + 0.5 * 0.9 / (4 * pi * 0.04) }')
check "brdf eval value ($expected)" bash -c "awk 'NR==3 { printf \"%.5g\", \$5 }' '$WORK/out' | grep -qx '$expected'"

expect 0 "brdf eval of an RGL file" -- "$BISCALE" brdf eval --brdf "$SAMPLES/rgl/paper_blue_rgb.bsdf" --at 30,0,30,180 --degrees
check "RGL value row" bash -c "[[ \$(wc -l <'$WORK/out') -eq 3 ]]"

# brdf slice, bake and error.
expect 0 "brdf slice" -- "$BISCALE" --quiet brdf slice --brdf "$CT" --view 30,0 --degrees --size 64 --out "$WORK/slice"
check "slice files" test -s "$WORK/slice/slice.png" -a -s "$WORK/slice/slice.exr"
check "--quiet prints nothing" test ! -s "$WORK/out"
expect 0 "brdf bake" -- "$BISCALE" brdf bake --brdf "$CT" --grid 8x32 --out "$WORK/ct.exr"
expect 0 "brdf error baked vs source" -- "$BISCALE" brdf error --target "$CT" --approx "$WORK/ct.exr" --grid 8x32
check "baked table is exact on its own grid" stdout_has "relative error: 0.0000%"
expect 2 "bake needs .exr" -- "$BISCALE" brdf bake --brdf "$CT" --out "$WORK/ct.txt"
# A range check alone lets NaN through; every floating-point option refuses it.
expect 2 "--exposure nan refused" -- "$BISCALE" brdf slice --brdf "$CT" --exposure nan --out "$WORK/slice_nan"
check "--exposure nan: why" stderr_has "--exposure: nan is not a finite number"
for bad in nan inf 1e999; do
  expect 2 "--exposure $bad refused" -- "$BISCALE" brdf slice --brdf "$CT" --exposure "$bad" --out "$WORK/slice_$bad"
  check "--exposure $bad: one line" one_line_stderr
  check "--exposure $bad: naming it" stderr_has "usage error: --exposure: "
done

# SVBRDF: import, validate, info, slices.
expect 0 "import-pbr" -- "$BISCALE" svbrdf import-pbr --set "$SAMPLES/ambientcg/Metal049A" --size 32x32 --out "$WORK/metal"
check "import-pbr manifest" test -s "$WORK/metal/svbrdf.json"
expect 1 "import-pbr refuses to overwrite" -- "$BISCALE" svbrdf import-pbr --set "$SAMPLES/ambientcg/Metal049A" --out "$WORK/metal"
check "overwrite: explained" stderr_has "already exists"
expect 2 "import-pbr refuses a size beyond the format's 16384" -- "$BISCALE" svbrdf import-pbr --set "$SAMPLES/ambientcg/Metal049A" --size 99999999x1 --out "$WORK/metal_huge"
check "one line" one_line_stderr
check "naming --size and the limit" stderr_has "--size: 99999999x1 has a side over 16384"
expect 0 "validate" -- "$BISCALE" svbrdf validate "$WORK/metal"
check "validate says ok" stdout_has "ok: "
expect 0 "validate the bundled SVBRDF" -- "$BISCALE" svbrdf validate "$SAMPLES/svbrdf/bricks102"
expect 0 "info" -- "$BISCALE" svbrdf info "$SAMPLES/svbrdf/bricks102"
check "info names the model" stdout_has "microfacet-ggx"
expect 0 "slices" -- "$BISCALE" svbrdf slices "$SAMPLES/svbrdf/bricks102" --grid 2 --size 32 --out "$WORK/sheet"
check "slices files" test -s "$WORK/sheet/sheet.png" -a -s "$WORK/sheet/sheet.json" -a -s "$WORK/sheet/sheet.exr"
expect 2 "slices pixel outside" -- "$BISCALE" svbrdf slices "$SAMPLES/svbrdf/bricks102" --pixel 64,0 --out "$WORK/x"

# The designed SVBRDF: the bundled one is its 64 x 64; a small one validates.
expect 0 "svbrdf design" -- "$BISCALE" --quiet svbrdf design --size 8x6 --out "$WORK/medallion"
expect 0 "designed SVBRDF validates" -- "$BISCALE" svbrdf validate "$WORK/medallion"
expect 0 "svbrdf design, the bundled size" -- "$BISCALE" --quiet svbrdf design --out "$WORK/medallion64"
check "the bundled medallion is the design" cmp -s "$WORK/medallion64/normal.exr" "$SAMPLES/svbrdf/medallion/normal.exr"
expect 2 "svbrdf design: bumps too steep" -- "$BISCALE" svbrdf design --bump 50 --out "$WORK/medallion2"
expect 2 "svbrdf design: no pixels" -- "$BISCALE" svbrdf design --size 0x4 --out "$WORK/medallion2"
check "refused designs wrote nothing" test ! -e "$WORK/medallion2"
# A broken SVBRDF is reported with the file and pixel.
cp -r "$WORK/metal" "$WORK/broken"
sed -i 's/"width": 32/"width": 31/' "$WORK/broken/svbrdf.json"
expect 1 "validate broken" -- "$BISCALE" svbrdf validate "$WORK/broken"
check "broken: one line" one_line_stderr
check "broken: names the map and the sizes" stderr_has "image is 32 x 32, but svbrdf.json says 31 x 32"
expect 1 "validate missing folder" -- "$BISCALE" svbrdf validate "$WORK/nothing"

# --threads gives the same pixels.
expect 0 "slice 1 thread" -- "$BISCALE" --threads 1 brdf slice --brdf "$CT" --size 48 --out "$WORK/t1"
expect 0 "slice 2 threads" -- "$BISCALE" --threads 2 brdf slice --brdf "$CT" --size 48 --out "$WORK/t2"
check "thread count does not change the output" cmp -s "$WORK/t1/slice.png" "$WORK/t2/slice.png"

# Charts: the paper's chart, a custom ink set, bad options, registration.
expect 0 "chart ink" -- "$BISCALE" --seed 7 chart ink --randomize --control base:0,0,0,0:4 --out "$WORK/chart"
check "chart files" test -s "$WORK/chart/chart.tif" -a -s "$WORK/chart/preview.png" -a -s "$WORK/chart/chart.json"
check "chart has 4100 tiles" bash -c "grep -c '\"kind\": \"combination\"' '$WORK/chart/chart.json' | grep -qx 4096"
check "chart records the seed" bash -c "grep -q '\"seed\": 7' '$WORK/chart/chart.json'"
expect 0 "chart ink CMYK+W" -- "$BISCALE" chart ink --inks C,M,Y,K,W --levels 3 --no-fiducials --out "$WORK/cmykw"
expect 2 "chart ink levels 1" -- "$BISCALE" chart ink --levels 1 --out "$WORK/bad1"
check "levels 1: explained" stderr_has "expected 2 to 256"
check "levels 1: nothing written" test ! -e "$WORK/bad1"
expect 2 "chart ink tiles too small" -- "$BISCALE" chart ink --tile-px 6 --out "$WORK/bad2"
check "tiles too small: explained" stderr_has "no measurement interior"
expect 2 "chart ink bad control" -- "$BISCALE" chart ink --control base:0,0 --out "$WORK/bad3"
check "bad control: explained" stderr_has "expected 4 comma-separated numbers"
expect 0 "chart vernier" -- "$BISCALE" chart vernier --out "$WORK/vernier"
check "vernier files" test -s "$WORK/vernier/vernier_geometry.json" -a -s "$WORK/vernier/vernier_x.tif" -a -s "$WORK/vernier/vernier_y.png"
expect 0 "register" -- "$BISCALE" register --ink "$WORK/chart/chart.tif" --x-mark 3 --y-mark -2 --out "$WORK/shifted.tif"
check "register reports the shift" stdout_has "shifted by (-3, 2) px"
expect 1 "register checks the inks" -- "$BISCALE" register --ink "$WORK/chart/chart.tif" --x-mark 0 --y-mark 0 --inks C,M,Y,K --out "$WORK/s2.tif"
check "register inks: explained" stderr_has "the image's inks are R,G,B,W, expected C,M,Y,K"
expect 1 "register mark out of range" -- "$BISCALE" register --ink "$WORK/chart/chart.tif" --x-mark 12 --y-mark 0 --out "$WORK/s3.tif"
check "register: no output on failure" test ! -e "$WORK/s3.tif"

# Capture with the virtual lab: a small rig derived from the sample one.
sed -e 's/"width": 1024, "height": 1024/"width": 64, "height": 64/' -e 's/"cx": 511.5, "cy": 511.5/"cx": 31.5, "cy": 31.5/' \
  -e 's/"fx": 2600.0, "fy": 2600.0/"fx": 160.0, "fy": 160.0/' -e 's/"steps": 64/"steps": 4/' \
  -e "s|\"../inks/virtual_inks.json\"|\"$SAMPLES/inks/virtual_inks.json\"|" "$SAMPLES/rig/virtual_rig.json" >"$WORK/rig.json"
expect 0 "capture" -- "$BISCALE" capture --rig "$WORK/rig.json" --chart "$WORK/chart/chart.json" --out "$WORK/session"
check "capture wrote 4 frames" test -s "$WORK/session/frames/frame_00003.exr"
check "capture wrote a preview" test -s "$WORK/session/preview.png"
check "capture says where the preview is" stdout_has "preview.png shows frame 2"
expect 1 "capture refuses an existing session" -- "$BISCALE" capture --rig "$WORK/rig.json" --chart "$WORK/chart/chart.json" --out "$WORK/session"
check "existing session: explained" stderr_has "pass --resume"
expect 0 "capture --resume of a complete session" -- "$BISCALE" capture --rig "$WORK/rig.json" --chart "$WORK/chart/chart.json" --out "$WORK/session" --resume
check "nothing left to take" stdout_has "(0 taken now)"
expect 2 "capture with an unknown camera" -- "$BISCALE" capture --rig "$WORK/rig.json" --camera firewire:x --chart "$WORK/chart/chart.json" --out "$WORK/s2"
check "unknown camera: says what exists" stderr_has "this build has: virtual"
echo '{"format": "biscale-rig", "version": 1}' >"$WORK/bad_rig.json"
expect 1 "capture with a bad rig" -- "$BISCALE" capture --rig "$WORK/bad_rig.json" --chart "$WORK/chart/chart.json" --out "$WORK/s3"
check "bad rig: names the file and field" stderr_has "bad_rig.json: missing field 'camera'"
check "bad rig: nothing written" test ! -e "$WORK/s3"

# Reconstruction needs the fiducials: a 64 x 64 camera cannot resolve them.
expect 1 "reconstruct an unregistrable session" -- "$BISCALE" reconstruct --session "$WORK/session" --chart "$WORK/chart/chart.json" --out "$WORK/m"
check "unregistrable: explained" stderr_has "fiducial markers"
check "unregistrable: nothing written" test ! -e "$WORK/m"
expect 1 "reconstruct a missing session" -- "$BISCALE" reconstruct --session "$WORK/none" --chart "$WORK/chart/chart.json" --out "$WORK/m"

# A 16-tile chart with large tiles that a 256 x 256 camera resolves.
expect 0 "small chart" -- "$BISCALE" chart ink --levels 2 --tile-px 40 --inset-px 8 --out "$WORK/chart16"
sed -e 's/"width": 1024, "height": 1024/"width": 256, "height": 256/' -e 's/"cx": 511.5, "cy": 511.5/"cx": 127.5, "cy": 127.5/' \
  -e 's/"fx": 2600.0, "fy": 2600.0/"fx": 640.0, "fy": 640.0/' \
  -e 's/"position_mm": \[56.4, -150.0, 300.0\], "look_at_mm": \[56.4, 55.6, 0.0\]/"position_mm": [11.9, -30.0, 70.0], "look_at_mm": [11.9, 11.9, 0.0]/' \
  -e 's/"length_mm": 250.0/"length_mm": 80.0/' -e 's/"height_mm": 50.0/"height_mm": 20.0/' \
  -e 's/"start_mm": \[56.4, -80.0\], "end_mm": \[56.4, 200.0\], "steps": 64/"start_mm": [11.9, -15.0], "end_mm": [11.9, 40.0], "steps": 16/' \
  -e "s|\"../inks/virtual_inks.json\"|\"$SAMPLES/inks/virtual_inks.json\"|" "$SAMPLES/rig/virtual_rig.json" >"$WORK/rig16.json"
expect 0 "capture the small chart" -- "$BISCALE" capture --rig "$WORK/rig16.json" --chart "$WORK/chart16/chart.json" --out "$WORK/session16" --quiet
expect 0 "reconstruct per pixel" -- "$BISCALE" reconstruct --session "$WORK/session16" --chart "$WORK/chart16/chart.json" --out "$WORK/m16" --f0 0.661 --per-pixel
check "reconstruct: 16 tiles, none flagged" stdout_has "16 tiles, 0 flagged"
check "reconstruct files" test -s "$WORK/m16/measurements.json" -a -s "$WORK/m16/contact_sheet.png" -a -s "$WORK/m16/pixel_fits.exr"
expect 1 "reconstruct refuses an existing output" -- "$BISCALE" reconstruct --session "$WORK/session16" --chart "$WORK/chart16/chart.json" --out "$WORK/m16" --f0 0.661
check "existing output: explained" stderr_has "overwrite"
expect 1 "reconstruct another chart's session" -- "$BISCALE" reconstruct --session "$WORK/session16" --chart "$WORK/chart/chart.json" --out "$WORK/m17" --f0 0.661
check "another chart: explained" stderr_has "the session was captured of"
expect 0 "reconstruct with one f0 for the chart" -- "$BISCALE" reconstruct --session "$WORK/session16" --chart "$WORK/chart16/chart.json" --out "$WORK/m16_f0" --f0 shared --f0-tiles 8
check "shared f0: said" stdout_has "(fitted jointly on 8 tiles; every f0 from "
check "shared f0: recorded" bash -c "grep -q '\"source\": \"shared fit\"' '$WORK/m16_f0/measurements.json'"
expect 2 "reconstruct --f0-tiles 0" -- "$BISCALE" reconstruct --session "$WORK/session16" --chart "$WORK/chart16/chart.json" --out "$WORK/m16_x" --f0 shared --f0-tiles 0
expect 2 "reconstruct --f0 out of range" -- "$BISCALE" reconstruct --session "$WORK/session16" --chart "$WORK/chart16/chart.json" --out "$WORK/m16_x" --f0 1.5
check "bad --f0: explained" stderr_has "must be a value 0..1, 'shared' or 'per-tile', not 1.5"
expect 2 "reconstruct --f0 neither" -- "$BISCALE" reconstruct --session "$WORK/session16" --chart "$WORK/chart16/chart.json" --out "$WORK/m16_x" --f0 glossy
check "no output after refusals" test ! -e "$WORK/m16_x"

# Light stages in front of the virtual one: a command per position (a
# failing one leaves a resumable session), and the operator's Enter key.
expect 0 "capture with a command stage" -- "$BISCALE" capture --rig "$WORK/rig16.json" --chart "$WORK/chart16/chart.json" --out "$WORK/s_cmd" --stage command --stage-command "echo {step} {y} >> '$WORK/moves.txt'" --quiet
check "the command ran at every step" test "$(wc -l <"$WORK/moves.txt")" -eq 16
expect 1 "capture with a failing stage command" -- "$BISCALE" capture --rig "$WORK/rig16.json" --chart "$WORK/chart16/chart.json" --out "$WORK/s_fail" --stage command --stage-command "test {step} -lt 3" --quiet
check "failing stage: explained" stderr_has "stage command at step 3 failed with exit status 1"
check "failing stage: resumable" stderr_has "3 frames are complete; continue with --resume"
expect 0 "resume after the stage is fixed" -- "$BISCALE" capture --rig "$WORK/rig16.json" --chart "$WORK/chart16/chart.json" --out "$WORK/s_fail" --stage command --stage-command "true" --resume --quiet
expect 2 "command stage without a command" -- "$BISCALE" capture --rig "$WORK/rig16.json" --chart "$WORK/chart16/chart.json" --out "$WORK/s_x" --stage command
check "no command: explained" stderr_has "give the command with --stage-command"
expect 0 "capture with a manual stage" -- bash -c "yes '' | head -16 | '$BISCALE' capture --rig '$WORK/rig16.json' --chart '$WORK/chart16/chart.json' --out '$WORK/s_man' --stage manual --quiet"
check "manual stage prompts" stderr_has "step 15: put the light's centre at x 11.9000"

python3 "$(dirname "$0")/../capture/fake_camera_rig.py" "$SAMPLES" "$WORK/rig_arv.json" 2
# A V4L2 camera: this machine has none, which must be said clearly.
# Only Aravis's in-process Fake interface: GigE discovery would broadcast.
expect 0 "cameras" -- "$BISCALE" cameras --interfaces fake
check "cameras lists the virtual lab" stdout_has "^virtual "
check "cameras lists the fake Aravis camera" stdout_has "^aravis:Fake_1 "
expect 2 "cameras with an unknown interface" -- "$BISCALE" cameras --interfaces firewire
expect 0 "capture from the fake Aravis camera" -- "$BISCALE" capture --rig "$WORK/rig_arv.json" --camera aravis:Fake_1 --interfaces fake --stage command --stage-command true --out "$WORK/s_arv" --quiet
check "aravis session records the camera" bash -c "grep -q '\"pixel_format\": \"Mono8\"' '$WORK/s_arv/session.json'"
expect 1 "capture from a missing Aravis camera" -- "$BISCALE" capture --rig "$WORK/rig_arv.json" --camera aravis:Basler-0 --interfaces fake --stage manual --out "$WORK/s_arv2"
check "missing Aravis camera: says what exists" stderr_has "found: aravis:Fake_1"
expect 1 "capture from a missing V4L2 device" -- "$BISCALE" capture --rig "$WORK/rig16.json" --camera v4l2:/dev/video99 --stage manual --out "$WORK/s_v4l2"
check "missing device: explained" stderr_has "/dev/video99: cannot open the video device"
check "missing device: nothing written" test ! -e "$WORK/s_v4l2"
expect 2 "a real camera with the virtual stage" -- "$BISCALE" capture --rig "$WORK/rig16.json" --camera v4l2:/dev/video0 --out "$WORK/s_v4l2"
check "virtual stage: explained" stderr_has "a real camera needs a real stage"

# The camera's pose from one picture of the chart (the rig says (11.9, -30, 70);
# the virtual lab hides a chart misplacement of up to 0.5 mm).
expect 0 "calibrate pose" -- "$BISCALE" calibrate pose --rig "$WORK/rig16.json" --chart "$WORK/chart16/chart.json" --image "$WORK/session16/preview.png" --out "$WORK/rig16_pose.json"
check "calibrate pose: all markers" stdout_has "8 markers"
check "calibrate pose: where the camera is" stdout_has "camera at (1[12]\.[0-9], -[23][09]\.[0-9], [67][09]\.[0-9]) mm"
expect 1 "calibrate camera without a board" -- "$BISCALE" calibrate camera --rig "$WORK/rig16.json" --images "$WORK/session16/preview.png" "$WORK/session16/preview.png" --square-mm 10 --out "$WORK/rig_cam.json"
check "no board: explained" stderr_has "found in 0 image(s), at least 3 are needed"
check "no board: nothing written" test ! -e "$WORK/rig_cam.json"

# A gamut from those 16 measurements (a small basis and table, to be quick).
expect 0 "gamut build" -- "$BISCALE" gamut build --measurements "$WORK/m16" --out "$WORK/inks.gamut" --terms 3 --restarts 1 --lut-levels 4
check "gamut build reports the fit" stdout_has "3 basis BRDFs; fit error mean"
expect 0 "gamut build on one thread" -- "$BISCALE" --threads 1 gamut build --measurements "$WORK/m16" --out "$WORK/inks1.gamut" --terms 3 --restarts 1 --lut-levels 4
check "same gamut whatever the thread count" bash -c "diff <(grep -v '\"date\"' '$WORK/inks.gamut' | grep -v checksum) <(grep -v '\"date\"' '$WORK/inks1.gamut' | grep -v checksum)"
expect 1 "gamut build refuses an existing file" -- "$BISCALE" gamut build --measurements "$WORK/m16" --out "$WORK/inks.gamut" --terms 3
check "existing gamut: explained" stderr_has "pass --overwrite"
expect 0 "gamut info" -- "$BISCALE" gamut info "$WORK/inks.gamut"
check "gamut info lists the basis" stdout_has "inks R,G,B,W, 16 measured combinations"
check "gamut info: the tone curves" stdout_has "^tone curve W: 0:0.000 255:1.000"
check "gamut info: the interpolation's space" stdout_has "in tone space"
expect 2 "gamut build: unknown ink space" -- "$BISCALE" gamut build --measurements "$WORK/m16" --out "$WORK/x.gamut" --ink-space cmyk
expect 0 "gamut build in coverage space" -- "$BISCALE" --quiet gamut build --measurements "$WORK/m16" --out "$WORK/inks_cov.gamut" --terms 3 --restarts 1 --lut-levels 4 --ink-space coverage
expect 0 "gamut info: coverage" -- "$BISCALE" gamut info "$WORK/inks_cov.gamut"
check "gamut info: coverage space, no curves" bash -c "grep -q 'in coverage space' '$WORK/out' && ! grep -q '^tone curve' '$WORK/out'"
expect 0 "gamut query by ink" -- "$BISCALE" gamut query "$WORK/inks.gamut" --ink 255,0,0,0
check "query by ink: a measured combination" stdout_has "from measured 255,0,0,0 (1.000)"
expect 0 "gamut query by weights" -- "$BISCALE" gamut query "$WORK/inks.gamut" --weights 0.2,0.2,0.2
check "query by weights: an ink" stdout_has "^ink "
expect 2 "gamut query: wrong count" -- "$BISCALE" gamut query "$WORK/inks.gamut" --weights 0.2,0.2
expect 2 "gamut query: needs one" -- "$BISCALE" gamut query "$WORK/inks.gamut"
expect 0 "gamut plot" -- "$BISCALE" gamut plot "$WORK/inks.gamut" --out "$WORK/gplot"
check "gamut pictures" test -s "$WORK/gplot/gamut.png" -a -s "$WORK/gplot/basis.png"
check "a fixed N_m has no size curve to draw" bash -c "test ! -e '$WORK/gplot/basis_sizes.png' && grep -q 'N_m was fixed' '$WORK/out'"
expect 0 "gamut build, N_m from the data" -- "$BISCALE" gamut build --measurements "$WORK/m16" --out "$WORK/inks_auto.gamut" --terms auto --terms-range 1..3 --restarts 1 --lut-levels 4
check "the size choice is reported" stdout_has "^basis size: .*N_m = [123]"
expect 0 "gamut info: the size curve" -- "$BISCALE" gamut info "$WORK/inks_auto.gamut"
check "gamut info: every fitted size" bash -c "grep -q '^1 ' '$WORK/out' && grep -q '<- chosen' '$WORK/out'"
expect 0 "gamut plot: the size curve" -- "$BISCALE" gamut plot "$WORK/inks_auto.gamut" --out "$WORK/gplot_auto"
check "gamut plot: basis_sizes.png" test -s "$WORK/gplot_auto/basis_sizes.png"
expect 2 "gamut build: a reversed size range" -- "$BISCALE" gamut build --measurements "$WORK/m16" --out "$WORK/x.gamut" --terms-range 5..3
check "reversed range: explained" stderr_has "MIN <= MAX"
expect 2 "gamut build: a size out of range" -- "$BISCALE" gamut build --measurements "$WORK/m16" --out "$WORK/x.gamut" --terms 17
head -c 300 "$WORK/inks.gamut" >"$WORK/cut.gamut"
expect 1 "gamut info on a truncated file" -- "$BISCALE" gamut info "$WORK/cut.gamut"
check "truncated: explained" stderr_has "truncated or damaged"
check "truncated: one line" one_line_stderr
expect 1 "gamut build from a missing file" -- "$BISCALE" gamut build --measurements "$WORK/nothing" --out "$WORK/x.gamut"
check "missing measurements: explained" stderr_has "file not found"

# BRDF mapping of one BRDF onto that small gamut (a 2 x 2 patch, one round).
CT='{"model":"cook-torrance","kd":[0.1,0.05,0.02],"ks":0.2,"alpha":0.3,"f0":0.66}'
expect 0 "map patch" -- "$BISCALE" --quiet map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch" --nh 2 --rounds 1 --slice-size 32
check "map patch reports both errors" stdout_has "mapped"
check "map patch files" test -s "$WORK/patch/patch.json" -a -s "$WORK/patch/slices.png" -a -s "$WORK/patch/slices.exr"
check "patch file: heights and inks" bash -c "grep -q biscale-patch '$WORK/patch/patch.json' && grep -q heights_mm '$WORK/patch/patch.json' && grep -q '\"ink\"' '$WORK/patch/patch.json'"
check "patch file: what reproduces the run" bash -c "grep -q '\"seed\": 1' '$WORK/patch/patch.json' && grep -q step_phi '$WORK/patch/patch.json'"
expect 0 "map patch again, same seed" -- "$BISCALE" --quiet --threads 1 map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch_again" --nh 2 --rounds 1 --slice-size 32
same_heights() { python3 -c 'import json,sys; a,b=(json.load(open(f))["geometry"]["heights_mm"] for f in sys.argv[1:]); sys.exit(a!=b)' "$1" "$2"; }
check "same seed, another thread count: the same heights" same_heights "$WORK/patch/patch.json" "$WORK/patch_again/patch.json"
expect 2 "map patch: too many step directions" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch3" --nh 2 --step-phi 41
check "step directions: explained" stderr_has "step directions per theta row must be 1 to the error grid's 40"
expect 1 "map patch refuses an existing folder" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch" --nh 2
check "existing patch folder: explained" stderr_has "pass --overwrite"
expect 1 "map patch: truncated gamut" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/cut.gamut" --out "$WORK/patch2" --nh 2
check "no half-written patch folder" test ! -e "$WORK/patch2"
expect 2 "map patch: bad slope" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch3" --max-slope 95
expect 2 "map patch: no rounds" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch3" --rounds 0
# The same BRDF in a tilted shading frame: stage 1 unrotated, then stage 2.
expect 0 "map patch in a frame" -- "$BISCALE" --quiet map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch_frame" --nh 2 --rounds 1 --frame-rounds 1 --frame-diagonal-passes 2 --frame-starts 2 --frame-restart-ratio 1 --slice-size 32 --normal 20,45 --tangent 90,120
check "map patch in a frame reports both stages" stdout_has "unrotated BRDF (stage 1)"
ramp_ok() { python3 -c 'import json,math,sys; d=json.load(open(sys.argv[1])); n=d["frame"]["normal"]; r=d["geometry"]["ramp_mm"]; L=2*d["geometry"]["pitch_mm"]; sys.exit(not (abs(r[0]+n[0]/n[2]*L)<1e-9 and abs(r[1]+n[1]/n[2]*L)<1e-9 and abs(n[2]-math.cos(math.radians(20)))<1e-9 and "unrotated" in d["error"]))' "$1"; }
check "patch in a frame: its ramp is the frame's" ramp_ok "$WORK/patch_frame/patch.json"
cells_ok() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); g=d["geometry"]; o=d["optimization"]; sys.exit(not (len(g["diagonals"])==g["n_h"]**2 and set(g["diagonals"])<={0,1} and o["max_rounds"]==1 and o["patience"]==6 and o["diagonal_passes"]==2 and o["starts"] in (1, 2) and o["seed"] in (1, 2)))' "$1"; }
check "patch in a frame: each cell's diagonal, the turned start's rounds and restarts" cells_ok "$WORK/patch_frame/patch.json"
expect 2 "map patch: no turned start" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch3" --frame-starts 0
expect 2 "map patch: restart ratio below 1" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch3" --frame-restart-ratio 0.5
expect 2 "map patch: normal steeper than the slope limit" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch3" --normal 75,0
check "steep normal: explained" stderr_has "tilted more than --max-slope"
expect 2 "map patch: tangent along the normal" -- "$BISCALE" map patch --brdf "$CT" --gamut "$WORK/inks.gamut" --out "$WORK/patch3" --normal 30,0 --tangent 30,0
check "tangent along the normal: explained" stderr_has "is parallel to --normal"

# BRDF mapping of a whole SVBRDF (stage 1 of 'biscale map'): an 8 x 8
# import of the bundled bricks on the bundled gamut, 3 x 3 patches.
G="$SAMPLES/gamut/virtual_inks.gamut"
expect 0 "svbrdf import for map" -- "$BISCALE" --quiet svbrdf import-pbr --set "$SAMPLES/ambientcg/Bricks102" --size 8x8 --out "$WORK/sv8"
MAP=(map --svbrdf "$WORK/sv8" --gamut "$G" --nh 3 --rounds 2 --block-pixels 8 --stages 1)
expect 0 "map" -- "$BISCALE" --quiet --threads 2 "${MAP[@]}" --out "$WORK/run_a"
check "map reports the stage" stdout_has "stage 1 (BRDF mapping): 8 x 8 pixels"
check "map: bricks are within reach, no warning" bash -c "! grep -q 'far outside' '$WORK/err'"
check "map files" test -s "$WORK/run_a/run.json" -a -s "$WORK/run_a/stage1/patches.bin" -a -s "$WORK/run_a/stage1/errors.exr" -a -s "$WORK/run_a/stage1/error_mapped.png" -a -s "$WORK/run_a/stage1/error_printed.png"
check "map: no checkpoints left" test ! -e "$WORK/run_a/checkpoint"
check "run.json: the stage's errors" bash -c "grep -q error_printed '$WORK/run_a/run.json' && grep -q '\"done\": true' '$WORK/run_a/run.json'"
# The bundled Metal049A is polished metal (GGX alpha about 0.001): no ink
# lobe comes near such a mirror, and the run says so.
expect 0 "svbrdf import of a mirror" -- "$BISCALE" --quiet svbrdf import-pbr --set "$SAMPLES/ambientcg/Metal049A" --size 2x2 --out "$WORK/sv_mirror"
expect 0 "map a mirror" -- "$BISCALE" --quiet map --svbrdf "$WORK/sv_mirror" --gamut "$G" --nh 2 --rounds 1 --stages 1 --out "$WORK/run_mirror"
check "map a mirror: warned, with the count and the worst pixel" stderr_has "warning: stage 1: 4 of 4 pixels map with an error of 50% or more (the worst: pixel ("
check "map a mirror: the warning says why and where to look" stderr_has "far outside what this gamut's inks and heights reproduce.*run_mirror/stage1/error_mapped.png"
expect 0 "map, one thread" -- "$BISCALE" --quiet --threads 1 "${MAP[@]}" --out "$WORK/run_b"
check "1 and 2 threads: byte-identical patches" cmp -s "$WORK/run_a/stage1/patches.bin" "$WORK/run_b/stage1/patches.bin"
# Killed (SIGKILL) while it maps, twice (among the representatives, then
# among the members), and resumed: the same file as the uninterrupted run.
kill_when() {  # kill_when PATTERN [ARGS]: start the run, SIGKILL it when a checkpoint matching PATTERN appears
  local pattern=$1 args=("${MAP[@]}")
  shift
  (($#)) && args=("$@")
  "$BISCALE" --quiet "${args[@]}" --out "$WORK/run_k" >/dev/null 2>&1 &
  local pid=$! waited=0
  until compgen -G "$WORK/run_k/checkpoint/$pattern" >/dev/null || ! kill -0 $pid 2>/dev/null || ((waited > 6000)); do
    sleep 0.01
    waited=$((waited + 1))
  done
  kill -9 $pid 2>/dev/null
  wait $pid 2>/dev/null
}
kill_when 'stage1/rep-*.bin'
check "killed among the representatives, before the end" test ! -e "$WORK/run_k/stage1"
expect 0 "resume after a kill" -- "$BISCALE" --quiet "${MAP[@]}" --out "$WORK/run_k" --resume
check "killed and resumed: byte-identical patches" cmp -s "$WORK/run_a/stage1/patches.bin" "$WORK/run_k/stage1/patches.bin"
rm -rf "$WORK/run_k"
kill_when 'stage1/block-*.bin'
check "killed among the members, before the end" test ! -e "$WORK/run_k/stage1"
expect 0 "resume after a second kill" -- "$BISCALE" --quiet "${MAP[@]}" --out "$WORK/run_k" --resume
check "killed among members and resumed: byte-identical patches" cmp -s "$WORK/run_a/stage1/patches.bin" "$WORK/run_k/stage1/patches.bin"
expect 0 "resume a finished run" -- "$BISCALE" "${MAP[@]}" --out "$WORK/run_k" --resume
check "finished run: nothing to do" stdout_has "already done"
# A good RUN is never written over, nor resumed from other inputs or options.
cp "$WORK/run_a/stage1/patches.bin" "$WORK/patches.keep"
expect 1 "map refuses an existing run" -- "$BISCALE" "${MAP[@]}" --out "$WORK/run_a"
check "existing run: explained" stderr_has "pass --resume"
check "existing run: one line" one_line_stderr
expect 0 "svbrdf import, another input" -- "$BISCALE" --quiet svbrdf import-pbr --set "$SAMPLES/ambientcg/Metal049A" --size 8x8 --out "$WORK/sv8m"
sed -i 's/"done": true/"done": false/' "$WORK/run_a/run.json"
expect 1 "resume from another input" -- "$BISCALE" map --svbrdf "$WORK/sv8m" --gamut "$G" --nh 3 --rounds 2 --block-pixels 8 --out "$WORK/run_a" --resume
check "another input: explained" stderr_has "made from another svbrdf"
expect 1 "resume with another gamut" -- "$BISCALE" "${MAP[@]/$G/$WORK/inks.gamut}" --out "$WORK/run_a" --resume
check "another gamut: explained" stderr_has "made from another gamut"
expect 1 "resume with other options" -- "$BISCALE" map --svbrdf "$WORK/sv8" --gamut "$G" --nh 4 --rounds 2 --block-pixels 8 --out "$WORK/run_a" --resume
check "other options: explained" stderr_has "options.n_h"
cp "$WORK/run_a/run.json" "$WORK/run.json.keep"
sed -i '/"frame_patience"/d' "$WORK/run_a/run.json"
expect 1 "resume a run made before an option existed" -- "$BISCALE" "${MAP[@]}" --out "$WORK/run_a" --resume
check "older run: explained" stderr_has "options.frame_patience: this run was made by biscale"
check "older run: what to do" stderr_has "--overwrite to start again"
cp "$WORK/run.json.keep" "$WORK/run_a/run.json"
check "the refused runs left the good one" cmp -s "$WORK/patches.keep" "$WORK/run_a/stage1/patches.bin"
expect 1 "map: memory estimate above the limit" -- "$BISCALE" "${MAP[@]}" --out "$WORK/run_m" --memory-limit 0.001
check "memory: the estimate is given" stderr_has "needs about"
check "memory: nothing written" test ! -e "$WORK/run_m"
# Stages 2 (shading frames) and 3 (whole surface) of a 4 x 4 import, whose
# normals are tilted: from a finished stage 1, killed during stages 2 and 3
# and resumed, on 1 and 2 threads.
expect 0 "svbrdf import, 4 x 4" -- "$BISCALE" --quiet svbrdf import-pbr --set "$SAMPLES/ambientcg/Bricks102" --size 4x4 --out "$WORK/sv4"
MAP2=(map --svbrdf "$WORK/sv4" --gamut "$G" --nh 2 --rounds 1 --block-pixels 4)
expect 0 "map, all three stages" -- "$BISCALE" --quiet --threads 2 "${MAP2[@]}" --out "$WORK/run_f"
check "map reports stage 2" stdout_has "stage 2 (shading frames): 4 x 4 pixels, 16 mapped"
check "map reports stage 3" stdout_has "stage 3 (whole surface): 4 x 4 pixels, 9 x 9 vertices"
check "stage 2 files" test -s "$WORK/run_f/stage2/patches.bin" -a -s "$WORK/run_f/stage2/errors.exr" -a -s "$WORK/run_f/stage2/error_mapped.png"
check "run.json: stage 2 done" grep -q '"frames"' "$WORK/run_f/run.json"
expect 0 "map, stage 1 only, one thread" -- "$BISCALE" --quiet --threads 1 "${MAP2[@]}" --stages 1 --out "$WORK/run_g"
check "stage 1 only: no stage 2" test ! -e "$WORK/run_g/stage2"
expect 0 "map, stage 2 resumed from a finished stage 1" -- "$BISCALE" --quiet --threads 1 "${MAP2[@]}" --out "$WORK/run_g" --resume
check "stage 1 then 2, 1 and 2 threads: byte-identical" cmp -s "$WORK/run_f/stage2/patches.bin" "$WORK/run_g/stage2/patches.bin"
rm -rf "$WORK/run_k"
kill_when 'stage2/*.bin' "${MAP2[@]}"
check "killed during stage 2, before its end" test ! -e "$WORK/run_k/stage2"
expect 0 "resume in stage 2" -- "$BISCALE" --quiet "${MAP2[@]}" --out "$WORK/run_k" --resume
check "killed in stage 2 and resumed: byte-identical" cmp -s "$WORK/run_f/stage2/patches.bin" "$WORK/run_k/stage2/patches.bin"
check "stage 3 files" test -s "$WORK/run_f/stage3/surface.json" -a -s "$WORK/run_f/stage3/heights.exr" -a -s "$WORK/run_f/stage3/patches.bin" -a -s "$WORK/run_f/stage3/error_before.png"
check "stages 1 to 3, 1 and 2 threads: byte-identical surfaces" cmp -s "$WORK/run_f/stage3/heights.exr" "$WORK/run_g/stage3/heights.exr"
check "... and patches" cmp -s "$WORK/run_f/stage3/patches.bin" "$WORK/run_k/stage3/patches.bin"
expect 0 "map reports stage 3" -- grep -q '"surface"' "$WORK/run_f/run.json"
rm -rf "$WORK/run_k"
MAP3=(map --svbrdf "$WORK/sv4" --gamut "$G" --nh 2 --rounds 1 --block-pixels 2)
kill_when 'stage3/*.bin' "${MAP3[@]}"
check "killed during stage 3, before its end" test ! -e "$WORK/run_k/stage3"
expect 0 "resume in stage 3" -- "$BISCALE" --quiet "${MAP3[@]}" --out "$WORK/run_k" --resume
expect 0 "the same, straight through" -- "$BISCALE" --quiet "${MAP3[@]}" --out "$WORK/run_h"
check "killed in stage 3 and resumed: byte-identical" cmp -s "$WORK/run_h/stage3/patches.bin" "$WORK/run_k/stage3/patches.bin"
# (A sweep kept: the list holds its error after the first, so that one ends with a comma.)
check "stage 3 swept the boundaries" bash -c "grep -A1 '\"sweeps\": \\[' '$WORK/run_h/stage3/surface.json' | grep -q '[0-9],\$'"
rm -rf "$WORK/run_k"
kill_when 'stage3/sweeps.bin' "${MAP3[@]}"
check "killed during stage 3's sweeps, before its end" test ! -e "$WORK/run_k/stage3"
expect 0 "resume in stage 3's sweeps" -- "$BISCALE" --quiet "${MAP3[@]}" --out "$WORK/run_k" --resume
check "killed in the sweeps and resumed: byte-identical" cmp -s "$WORK/run_h/stage3/patches.bin" "$WORK/run_k/stage3/patches.bin"
check "... and heights" cmp -s "$WORK/run_h/stage3/heights.exr" "$WORK/run_k/stage3/heights.exr"
expect 2 "map: a negative --sweeps" -- "$BISCALE" "${MAP3[@]}" --sweeps -1 --out "$WORK/run_bad"
check "bad --sweeps: nothing written" test ! -e "$WORK/run_bad"
# The printers' files of that surface.
expect 0 "print" -- "$BISCALE" --quiet print --surface "$WORK/run_f" --gamut "$G" --out "$WORK/print"
check "print reports the block" stdout_has "print: block"
check "print files" test -s "$WORK/print/print.stl" -a -s "$WORK/print/print.3mf" -a -s "$WORK/print/inks.tif" -a -s "$WORK/print/preview.png" -a -s "$WORK/print/print.json"
check "print.json: the STL's SHA-256" grep -q "$(sha256sum "$WORK/print/print.stl" | cut -c1-64)" "$WORK/print/print.json"
check "print.json: the 3MF's SHA-256" grep -q "$(sha256sum "$WORK/print/print.3mf" | cut -c1-64)" "$WORK/print/print.json"
check "print.json: the ink image's SHA-256" grep -q "$(sha256sum "$WORK/print/inks.tif" | cut -c1-64)" "$WORK/print/print.json"
# The STL read by an independent reader (Debian's admesh): one closed shell
# per part, no edge used backwards, no normal or facet to fix, and the volume
# print.json states.
if ! command -v admesh >/dev/null; then
  failed=$((failed + 1))
  echo "FAIL: print.stl in admesh: admesh is not installed (scripts/install-deps.sh installs it)"
else
  admesh "$WORK/print/print.stl" >"$WORK/admesh.txt" 2>&1
  check "admesh: every facet connected" grep -qE "Total disconnected facets +: +0 +0" "$WORK/admesh.txt"
  for field in "Backwards edges" "Normals fixed" "Facets reversed" "Edges fixed" "Degenerate facets" "Facets added"; do
    check "admesh: $field 0" grep -qE "$field +: +0$" "$WORK/admesh.txt"
  done
  check "admesh: the volume of print.json" python3 -c "
import json, re, sys
v = float(re.search(r'Volume +: +([0-9.]+)', open('$WORK/admesh.txt').read()).group(1))
want = json.load(open('$WORK/print/print.json'))['stl']['volume_mm3']
sys.exit(0 if abs(v - want) <= 1e-4 * want else 1)"
fi
expect 1 "print refuses an existing folder" -- "$BISCALE" print --surface "$WORK/run_f" --gamut "$G" --out "$WORK/print"
check "existing print: one line" one_line_stderr
expect 1 "print: not a surface" -- "$BISCALE" print --surface "$WORK/run_g/stage1" --gamut "$G" --out "$WORK/print2"
check "not a surface: explained" stderr_has "run 'biscale map' through stage 3"
expect 2 "print: unknown light ink" -- "$BISCALE" print --surface "$WORK/run_f" --gamut "$G" --out "$WORK/print2" --light-ink Q
expect 2 "print: base too thin" -- "$BISCALE" print --surface "$WORK/run_f" --gamut "$G" --out "$WORK/print2" --base-mm 0
check "refused prints wrote nothing" test ! -e "$WORK/print2"
# The predicted appearance of that surface beside its input (the run's, found
# through run.json), under a point light and the bundled environment map.
RENDER=(render --surface "$WORK/run_f" --gamut "$G" --light point:40,210 --light "env:$SAMPLES/env/courtyard.exr" --degrees --env-grid 4x16)
expect 0 "render" -- "$BISCALE" --quiet --threads 2 "${RENDER[@]}" --side-by-side --out "$WORK/render"
check "render reports both lights" stdout_has "light2 env:"
for f in light1-input.exr light1-predicted.exr light1-difference.exr light1-predicted.png light2-side_by_side.png render.json; do
  check "render wrote $f" test -s "$WORK/render/$f"
done
expect 0 "render, one thread" -- "$BISCALE" --quiet --threads 1 "${RENDER[@]}" --out "$WORK/render1"
check "render: 1 and 2 threads byte-identical" cmp -s "$WORK/render/light2-predicted.exr" "$WORK/render1/light2-predicted.exr"
expect 0 "render the input alone" -- "$BISCALE" --quiet render --svbrdf "$WORK/sv4" --out "$WORK/render_in"
check "input alone: no prediction" test -s "$WORK/render_in/light1-input.png" -a ! -e "$WORK/render_in/light1-predicted.exr"
expect 2 "render: an environment that is not an EXR" -- "$BISCALE" "${RENDER[@]}" --light "env:$WORK/print/preview.png" --out "$WORK/render2"
check "not an EXR: explained" stderr_has "OpenEXR"
expect 2 "render: unknown light" -- "$BISCALE" "${RENDER[@]}" --light spot:1,2 --out "$WORK/render2"
expect 2 "render: light below the horizon" -- "$BISCALE" "${RENDER[@]}" --light point:95,0 --out "$WORK/render2"
expect 2 "render: side by side without a surface" -- "$BISCALE" render --svbrdf "$WORK/sv4" --side-by-side --out "$WORK/render2"
cp -r "$WORK/run_f/stage3" "$WORK/damaged_surface"
truncate -s 100 "$WORK/damaged_surface/heights.exr"
expect 1 "render: a damaged surface" -- "$BISCALE" render --surface "$WORK/damaged_surface" --gamut "$G" --out "$WORK/render2"
check "damaged surface: one line naming the file" stderr_has "heights.exr"
check "refused renders wrote nothing" test ! -e "$WORK/render2"
# A report of that run, with its print; then a real headless browser loads
# it: no console message, every picture decodes. The browser runs in a
# network namespace that holds nothing but lo where one can be made, and is
# told to resolve no name and use a dead loopback proxy in any case.
expect 0 "report" -- "$BISCALE" --quiet report "$WORK/run_f" --print "$WORK/print" --light point:30,0 --light "env:$SAMPLES/env/courtyard.exr" --degrees --env-grid 4x16 --subdivisions 8 --out "$WORK/report"
check "report.html" test -s "$WORK/report/report.html"
check "report: nothing from the network" bash -c "! grep -qiE '(src|href)=\"?(https?:)?//' '$WORK/report/report.html'"
check "report: the STL's SHA-256" grep -q "$(sha256sum "$WORK/print/print.stl" | cut -c1-64)" "$WORK/report/report.html"
check "report: stage 3's error maps" test -s "$WORK/report/images/stage3-error_before.png" -a -s "$WORK/report/images/gamut.png"
# A gamut whose N_m was chosen from the data: its report shows the size curve.
expect 0 "map on a gamut sized from the data" -- "$BISCALE" --quiet map --svbrdf "$WORK/sv4" --gamut "$WORK/inks_auto.gamut" --nh 2 --rounds 1 --block-pixels 4 --stages 1 --out "$WORK/run_auto"
expect 0 "report of that run" -- "$BISCALE" --quiet report "$WORK/run_auto" --light point:30,0 --degrees --subdivisions 8 --out "$WORK/report_auto"
check "report: the basis size curve" bash -c "test -s '$WORK/report_auto/images/basis_sizes.png' && grep -q 'images/basis_sizes.png' '$WORK/report_auto/report.html'"
expect 1 "report refuses an existing folder" -- "$BISCALE" report "$WORK/run_f" --out "$WORK/report"
expect 1 "report: not a run folder" -- "$BISCALE" report "$WORK/print" --out "$WORK/report2"
check "not a run folder: explained" stderr_has "no run.json"
browser() {  # browser OUTPUT ARGS...: chromium's stdout in OUTPUT, its log in OUTPUT.log
  local output=$1
  shift
  local cmd=(chromium --headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking
    --disable-component-update --disable-sync --disable-default-apps --proxy-server=127.0.0.1:9
    "--host-resolver-rules=MAP * ~NOTFOUND" "--user-data-dir=$WORK/chromium-profile" --enable-logging=stderr --v=0 "$@")
  if unshare -n true 2>/dev/null; then
    timeout 120 unshare -n "${cmd[@]}" >"$output" 2>"$output.log"
  else
    timeout 120 "${cmd[@]}" >"$output" 2>"$output.log"
  fi
}
if ! command -v chromium >/dev/null; then
  failed=$((failed + 1))
  echo "FAIL: report in a browser: chromium is not installed (scripts/install-deps.sh installs it)"
else
  images=$(grep -o "<img " "$WORK/report/report.html" | wc -l)
  browser "$WORK/dom" --virtual-time-budget=5000 --dump-dom "file://$WORK/report/report.html"
  check "report in a browser: all $images pictures decode" grep -q "data-images=\"$images/$images\"" "$WORK/dom"
  check "report in a browser: no console message" bash -c "! grep -q ':CONSOLE' '$WORK/dom.log'"
  check "report in a browser: more than a handful of pictures" test "$images" -ge 10
  if [[ -n $ARTIFACTS ]]; then
    mkdir -p "$ARTIFACTS"
    browser "$WORK/shot" --hide-scrollbars --window-size=1280,2400 "--screenshot=$ARTIFACTS/report_screenshot.png" "file://$WORK/report/report.html"
    check "report screenshot kept" test -s "$ARTIFACTS/report_screenshot.png"
  fi
  # The check itself: a picture moved away is counted as not decoded.
  mv "$WORK/report/images/gamut.png" "$WORK/gamut_moved.png"
  browser "$WORK/dom2" --virtual-time-budget=5000 --dump-dom "file://$WORK/report/report.html"
  check "report in a browser: a missing picture is noticed" grep -q "data-images=\"$((images - 1))/$images\"" "$WORK/dom2"
fi
expect 2 "map: no stage 4" -- "$BISCALE" "${MAP2[@]}" --out "$WORK/run_m" --stages 4
expect 2 "map: --svbrdf is required" -- "$BISCALE" map --gamut "$G" --out "$WORK/run_m"
expect 2 "map: bad shape tolerance" -- "$BISCALE" "${MAP[@]}" --out "$WORK/run_m" --shape-tolerance 0

# Response calibration from an exposure stack of PNGs (the slice pictures of
# a Lambertian at four exposures are a smooth, static scene).
for e in 0.25 0.5 1 2; do
  expect 0 "stack image $e" -- "$BISCALE" brdf slice --brdf '{"model":"lambertian","albedo":0.6}' --size 64 --exposure "$e" --out "$WORK/stack_$e"
done
expect 0 "calibrate response" -- "$BISCALE" calibrate response --images "$WORK"/stack_0.25/slice.png "$WORK"/stack_0.5/slice.png \
  "$WORK"/stack_1/slice.png "$WORK"/stack_2/slice.png --exposures 0.25,0.5,1,2 --out "$WORK/response.json"
check "response file" bash -c "grep -q biscale-camera-response '$WORK/response.json'"
expect 2 "calibrate: exposures must match images" -- "$BISCALE" calibrate response --images "$WORK"/stack_1/slice.png "$WORK"/stack_2/slice.png --exposures 1 --out "$WORK/r2.json"

echo "slowest commands (wall seconds):"
sort -rn "$WORK/times" | head -12 | sed 's/^/  /'
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
