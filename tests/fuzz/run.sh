#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (default 60) with cargo fuzz (libFuzzer) and
# reports each one's executions, speed and coverage. Crashes, panics and hangs (over 10 s per
# input) are saved under tests/fuzz/artifacts/<target>/ and make the script fail; each one
# found becomes a regression input in tests/fuzz/regressions/<target>/, which
# tests/fuzz_regressions.rs replays on every `cargo test`.
#
# Needs cargo-fuzz (`cargo install cargo-fuzz --locked`). libFuzzer needs nightly compiler
# flags; the one stable toolchain gives them through RUSTC_BOOTSTRAP=1, set here for these
# builds only. No sanitizer (-s none): the crate is safe Rust (its one unsafe block is a
# bounds-checked conversion), so a memory error would be a panic, which libFuzzer catches.
#
# Seeds: the committed tests/fuzz/seeds/, the regressions, and the first 4 KiB of the real
# data sets in data/ (headers and the start of their data), copied into the git-ignored
# corpus at run time.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds="${1:-60}"
targets=(${TARGETS:-nrrd nifti raw tf render})
export RUSTC_BOOTSTRAP=1
fuzz=tests/fuzz
data=data
cargo fuzz build --fuzz-dir "$fuzz" -s none --release 2>&1 | tail -1
status=0
printf "%-8s %12s %10s %8s %8s  %s\n" target executions "exec/s" cov ft result
for t in "${targets[@]}"; do
  corpus="$fuzz/corpus/$t"
  mkdir -p "$corpus" "$fuzz/artifacts/$t"
  [ -d "$fuzz/seeds/$t" ] && cp -n "$fuzz/seeds/$t"/* "$corpus/" 2>/dev/null || true
  [ -d "$fuzz/regressions/$t" ] && cp -n "$fuzz/regressions/$t"/* "$corpus/" 2>/dev/null || true
  case "$t" in
    nrrd) for f in "$data"/*.nrrd; do head -c 4096 "$f" > "$corpus/data-$(basename "$f")"; done ;;
    nifti)
      head -c 4096 "$data/itk_t1_head.nii.gz" > "$corpus/data-head.nii.gz"
      gzip -dc "$data/itk_t1_head.nii.gz" 2>/dev/null | head -c 4096 > "$corpus/data-head.nii" || true ;;
    raw) head -c 4096 "$data/mitgcm_deep_convection_T_100x100x50_float32_be.bin" \
           > "$corpus/data-mitgcm.bin" ;;
  esac
  log="$fuzz/artifacts/$t/last.log"
  set +e
  cargo fuzz run --fuzz-dir "$fuzz" -s none --release "$t" "$corpus" -- \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
    -artifact_prefix="$fuzz/artifacts/$t/" -print_final_stats=1 > "$log" 2>&1
  rc=$?
  set -e
  runs="$(grep -o 'Done [0-9]* runs' "$log" | grep -o '[0-9]*' || echo 0)"
  speed="$(grep -o 'exec/s: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo 0)"
  cov="$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo 0)"
  ft="$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo 0)"
  if [ "$rc" -eq 0 ]; then result=ok; else result="FAILED (rc $rc, see $log)"; status=1; fi
  printf "%-8s %12s %10s %8s %8s  %s\n" "$t" "$runs" "$speed" "$cov" "$ft" "$result"
  if [ "$rc" -ne 0 ]; then
    grep -m5 -E "panicked|ERROR|SUMMARY|Test unit written" "$log" | sed 's/^/    /'
  fi
done
exit "$status"
