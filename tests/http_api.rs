//! Every route's errors and auth over real HTTP: problem+json everywhere, scopes, key rotation,
//! idempotency, body limits, bad uploads that never change stored data, rate limits.

#[path = "http_support.rs"]
mod support;

use futures_util::StreamExt;
use serde_json::{Value, json};
use support::*;

async fn create_key(server: &Server, http: &reqwest::Client, scopes: &[&str]) -> Value {
    let response = http
        .post(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"name": "tester", "scopes": scopes}))
        .send()
        .await
        .expect("create key");
    assert_eq!(response.status(), 201);
    response.json().await.expect("json")
}

async fn new_subject(server: &Server, http: &reqwest::Client, id: &str) {
    let response = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"id": id, "display_name": "Someone", "consent_ref": "c-1"}))
        .send()
        .await
        .expect("create");
    assert_eq!(response.status(), 201, "{:?}", response.text().await);
}

async fn sample_count(server: &Server, http: &reqwest::Client, id: &str) -> i64 {
    let subject: Value = http
        .get(server.url(&format!("/v1/subjects/{id}")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    subject["samples"].as_i64().expect("samples")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn auth_scopes_rotation_and_revocation() {
    let dir = temp_dir("auth");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();

    let missing = http
        .get(server.url("/v1/subjects"))
        .send()
        .await
        .expect("send");
    assert!(missing.headers().contains_key("www-authenticate"));
    problem(missing, 401, "unauthenticated").await;
    let wrong = http
        .get(server.url("/v1/subjects"))
        .bearer_auth(
            "gk_testadmin_ffffffffffffffffffffffffffffffffffffffffffffffffffffffffffffffff",
        )
        .send()
        .await
        .expect("send");
    problem(wrong, 401, "unauthenticated").await;
    let basic = http
        .get(server.url("/v1/subjects"))
        .basic_auth("admin", Some(ADMIN_KEY))
        .send()
        .await
        .expect("send");
    problem(basic, 401, "unauthenticated").await;

    let reader = create_key(&server, &http, &["read"]).await;
    let reader_key = reader["key"].as_str().expect("key").to_string();
    assert!(reader_key.starts_with("gk_"));
    let listed: Value = http
        .get(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("list")
        .json()
        .await
        .expect("json");
    assert!(
        !listed.to_string().contains(&reader_key),
        "secrets are never listed"
    );

    let ok = http
        .get(server.url("/v1/subjects"))
        .bearer_auth(&reader_key)
        .send()
        .await
        .expect("send");
    assert_eq!(ok.status(), 200);
    let forbidden = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(&reader_key)
        .json(&json!({"id": "x1", "display_name": "X", "consent_ref": "c"}))
        .send()
        .await
        .expect("send");
    let body = problem(forbidden, 403, "forbidden").await;
    assert_eq!(body["required_scope"], "enroll");
    for (method, path) in [("GET", "/v1/keys"), ("GET", "/v1/audit")] {
        let response = http
            .request(method.parse().expect("method"), server.url(path))
            .bearer_auth(&reader_key)
            .send()
            .await
            .expect("send");
        problem(response, 403, "forbidden").await;
    }
    let identify = http
        .post(server.url("/v1/identify"))
        .bearer_auth(&reader_key)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("a.amc".into(), amc("07", "01"))],
        ))
        .send()
        .await
        .expect("send");
    problem(identify, 403, "forbidden").await;

    // Rotation: both keys work during the grace period; revocation stops the new one.
    let id = reader["id"].as_str().expect("id");
    let rotated = http
        .post(server.url(&format!("/v1/keys/{id}/rotate?grace_s=600")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("rotate");
    assert_eq!(rotated.status(), 201);
    let rotated: Value = rotated.json().await.expect("json");
    let new_key = rotated["key"].as_str().expect("key");
    for key in [reader_key.as_str(), new_key] {
        let response = http
            .get(server.url("/v1/subjects"))
            .bearer_auth(key)
            .send()
            .await
            .expect("send");
        assert_eq!(response.status(), 200);
    }
    let revoked = http
        .delete(server.url(&format!("/v1/keys/{}", rotated["id"].as_str().expect("id"))))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("revoke");
    assert_eq!(revoked.status(), 204);
    let after = http
        .get(server.url("/v1/subjects"))
        .bearer_auth(new_key)
        .send()
        .await
        .expect("send");
    problem(after, 401, "unauthenticated").await;
    let expired = http
        .post(server.url(&format!("/v1/keys/{id}/rotate?grace_s=0")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("rotate");
    assert_eq!(expired.status(), 201);
    let old = http
        .get(server.url("/v1/subjects"))
        .bearer_auth(&reader_key)
        .send()
        .await
        .expect("send");
    problem(old, 401, "unauthenticated").await;
    let bad_scope = http
        .post(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"name": "x", "scopes": ["root"]}))
        .send()
        .await
        .expect("send");
    problem(bad_scope, 422, "invalid-request").await;
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn framework_errors_are_problems() {
    let dir = temp_dir("errors");
    let server = Server::start(Options {
        max_upload_bytes: 1 << 20,
        ..Options::new(dir.join("db.sqlite"))
    });
    let http = client();
    problem(
        http.get(server.url("/nowhere")).send().await.expect("send"),
        404,
        "not-found",
    )
    .await;
    let not_allowed = http
        .put(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("send");
    assert!(not_allowed.headers().contains_key("allow"));
    problem(not_allowed, 405, "method-not-allowed").await;
    let huge = oversized(
        &server.url("/v1/identify"),
        "multipart/form-data; boundary=x",
        (1 << 20) + 1024,
    )
    .await;
    problem(huge, 413, "payload-too-large").await;
    let json_huge = oversized(&server.url("/v1/subjects"), "application/json", 200 << 10).await;
    problem(json_huge, 413, "payload-too-large").await;
    let wrong_type = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .header("content-type", "text/plain")
        .body("id=1")
        .send()
        .await
        .expect("send");
    problem(wrong_type, 415, "unsupported-media-type").await;
    let malformed = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .header("content-type", "application/json")
        .body("{\"id\": ")
        .send()
        .await
        .expect("send");
    problem(malformed, 400, "bad-request").await;
    let not_multipart = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({}))
        .send()
        .await
        .expect("send");
    assert!(not_multipart.status().is_client_error());
    let bad_query = http
        .post(server.url("/v1/identify?top_k=lots"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("a.amc".into(), amc("07", "01"))],
        ))
        .send()
        .await
        .expect("send");
    problem(bad_query, 400, "bad-request").await;
    let live: Value = http
        .get(server.url("/health/live"))
        .send()
        .await
        .expect("live")
        .json()
        .await
        .expect("json");
    assert_eq!(live["status"], "ok");
    let metrics = http
        .get(server.url("/metrics"))
        .send()
        .await
        .expect("metrics")
        .text()
        .await
        .expect("text");
    assert!(
        metrics.contains("gaitkeeper_http_requests_total"),
        "{metrics}"
    );
    assert!(
        metrics.contains("gaitkeeper_http_request_duration_seconds"),
        "{metrics}"
    );
    let spec: Value = http
        .get(server.url("/openapi.json"))
        .send()
        .await
        .expect("spec")
        .json()
        .await
        .expect("json");
    assert_eq!(spec["openapi"], "3.1.0");
    let docs = http.get(server.url("/docs/")).send().await.expect("docs");
    assert_eq!(docs.status(), 200);
    assert!(docs.text().await.expect("html").contains("swagger"));
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn subjects_pagination_idempotency_and_bad_uploads() {
    let dir = temp_dir("subjects");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();
    for id in ["a1", "a2", "a3"] {
        new_subject(&server, &http, id).await;
    }
    let duplicate = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"id": "a1", "display_name": "Again", "consent_ref": "c"}))
        .send()
        .await
        .expect("send");
    problem(duplicate, 409, "conflict").await;
    for body in [
        json!({"id": "bad id!", "display_name": "X", "consent_ref": "c"}),
        json!({"id": "ok", "display_name": "", "consent_ref": "c"}),
        json!({"id": "ok", "display_name": "X", "consent_ref": "c", "retain_until": "2001-01-01"}),
        json!({"id": "ok", "display_name": "X", "consent_ref": "c", "retain_until": "tomorrow"}),
    ] {
        let response = http
            .post(server.url("/v1/subjects"))
            .bearer_auth(ADMIN_KEY)
            .json(&body)
            .send()
            .await
            .expect("send");
        problem(response, 422, "invalid-request").await;
    }
    let first: Value = http
        .get(server.url("/v1/subjects?limit=2"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("list")
        .json()
        .await
        .expect("json");
    assert_eq!(first["subjects"].as_array().map(Vec::len), Some(2));
    let cursor = first["next_cursor"].as_str().expect("cursor");
    let second: Value = http
        .get(server.url(&format!("/v1/subjects?limit=2&cursor={cursor}")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("list")
        .json()
        .await
        .expect("json");
    assert_eq!(second["subjects"][0]["id"], "a3");
    assert!(second["next_cursor"].is_null());

    // Idempotency-Key: the same call replays, a different one with the same key is refused.
    let body = json!({"id": "idem", "display_name": "Idem", "consent_ref": "c"});
    let once = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .header("idempotency-key", "k-1")
        .json(&body)
        .send()
        .await
        .expect("send");
    assert_eq!(once.status(), 201);
    let once = once.text().await.expect("text");
    let twice = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .header("idempotency-key", "k-1")
        .json(&body)
        .send()
        .await
        .expect("send");
    assert_eq!(twice.status(), 201);
    assert_eq!(twice.headers()["idempotent-replayed"], "true");
    assert_eq!(twice.text().await.expect("text"), once);
    let other = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .header("idempotency-key", "k-1")
        .json(&json!({"id": "idem2", "display_name": "Idem", "consent_ref": "c"}))
        .send()
        .await
        .expect("send");
    problem(other, 422, "idempotency-key-reused").await;
    // Erasure also forgets the stored answer that repeated the subject: the key is free again and
    // the same call creates the subject anew instead of replaying the erased one.
    let erased = http
        .delete(server.url("/v1/subjects/idem"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("send");
    assert_eq!(erased.status(), 200);
    let after = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .header("idempotency-key", "k-1")
        .json(&body)
        .send()
        .await
        .expect("send");
    assert_eq!(after.status(), 201);
    assert!(after.headers().get("idempotent-replayed").is_none());

    // Samples: AMC only without a stored skeleton is refused.
    let no_skeleton = http
        .post(server.url("/v1/subjects/a1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            None,
            vec![("07_01.amc.gz".into(), amc("07", "01"))],
        ))
        .send()
        .await
        .expect("send");
    problem(no_skeleton, 409, "not-ready").await;
    let good = http
        .post(server.url("/v1/subjects/a1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("07_01.amc.gz".into(), amc("07", "01"))],
        ))
        .send()
        .await
        .expect("send");
    assert_eq!(good.status(), 201);
    assert_eq!(sample_count(&server, &http, "a1").await, 1);

    // Bad uploads: positioned problems, nothing stored.
    let text = amc_text("07", "01");
    let truncated: String = text.lines().take(40).collect::<Vec<_>>().join("\n") + "\nroot 1.0 2.0";
    let short: String = text
        .lines()
        .take_while(|l| l.trim() != "20")
        .collect::<Vec<_>>()
        .join("\n");
    let bone = text.replacen("lhumerus", "lhumerrus", 1);
    let bone_line = text
        .lines()
        .position(|l| l.starts_with("lhumerus"))
        .expect("line")
        + 1;
    type Case = (Option<Vec<u8>>, Vec<u8>, &'static str);
    let cases: Vec<Case> = vec![
        (None, truncated.into_bytes(), "invalid-upload"),
        (None, bone.into_bytes(), "invalid-upload"),
        (None, b"\x1f\x8b\x08\x00garbage".to_vec(), "invalid-upload"),
        (
            Some(b":version 1.10\n:units\n  mass 1\n:nonsense".to_vec()),
            amc("07", "01"),
            "invalid-upload",
        ),
        (None, short.into_bytes(), "quality-gate"),
    ];
    for (index, (skeleton, motion, kind)) in cases.into_iter().enumerate() {
        let response = http
            .post(server.url("/v1/subjects/a1/samples"))
            .bearer_auth(ADMIN_KEY)
            .multipart(walk_form(skeleton, vec![("bad.amc".into(), motion)]))
            .send()
            .await
            .expect("send");
        let body = problem(response, 422, kind).await;
        if index == 1 {
            assert_eq!(body["line"], bone_line, "{body}");
            assert_eq!(body["column"], 1, "{body}");
            assert_eq!(body["code"], "unknown-bone", "{body}");
        }
        if index == 0 {
            assert!(body["line"].as_u64().is_some_and(|l| l > 0), "{body}");
        }
    }
    // A skeleton of another layout (a renamed bone) is refused against the stored one.
    let renamed_asf = String::from_utf8(asf("07"))
        .expect("utf8")
        .replace("lhumerus", "lupperarm");
    let renamed_amc = text.replace("lhumerus", "lupperarm");
    let other_layout = http
        .post(server.url("/v1/subjects/a1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(renamed_asf.clone().into_bytes()),
            vec![("x.amc".into(), renamed_amc.clone().into_bytes())],
        ))
        .send()
        .await
        .expect("send");
    problem(other_layout, 422, "layout-mismatch").await;
    let unknown_part = http
        .post(server.url("/v1/subjects/a1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(reqwest::multipart::Form::new().text("motion", "x"))
        .send()
        .await
        .expect("send");
    problem(unknown_part, 422, "invalid-request").await;
    assert_eq!(
        sample_count(&server, &http, "a1").await,
        1,
        "bad input changed nothing"
    );

    // Identify and verify without models, and with a walk of another layout.
    let empty: Value = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("a.amc".into(), amc("07", "02"))],
        ))
        .send()
        .await
        .expect("send")
        .json()
        .await
        .expect("json");
    assert_eq!(empty["decision"], "unknown");
    assert_eq!(empty["reason"], "empty_gallery");
    let untrained = http
        .post(server.url("/v1/subjects/a1/verify"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(None, vec![("a.amc".into(), amc("07", "02"))]))
        .send()
        .await
        .expect("send");
    problem(untrained, 409, "not-ready").await;
    let job = train(&server, &http, "a1").await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let mismatch = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(renamed_asf.into_bytes()),
            vec![("x.amc".into(), renamed_amc.into_bytes())],
        ))
        .send()
        .await
        .expect("send");
    problem(mismatch, 422, "layout-mismatch").await;
    let no_samples = http
        .post(server.url("/v1/subjects/a2/train"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("train");
    problem(no_samples, 409, "not-ready").await;
    let unknown_job = http
        .get(server.url("/v1/jobs/nope"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("job");
    problem(unknown_job, 404, "not-found").await;
    let generate = http
        .post(server.url("/v1/subjects/a2/generate"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"cycles": 2, "seed": 7}))
        .send()
        .await
        .expect("generate");
    problem(generate, 409, "not-ready").await;
    let health: Value = http
        .get(server.url("/health/ready"))
        .send()
        .await
        .expect("ready")
        .json()
        .await
        .expect("json");
    assert_eq!(health["registry_models"], 1);
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rate_limit_answers_429_with_retry_after() {
    let dir = temp_dir("rate");
    let server = Server::start(Options {
        rate_per_s: 0.5,
        ..Options::new(dir.join("db.sqlite"))
    });
    let http = client();
    let mut limited = None;
    for _ in 0..10 {
        let response = http
            .get(server.url("/v1/subjects"))
            .bearer_auth(ADMIN_KEY)
            .send()
            .await
            .expect("send");
        if response.status() == 429 {
            limited = Some(response);
            break;
        }
    }
    let response = limited.expect("a 429 after the burst");
    let retry: u64 = response.headers()["retry-after"]
        .to_str()
        .expect("header")
        .parse()
        .expect("seconds");
    assert!((1..=2).contains(&retry), "{retry}");
    let body = problem(response, 429, "rate-limited").await;
    assert_eq!(body["retry_after_s"], retry);
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn saturated_cpu_pool_answers_503_with_retry_after() {
    let dir = temp_dir("busy");
    // One CPU thread and no waiting place, taken by the test: the next upload finds the pool full.
    let server = Server::start(Options {
        cpu_workers: Some(1),
        ..Options::new(dir.join("db.sqlite"))
    });
    let identify = || {
        client()
            .post(server.url("/v1/identify"))
            .bearer_auth(ADMIN_KEY)
            .multipart(walk_form(
                Some(asf("07")),
                vec![("a.amc".into(), amc("07", "01"))],
            ))
            .send()
    };
    let held = server.service.cpu_pool().admit().expect("a free place");
    let response = identify().await.expect("send");
    let retry: u64 = response.headers()["retry-after"]
        .to_str()
        .expect("header")
        .parse()
        .expect("seconds");
    assert!(retry >= 1, "{retry}");
    let body = problem(response, 503, "busy").await;
    assert_eq!(body["retry_after_s"], retry);
    drop(held);
    let response = identify().await.expect("send");
    assert_eq!(
        response.status(),
        200,
        "served again once the pool has room"
    );
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_upload_times_out_with_408() {
    let dir = temp_dir("timeout");
    let server = Server::start(Options {
        request_timeout: std::time::Duration::from_millis(300),
        ..Options::new(dir.join("db.sqlite"))
    });
    // Half a multipart body, then silence.
    let head = "--x\r\nContent-Disposition: form-data; name=\"amc\"; filename=\"a.amc\"\r\n\r\n:FULLY-SPECIFIED\r\n";
    let stalled =
        futures_util::stream::once(
            async move { Ok::<_, std::io::Error>(head.as_bytes().to_vec()) },
        )
        .chain(futures_util::stream::once(async {
            tokio::time::sleep(std::time::Duration::from_secs(5)).await;
            Ok(Vec::new())
        }));
    let response = client()
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .header("content-type", "multipart/form-data; boundary=x")
        .body(reqwest::Body::wrap_stream(stalled))
        .send()
        .await
        .expect("send");
    problem(response, 408, "timeout").await;
    server.stop();
}

/// Announces an over-limit body of `bytes` and sends none of it: the server must answer from
/// the headers alone. (Sending the body raced with the server closing the connection after its
/// early 413, and the client then saw a broken pipe instead of the answer.)
async fn oversized(url: &str, content_type: &str, bytes: usize) -> reqwest::Response {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let url = reqwest::Url::parse(url).expect("url");
    let address = (url.host_str().expect("host"), url.port().expect("port"));
    let mut stream = tokio::net::TcpStream::connect(address)
        .await
        .expect("connect");
    let head = format!(
        "POST {} HTTP/1.1\r\nHost: {}\r\nAuthorization: Bearer {ADMIN_KEY}\r\n\
         Content-Type: {content_type}\r\nContent-Length: {bytes}\r\nConnection: close\r\n\r\n",
        url.path(),
        url.authority()
    );
    stream.write_all(head.as_bytes()).await.expect("write");
    let mut raw = Vec::new();
    tokio::time::timeout(
        std::time::Duration::from_secs(10),
        stream.read_to_end(&mut raw),
    )
    .await
    .expect("an answer before the body")
    .expect("read");
    let text = String::from_utf8(raw).expect("text");
    let (head, body) = text.split_once("\r\n\r\n").expect("a complete head");
    let mut lines = head.lines();
    let status: u16 = lines
        .next()
        .and_then(|line| line.split(' ').nth(1))
        .and_then(|code| code.parse().ok())
        .expect("status line");
    let mut answer = axum::http::Response::builder().status(status);
    let mut chunked = false;
    for line in lines {
        let (name, value) = line.split_once(':').expect("header");
        chunked |= name.eq_ignore_ascii_case("transfer-encoding") && value.contains("chunked");
        answer = answer.header(name.trim(), value.trim());
    }
    let body = if chunked {
        unchunked(body)
    } else {
        body.to_string()
    };
    reqwest::Response::from(answer.body(body).expect("response"))
}

/// The payload of a chunked body.
fn unchunked(mut body: &str) -> String {
    let mut payload = String::new();
    while let Some((size, rest)) = body.split_once("\r\n") {
        let size = usize::from_str_radix(size.trim(), 16).expect("chunk size");
        if size == 0 {
            break;
        }
        payload.push_str(&rest[..size]);
        body = &rest[size + 2..];
    }
    payload
}
