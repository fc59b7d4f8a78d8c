#!/usr/bin/env bash
# Fuzz the running API with schemathesis against the committed openapi.yaml.
# Starts a throw-away server on a fresh SQLite file with a known admin key, enrolls one trained
# subject so the deeper routes have data, runs schemathesis, and stops the server.
# Needs: pip install schemathesis (a venv is fine: SCHEMATHESIS=/path/to/bin/schemathesis).
# Checks: no 5xx (not_a_server_error), responses conform to the schema (status codes, content
# types, bodies, headers).
set -euo pipefail
cd "$(dirname "$0")/.."
ST=${SCHEMATHESIS:-schemathesis}
PORT=${PORT:-18181}
MAX_EXAMPLES=${MAX_EXAMPLES:-40}
DATA=$(mktemp -d)
KEY=gk_fuzzadmin_$(head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n')
cargo build --quiet --release
GAITKEEPER_ADMIN_KEY=$KEY GAITKEEPER_RATE_PER_S=0 GAITKEEPER_TRAIN_RESTARTS=1 GAITKEEPER_LOG=warn \
  target/release/gaitkeeper serve --bind 127.0.0.1:$PORT --data "$DATA" --log-format text \
  >"$DATA/server.log" 2>&1 &
SERVER=$!
trap 'kill $SERVER 2>/dev/null; wait $SERVER 2>/dev/null; rm -rf "$DATA"' EXIT
for _ in $(seq 50); do curl -sf localhost:$PORT/health/ready >/dev/null && break; sleep 0.2; done
AUTH="Authorization: Bearer $KEY"
D=data/cmu/subjects/07
curl -sf -H "$AUTH" -H 'content-type: application/json' \
  -d '{"id":"07","display_name":"Subject 07","consent_ref":"c-1"}' localhost:$PORT/v1/subjects >/dev/null
curl -sf -H "$AUTH" -F asf=@$D/07.asf -F amc=@$D/07_01.amc.gz -F amc=@$D/07_02.amc.gz \
  localhost:$PORT/v1/subjects/07/samples >/dev/null
curl -sf -XPOST -H "$AUTH" localhost:$PORT/v1/subjects/07/train >/dev/null
sleep 3
set +e
"$ST" run openapi.yaml --url "http://127.0.0.1:$PORT" -H "$AUTH" \
  --checks not_a_server_error,status_code_conformance,content_type_conformance,response_schema_conformance,response_headers_conformance \
  --max-examples "$MAX_EXAMPLES" --phases "${PHASES:-examples,coverage,fuzzing}" --workers 2 "$@"
status=$?
if grep -E "panicked|ERROR" "$DATA/server.log"; then echo "server logged errors"; exit 1; fi
exit $status
