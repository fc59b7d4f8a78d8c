//! The web console over real HTTP: the page and assets with their headers, the joint positions
//! the console's player draws (of an upload, and of a stored sample), and a walk a subject holds
//! already being recognised instead of stored twice.

#[path = "http_support.rs"]
mod support;

use serde_json::Value;
use support::*;

fn header(response: &reqwest::Response, name: &str) -> String {
    response
        .headers()
        .get(name)
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn page_and_assets_are_embedded_with_a_strict_policy() {
    let dir = temp_dir("console");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();

    let page = http.get(server.url("/")).send().await.expect("page");
    assert_eq!(page.status(), 200);
    assert_eq!(header(&page, "content-type"), "text/html; charset=utf-8");
    let csp = header(&page, "content-security-policy");
    assert!(csp.starts_with("default-src 'self'"), "{csp}");
    assert!(csp.contains("frame-ancestors 'none'"), "{csp}");
    assert_eq!(header(&page, "x-content-type-options"), "nosniff");
    assert_eq!(header(&page, "cache-control"), "no-cache");
    assert!(page.text().await.expect("html").contains("/console/app.js"));

    for (file, kind) in [
        ("app.js", "text/javascript; charset=utf-8"),
        ("player.js", "text/javascript; charset=utf-8"),
        ("console.css", "text/css; charset=utf-8"),
        ("icon.svg", "image/svg+xml"),
    ] {
        let asset = http
            .get(server.url(&format!("/console/{file}")))
            .send()
            .await
            .expect("asset");
        assert_eq!(asset.status(), 200, "{file}");
        assert_eq!(header(&asset, "content-type"), kind);
        let etag = header(&asset, "etag");
        let again = http
            .get(server.url(&format!("/console/{file}")))
            .header("if-none-match", &etag)
            .send()
            .await
            .expect("revalidate");
        assert_eq!(again.status(), 304, "{file}");
    }
    problem(
        http.get(server.url("/console/nothing.js"))
            .send()
            .await
            .expect("missing"),
        404,
        "not-found",
    )
    .await;
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn positions_of_an_upload_as_ndjson() {
    let dir = temp_dir("positions");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();

    // Its own client: the 401 comes before the body is read, which spoils the connection.
    let unauthenticated = client()
        .post(server.url("/v1/positions"))
        .multipart(walk_form(
            Some(asf("07")),
            vec![("07_01.amc.gz".into(), amc("07", "01"))],
        ))
        .send()
        .await
        .expect("send");
    problem(unauthenticated, 401, "unauthenticated").await;

    let response = http
        .post(server.url("/v1/positions"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("07_01.amc.gz".into(), amc("07", "01"))],
        ))
        .send()
        .await
        .expect("send");
    assert_eq!(response.status(), 200);
    assert_eq!(header(&response, "content-type"), "application/x-ndjson");
    let text = response.text().await.expect("body");
    let mut lines = text.lines();
    let head: Value = serde_json::from_str(lines.next().expect("header")).expect("json");
    assert_eq!(head["units"], "m");
    assert_eq!(head["up"], "y");
    let joints = head["joints"].as_array().expect("joints").len();
    assert_eq!(head["joints"][0], "root");
    assert_eq!(head["parents"].as_array().expect("parents").len(), joints);
    let frames: Vec<Vec<[f64; 3]>> = lines
        .map(|l| serde_json::from_str(l).expect("frame"))
        .collect();
    assert_eq!(
        frames.len() as u64,
        head["frame_count"].as_u64().expect("n")
    );
    assert!(frames.iter().all(|f| f.len() == joints));

    let broken = http
        .post(server.url("/v1/positions"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![(
                "broken.amc".into(),
                b":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 0\nnosuchbone 1\n".to_vec(),
            )],
        ))
        .send()
        .await
        .expect("send");
    let body = problem(broken, 422, "invalid-upload").await;
    assert_eq!(body["line"], 5, "{body}");
    assert_eq!(body["field"], "amc", "{body}");
    // The location travels in `field`, `line` and `column`, not again in the detail.
    let detail = body["detail"].as_str().expect("detail");
    assert_eq!(detail, "unknown bone `nosuchbone`", "{body}");

    let no_skeleton = http
        .post(server.url("/v1/positions"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(None, vec![("a.amc".into(), amc("07", "01"))]))
        .send()
        .await
        .expect("send");
    problem(no_skeleton, 422, "invalid-request").await;
    server.stop();
}

async fn upload(
    server: &Server,
    http: &reqwest::Client,
    skeleton: Option<Vec<u8>>,
    walks: Vec<(&str, Vec<u8>)>,
) -> reqwest::Response {
    http.post(server.url("/v1/subjects/07/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            skeleton,
            walks.into_iter().map(|(n, b)| (n.to_string(), b)).collect(),
        ))
        .send()
        .await
        .expect("upload")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_held_walk_is_reported_not_stored_twice_and_stored_walks_replay() {
    let dir = temp_dir("duplicates");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();
    let created = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&serde_json::json!({"id": "07", "display_name": "Seven", "consent_ref": "c-7"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);

    let first = upload(
        &server,
        &http,
        Some(asf("07")),
        vec![("07_01.amc.gz", amc("07", "01"))],
    )
    .await;
    assert_eq!(first.status(), 201);
    let first: Value = first.json().await.expect("json");
    let sample_id = first["samples"][0]["id"].as_str().expect("id").to_string();

    // The same walk, now plain text with CRLF line endings: refused, naming the held sample.
    let plain = amc_text("07", "01").replace('\n', "\r\n").into_bytes();
    let again = upload(&server, &http, None, vec![("07_01.amc", plain)]).await;
    let body = problem(again, 409, "duplicate-walk").await;
    assert_eq!(body["code"], "duplicate-walk", "{body}");
    assert!(
        body["detail"]
            .as_str()
            .expect("detail")
            .contains(&sample_id),
        "{body}"
    );

    // With a new walk (and the new walk twice): one stored, the others listed as held.
    let mixed = upload(
        &server,
        &http,
        None,
        vec![
            ("07_01.amc.gz", amc("07", "01")),
            ("07_02.amc.gz", amc("07", "02")),
            ("07_02-copy.amc.gz", amc("07", "02")),
        ],
    )
    .await;
    assert_eq!(mixed.status(), 201);
    let mixed: Value = mixed.json().await.expect("json");
    assert_eq!(
        mixed["samples"].as_array().expect("samples").len(),
        1,
        "{mixed}"
    );
    let rejected = mixed["rejected"].as_array().expect("rejected");
    assert_eq!(rejected.len(), 2, "{mixed}");
    assert!(
        rejected
            .iter()
            .all(|r| r["problem"]["code"] == "duplicate-walk"),
        "{mixed}"
    );
    let listed: Value = http
        .get(server.url("/v1/subjects/07/samples"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("list")
        .json()
        .await
        .expect("json");
    assert_eq!(listed["samples"].as_array().expect("samples").len(), 2);

    // A stored sample's positions: the same document as the upload's.
    let stored = http
        .get(server.url(&format!("/v1/subjects/07/samples/{sample_id}/positions")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("positions");
    assert_eq!(stored.status(), 200);
    assert_eq!(header(&stored, "content-type"), "application/x-ndjson");
    let stored = stored.text().await.expect("body");
    let uploaded = http
        .post(server.url("/v1/positions"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("07_01.amc.gz".into(), amc("07", "01"))],
        ))
        .send()
        .await
        .expect("upload positions")
        .text()
        .await
        .expect("body");
    assert_eq!(stored, uploaded);
    // A read key sees samples' metadata, never the walks.
    let reader: Value = http
        .post(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .json(&serde_json::json!({"name": "reader", "scopes": ["read"]}))
        .send()
        .await
        .expect("create key")
        .json()
        .await
        .expect("json");
    let refused = http
        .get(server.url(&format!("/v1/subjects/07/samples/{sample_id}/positions")))
        .bearer_auth(reader["key"].as_str().expect("key"))
        .send()
        .await
        .expect("positions as reader");
    problem(refused, 403, "forbidden").await;
    let missing = http
        .get(server.url("/v1/subjects/07/samples/nosuchsample/positions"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("missing");
    problem(missing, 404, "not-found").await;
    server.stop();
}
