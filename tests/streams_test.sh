#!/usr/bin/env bash
# The run's streams read back by other people's readers (issue 23):
#   1. the MCAP recording (--record-mcap) read by @mcap/core, streaming and indexed, every
#      message checked against its channel's schema;
#   2. the live view (--live) read by @foxglove/ws-protocol's client, which disconnects and
#      reconnects, while another viewer subscribes to everything and never reads;
#   3. the run with both gives the same figures as the run without (same seed);
#   4. Ctrl-C mid-run still leaves a complete, readable recording.
# usage: streams_test.sh MIMIC SOURCE_DIR JS_DIR WORK_DIR
set -euo pipefail
mimic=$1 src=$2 js=$3 work=$4
rm -rf "$work"
mkdir -p "$work"
pipeline="$src/tests/data/streams.yaml"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# Without any sink.
"$mimic" run "$pipeline" --run-dir "$work/plain" -q

# With the recording and the live view; the run waits for the first viewer.
"$mimic" run "$pipeline" --run-dir "$work/streamed" --record-mcap --live 0 --live-wait 60 > "$work/streamed.log" 2>&1 &
run=$!
pids+=("$run")
url=""
for _ in $(seq 1 200); do
  url=$(grep -o 'ws://127.0.0.1:[0-9]*' "$work/streamed.log" | head -1 || true)
  [ -n "$url" ] && break
  sleep 0.05
done
[ -n "$url" ] || { cat "$work/streamed.log"; fail "the live view never said where it listens"; }
node "$js/stalled_client.mjs" "$url" &
pids+=("$!")
node "$js/live_client.mjs" "$url" --need /train/camera --need /train/camera/annotations --need /train/reward \
  --need /train/joint_states --need /train/action --need /train/observation || { cat "$work/streamed.log"; fail "live view"; }
wait "$run" || { cat "$work/streamed.log"; fail "the streamed run failed"; }
grep -q "live view: closed" "$work/streamed.log" || fail "the live view was not closed"

node "$js/read_mcap.mjs" "$work/streamed/streams.mcap" --min-messages 1000 \
  --topic /train/camera --topic /train/camera/annotations --topic /train/estimate --topic /train/joint_states \
  --topic /train/action --topic /train/observation --topic /train/reward --topic /train/episode \
  --topic /eval/camera --topic /eval/reward --topic /eval/episode

# The same figures: every column of metrics.csv but the wall-clock seconds, every evaluation.
strip() { python3 -c 'import csv,sys
r=list(csv.reader(open(sys.argv[1])))
i=r[0].index("seconds") if "seconds" in r[0] else -1
for row in r: print(",".join(v for k,v in enumerate(row) if k!=i))' "$1"; }
diff <(strip "$work/plain/02_train_policy/metrics.csv") <(strip "$work/streamed/02_train_policy/metrics.csv") ||
  fail "metrics.csv differs with the live view and the recording"
diff "$work/plain/03_evaluate/evaluation.csv" "$work/streamed/03_evaluate/evaluation.csv" ||
  fail "evaluation.csv differs with the live view and the recording"

# Ctrl-C during train_policy: exit status 130 and a complete recording.
sed 's/episodes: 8, eval_every/episodes: 100000, eval_every/' "$pipeline" > "$work/long.yaml"
sed -i "s|\.\./\.\./configs|$src/configs|" "$work/long.yaml"
"$mimic" run "$work/long.yaml" --run-dir "$work/stopped" --record-mcap > "$work/stopped.log" 2>&1 &
run=$!
pids+=("$run")
for _ in $(seq 1 600); do
  grep -q "train_policy" "$work/stopped.log" && break
  sleep 0.05
done
sleep 1.5
kill -INT "$run"
status=0
wait "$run" || status=$?
[ "$status" -eq 130 ] || { cat "$work/stopped.log"; fail "Ctrl-C gave exit status $status, not 130"; }
node "$js/read_mcap.mjs" "$work/stopped/streams.mcap" --topic /train/camera --topic /train/reward
echo "streams: ok"
