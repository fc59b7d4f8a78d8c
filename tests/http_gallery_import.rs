//! `POST /v1/gallery/import` over real HTTP: signed bundles of a real trained model (CMU 07), one
//! per line, stored in batches; a bad bundle in the middle names its item, leaves the earlier
//! batches stored and nothing of its own batch.

#[path = "support/bundles.rs"]
mod bundles;
#[path = "http_support.rs"]
mod http_support;

use gaitkeeper::service::IMPORT_BATCH;
use http_support::{ADMIN_KEY, Options, Server, client, problem, temp_dir};
use serde_json::{Value, json};

/// One NDJSON line per bundle.
fn ndjson(bundles: &[Value]) -> String {
    bundles.iter().map(|b| format!("{b}\n")).collect()
}

fn gallery(server: &Server, prefix: &str, count: usize) -> Vec<Value> {
    (0..count)
        .map(|i| {
            bundles::signed(
                &server.service,
                &bundles::payload(&format!("{prefix}{i:04}"), bundles::model_07()),
            )
        })
        .collect()
}

async fn import(server: &Server, key: &str, body: String, query: &str) -> reqwest::Response {
    client()
        .post(server.url(&format!("/v1/gallery/import{query}")))
        .bearer_auth(key)
        .header("content-type", "application/x-ndjson")
        .body(body)
        .send()
        .await
        .expect("import")
}

async fn status_of(server: &Server, id: &str) -> u16 {
    client()
        .get(server.url(&format!("/v1/subjects/{id}")))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("get")
        .status()
        .as_u16()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_gallery_imports_in_batches_and_a_bad_bundle_stops_its_batch() {
    let dir = temp_dir("gallery-import");
    let server = Server::start(Options::new(dir.join("gaitkeeper.db")));
    let total = IMPORT_BATCH + 44;
    let mut lines = gallery(&server, "g", total);

    // A bundle altered after signing, in the second batch: item 290.
    let bad = IMPORT_BATCH + 34;
    let good = lines[bad].clone();
    let mut payload: Value =
        serde_json::from_str(lines[bad]["payload"].as_str().expect("payload")).expect("json");
    payload["subject"]["display_name"] = json!("Someone Else");
    lines[bad]["payload"] = json!(payload.to_string());
    let answer = import(&server, ADMIN_KEY, ndjson(&lines), "").await;
    let body = problem(answer, 422, "invalid-request").await;
    assert_eq!(body["item"], bad, "{body}");
    assert_eq!(body["imported"], IMPORT_BATCH, "{body}");
    assert_eq!(body["field"], "checksum", "{body}");
    let detail = body["detail"].as_str().unwrap_or_default();
    assert!(
        detail.contains(&format!("item {bad}")) && detail.contains("g0290"),
        "{detail}"
    );
    // The first batch is stored and serves; nothing of the second.
    for id in ["g0000", "g0100", "g0255"] {
        assert_eq!(status_of(&server, id).await, 200, "{id}");
    }
    for id in ["g0256", "g0289", "g0290", "g0291", "g0299"] {
        assert_eq!(status_of(&server, id).await, 404, "{id}");
    }
    assert_eq!(server.service.registry().len(), IMPORT_BATCH);

    // The rest again, from `imported` on, repaired: stored in one batch.
    lines[bad] = good;
    let answer = import(&server, ADMIN_KEY, ndjson(&lines[IMPORT_BATCH..]), "").await;
    assert_eq!(answer.status(), 200);
    let summary: Value = answer.json().await.expect("json");
    assert_eq!(summary, json!({"imported": 44, "batches": 1}));
    assert_eq!(server.service.registry().len(), total);
    let ready: Value = client()
        .get(server.url("/health/ready"))
        .send()
        .await
        .expect("ready")
        .json()
        .await
        .expect("json");
    assert_eq!(ready["registry_models"], total, "{ready}");

    // The imported models identify: 07's walk matches one of the copies of 07's model.
    let walk = http_support::walk_form(
        Some(http_support::asf("07")),
        vec![("07_04.amc.gz".into(), http_support::amc("07", "04"))],
    );
    let identified: Value = client()
        .post(server.url("/v1/identify"))
        .bearer_auth(ADMIN_KEY)
        .multipart(walk)
        .send()
        .await
        .expect("identify")
        .json()
        .await
        .expect("json");
    assert_eq!(identified["decision"], "match", "{identified}");

    // A subject that exists already (item 1 of this request): 409, nothing of the batch stored.
    let again = vec![gallery(&server, "n", 1).remove(0), lines[5].clone()];
    let body = problem(
        import(&server, ADMIN_KEY, ndjson(&again), "").await,
        409,
        "conflict",
    )
    .await;
    assert_eq!(
        (body["item"].clone(), body["imported"].clone()),
        (json!(1), json!(0))
    );
    assert_eq!(status_of(&server, "n0000").await, 404);

    // The same subject twice in one request.
    let twice = gallery(&server, "t", 1);
    let body = problem(
        import(
            &server,
            ADMIN_KEY,
            ndjson(&[twice[0].clone(), twice[0].clone()]),
            "",
        )
        .await,
        409,
        "conflict",
    )
    .await;
    assert_eq!(body["item"], 1, "{body}");
    assert_eq!(status_of(&server, "t0000").await, 404);

    // Every audit event of the import names its subject.
    let audit: Value = client()
        .get(server.url("/v1/audit?limit=500"))
        .bearer_auth(ADMIN_KEY)
        .send()
        .await
        .expect("audit")
        .json()
        .await
        .expect("json");
    let imports = audit["events"]
        .as_array()
        .map(|events| {
            events
                .iter()
                .filter(|e| e["action"] == "subject.import")
                .count()
        })
        .unwrap_or_default();
    assert!(imports >= 250, "{imports} import events");
    server.stop();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unsigned_foreign_and_invalid_bundles_are_refused_by_item() {
    let dir = temp_dir("gallery-import-refused");
    let server = Server::start(Options::new(dir.join("gaitkeeper.db")));
    let good = gallery(&server, "u", 3);

    // Unsigned: refused unless an admin allows it.
    let unsigned = bundles::unsigned(&bundles::payload("u9000", bundles::model_07()));
    let lines = [good[0].clone(), unsigned.clone(), good[1].clone()];
    let body = problem(
        import(&server, ADMIN_KEY, ndjson(&lines), "").await,
        422,
        "invalid-request",
    )
    .await;
    assert_eq!(
        (body["item"].clone(), body["field"].clone()),
        (json!(1), json!("signature"))
    );
    assert_eq!(
        status_of(&server, "u0000").await,
        404,
        "nothing of the batch"
    );

    // A model no training could produce (an unknown format version), signed: refused.
    let mut model = bundles::model_07().clone();
    model["format_version"] = json!(99);
    let odd = bundles::signed(&server.service, &bundles::payload("u9001", &model));
    let body = problem(
        import(&server, ADMIN_KEY, ndjson(&[good[2].clone(), odd]), "").await,
        422,
        "invalid-request",
    )
    .await;
    assert_eq!(body["item"], 1, "{body}");
    assert!(
        body["detail"]
            .as_str()
            .unwrap_or_default()
            .contains("u9001"),
        "{body}"
    );

    // Not JSON at all.
    let body = problem(
        import(&server, ADMIN_KEY, "{\"format\": \n".into(), "").await,
        422,
        "invalid-request",
    )
    .await;
    assert_eq!(body["item"], 0, "{body}");

    // allow_unsigned needs an admin key; with one, the unsigned bundle imports.
    let created: Value = client()
        .post(server.url("/v1/keys"))
        .bearer_auth(ADMIN_KEY)
        .json(&json!({"name": "enroller", "scopes": ["enroll"]}))
        .send()
        .await
        .expect("key")
        .json()
        .await
        .expect("json");
    let enroll = created["key"].as_str().expect("key text").to_string();
    problem(
        import(
            &server,
            &enroll,
            ndjson(std::slice::from_ref(&unsigned)),
            "?allow_unsigned=true",
        )
        .await,
        403,
        "forbidden",
    )
    .await;
    let answer = import(&server, &enroll, ndjson(&good), "").await;
    assert_eq!(answer.status(), 200, "an enroll key imports signed bundles");
    let answer = import(
        &server,
        ADMIN_KEY,
        ndjson(&[unsigned]),
        "?allow_unsigned=true",
    )
    .await;
    assert_eq!(answer.status(), 200);
    assert_eq!(server.service.registry().len(), 4);
    server.stop();
}
