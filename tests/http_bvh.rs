//! BVH walks over HTTP: positions of a BVH part without an ASF, its errors with line and column,
//! and enrolment refusing BVH clearly (stored samples are AMC with the subject's ASF).

#[path = "http_support.rs"]
mod support;

use reqwest::multipart::{Form, Part};
use serde_json::{Value, json};
use std::path::Path;
use support::*;

fn bvh(ss: &str, tt: &str) -> Vec<u8> {
    std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("data/cmu-bvh/{ss}/{ss}_{tt}.bvh.gz")),
    )
    .expect("bvh")
}

fn bvh_form(part: &str, bytes: Vec<u8>) -> Form {
    Form::new().part(
        part.to_string(),
        Part::bytes(bytes).file_name("walk.bvh.gz"),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bvh_uploads_carry_their_own_skeleton() {
    let dir = temp_dir("bvh");
    let server = Server::start(Options::new(dir.join("db.sqlite")));
    let http = client();

    // By part name `bvh`, and sniffed in an `amc` part.
    for part in ["bvh", "amc"] {
        let response = http
            .post(server.url("/v1/positions"))
            .bearer_auth(ADMIN_KEY)
            .multipart(bvh_form(part, bvh("07", "01")))
            .send()
            .await
            .expect("send");
        assert_eq!(response.status(), 200, "{part}");
        let text = response.text().await.expect("body");
        let head: Value = serde_json::from_str(text.lines().next().expect("header")).expect("json");
        let joints: Vec<&str> = head["joints"]
            .as_array()
            .expect("joints")
            .iter()
            .filter_map(Value::as_str)
            .collect();
        assert!(joints.contains(&"LeftUpLeg"), "{joints:?}");
        assert_eq!(head["frame_count"], 316, "the T-pose frame is dropped");
    }

    let broken = b"HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Wrotation\n".to_vec();
    let response = http
        .post(server.url("/v1/positions"))
        .bearer_auth(ADMIN_KEY)
        .multipart(bvh_form("bvh", broken))
        .send()
        .await
        .expect("send");
    let body = problem(response, 422, "invalid-upload").await;
    assert_eq!(
        (body["line"].clone(), body["column"].clone()),
        (json!(5), json!(63)),
        "{body}"
    );
    assert_eq!(body["field"], "bvh", "{body}");
    assert_eq!(body["code"], "unknown-channel", "{body}");

    let created = http
        .post(server.url("/v1/subjects"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"id": "07", "display_name": "Subject 07", "consent_ref": "consent-2026-001", "retain_until": "2099-12-31"}))
        .send()
        .await
        .expect("create");
    assert_eq!(created.status(), 201);
    let upload = http
        .post(server.url("/v1/subjects/07/samples"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk_form(
            Some(asf("07")),
            vec![("07_01.bvh.gz".into(), bvh("07", "01"))],
        ))
        .send()
        .await
        .expect("upload");
    let body = problem(upload, 422, "invalid-request").await;
    assert_eq!(body["field"], "bvh", "{body}");
    server.stop();
}
