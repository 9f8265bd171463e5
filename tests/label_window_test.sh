#!/usr/bin/env bash
# mimic label as a person uses it: a real HighGUI window (under Xvfb), real mouse clicks and key
# presses (xdotool). Exit 77 (skipped) where xvfb-run or xdotool is missing.
set -euo pipefail
mimic="$1"
work="$2"
command -v xvfb-run > /dev/null && command -v xdotool > /dev/null || { echo "xvfb-run or xdotool missing: skipped"; exit 77; }
rm -rf "$work"
mkdir -p "$work"
cat > "$work/p.yaml" <<'YAML'
components:
  cam: {interface: camera, plugin: pattern_camera, params: {width: 80, height: 60}}
stages:
  - stage: preview
    params: {camera: cam}
YAML
"$mimic" record "$work/p.yaml" -o "$work/rec" --frames 5 > /dev/null
printf 'file,u,v,cell,kind,source\n' > "$work/rec/labels.csv"   # as a webcam recording: no labels
sed -i 's/"count": [0-9]*/"count": 0/' "$work/rec/manifest.json"   # (and its manifest counts none)

cat > "$work/drive.sh" <<'EOF2'
set -eu
mimic="$1"
work="$2"
"$mimic" label "$work/rec" --view-size 320 > "$work/out.txt" 2>&1 &
pid=$!
# The label window, looked up again before every action: HighGUI may replace the first window it
# maps (an event sent to the old id fails with BadWindow), so each action is retried on a fresh id.
window() { xdotool search --onlyvisible --name "mimic label" 2>/dev/null | tail -1 || true; }
act() {  # act VERB X Y | act key K: one xdotool action on the window, retried
  for attempt in 1 2 3 4 5; do
    w=$(window)
    if [ -n "$w" ]; then
      if [ "$1" = click ]; then
        xdotool mousemove --window "$w" "$2" "$3" click 1 && return 0
      else
        xdotool key --window "$w" "$2" && return 0
      fi
    fi
    sleep 0.3
  done
  echo "xdotool $* failed 5 times"; kill $pid; exit 1
}
for i in $(seq 300); do  # up to 30 s: Qt's first window under a full suite on two cores
  [ -n "$(window)" ] && break
  sleep 0.1
done
[ -n "$(window)" ] || { echo "no window appeared"; kill $pid; exit 1; }
sleep 1.5   # under load HighGUI may map the window before it shows the first frame
# The view is 320x240 (80x60 enlarged 4x): click at (80, 180) = (0.25, 0.75) of frame 1.
act click 80 180
sleep 0.5
act key s      # frame 2: not in the frame
sleep 0.5
act click 240 60   # frame 3 at (0.75, 0.25)
sleep 0.5
# q ends the program, which may destroy the window between xdotool's key-down and key-up: the
# key-up then fails with BadWindow although q was taken. So q is done when the program has ended.
for attempt in 1 2 3 4 5; do
  kill -0 $pid 2>/dev/null || break
  w=$(window)
  [ -n "$w" ] && xdotool key --window "$w" q 2>/dev/null || true
  for i in $(seq 20); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
done
kill -0 $pid 2>/dev/null && { echo "q did not end mimic label"; kill $pid; exit 1; }
wait $pid
EOF2
timeout 90 xvfb-run -a bash "$work/drive.sh" "$mimic" "$work" || { echo "--- mimic label printed:"; cat "$work/out.txt"; exit 1; }
cat "$work/out.txt"
grep -q "5 frames; hand 2 labelled, 1 absent" "$work/out.txt"
# The clicks landed where they were made (u, v within half a view pixel).
awk -F, 'NR == 2 { exit !($1 == "images/000000.png" && $2 > 0.249 && $2 < 0.254 && $3 > 0.749 && $3 < 0.754) }' "$work/rec/labels.csv"
awk -F, 'NR == 3 { exit !($1 == "images/000002.png" && $2 > 0.749 && $2 < 0.754 && $3 > 0.249 && $3 < 0.254) }' "$work/rec/labels.csv"
echo "label window: ok"
