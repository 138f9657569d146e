#!/usr/bin/env bash
# A GigE Vision capture over loopback: Aravis's fake GigE camera
# (arv-fake-gv-camera-0.8) on 127.0.0.1, discovered and captured from by
# biscale, all inside a network namespace that holds nothing but lo, so
# that no discovery broadcast leaves the machine.
# Usage: gige_loopback.sh BISCALE SAMPLES_DIR   (needs root for unshare -n)
set -euo pipefail
BISCALE=$1
SAMPLES=$(cd "$2" && pwd)
if ! unshare -n true 2>/dev/null; then
  echo "gige_loopback: cannot create a network namespace (needs root); not run" >&2
  exit 77
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
python3 "$(dirname "$0")/fake_camera_rig.py" "$SAMPLES" "$WORK/rig.json" 3
exec unshare -n bash -s "$BISCALE" "$WORK" <<'NS'
set -euo pipefail
BISCALE=$1
WORK=$2
ip link set lo up
links=$(ip -o link show | wc -l)
[[ $links -eq 1 ]] || { echo "gige_loopback: the namespace has $links links, expected only lo" >&2; exit 1; }
arv-fake-gv-camera-0.8 -i 127.0.0.1 >"$WORK/fake.log" 2>&1 &
echo $! >"$WORK/fake.pid"
trap 'kill "$(cat "$WORK/fake.pid")" 2>/dev/null || true' EXIT
sleep 1
"$BISCALE" cameras --interfaces gige >"$WORK/cameras.txt"
id=$(grep -o '^aravis:[^ ]*' "$WORK/cameras.txt" | head -1)
[[ -n $id ]] || { echo "gige_loopback: no GigE camera found:" >&2; cat "$WORK/cameras.txt" >&2; exit 1; }
"$BISCALE" --quiet capture --rig "$WORK/rig.json" --camera "$id" --interfaces gige --stage command --stage-command true --out "$WORK/session"
python3 - "$WORK/session/session.json" "$id" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
assert m["status"] == "complete", m["status"]
assert len(m["frames"]) == 3, len(m["frames"])
assert m["camera"]["id"] == sys.argv[2], m["camera"]
print("gige_loopback: captured 3 frames from", sys.argv[2], "over 127.0.0.1:", m["camera"]["settings"]["model"])
PY
# The camera power-cycled while the light moves to step 1: biscale must
# notice the missing frames, open the camera anew and finish the session.
cat >"$WORK/power_cycle.sh" <<EOS
#!/usr/bin/env bash
[[ \$1 == 1 ]] || exit 0
kill "\$(cat '$WORK/fake.pid')"
sleep 0.5
arv-fake-gv-camera-0.8 -i 127.0.0.1 >>'$WORK/fake.log' 2>&1 &
echo \$! >'$WORK/fake.pid'
sleep 1
EOS
"$BISCALE" --quiet capture --rig "$WORK/rig.json" --camera "$id" --interfaces gige --stage command \
  --stage-command "bash '$WORK/power_cycle.sh' {step}" --out "$WORK/session2"
python3 - "$WORK/session2/session.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
assert m["status"] == "complete" and len(m["frames"]) == 3, (m["status"], len(m["frames"]))
print("gige_loopback: the session survived the camera's power cycle at step 1")
PY
NS
