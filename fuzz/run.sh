#!/usr/bin/env bash
# Runs every fuzz target (or those named) for a bounded time each and prints
# how many inputs each executed and whether it found anything.
#
#   fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]     (default 120 s, all targets)
#
# cargo-fuzz builds with sanitizer flags (-Z...) that only a nightly compiler
# accepts; RUSTC_BOOTSTRAP=1 lets the stable compiler accept them too, so no
# second toolchain is needed. cargo-fuzz itself is installed from crates.io
# when missing.
#
# The committed seeds (fuzz/corpus/<target>, written by
# `cargo run --example fuzz_seeds -- fuzz/corpus`) are read but never
# written: what the fuzzer learns goes to fuzz/target/corpus/<target>.
# Findings go to fuzz/artifacts/<target>/; reproduce one with
#   RUSTC_BOOTSTRAP=1 cargo fuzz run -O <target> fuzz/artifacts/<target>/<file>
set -euo pipefail
cd "$(dirname "$0")"
export RUSTC_BOOTSTRAP=1

secs=${1:-120}
shift || true
all=(config_toml protocol_line image_decode raw_analysis)
targets=("${@:-${all[@]}}")

if ! cargo fuzz --version >/dev/null 2>&1; then
  cargo install cargo-fuzz --locked
fi

# Longest input per target: a request line up to the server's line limit,
# images and raw buffers up to 256 KiB (a 512×512 raw frame plus header).
max_len() {
  case $1 in
    config_toml) echo 16384 ;;
    protocol_line) echo 65536 ;;
    *) echo 262149 ;;
  esac
}

mkdir -p target/logs
status=0
summary=()
for t in "${targets[@]}"; do
  mkdir -p "target/corpus/$t" "artifacts/$t"
  cargo fuzz build -O "$t"
  log="target/logs/$t.log"
  set +e
  # -rss_limit_mb: an input that makes the process hold more than 2 GiB is
  # a finding (the image limits must stop it first); -timeout: so is one
  # that takes longer than 10 s.
  cargo fuzz run -O "$t" "target/corpus/$t" "corpus/$t" -- \
    -max_total_time="$secs" -max_len="$(max_len "$t")" \
    -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  found=$(find "artifacts/$t" -type f | wc -l)
  if [ $rc -ne 0 ] || [ "$found" -ne 0 ]; then
    status=1
    summary+=("$t: $runs inputs in ${secs} s, FAILED (exit $rc, $found artifact(s) in fuzz/artifacts/$t; log $log)")
  else
    summary+=("$t: $runs inputs in ${secs} s, no finding")
  fi
done
printf '%s\n' "${summary[@]}"
exit $status
