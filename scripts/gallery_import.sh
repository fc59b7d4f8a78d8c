#!/usr/bin/env bash
# A gallery of N real-sized subjects over HTTP: import rate, size on disk, start-up time to
# /health/ready from a cold file and resident memory; then identify over HTTP on it
# (`scripts/gallery_identify.sh`).
#
#   scripts/gallery_import.sh N [BUNDLES_PER_REQUEST]      (default 10000 and 5000)
#
# Needs `cargo build --release --bin gaitkeeper --bench registry_scale` first. The bundles (the
# trained models of 07, 16, 35, 39 with their generation style, and perturbed copies; see
# benches/support) are written by the registry_scale bench and signed with a bundle key that the
# server is given. They are written to a file first, or with GK_STREAM=1 (for galleries whose
# bundles do not fit on the disk) streamed from the bench into the requests as it writes them,
# so the import then shares the cores with writing the bundles. The server runs release, on
# 127.0.0.1, with a fresh data folder under GK_WORK (default a new /tmp folder), which is left
# in place. "Cold" means every page of the
# store's files was dropped from the page cache (`dd iflag=nocache`, posix_fadvise DONTNEED):
# dropping all caches needs a privilege these machines do not give. GK_LOG=info keeps the
# server's start-up log lines (scoring mirror read ahead, registry loaded) in server-N.log.
set -euo pipefail
N=${1:-10000}
PER=${2:-5000}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=$ROOT/target/release/gaitkeeper
BENCH=$(ls -t "$ROOT"/target/release/deps/registry_scale-* | grep -v '\.d$' | head -1)
WORK=${GK_WORK:-$(mktemp -d /tmp/gk-gallery-XXXXXX)}
PORT=${GK_PORT:-18391}
URL=http://127.0.0.1:$PORT
random_hex() { od -An -tx1 -N32 /dev/urandom | tr -d ' \n'; }
ADMIN="gk_bench_$(random_hex)"
BUNDLE_KEY="bench:$(random_hex)"
DATA=$WORK/data-$N
BUNDLES=$WORK/bundles-$N.ndjson
mkdir -p "$WORK"
rm -rf "$DATA" "$WORK/server-$N.log"

# One request of the bundles on standard input; prints its wall time in seconds.
import_request() {
    local t0; t0=$(date +%s.%N)
    curl -sS --fail-with-body -H "Authorization: Bearer $ADMIN" \
        -H 'content-type: application/x-ndjson' -T - -X POST "$URL/v1/gallery/import" \
        >"$WORK/answer-$N.json"
    echo "$(date +%s.%N) - $t0" | bc
}

if [ -z "${GK_STREAM:-}" ]; then
    echo "writing $N bundles to $BUNDLES"
    GK_BUNDLES=$N GK_BUNDLES_OUT=$BUNDLES GK_BUNDLE_KEY=$BUNDLE_KEY "$BENCH"
    echo "bundles: $(du -h "$BUNDLES" | cut -f1) ($(( $(stat -c %s "$BUNDLES") / N )) bytes each)"
fi
rm -f "$WORK"/answer-*

PID=
start() {
    GAITKEEPER_ADMIN_KEY=$ADMIN GAITKEEPER_BUNDLE_KEY=$BUNDLE_KEY GAITKEEPER_LOG=${GK_LOG:-warn} \
        "$BIN" serve --bind 127.0.0.1:$PORT --data "$DATA" --rate-per-s 0 >>"$WORK/server-$N.log" 2>&1 &
    PID=$!
    local began; began=$(date +%s.%N)
    until curl -sf "$URL/health/ready" >/dev/null 2>&1; do
        kill -0 $PID 2>/dev/null || { echo "server died"; cat "$WORK/server-$N.log"; exit 1; }
        sleep 0.02
    done
    READY_S=$(echo "$(date +%s.%N) - $began" | bc)
    RSS_MIB=$(( $(awk '/VmRSS/ {print $2}' /proc/$PID/status) / 1024 ))
}
stop() { kill -TERM $PID; wait $PID || true; }
cold() {
    sync
    for file in "$DATA"/*; do dd if="$file" iflag=nocache count=0 status=none; done
}
trap 'kill $PID 2>/dev/null || true' EXIT

# Prints the running total after a request of $1 subjects that took $2 seconds.
progress() {
    done_count=$(( done_count + $1 ))
    printf '  %6d subjects imported (this request: %d at %.0f/s)\n' "$done_count" "$1" \
        "$(echo "$1 / $2" | bc -l)"
}

start
began=$(date +%s.%N)
done_count=0
if [ -n "${GK_STREAM:-}" ]; then
    # split runs one request per PER lines as the bench writes them.
    export ADMIN URL WORK N
    export -f import_request
    GK_BUNDLES=$N GK_BUNDLES_OUT=- GK_BUNDLE_KEY=$BUNDLE_KEY "$BENCH" |
        SHELL=/bin/bash split -l "$PER" --filter=import_request |
        while read -r seconds; do
            progress $(( N - done_count < PER ? N - done_count : PER )) "$seconds"
        done
else
    while [ "$done_count" -lt "$N" ]; do
        first=$(( done_count + 1 )); last=$(( done_count + PER ))
        # One request of lines first..last, streamed from the file (no copy on disk).
        seconds=$(sed -n "${first},${last}p;${last}q" "$BUNDLES" | import_request)
        progress $(( (last > N ? N : last) - done_count )) "$seconds"
    done
fi
IMPORT_S=$(echo "$(date +%s.%N) - $began" | bc)
stop
DB_BYTES=$(du -cb "$DATA" | tail -1 | cut -f1)

cold
start
COLD_S=$READY_S; COLD_RSS=$RSS_MIB
MODELS=$(curl -s "$URL/health/ready")
stop
start
WARM_S=$READY_S
stop

echo
echo "| subjects | import | rate | store on disk | per subject | ready, cold file | ready, warm | RSS once ready |"
echo "|---:|---:|---:|---:|---:|---:|---:|---:|"
printf '| %d | %.1f s | %.0f/s | %.2f GiB | %.1f KB | %.2f s | %.2f s | %d MiB |\n' "$N" "$IMPORT_S" \
    "$(echo "$N / $IMPORT_S" | bc -l)" "$(echo "$DB_BYTES / 1073741824" | bc -l)" \
    "$(echo "$DB_BYTES / $N / 1000" | bc -l)" "$COLD_S" "$WARM_S" "$COLD_RSS"
echo "ready answered: $MODELS"
echo
"$ROOT/scripts/gallery_identify.sh" "$DATA"
