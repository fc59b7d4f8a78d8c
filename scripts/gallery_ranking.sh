#!/usr/bin/env bash
# Checks the ranking a gallery server gives over HTTP against exact scoring from outside.
#
#   scripts/gallery_ranking.sh DATA_DIR
#
# DATA_DIR is a server's `--data` folder of the benchmark gallery (`scripts/gallery_import.sh`
# leaves one). Starts a release server on it (GK_PORT, default 18393), identifies 39_04 (ASF +
# gzip AMC) over HTTP, exports each returned candidate (`GET /v1/subjects/{id}/export`) and
# identifies the walk among the exported models with `gaitkeeper identify` (the exact scores, not
# `gaitkeeper score`'s likelihood of the walk as it is, which does not score frozen channels at
# the model's pose): the same candidates in the same order, scores and log-likelihoods bit for bit. When `cargo bench --bench gallery_scale` has cached the
# exhaustive exact scores of 39_04 (`target/gallery_scale/exhaustive-39_04.f64`, one per gallery
# member, for at least as many members as the gallery holds), the server's candidates must also
# be the exhaustive top ones, subjects and scores bit for bit. Needs `cargo build --release --bin
# gaitkeeper` (GK_BIN names another build) and python3.
set -euo pipefail
DATA=${1:?usage: gallery_ranking.sh DATA_DIR}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${GK_BIN:-$ROOT/target/release/gaitkeeper}
PORT=${GK_PORT:-18393}
URL=http://127.0.0.1:$PORT
OUT=$(mktemp -d /tmp/gk-ranking-XXXXXX)
mkdir "$OUT/models"
ASF=$ROOT/data/cmu/subjects/39/39.asf
AMC=$ROOT/data/cmu/subjects/39/39_04.amc.gz
KEY=$("$BIN" keys create --data "$DATA" --scope identify,read --name gallery-ranking 2>/dev/null | grep -o 'gk_[A-Za-z0-9_]*' | head -1)
. "$ROOT/scripts/serve_gallery.sh"
PID=
trap 'kill $PID 2>/dev/null || true; wait $PID 2>/dev/null || true; rm -rf "$OUT"' EXIT
serve_gallery
MODELS=$(curl -s "$URL/health/ready" | python3 -c 'import json, sys; print(json.load(sys.stdin)["registry_models"])')

curl -sS --fail-with-body -H "Authorization: Bearer $KEY" -F "asf=@$ASF" -F "amc=@$AMC" \
    "$URL/v1/identify" >"$OUT/answer.json"
python3 - "$OUT" <<'EOF' | while read -r subject; do
import json, sys
for c in json.load(open(f"{sys.argv[1]}/answer.json"))["candidates"]:
    print(c["subject_id"])
EOF
    curl -sS --fail-with-body -H "Authorization: Bearer $KEY" "$URL/v1/subjects/$subject/export" |
        python3 -c '
import json, sys
payload = json.loads(json.load(sys.stdin)["payload"])
active = payload["active_version"]
model = next(m["model"] for m in payload["models"] if m["version"] == active)
json.dump(model, open(sys.argv[1], "w"))' "$OUT/models/$subject.json"
done
N=$(ls "$OUT/models" | wc -l)
"$BIN" identify --models "$OUT/models" --asf "$ASF" "$AMC" --top "$N" --json >"$OUT/cli.json"

python3 - "$OUT" "$MODELS" "$ROOT/target/gallery_scale/exhaustive-39_04.f64" <<'EOF'
import json, os, struct, sys
out, models, cache = sys.argv[1], int(sys.argv[2]), sys.argv[3]
answer = json.load(open(f"{out}/answer.json"))
cli = json.load(open(f"{out}/cli.json"))["candidates"]
candidates = answer["candidates"]
print(f"{models} subjects; decision {answer['decision']}, {answer.get('subject_id')}")
failed = len(cli) != len(candidates)
for c, local in zip(candidates, cli):
    mine = (c["subject_id"], c["score"], c["log_likelihood"])
    theirs = (local["subject"], local["score"], local["log_likelihood"])
    failed |= mine != theirs
    print(f"  {c['subject_id']:>10}  score {c['score']!r:<20} log-likelihood {c['log_likelihood']!r:<20}"
          f" gaitkeeper identify: {'same' if mine == theirs else theirs}")
if os.path.exists(cache) and os.path.getsize(cache) >= 8 * models:
    raw = open(cache, "rb").read(8 * models)
    scores = struct.unpack(f"<{models}d", raw)
    order = sorted(range(models), key=lambda i: -scores[i])[: len(candidates)]
    real = ["07", "16", "35", "39"]
    name = lambda i: real[i] if i < len(real) else f"syn{i:06d}"
    top = [(name(i), scores[i]) for i in order]
    same = top == [(c["subject_id"], c["score"]) for c in candidates]
    failed |= not same
    print(f"exhaustive top {len(top)} of {models}: {'same subjects and scores' if same else top}")
else:
    print("no exhaustive scores cached for this gallery size: ranking not compared")
sys.exit(1 if failed else 0)
EOF
