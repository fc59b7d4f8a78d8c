//! Bounds a hostile or careless client meets over real HTTP: connections (cap, idle and header
//! timeouts), failed authentications, authorisation before any write, decisions the deployment
//! owns, decompression budgets, malformed HTTP as problem+json, and the headers every answer
//! carries.

#[path = "support/bundles.rs"]
mod bundles;
#[path = "http_support.rs"]
mod support;

use serde_json::{Value, json};
use std::time::Duration;
use support::*;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

fn address(server: &Server) -> std::net::SocketAddr {
    server
        .base
        .trim_start_matches("http://")
        .parse()
        .expect("address")
}

/// Writes `request` on a fresh connection and reads until the server closes it (or 10 s).
async fn raw(server: &Server, request: &[u8]) -> String {
    let mut stream = TcpStream::connect(address(server)).await.expect("connect");
    let _ = stream.write_all(request).await;
    let mut answer = Vec::new();
    let _ = tokio::time::timeout(Duration::from_secs(10), stream.read_to_end(&mut answer)).await;
    String::from_utf8_lossy(&answer).into_owned()
}

async fn key_with(server: &Server, scopes: &[&str]) -> Value {
    client()
        .post(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"name": "t", "scopes": scopes}))
        .send()
        .await
        .expect("key")
        .json()
        .await
        .expect("json")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connections_and_failed_keys_are_bounded() {
    let dir = temp_dir("connections");
    let server = Server::start(Options {
        configure: |_, http| {
            http.max_connections = 6;
            http.header_read_timeout = Duration::from_millis(800);
        },
        ..Options::new(dir.join("db.sqlite"))
    });
    // Idle connections and a slow sender fill the cap; the next one is told so and closed.
    let mut idle = Vec::new();
    for _ in 0..5 {
        idle.push(TcpStream::connect(address(&server)).await.expect("connect"));
    }
    let mut slow = TcpStream::connect(address(&server)).await.expect("connect");
    slow.write_all(b"GET /health/live HTTP/1.1\r\nhost: x\r\n")
        .await
        .expect("half");
    tokio::time::sleep(Duration::from_millis(100)).await;
    let refused = raw(&server, b"GET /health/live HTTP/1.1\r\nhost: x\r\n\r\n").await;
    assert!(refused.starts_with("HTTP/1.1 503"), "{refused}");
    assert!(
        refused.contains("urn:gaitkeeper:problem:unavailable"),
        "{refused}"
    );
    // Neither the idle ones nor the half-sent request outlive the header timeout.
    for stream in idle.iter_mut().chain([&mut slow]) {
        let mut rest = Vec::new();
        let closed =
            tokio::time::timeout(Duration::from_secs(5), stream.read_to_end(&mut rest)).await;
        assert!(closed.is_ok(), "the server closed the connection");
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    let live = client()
        .get(server.url("/health/live"))
        .send()
        .await
        .expect("live");
    assert_eq!(
        live.status(),
        200,
        "served again once the stalled connections are gone"
    );

    // Made-up keys: refused, then rate limited per client address, while a real key still works.
    let mut limited = None;
    for i in 0..40 {
        let made_up = format!("gk_made{i}_{}", "0123456789abcdef".repeat(4));
        let answer = client()
            .get(server.url("/v1/subjects"))
            .bearer_auth(made_up)
            .send()
            .await
            .expect("send");
        match answer.status().as_u16() {
            401 => {}
            429 => {
                limited = Some(answer);
                break;
            }
            other => panic!("made-up key answered {other}"),
        }
    }
    let limited = limited.expect("failed authentications are rate limited");
    assert!(limited.headers().contains_key("retry-after"));
    problem(limited, 429, "rate-limited").await;
    let real = client()
        .get(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("send");
    assert_eq!(real.status(), 200);
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn authorisation_and_decisions_belong_to_the_deployment() {
    let dir = temp_dir("authz");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();
    let enroll = key_with(&server, &["enroll"]).await["key"]
        .as_str()
        .unwrap()
        .to_string();
    let identify = key_with(&server, &["identify"]).await["key"]
        .as_str()
        .unwrap()
        .to_string();
    let reader = key_with(&server, &["read"]).await["key"]
        .as_str()
        .unwrap()
        .to_string();

    // An enroll-only key creates and activates: the answers need no read scope.
    let created = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(&enroll)
        .json(&json!({"id": "a1", "display_name": "A", "consent_ref": "c"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);
    problem(
        http.post(server.url("/v1/subjects"))
            .bearer_auth(&reader)
            .json(&json!({"id": "a2", "display_name": "A", "consent_ref": "c"}))
            .send()
            .await
            .expect("create"),
        403,
        "forbidden",
    )
    .await;
    let bundle = bundles::signed(
        &server.service,
        &bundles::payload("m1", bundles::model_07()),
    );
    let imported = http
        .post(server.url("/v1/subjects/import"))
        .bearer_auth(&enroll)
        .json(&bundle)
        .send()
        .await
        .expect("import");
    assert_eq!(imported.status(), 201);
    let activated = http
        .post(server.url("/v1/subjects/m1/models/1/activate"))
        .bearer_auth(&enroll)
        .send()
        .await
        .expect("activate");
    assert_eq!(activated.status(), 200);
    problem(
        http.post(server.url("/v1/subjects/m1/models/1/activate"))
            .bearer_auth(&reader)
            .send()
            .await
            .expect("activate"),
        403,
        "forbidden",
    )
    .await;
    let subject: Value = http
        .get(server.url("/v1/subjects/a2"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("get")
        .json()
        .await
        .expect("json");
    assert_eq!(
        subject["type"], "urn:gaitkeeper:problem:not-found",
        "nothing was written"
    );

    // The threshold: stricter is anyone's choice, looser only an admin's.
    let judge = |key: String, query: &'static str| {
        http.post(server.url(&format!("/v1/subjects/m1/verify{query}")))
            .bearer_auth(key)
            .multipart(walk_form(
                None,
                vec![("02_01.amc.gz".into(), amc("02", "01"))],
            ))
            .send()
    };
    for query in ["?threshold=-1e308", "?threshold=-1000", "?min_speed_m_s=0"] {
        let answer = judge(identify.clone(), query).await.expect("verify");
        assert!(
            matches!(answer.status().as_u16(), 403 | 422),
            "{query}: {}",
            answer.status()
        );
    }
    let strict: Value = judge(identify.clone(), "?threshold=1")
        .await
        .expect("verify")
        .json()
        .await
        .expect("json");
    assert_eq!(
        (strict["threshold"].as_f64(), strict["accepted"].as_bool()),
        (Some(1.0), Some(false))
    );
    let admin: Value = judge(ADMIN_KEY.to_string(), "?threshold=-1000000")
        .await
        .expect("verify")
        .json()
        .await
        .expect("json");
    assert_eq!(admin["threshold"], -1_000_000.0);

    // Rotating an expired key does not bring it back.
    let victim = key_with(&server, &["read"]).await;
    let (id, secret) = (
        victim["id"].as_str().unwrap(),
        victim["key"].as_str().unwrap(),
    );
    let rotate = |grace: u32| {
        http.post(server.url(&format!("/v1/keys/{id}/rotate?grace_s={grace}")))
            .bearer_auth(ADMIN_KEY)
            .send()
    };
    assert_eq!(rotate(0).await.expect("rotate").status(), 201);
    tokio::time::sleep(Duration::from_millis(20)).await;
    problem(rotate(3600).await.expect("rotate"), 404, "not-found").await;
    problem(
        http.get(server.url("/v1/subjects"))
            .bearer_auth(secret)
            .send()
            .await
            .expect("get"),
        401,
        "unauthenticated",
    )
    .await;
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_are_bounded_after_decompression() {
    let dir = temp_dir("budget");
    let server = Server::start(Options {
        configure: |service, _| {
            service.walks.max_request_bytes = 1 << 20;
            service.max_samples_per_subject = 9;
        },
        ..Options::new(dir.join("db.sqlite"))
    });
    let http = client();
    let created = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"id": "b1", "display_name": "B", "consent_ref": "c"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);
    // Distinct walks (the same one twice is stored once): 07_01..03 decompress to 0.78 MiB and
    // fit the 1 MiB budget; eight walks (07_01..07 and 07_01 again) do not.
    let walks = |n: usize| {
        (0..n)
            .map(|i| {
                let trial = format!("{:02}", i % 7 + 1);
                (format!("w{i}.amc.gz"), amc("07", &trial))
            })
            .collect()
    };
    let too_much = http
        .post(server.url("/v1/subjects/b1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(Some(asf("07")), walks(8)))
        .send()
        .await
        .expect("upload");
    problem(too_much, 413, "payload-too-large").await;
    let fits = http
        .post(server.url("/v1/subjects/b1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(Some(asf("07")), walks(3)))
        .send()
        .await
        .expect("upload");
    assert_eq!(fits.status(), 201);
    let full = http
        .post(server.url("/v1/subjects/b1/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(None, walks(7)))
        .send()
        .await
        .expect("upload");
    problem(full, 409, "conflict").await;
    // A skeleton can be set on its own, and must keep the subject's joints.
    let skeleton = |bytes: Vec<u8>| {
        http.put(server.url("/v1/subjects/b1/skeleton"))
            .bearer_auth(ADMIN_KEY)
            .body(bytes)
            .send()
    };
    let same: Value = skeleton(asf("07"))
        .await
        .expect("put")
        .json()
        .await
        .expect("json");
    assert_eq!(same["has_skeleton"], true, "{same}");
    let renamed = String::from_utf8(asf("07"))
        .unwrap()
        .replace("lhumerus", "lupperarm");
    problem(
        skeleton(renamed.into_bytes()).await.expect("put"),
        422,
        "layout-mismatch",
    )
    .await;
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_http_and_every_answer_are_well_formed() {
    let dir = temp_dir("http");
    let server = Server::start(Options {
        max_upload_bytes: 1 << 20,
        ..Options::new(dir.join("gaitkeeper.db"))
    });
    // What hyper refuses by itself, and what the size limits refuse, is problem+json.
    let long_target = format!(
        "GET /{} HTTP/1.1\r\nhost: x\r\nconnection: close\r\n\r\n",
        "a".repeat(20_000)
    );
    let huge_target = format!("GET /{} HTTP/1.1\r\nhost: x\r\n\r\n", "a".repeat(70_000));
    let many_headers = format!(
        "GET /health/live HTTP/1.1\r\nhost: x\r\n{}\r\n",
        (0..300)
            .map(|i| format!("x-h{i}: v\r\n"))
            .collect::<String>()
    );
    let big_header = format!(
        "GET /health/live HTTP/1.1\r\nhost: x\r\nconnection: close\r\nx-big: {}\r\n\r\n",
        "v".repeat(40_000)
    );
    for (request, status) in [
        ("GARBAGE\r\n\r\n".to_string(), "400"),
        (long_target, "414"),
        (huge_target, "414"),
        (many_headers, "431"),
        (big_header, "431"),
    ] {
        let answer = raw(&server, request.as_bytes()).await;
        assert!(
            answer.starts_with(&format!("HTTP/1.1 {status}")),
            "{}",
            &answer[..answer.len().min(200)]
        );
        assert!(
            answer.contains("application/problem+json"),
            "{status}: {answer}"
        );
        assert!(answer.contains("\"request_id\""), "{status}: {answer}");
    }
    let http = client();
    // A walk route without a multipart body is 415; a chunked upload over the limit is 413.
    let json_body = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({}))
        .send()
        .await
        .expect("send");
    problem(json_body, 415, "unsupported-media-type").await;
    let no_body = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("send");
    problem(no_body, 415, "unsupported-media-type").await;
    let chunks =
        futures_util::stream::iter((0..64).map(|_| Ok::<_, std::io::Error>(vec![b'x'; 32 << 10])));
    let chunked = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .header("content-type", "multipart/form-data; boundary=x")
        .body(reqwest::Body::wrap_stream(futures_util::StreamExt::chain(
            futures_util::stream::once(async {
                Ok::<_, std::io::Error>(
                    b"--x\r\ncontent-disposition: form-data; name=\"amc\"; filename=\"a\"\r\n\r\n"
                        .to_vec(),
                )
            }),
            chunks,
        )))
        .send()
        .await;
    if let Ok(answer) = chunked {
        problem(answer, 413, "payload-too-large").await;
    }
    // Headers: the docs page has a policy and no framing; API answers are never cached.
    let docs = http.get(server.url("/docs/")).send().await.expect("docs");
    assert!(
        docs.headers()["content-security-policy"]
            .to_str()
            .unwrap()
            .contains("frame-ancestors 'none'")
    );
    assert_eq!(docs.headers()["x-frame-options"], "DENY");
    let identify = http
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("a.amc.gz".into(), amc("07", "04"))],
        ))
        .send()
        .await
        .expect("identify");
    assert_eq!(identify.status(), 200);
    assert_eq!(identify.headers()["cache-control"], "no-store");
    let key = http
        .post(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"name": "n", "scopes": ["read"]}))
        .send()
        .await
        .expect("key");
    assert_eq!(key.headers()["cache-control"], "no-store");
    // The seed is bounded as the schema says.
    let seed = http
        .post(server.url("/v1/subjects/none/generate"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"seed": 9_007_199_254_740_992_u64}))
        .send()
        .await
        .expect("generate");
    problem(seed, 422, "invalid-request").await;
    // The store is readable by its owner only.
    #[cfg(unix)]
    for entry in std::fs::read_dir(&dir).expect("dir").flatten() {
        use std::os::unix::fs::PermissionsExt;
        let mode = entry.metadata().expect("metadata").permissions().mode() & 0o777;
        assert_eq!(mode, 0o600, "{}", entry.path().display());
    }
    server.stop();
}
