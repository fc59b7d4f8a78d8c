# Sourced by the gallery scripts: `serve_gallery` starts a release `gaitkeeper serve` on the data
# folder DATA at URL (127.0.0.1:PORT), its log in OUT/server.log, and returns once it is ready,
# with its process id in PID. BIN, DATA, PORT, URL and OUT must be set.
serve_gallery() {
    GAITKEEPER_LOG=warn "$BIN" serve --bind 127.0.0.1:$PORT --data "$DATA" --rate-per-s 0 \
        >"$OUT/server.log" 2>&1 &
    PID=$!
    until curl -sf "$URL/health/ready" >/dev/null 2>&1; do
        kill -0 $PID 2>/dev/null || { echo "server died"; cat "$OUT/server.log"; exit 1; }
        sleep 0.05
    done
}
