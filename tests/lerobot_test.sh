#!/usr/bin/env bash
# `mimic export lerobot` read back by hyparquet and ffprobe (issue 23): a short run whose
# evaluate stage keeps its episodes, exported, every table checked against steps.csv; and the
# mistakes a user makes get errors that name the file and the field.
# usage: lerobot_test.sh MIMIC SOURCE_DIR JS_DIR WORK_DIR
set -euo pipefail
mimic=$1 src=$2 js=$3 work=$4
rm -rf "$work"
mkdir -p "$work"
fail() { echo "FAIL: $*" >&2; exit 1; }
sed "s|\.\./\.\./configs|$src/configs|; s|episodes: 3, view_size: 64}|episodes: 3, view_size: 64, save_episodes: true, episode_task: \"follow the hand's path\"}|" \
  "$src/tests/data/streams.yaml" > "$work/pipeline.yaml"
grep -q "save_episodes: true" "$work/pipeline.yaml" || fail "the test pipeline did not get save_episodes"
"$mimic" run "$work/pipeline.yaml" --run-dir "$work/run" -q
"$mimic" export lerobot "$work/run" -o "$work/dataset"
node "$js/read_lerobot.mjs" "$work/dataset" "$work/run/03_evaluate/episodes"
# Again into the same folder: the earlier export is replaced.
"$mimic" export lerobot "$work/run/03_evaluate/episodes" -o "$work/dataset" > /dev/null
node "$js/read_lerobot.mjs" "$work/dataset" "$work/run/03_evaluate/episodes" > /dev/null

# Mistakes: each a clear error, exit status 1, nothing written over.
expect_error() {  # expect_error TEXT COMMAND...
  local text=$1; shift
  local out status=0
  out=$("$@" 2>&1) || status=$?
  [ "$status" -ne 0 ] || fail "'$*' succeeded"
  grep -qF -- "$text" <<<"$out" || fail "'$*' said: $out (expected: $text)"
}
sed 's/save_episodes: true, //' "$work/pipeline.yaml" > "$work/plain.yaml"
"$mimic" run "$work/plain.yaml" --run-dir "$work/plain" -q
expect_error "save_episodes: true" "$mimic" export lerobot "$work/plain" -o "$work/out1"
mkdir -p "$work/notes" && echo keep > "$work/notes/mine.txt"
expect_error "holds files and is not an export of mimic" "$mimic" export lerobot "$work/run" -o "$work/notes"
[ -f "$work/notes/mine.txt" ] || fail "an export wrote over a folder that was not a dataset"
cp -r "$work/run/03_evaluate/episodes" "$work/bad"
sed -i '3s/^\([^,]*,[^,]*,[^,]*,[^,]*\),[^,]*/\1,oops/' "$work/bad/steps.csv"
expect_error "steps.csv:3: column 'state.shoulder_yaw' is 'oops'" "$mimic" export lerobot "$work/bad" -o "$work/out2"
# A recording (mimic record): one episode of frames at the rate of their time stamps.
"$mimic" record "$src/configs/preview.yaml" -o "$work/recording" --frames 40 > /dev/null
"$mimic" export lerobot "$work/recording" -o "$work/recorded"
node "$js/read_lerobot.mjs" "$work/recorded" "$work/recording"
echo "lerobot: ok"
