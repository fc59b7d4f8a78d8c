#!/usr/bin/env bash
# Identify over HTTP against an existing gallery: one client, then four at once, each request a
# curl multipart upload of 39_04 (ASF + gzip AMC, 410 frames), timed by curl from outside.
#
#   scripts/gallery_identify.sh DATA_DIR [REQUESTS_ONE_CLIENT] [REQUESTS_PER_CLIENT_OF_FOUR]
#                                        (default 40 and 25)
#
# DATA_DIR is a server's `--data` folder, e.g. the one `scripts/gallery_import.sh` leaves. Needs
# `cargo build --release --bin gaitkeeper` (GK_BIN names another build). Starts a release server
# on it (GK_PORT, default 18392), creates an identify key with `gaitkeeper keys create`, and sends
# 3 requests before the timed ones. Every answer must be 200.
set -euo pipefail
DATA=${1:?usage: gallery_identify.sh DATA_DIR [REQUESTS] [PER_CLIENT]}
SEQ=${2:-40}
PAR=${3:-25}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${GK_BIN:-$ROOT/target/release/gaitkeeper}
PORT=${GK_PORT:-18392}
URL=http://127.0.0.1:$PORT
OUT=$(mktemp -d /tmp/gk-identify-XXXXXX)
KEY=$("$BIN" keys create --data "$DATA" --scope identify --name gallery-identify 2>/dev/null | grep -o 'gk_[A-Za-z0-9_]*' | head -1)
. "$ROOT/scripts/serve_gallery.sh"
PID=
trap 'kill $PID 2>/dev/null || true; wait $PID 2>/dev/null || true' EXIT
serve_gallery
PROBE=(-F "asf=@$ROOT/data/cmu/subjects/39/39.asf" -F "amc=@$ROOT/data/cmu/subjects/39/39_04.amc.gz")

# $2 requests, one after another; each one's total time in ms, one per line, into file $1.
identify_loop() {
    for _ in $(seq "$2"); do
        curl -sS -o /dev/null -w '%{http_code} %{time_total}\n' -H "Authorization: Bearer $KEY" \
            "${PROBE[@]}" "$URL/v1/identify"
    done | awk '$1 != 200 { bad++ } { print $2 * 1000 } END { if (bad) exit 1 }' >"$1"
}
percentiles() { # file label wall_s
    sort -n "$1" | awk -v label="$2" -v wall="$3" '{ t[NR] = $1 } END {
        p50 = t[int((NR + 1) / 2)]; p99 = t[int(NR * 0.99 + 0.999)]
        printf "| %s | %d | %.0f ms | %.0f ms | %.0f ms | %.1f/s |\n", label, NR, p50, p99, t[NR], NR / wall }'
}

identify_loop "$OUT/warmup.txt" 3
t0=$(date +%s.%N)
identify_loop "$OUT/one.txt" "$SEQ"
ONE_S=$(echo "$(date +%s.%N) - $t0" | bc)
t0=$(date +%s.%N)
CLIENTS=()
for c in 1 2 3 4; do identify_loop "$OUT/four-$c.txt" "$PAR" & CLIENTS+=($!); done
wait "${CLIENTS[@]}"
FOUR_S=$(echo "$(date +%s.%N) - $t0" | bc)
cat "$OUT"/four-?.txt >"$OUT/four.txt"
ANSWER=$(curl -sS -H "Authorization: Bearer $KEY" "${PROBE[@]}" "$URL/v1/identify")

echo "| identify of 39_04 over HTTP, $(curl -s "$URL/health/ready") | requests | p50 | p99 | slowest | answers |"
echo "|---|---:|---:|---:|---:|---:|"
percentiles "$OUT/one.txt" "one client" "$ONE_S"
percentiles "$OUT/four.txt" "four clients" "$FOUR_S"
echo "answer: ${ANSWER:0:300}"
rm -rf "$OUT"
