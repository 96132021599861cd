#!/usr/bin/env bash
# Soak run: FRAMES frames (default 10000) through a real `fibregrasp serve`
# (a looping replay of generated 640x512 scenes at a high frame rate: smaller
# and faster than the camera's, so that 10,000 frames take minutes, not
# hours) with subscribers and `latest` clients attached (`fibregrasp
# bench-server`). Samples the service's resident memory and open file
# descriptors as it goes, then checks that its counters add up. Not part of
# `make test`: it takes minutes. Exit status 1 if memory or descriptors grew
# or the counters disagree.
#
#   benches/soak.sh [FRAMES] [FPS]        (defaults 10000 and 60)
#
# FIBREGRASP=path/to/fibregrasp uses that binary instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
frames=${1:-10000}
fps=${2:-60}
if [ -z "${FIBREGRASP:-}" ]; then
  cargo build --release --quiet
  FIBREGRASP=target/release/fibregrasp
fi
work=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$work"' EXIT

"$FIBREGRASP" synth --out "$work/scenes" --count 20 --size 640x512 --fibres 3..8 --no-ring >/dev/null
"$FIBREGRASP" serve --listen 127.0.0.1:0 --fps "$fps" --replay "$work/scenes" \
  >"$work/serve.out" 2>"$work/serve.err" &
pid=$!
for _ in $(seq 100); do
  grep -q '^listening on ' "$work/serve.out" 2>/dev/null && break
  sleep 0.1
done
addr=$(sed -n 's/^listening on //p' "$work/serve.out" | head -1)
[ -n "$addr" ] || { echo "the service did not start:"; cat "$work/serve.err"; exit 1; }

status() { "$FIBREGRASP" query --addr "$addr" status; }
field() { python3 -c "import json,sys; d=json.load(sys.stdin); print($1)"; }
sample() {
  local rss fds received
  rss=$(awk '/^VmRSS:/ {print $2}' "/proc/$pid/status")
  fds=$(ls "/proc/$pid/fd" | wc -l)
  received=$(status | field 'd["frames"]["received"]')
  echo "$received $rss $fds"
}

# The clients come in rounds of 30 s (bench-server runs for a fixed time)
# until the service has received FRAMES frames: a busy machine may replay
# slower than FPS, and every round opens and closes its connections again,
# which is what a descriptor leak needs to show. Memory and descriptors are
# sampled every 10 s during the rounds and between rounds, with no client
# connected: those idle samples are what must not grow.
limit=$(( 3 * frames / fps + 120 ))
echo "soak: $frames frames at $fps fps into $addr, 8 subscribers + 4 latest clients in rounds of 30 s"
echo "frames_received rss_kib open_fds" | tee "$work/samples"
: >"$work/idle"
: >"$work/bench.out"
start=$SECONDS
rounds=0
while [ "$(status | field 'd["frames"]["received"]')" -lt "$frames" ]; do
  if [ $(( SECONDS - start )) -gt "$limit" ]; then
    echo "fewer than $frames frames in $limit s"; exit 1
  fi
  "$FIBREGRASP" bench-server --addr "$addr" --subscribers 8 --clients 4 --seconds 30 \
    >"$work/round.out" 2>&1 &
  bench=$!
  while kill -0 "$bench" 2>/dev/null; do
    sleep 10
    sample | tee -a "$work/samples"
  done
  wait "$bench" || { echo "bench-server reported broken connections"; cat "$work/round.out"; exit 1; }
  cat "$work/round.out" >>"$work/bench.out"
  rounds=$(( rounds + 1 ))
  sleep 1
  sample >>"$work/idle"
done
echo "$rounds rounds in $(( SECONDS - start )) s; service idle between rounds (frames_received rss_kib open_fds):"
cat "$work/idle"
grep -E '^ *(latest|subscribe):' "$work/bench.out"
final=$(status)
echo "$final" | field 'json.dumps(d["frames"])'

fail=0
python3 - "$work/idle" "$final" "$frames" <<'PY' || fail=1
import json, sys
rows = [list(map(int, l.split())) for l in open(sys.argv[1]).read().splitlines() if l.strip()]
status, want = json.loads(sys.argv[2]), int(sys.argv[3])
f = status["frames"]
ok = True
total = f["analysed"] + f["failed"] + f["dropped"] + f["skipped"] + f["in_flight"]
print(f"counters: received {f['received']} = analysed {f['analysed']} + failed {f['failed']} "
      f"+ dropped {f['dropped']} + skipped {f['skipped']} + in flight {f['in_flight']} ({total})")
if f["received"] != total:
    print("counters do not add up"); ok = False
if f["received"] < want:
    print(f"only {f['received']} frames received, wanted {want}"); ok = False
if f["failed"] != 0:
    print(f"{f['failed']} analyses failed"); ok = False
# Idle memory and descriptors after the first round (warm-up) against the
# last: allow 10 % (or 8 MiB) of noise in memory, none in descriptors.
warm, end = rows[0], rows[-1]
print(f"idle rss after the first round {warm[1]} KiB, after the last {end[1]} KiB; "
      f"idle open fds {warm[2]} -> {end[2]} (max {max(r[2] for r in rows)})")
if end[1] > max(warm[1] * 1.10, warm[1] + 8192):
    print("memory grew"); ok = False
if end[2] > warm[2]:
    print("file descriptors grew"); ok = False
sys.exit(0 if ok else 1)
PY
kill -TERM "$pid"; wait "$pid" || true
[ $fail -eq 0 ] && echo "soak: held" || echo "soak: FAILED"
exit $fail
