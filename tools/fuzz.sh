#!/usr/bin/env bash
# Fuzz the firmware's frame parser and message handlers with libFuzzer for N seconds.
#   tools/fuzz.sh [SECONDS=60] [extra libFuzzer flags...]
# CI runs `tools/fuzz.sh 60`; the documented long run is `tools/fuzz.sh 3600`.
# Builds build/fuzz/fuzz_link (clang + libclang-rt-14-dev), starts from the committed seeds in
# firmware/fuzz/corpus (never written to) plus the working corpus build/fuzz/corpus, and leaves
# crash/timeout/leak inputs in build/fuzz/artifacts/. Exit 0 only if nothing was found.
# Reproduce a finding: build/fuzz/fuzz_link build/fuzz/artifacts/crash-<sha1>
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECONDS_TO_RUN="${1:-60}"
shift || true
if ! [[ "$SECONDS_TO_RUN" =~ ^[0-9]+$ ]] || [ "$SECONDS_TO_RUN" -lt 1 ]; then
    echo "tools/fuzz.sh: '$SECONDS_TO_RUN' is not a whole number of seconds; e.g. tools/fuzz.sh 60" >&2
    exit 2
fi
if ! command -v clang++ >/dev/null; then
    echo "tools/fuzz.sh: clang++ not found; install it: apt-get install -y --no-install-recommends clang libclang-rt-14-dev" >&2
    exit 2
fi
BUILD="${BUILD:-$ROOT/build}"
PYTHON="${PYTHON:-$ROOT/.venv/bin/python}"
make -s -C "$ROOT/firmware" BUILD="$BUILD" PYTHON="$PYTHON" fuzz
FUZZ_DIR="$BUILD/fuzz"
ARTIFACTS="$FUZZ_DIR/artifacts"
WORK_CORPUS="$FUZZ_DIR/corpus"
mkdir -p "$ARTIFACTS" "$WORK_CORPUS"
rm -f "$ARTIFACTS"/crash-* "$ARTIFACTS"/timeout-* "$ARTIFACTS"/leak-* "$ARTIFACTS"/oom-*
set +e
"$FUZZ_DIR/fuzz_link" -max_total_time="$SECONDS_TO_RUN" -max_len=4096 -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$ARTIFACTS/" "$@" "$WORK_CORPUS" "$ROOT/firmware/fuzz/corpus"
rc=$?
set -e
found=$(find "$ARTIFACTS" -maxdepth 1 -type f | wc -l)
if [ "$rc" -ne 0 ] || [ "$found" -ne 0 ]; then
    echo "tools/fuzz.sh: fuzzer exit $rc, $found finding(s) in $ARTIFACTS; reproduce with $FUZZ_DIR/fuzz_link <file>" >&2
    exit 1
fi
echo "tools/fuzz.sh: ${SECONDS_TO_RUN} s, no findings"
