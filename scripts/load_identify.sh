#!/usr/bin/env bash
# Load benchmark of POST /v1/identify with wrk (Debian package `wrk`).
# Starts a release server on a fresh SQLite file, enrolls and trains subjects 07 16 35 39 from
# three walks each, then measures identify of a ~400-frame walk (39_04, 410 frames) against
# 4 subjects, and against 1000 subjects (996 synthetic subjects imported through the bundle route,
# each a trained model with its mean pose shifted by half a standard deviation per channel and its
# spreads scaled by up to 10 %), and a concurrent mix (identify + enroll + generate + reads).
# Usage: scripts/load_identify.sh [duration_s=20] [connections=4]
set -euo pipefail
cd "$(dirname "$0")/.."
DURATION=${1:-20}
CONNS=${2:-4}
PORT=${PORT:-18282}
DATA=$(mktemp -d)
KEY=gk_loadadmin_$(head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n')
cargo build --quiet --release
GAITKEEPER_ADMIN_KEY=$KEY GAITKEEPER_RATE_PER_S=0 GAITKEEPER_LOG=warn GAITKEEPER_CPU_QUEUE=256 \
  target/release/gaitkeeper serve --bind 127.0.0.1:$PORT --data "$DATA" --log-format text \
  >"$DATA/server.log" 2>&1 &
SERVER=$!
trap 'kill $SERVER 2>/dev/null; wait $SERVER 2>/dev/null; rm -rf "$DATA"' EXIT
for _ in $(seq 50); do curl -sf localhost:$PORT/health/ready >/dev/null && break; sleep 0.2; done
AUTH="Authorization: Bearer $KEY"
B=http://127.0.0.1:$PORT
enroll() { # subject trials...
  local ss=$1; shift
  curl -sf -H "$AUTH" -H 'content-type: application/json' \
    -d "{\"id\":\"$ss\",\"display_name\":\"S$ss\",\"consent_ref\":\"bench\"}" $B/v1/subjects >/dev/null
  local args=(-F "asf=@data/cmu/subjects/$ss/$ss.asf")
  for tt in "$@"; do args+=(-F "amc=@data/cmu/subjects/$ss/${ss}_$tt.amc.gz"); done
  curl -sf -H "$AUTH" "${args[@]}" $B/v1/subjects/$ss/samples >/dev/null
  curl -sf -XPOST -H "$AUTH" $B/v1/subjects/$ss/train >/dev/null
}
enroll 07 01 02 03; enroll 16 15 16 21; enroll 35 01 02 05; enroll 39 01 02 03
until [ "$(curl -sf $B/health/ready | python3 -c 'import json,sys; print(json.load(sys.stdin)["registry_models"])')" = 4 ]; do sleep 1; done

# The probe as a fixed multipart body for wrk.
BOUNDARY=gaitkeeperbench
BODY=$DATA/body.bin
{ printf -- "--%s\r\nContent-Disposition: form-data; name=\"asf\"; filename=\"39.asf\"\r\n\r\n" $BOUNDARY
  cat data/cmu/subjects/39/39.asf
  printf -- "\r\n--%s\r\nContent-Disposition: form-data; name=\"amc\"; filename=\"39_04.amc.gz\"\r\n\r\n" $BOUNDARY
  cat data/cmu/subjects/39/39_04.amc.gz
  printf -- "\r\n--%s--\r\n" $BOUNDARY; } > "$BODY"
cat > "$DATA/identify.lua" <<LUA
local f = io.open("$BODY", "rb"); local body = f:read("*a"); f:close()
wrk.method = "POST"; wrk.body = body
wrk.headers["Authorization"] = "Bearer $KEY"
wrk.headers["Content-Type"] = "multipart/form-data; boundary=$BOUNDARY"
wrk.path = "/v1/identify"
LUA
cat > "$DATA/mix.lua" <<LUA
local f = io.open("$BODY", "rb"); local body = f:read("*a"); f:close()
local n = 0
request = function()
  n = n + 1
  local h = { ["Authorization"] = "Bearer $KEY" }
  if n % 4 == 0 then return wrk.format("GET", "/v1/subjects?limit=50", h) end
  if n % 4 == 2 then
    h["Content-Type"] = "application/json"
    return wrk.format("POST", "/v1/subjects/39/generate", h, '{"cycles":1,"format":"ndjson","seed":' .. n .. '}')
  end
  h["Content-Type"] = "multipart/form-data; boundary=$BOUNDARY"
  if n % 4 == 1 then return wrk.format("POST", "/v1/subjects/mixer/samples", h, body) end
  return wrk.format("POST", "/v1/identify", h, body)
end
LUA
run() { echo "== $1"; wrk -t"$(( CONNS < 2 ? 1 : 2 ))" -c"$CONNS" -d"${DURATION}s" --latency -s "$2" $B | grep -E "Requests/sec|50%|90%|99%|Non-2xx|Socket"; }
run "identify, 4 subjects, $CONNS connections" "$DATA/identify.lua"
curl -sf -H "$AUTH" -H 'content-type: application/json' \
  -d '{"id":"mixer","display_name":"mix","consent_ref":"bench"}' $B/v1/subjects >/dev/null
run "mix (identify, enroll a sample, generate 1 cycle, list subjects: 25% each), 4 subjects" "$DATA/mix.lua"

# 1000 subjects: 996 synthetic subjects around the four trained ones.
python3 - "$B" "$KEY" <<'PY'
import hashlib, json, random, sys, urllib.request
base, key = sys.argv[1], sys.argv[2]
def call(method, path, body=None):
    req = urllib.request.Request(base + path, method=method, data=None if body is None else json.dumps(body).encode(),
        headers={"Authorization": "Bearer " + key, "Content-Type": "application/json"})
    return json.load(urllib.request.urlopen(req))
for ss in ["07", "16", "35", "39"]:
    bundle = call("GET", f"/v1/subjects/{ss}/export")
    payload = json.loads(bundle["payload"])
    original = json.dumps(payload)
    for i in range(249):
        rng = random.Random(f"{ss}-{i}")
        copy = json.loads(original)
        copy["subject"]["id"] = f"{ss}-syn-{i:03d}"
        for version in copy["models"]:
            norm = version["model"]["normalisation"]
            mean, scale = norm["mean"][0], norm["scale"][0]  # nalgebra: [values, rows, cols]
            norm["mean"][0] = [m + rng.gauss(0, 0.5) * s for m, s in zip(mean, scale)]
            # Spreads scaled by up to ±10 %, never below the floor training keeps (1 degree).
            norm["scale"][0] = [max(s * rng.uniform(0.9, 1.1), 1.0) for s in scale]
        text = json.dumps(copy)
        # Edited bundles carry no valid signature: the admin key imports them explicitly.
        call("POST", "/v1/subjects/import?allow_unsigned=true", {"format": bundle["format"], "payload": text,
             "checksum": "sha256:" + hashlib.sha256(text.encode()).hexdigest()})
print("registry:", call("GET", "/health/ready")["registry_models"])
PY
run "identify, 1000 subjects, $CONNS connections" "$DATA/identify.lua"
CONNS=1 run "identify, 1000 subjects, 1 connection" "$DATA/identify.lua"
run "mix (identify, enroll, generate, list: 25% each), 1000 subjects" "$DATA/mix.lua"
