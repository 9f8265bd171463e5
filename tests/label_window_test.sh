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

cat > "$work/drive.sh" <<EOF2
set -eu
"$mimic" label "$work/rec" --view-size 320 > "$work/out.txt" 2>&1 &
pid=\$!
w=""
for i in \$(seq 100); do
  w=\$(xdotool search --name "mimic label" 2>/dev/null | head -1 || true)
  [ -n "\$w" ] && break
  sleep 0.1
done
[ -n "\$w" ] || { echo "no window appeared"; kill \$pid; exit 1; }
sleep 0.5
# The view is 320x240 (80x60 enlarged 4x): click at (80, 180) = (0.25, 0.75) of frame 1.
xdotool mousemove --window "\$w" 80 180 click 1
sleep 0.3
xdotool key --window "\$w" s      # frame 2: not in the frame
sleep 0.3
xdotool mousemove --window "\$w" 240 60 click 1   # frame 3 at (0.75, 0.25)
sleep 0.3
xdotool key --window "\$w" q
wait \$pid
EOF2
timeout 90 xvfb-run -a bash "$work/drive.sh"
cat "$work/out.txt"
grep -q "5 frames; hand 2 labelled, 1 absent" "$work/out.txt"
# The clicks landed where they were made (u, v within half a view pixel).
awk -F, 'NR == 2 { exit !($1 == "images/000000.png" && $2 > 0.249 && $2 < 0.254 && $3 > 0.749 && $3 < 0.754) }' "$work/rec/labels.csv"
awk -F, 'NR == 3 { exit !($1 == "images/000002.png" && $2 > 0.749 && $2 < 0.754 && $3 > 0.249 && $3 < 0.254) }' "$work/rec/labels.csv"
echo "label window: ok"
