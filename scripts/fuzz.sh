#!/usr/bin/env bash
# Fuzz stlc's input readers with libFuzzer (cargo-fuzz), each for a bounded time.
#
#   scripts/fuzz.sh TARGET SECONDS [LIBFUZZER-FLAG...]   one target, e.g. `scripts/fuzz.sh trace 600`
#   scripts/fuzz.sh all SECONDS                          every target, one after another
#   scripts/fuzz.sh list                                 the targets
#
# Needs the nightly toolchain (`rustup toolchain install nightly`); installs cargo-fuzz with
# `cargo install cargo-fuzz --locked` when it is missing. The seed corpus of each target is
# fuzz/corpus/TARGET (committed, read only); what libFuzzer finds goes to
# target/fuzz-corpus/TARGET, and a crashing input to fuzz/artifacts/TARGET/ (reproduce it with
# `cargo +nightly fuzz run TARGET FILE` in fuzz/, then add it to tests/fuzz-regressions/TARGET/).
# FUZZ_SANITIZER=none builds without AddressSanitizer (faster to build; the readers are safe
# Rust). Each run ends with libFuzzer's `Done N runs in S second(s)` line.
set -euo pipefail
cd "$(dirname "$0")/.."

targets() {
  sed -n 's/^name = "\(.*\)"$/\1/p' fuzz/Cargo.toml | grep -v '^stlc-fuzz$'
}

usage() {
  sed -n '2,8p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[ $# -ge 1 ] || usage
if [ "$1" = list ]; then
  targets
  exit 0
fi
[ $# -ge 2 ] || usage
target=$1
seconds=$2
shift 2
case "$seconds" in
  ''|*[!0-9]*) echo "fuzz.sh: SECONDS must be a whole number, got '$seconds'" >&2; exit 2 ;;
esac

if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "fuzz.sh: the nightly toolchain is missing: rustup toolchain install nightly" >&2
  exit 2
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "fuzz.sh: installing cargo-fuzz" >&2
  cargo install cargo-fuzz --locked
fi

run_one() {
  local t=$1
  shift
  if ! targets | grep -qx "$t"; then
    echo "fuzz.sh: no target '$t'; the targets are: $(targets | tr '\n' ' ')" >&2
    exit 2
  fi
  local scratch="target/fuzz-corpus/$t"
  mkdir -p "$scratch"
  echo "fuzz.sh: $t for ${seconds}s" >&2
  (cd fuzz && cargo +nightly fuzz run --sanitizer "${FUZZ_SANITIZER:-address}" "$t" \
    "../$scratch" "corpus/$t" -- \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 "$@")
}

if [ "$target" = all ]; then
  for t in $(targets); do
    run_one "$t" "$@"
  done
else
  run_one "$target" "$@"
fi
