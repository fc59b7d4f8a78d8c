//! What the server keeps and for how long: Idempotency-Key records (after auth, per key, on
//! creating routes only, no secrets, gone with the subject, recoverable after a crash), and
//! erasure that leaves no byte of an erased upload, model or scoring entry in the SQLite files.

#[path = "support/bundles.rs"]
mod bundles;
#[path = "http_support.rs"]
mod support;

use gaitkeeper::service::Fingerprint;
use serde_json::{Value, json};
use std::time::Duration;
use support::*;

fn subject(id: &str) -> Value {
    json!({"id": id, "display_name": format!("Name of {id}"), "consent_ref": "c-1"})
}

async fn create(server: &Server, key: &str, idem: Option<&str>, body: &Value) -> reqwest::Response {
    let mut request = client()
        .post(server.url("/v1/subjects"))
        .bearer_auth(key)
        .json(body);
    if let Some(idem) = idem {
        request = request.header("idempotency-key", idem);
    }
    request.send().await.expect("create")
}

fn replayed(response: &reqwest::Response) -> bool {
    response.headers().get("idempotent-replayed").is_some()
}

/// Every file of the store (database, WAL, shared memory) concatenated.
fn store_bytes(dir: &std::path::Path) -> Vec<u8> {
    let mut bytes = Vec::new();
    for entry in std::fs::read_dir(dir).expect("dir").flatten() {
        bytes.extend(std::fs::read(entry.path()).unwrap_or_default());
    }
    bytes
}

/// How many of `pieces` appear somewhere in the store's files.
fn pieces_in_store(dir: &std::path::Path, pieces: &[Vec<u8>]) -> usize {
    let bytes = store_bytes(dir);
    pieces
        .iter()
        .filter(|p| bytes.windows(p.len()).any(|w| w == p.as_slice()))
        .count()
}

/// The bytes of `subject`'s model as the store holds them (its deflated JSON).
async fn stored_model(db: &std::path::Path, subject: &str) -> Vec<u8> {
    use sqlx::{Connection, Row};
    let url = format!("sqlite://{}?mode=ro", db.display());
    let mut conn = sqlx::SqliteConnection::connect(&url).await.expect("open");
    let row = sqlx::query("SELECT model_deflated FROM models WHERE subject_id = ?")
        .bind(subject)
        .fetch_one(&mut conn)
        .await
        .expect("the model row");
    let stored: Vec<u8> = row.try_get(0).expect("deflated");
    conn.close().await.expect("close");
    stored
}

/// Erases `subject`, then checks that none of `pieces` is left in the store's files, while the
/// server runs and after it stops.
async fn erase_and_expect_none_left(
    server: Server,
    dir: &std::path::Path,
    subject: &str,
    pieces: &[Vec<u8>],
) {
    let erased = client()
        .delete(server.url(&format!("/v1/subjects/{subject}")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("erase");
    assert_eq!(erased.status(), 200);
    assert_eq!(
        pieces_in_store(dir, pieces),
        0,
        "nothing left while the server runs"
    );
    server.stop();
    assert_eq!(
        pieces_in_store(dir, pieces),
        0,
        "nothing left after shutdown"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idempotency_is_per_key_after_auth_and_keeps_no_secret() {
    let dir = temp_dir("idem");
    let server = Server::start(Options {
        configure: |service, _| service.idempotency_lease_ms = 400,
        ..Options::new(dir.join("db.sqlite"))
    });
    let http = client();

    // (a) A created key's secret is shown once; a replay describes the key without it, and the
    // secret is nowhere in the store.
    let make_key = || {
        http.post(server.url("/v1/keys"))
            .bearer_auth(ADMIN_KEY)
            .header("idempotency-key", "key-1")
            .json(&json!({"name": "gate", "scopes": ["enroll", "read"]}))
            .send()
    };
    let first: Value = make_key()
        .await
        .expect("create")
        .json()
        .await
        .expect("json");
    let secret = first["key"].as_str().expect("secret").to_string();
    let again = make_key().await.expect("replay");
    assert!(replayed(&again));
    let again: Value = again.json().await.expect("json");
    assert_eq!(again["id"], first["id"]);
    assert!(again.get("key").is_none(), "{again}");
    assert!(
        !store_bytes(&dir)
            .windows(secret.len())
            .any(|w| w == secret.as_bytes()),
        "the secret is not stored"
    );

    // Records belong to the key that made them: another key's same Idempotency-Key runs anew.
    let once = create(&server, &secret, Some("s-1"), &subject("p1")).await;
    assert_eq!(once.status(), 201);
    let other = create(&server, ADMIN_KEY, Some("s-1"), &subject("p2")).await;
    assert_eq!(other.status(), 201);
    assert!(!replayed(&other));
    let twice = create(&server, &secret, Some("s-1"), &subject("p1")).await;
    assert!(replayed(&twice) && twice.status() == 201);
    problem(
        create(&server, &secret, Some("s-1"), &subject("p3")).await,
        422,
        "idempotency-key-reused",
    )
    .await;

    // (b) A revoked key replays nothing: authentication comes first.
    let id = first["id"].as_str().expect("id");
    let revoked = http
        .delete(server.url(&format!("/v1/keys/{id}")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("revoke");
    assert_eq!(revoked.status(), 204);
    problem(
        create(&server, &secret, Some("s-1"), &subject("p1")).await,
        401,
        "unauthenticated",
    )
    .await;

    // (c) A bogus key with the header is refused before its body is read.
    let bogus = http
        .post(server.url("/v1/subjects/p2/samples"))
        .bearer_auth("gk_nobody_00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff")
        .header("idempotency-key", "big")
        .header("content-type", "multipart/form-data; boundary=x")
        .body(vec![b'x'; 4 << 20])
        .send()
        .await;
    if let Ok(answer) = bogus {
        assert_eq!(answer.status(), 401);
    }

    // (d) Erasure takes the records of its subject: the same call creates it anew. Routes that
    // create nothing keep nothing.
    let erased = http
        .delete(server.url("/v1/subjects/p2"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("erase");
    assert_eq!(erased.status(), 200);
    let fresh = create(&server, ADMIN_KEY, Some("s-1"), &subject("p2")).await;
    assert!(fresh.status() == 201 && !replayed(&fresh));
    for _ in 0..2 {
        let positions = http
            .post(server.url("/v1/positions"))
            .bearer_auth(ADMIN_KEY)
            .header("idempotency-key", "pos-1")
            .multipart(walk_form(
                Some(asf("07")),
                vec![("a.amc.gz".into(), amc("07", "01"))],
            ))
            .send()
            .await
            .expect("positions");
        assert_eq!(positions.status(), 200);
        assert!(!replayed(&positions));
        assert_eq!(positions.headers()["cache-control"], "no-store");
    }

    // (g) The same upload sent again (a new multipart boundary each time) replays.
    let upload = || {
        http.post(server.url("/v1/subjects/p2/samples"))
            .bearer_auth(ADMIN_KEY)
            .header("idempotency-key", "up-1")
            .multipart(walk_form(
                Some(asf("07")),
                vec![("07_01.amc.gz".into(), amc("07", "01"))],
            ))
            .send()
    };
    let first_upload = upload().await.expect("upload");
    assert_eq!(first_upload.status(), 201);
    let second_upload = upload().await.expect("upload");
    assert!(
        replayed(&second_upload),
        "a retry of the same files replays"
    );
    let stored: Value = http
        .get(server.url("/v1/subjects/p2"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    assert_eq!(stored["samples"], 1, "stored once");

    // (f) A request whose server died mid-way (its claim left behind) blocks retries only until
    // its lease lapses; then the retry runs.
    let principal = server
        .service
        .authenticate(ADMIN_KEY, None)
        .await
        .expect("admin");
    let fingerprint = Fingerprint::new("POST /v1/subjects")
        .field("id", b"p9")
        .field("display_name", b"Name of p9")
        .field("consent_ref", b"c-1")
        .optional("retain_until", None);
    server
        .service
        .idempotency_claim(&principal.key_id, "crash-1", fingerprint, Some("p9"))
        .await
        .expect("claim");
    problem(
        create(&server, ADMIN_KEY, Some("crash-1"), &subject("p9")).await,
        409,
        "idempotency-in-flight",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(600)).await;
    let retried = create(&server, ADMIN_KEY, Some("crash-1"), &subject("p9")).await;
    assert_eq!(
        retried.status(),
        201,
        "the retry runs once the lease lapsed"
    );
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn erasure_leaves_no_bytes_in_the_store_files() {
    let dir = temp_dir("erasure");
    let server = Server::start(Options::new(dir.join("gaitkeeper.db")));
    let http = client();
    let created = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(
            &json!({"id": "e1", "display_name": "Zebulon Quartermaine-Ortiz",
            "consent_ref": "consent/zq/99887766"}),
        )
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);
    // One plain walk (its lines are recognisable) and one gzip walk.
    let plain = amc_text("16", "15");
    let gzip = amc("16", "16");
    let upload = http
        .post(server.url("/v1/subjects/e1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("16")),
            vec![
                ("16_15.amc".into(), plain.clone().into_bytes()),
                ("16_16.amc.gz".into(), gzip.clone()),
            ],
        ))
        .send()
        .await
        .expect("upload");
    assert_eq!(upload.status(), 201);
    // The pieces to look for: every 40th long line of the plain walk, 64-byte runs of the gzip
    // file, the display name and the consent reference.
    let mut pieces: Vec<Vec<u8>> = plain
        .lines()
        .filter(|l| l.len() > 24)
        .step_by(40)
        .map(|l| l.as_bytes().to_vec())
        .collect();
    pieces.extend(gzip.chunks(64).step_by(25).map(<[u8]>::to_vec));
    pieces.push(b"Zebulon Quartermaine-Ortiz".to_vec());
    pieces.push(b"consent/zq/99887766".to_vec());
    let before = pieces_in_store(&dir, &pieces);
    assert!(
        before > pieces.len() / 2,
        "the upload is in the store: {before} of {}",
        pieces.len()
    );
    erase_and_expect_none_left(server, &dir, "e1", &pieces).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn erasure_leaves_no_model_or_scoring_entry_in_the_store_files() {
    use gaitkeeper::service::Scoring;
    let dir = temp_dir("erasure-models");
    let server = Server::start(Options::new(dir.join("gaitkeeper.db")));
    let bundle = bundles::signed(
        &server.service,
        &bundles::payload("m1", bundles::model_07()),
    );
    import_bundle(&server, &bundle).await;
    // The compact form (in `active_models` and the scoring mirror) and the model's JSON as
    // stored (deflated, in `models`): 64-byte runs of each.
    let entry = server.service.registry().get("m1").expect("registered");
    let Scoring::Compact(compact) = &entry.scoring else {
        panic!("a diagonal model has a compact form");
    };
    let bytes = compact.to_bytes();
    let mut pieces: Vec<Vec<u8>> = bytes.chunks(64).step_by(3).map(<[u8]>::to_vec).collect();
    let stored = stored_model(&dir.join("gaitkeeper.db"), "m1").await;
    pieces.extend(stored.chunks(64).step_by(3).map(<[u8]>::to_vec));
    let before = pieces_in_store(&dir, &pieces);
    assert!(
        before > pieces.len() / 2 && pieces.len() > 10,
        "the model is in the store: {before} of {}",
        pieces.len()
    );
    erase_and_expect_none_left(server, &dir, "m1", &pieces).await;
}
