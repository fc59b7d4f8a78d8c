//! The store's contract, run on SQLite and (when `GAITKEEPER_TEST_POSTGRES_URL` is set) on
//! PostgreSQL from the same migrations: every query, type (BIGINT, BYTEA, DOUBLE PRECISION,
//! NULLs), upsert-free conflict handling, `RETURNING`, and the transactions.

#[path = "support/backends.rs"]
mod backends;

use futures_util::TryStreamExt;
use gaitkeeper::store::{
    AuditRow, IdempotencyClaim, ImportedSubject, JobRow, KeyRow, ModelRow, NewClaim, NewSubject,
    SampleRow, Store, StoreError,
};

fn subject(id: &str) -> NewSubject {
    NewSubject {
        id: id.into(),
        display_name: format!("Subject {id}"),
        consent_ref: "consent/1".into(),
        retain_until: Some("2031-01-01".into()),
        created_at: 1_700_000_000_000,
    }
}

fn model(subject_id: &str, json: &str) -> ModelRow {
    ModelRow {
        subject_id: subject_id.into(),
        version: 0,
        created_at: 1_700_000_000_500,
        pipeline: "test".into(),
        sample_ids: "[\"s1\"]".into(),
        model_json: json.into(),
        fit_report_json: "{}".into(),
        compact: Some(vec![1, 2, 3]),
    }
}

fn imported(id: &str) -> ImportedSubject {
    ImportedSubject {
        subject: subject(id),
        skeleton_asf: Some(b"skeleton".to_vec()),
        models: vec![ModelRow {
            version: 1,
            ..model(id, "{}")
        }],
        active_version: Some(1),
    }
}

fn job(id: &str, subject_id: &str, created_at: i64) -> JobRow {
    JobRow {
        id: id.into(),
        subject_id: subject_id.into(),
        state: "queued".into(),
        progress: 0.0,
        created_at,
        updated_at: created_at,
        model_version: None,
        error: None,
    }
}

async fn contract(url: &str) {
    let store = Store::connect(url).await.expect("connect");
    store.migrate().await.expect("migrate");
    store.migrate().await.expect("migrating twice is a no-op");
    store.ping().await.expect("ping");

    // Subjects: create, conflict, read with derived columns, pages, retention.
    store.insert_subject(&subject("alice")).await.unwrap();
    store.insert_subject(&subject("bob")).await.unwrap();
    assert!(matches!(
        store.insert_subject(&subject("alice")).await,
        Err(StoreError::Conflict)
    ));
    let alice = store.subject("alice").await.unwrap();
    assert_eq!(alice.created_at, 1_700_000_000_000);
    assert!(!alice.has_skeleton);
    assert_eq!(alice.samples, 0);
    assert_eq!(alice.active_version, None);
    assert!(matches!(
        store.subject("nobody").await,
        Err(StoreError::NotFound)
    ));
    let page = store.subjects_page(None, 1).await.unwrap();
    assert_eq!(page.len(), 1);
    let page = store.subjects_page(Some("alice"), 10).await.unwrap();
    assert_eq!(
        page.iter().map(|s| s.id.as_str()).collect::<Vec<_>>(),
        ["bob"]
    );
    assert_eq!(store.expired_subjects("2031-01-02").await.unwrap().len(), 2);
    assert!(
        store
            .expired_subjects("2030-01-01")
            .await
            .unwrap()
            .is_empty()
    );

    // Blobs: arbitrary bytes (NUL, high bytes) round-trip as BYTEA/BLOB.
    let asf: Vec<u8> = (0..=255u8).chain([0, 0, 255]).collect();
    store.set_subject_skeleton("alice", &asf).await.unwrap();
    assert_eq!(
        store.subject_skeleton("alice").await.unwrap(),
        Some(asf.clone())
    );
    assert!(store.subject("alice").await.unwrap().has_skeleton);
    assert_eq!(store.subject_skeleton("bob").await.unwrap(), None);

    // Samples.
    let sample = SampleRow {
        id: "s1".into(),
        subject_id: "alice".into(),
        created_at: 1_700_000_000_100,
        frames: 321,
        quality_json: "{\"ok\":true}".into(),
        content_sha256: Some("ab".repeat(32)),
    };
    store
        .insert_sample(&sample, &asf, b"\x1f\x8b gz")
        .await
        .unwrap();
    let orphan = SampleRow {
        id: "s2".into(),
        subject_id: "nobody".into(),
        ..sample.clone()
    };
    assert!(matches!(
        store.insert_sample(&orphan, &asf, b"x").await,
        Err(StoreError::NotFound)
    ));
    assert_eq!(
        store.samples_of("alice").await.unwrap(),
        vec![sample.clone()]
    );
    let blobs = store.sample_blobs("alice").await.unwrap();
    assert_eq!(blobs[0].amc, b"\x1f\x8b gz");
    assert_eq!(blobs[0].skeleton_asf, asf);
    assert_eq!(store.subject("alice").await.unwrap().samples, 1);

    // Models: numbered, active, activation, the registry queries.
    assert_eq!(
        store
            .insert_active_model(&model("alice", "{\"v\":1}"))
            .await
            .unwrap(),
        1
    );
    assert_eq!(
        store
            .insert_active_model(&model("alice", "{\"v\":2}"))
            .await
            .unwrap(),
        2
    );
    assert!(matches!(
        store.insert_active_model(&model("nobody", "{}")).await,
        Err(StoreError::NotFound)
    ));
    assert_eq!(
        store.subject("alice").await.unwrap().active_version,
        Some(2)
    );
    let scoring: Vec<_> = store.active_scoring().try_collect().await.unwrap();
    assert_eq!(
        (
            scoring.len(),
            scoring[0].version,
            scoring[0].compact.as_deref()
        ),
        (1, 2, Some([1u8, 2, 3].as_slice())),
        "a commit writes the new version's scoring entry"
    );
    store
        .activate_model("alice", 1, Some(&[1, 2, 3]))
        .await
        .unwrap();
    assert!(matches!(
        store.activate_model("alice", 9, None).await,
        Err(StoreError::NotFound)
    ));
    let active = store.active_model("alice").await.unwrap().expect("active");
    assert_eq!(
        (active.version, active.model_json.as_str()),
        (1, "{\"v\":1}")
    );
    assert_eq!(store.active_model("bob").await.unwrap(), None);
    let scoring: Vec<_> = store.active_scoring().try_collect().await.unwrap();
    assert_eq!(scoring.len(), 1);
    assert_eq!(
        (
            scoring[0].version,
            scoring[0].compact.as_deref(),
            scoring[0].model.clone().map(|m| m.into_text().unwrap())
        ),
        (1, Some([1u8, 2, 3].as_slice()), None),
        "the compact form, and no JSON when there is one"
    );
    assert_eq!(active.compact, Some(vec![1, 2, 3]));
    // The compact form of a version that is not active is not stored; the active one's is.
    store.set_compact("alice", 2, &[9]).await.unwrap();
    store.set_compact("alice", 1, &[8]).await.unwrap();
    let scoring: Vec<_> = store.active_scoring().try_collect().await.unwrap();
    assert_eq!(
        (
            scoring.len(),
            scoring[0].version,
            scoring[0].compact.as_deref()
        ),
        (1, 1, Some([8u8].as_slice()))
    );
    assert_eq!(store.model("alice", 2).await.unwrap().compact, None);
    // Without a compact form the entry brings the model's JSON.
    store.activate_model("alice", 2, None).await.unwrap();
    let scoring: Vec<_> = store.active_scoring().try_collect().await.unwrap();
    assert_eq!(
        (
            scoring[0].version,
            scoring[0].compact.as_deref(),
            scoring[0].model.clone().map(|m| m.into_text().unwrap())
        ),
        (2, None, Some("{\"v\":2}".to_string()))
    );
    store
        .activate_model("alice", 1, Some(&[1, 2, 3]))
        .await
        .unwrap();
    assert_eq!(
        store.active_versions().await.unwrap(),
        vec![("alice".to_string(), 1)]
    );
    assert_eq!(store.models_of("alice").await.unwrap().len(), 2);
    assert_eq!(
        store.model("alice", 2).await.unwrap().model_json,
        "{\"v\":2}"
    );

    // Import: all or nothing.
    store.import_subject(&imported("carol")).await.unwrap();
    assert!(
        store
            .import_subject(&ImportedSubject {
                skeleton_asf: None,
                models: Vec::new(),
                active_version: None,
                ..imported("carol")
            })
            .await
            .is_err()
    );
    assert_eq!(
        store.subject("carol").await.unwrap().active_version,
        Some(1)
    );
    // A batch: every subject or none; the error names the item.
    let failed = store
        .import_subjects(
            &[imported("dave"), imported("erin"), imported("carol")],
            &[],
        )
        .await
        .expect_err("carol exists");
    assert_eq!(failed.item, Some(2));
    assert!(matches!(failed.source, StoreError::Conflict));
    assert!(matches!(
        store.subject("dave").await,
        Err(StoreError::NotFound)
    ));
    let event = AuditRow {
        id: "ev-batch".into(),
        at: 5,
        actor: "k1".into(),
        action: "subject.import".into(),
        subject_id: Some("dave".into()),
        request_id: None,
        outcome: "ok".into(),
    };
    store
        .import_subjects(&[imported("dave"), imported("erin")], &[event])
        .await
        .unwrap();
    assert_eq!(store.subject("erin").await.unwrap().active_version, Some(1));
    let entries: Vec<_> = store.active_scoring().try_collect().await.unwrap();
    let mut ids: Vec<_> = entries.iter().map(|e| e.subject_id.as_str()).collect();
    ids.sort();
    assert_eq!(ids, ["alice", "carol", "dave", "erin"]);
    assert!(
        store
            .audit_page(i64::MAX, 100)
            .await
            .unwrap()
            .iter()
            .any(|e| e.id == "ev-batch"),
        "the batch's audit events commit with it"
    );

    // Jobs: one open job per subject, claims, leases, ownership, commit with the job.
    store.insert_job(&job("j1", "bob", 10)).await.unwrap();
    assert!(matches!(
        store.insert_job(&job("j2", "bob", 11)).await,
        Err(StoreError::Conflict)
    ));
    assert_eq!(store.open_job_of("bob").await.unwrap().unwrap().id, "j1");
    let claimed = store
        .claim_job("r1", 100, 1_000, 3)
        .await
        .unwrap()
        .expect("claim");
    assert_eq!(
        (claimed.id.as_str(), claimed.state.as_str()),
        ("j1", "running")
    );
    assert_eq!(
        store.claim_job("r2", 200, 1_100, 3).await.unwrap(),
        None,
        "leased"
    );
    assert!(store.renew_lease("j1", "r1", 2_000).await.unwrap());
    assert!(!store.renew_lease("j1", "r2", 2_000).await.unwrap());
    // The lease runs out: another replica takes over and the first one's commit is refused.
    let taken = store
        .claim_job("r2", 2_001, 3_000, 3)
        .await
        .unwrap()
        .expect("take over");
    assert_eq!(taken.id, "j1");
    assert_eq!(
        store.job_lease("j1").await.unwrap(),
        (Some("r2".into()), Some(3_000), 2)
    );
    assert!(matches!(
        store
            .commit_job_model(&model("bob", "{\"by\":1}"), "j1", "r1", 2_500)
            .await,
        Err(StoreError::LeaseLost)
    ));
    assert_eq!(
        store.models_of("bob").await.unwrap().len(),
        0,
        "nothing half-written"
    );
    let mut progress = taken.clone();
    progress.progress = 0.5;
    assert!(store.update_job(&progress, "r2").await.unwrap());
    assert!(!store.update_job(&progress, "r1").await.unwrap());
    assert!(
        store
            .set_job_progress("j1", "r2", 0.7, 2_550)
            .await
            .unwrap()
    );
    assert!(
        !store
            .set_job_progress("j1", "r2", 0.6, 2_551)
            .await
            .unwrap(),
        "progress only rises"
    );
    assert!(
        !store
            .set_job_progress("j1", "r1", 0.8, 2_552)
            .await
            .unwrap()
    );
    assert_eq!(store.job("j1").await.unwrap().progress, 0.7);
    assert_eq!(
        store
            .commit_job_model(&model("bob", "{\"by\":2}"), "j1", "r2", 2_600)
            .await
            .unwrap(),
        1
    );
    let done = store.job("j1").await.unwrap();
    assert_eq!(
        (done.state.as_str(), done.progress, done.model_version),
        ("succeeded", 1.0, Some(1))
    );
    assert!(
        !store
            .set_job_progress("j1", "r2", 0.99, 2_700)
            .await
            .unwrap(),
        "a late report never overwrites the outcome"
    );
    assert_eq!(store.open_job_of("bob").await.unwrap(), None);
    // Abandoned too often: failed, not claimed again.
    store.insert_job(&job("j3", "alice", 20)).await.unwrap();
    for (i, owner) in ["a", "b", "c"].iter().enumerate() {
        let now = 10_000 * (i as i64 + 1);
        assert!(
            store
                .claim_job(owner, now, now + 1, 3)
                .await
                .unwrap()
                .is_some()
        );
    }
    assert_eq!(
        store.claim_job("d", 100_000, 100_001, 3).await.unwrap(),
        None
    );
    assert_eq!(store.job("j3").await.unwrap().state, "failed");

    // Keys.
    let key = KeyRow {
        id: "k1".into(),
        name: "ops".into(),
        scopes: "admin read".into(),
        key_hash: "ab".repeat(32),
        created_at: 5,
        expires_at: None,
        revoked_at: None,
    };
    store.insert_key(&key).await.unwrap();
    assert_eq!(store.key("k1").await.unwrap(), Some(key.clone()));
    store.expire_key("k1", 99, 10).await.unwrap();
    // A later expiry never extends the key, and an expired key cannot be given a new one.
    store.expire_key("k1", 500, 10).await.unwrap();
    assert!(matches!(
        store.expire_key("k1", 5_000, 100).await,
        Err(StoreError::NotFound)
    ));
    store.revoke_key("k1", 50).await.unwrap();
    assert!(matches!(
        store.revoke_key("k1", 51).await,
        Err(StoreError::NotFound)
    ));
    let keys = store.keys().await.unwrap();
    assert_eq!(
        (keys[0].expires_at, keys[0].revoked_at),
        (Some(99), Some(50))
    );

    // Audit.
    for i in 0..3 {
        store
            .insert_audit(&AuditRow {
                id: format!("e{i}"),
                at: 1_000 + i,
                actor: "k1".into(),
                action: "identify".into(),
                subject_id: if i == 0 { None } else { Some("alice".into()) },
                request_id: Some("req".into()),
                outcome: "ok".into(),
            })
            .await
            .unwrap();
    }
    let page = store.audit_page(i64::MAX, 2).await.unwrap();
    assert_eq!(
        page.iter().map(|e| e.id.as_str()).collect::<Vec<_>>(),
        ["e2", "e1"]
    );
    assert_eq!(
        store.audit_page(1_001, 10).await.unwrap()[0].subject_id,
        None
    );

    // Idempotency: a claim, a concurrent duplicate, completion and replay; a claim whose lease
    // lapsed is taken over; records of a subject go with its erasure.
    let claim = |key: &'static str, fingerprint: &'static str, now: i64| NewClaim {
        key_id: "k1",
        idem_key: key,
        route: "POST /v1/subjects",
        fingerprint,
        subject_id: Some("bob"),
        now,
        lease_until: now + 100,
    };
    assert_eq!(
        store
            .claim_idempotency(&claim("x", "fp", 10))
            .await
            .unwrap(),
        IdempotencyClaim::Claimed
    );
    match store
        .claim_idempotency(&claim("x", "fp", 11))
        .await
        .unwrap()
    {
        IdempotencyClaim::Existing(row) => {
            assert_eq!((row.status, row.lease_until), (None, Some(110)))
        }
        other => panic!("{other:?}"),
    }
    store
        .complete_idempotency("k1", "x", None, 201, Some("/v1/subjects/bob"), b"{}")
        .await
        .unwrap();
    match store
        .claim_idempotency(&claim("x", "fp", 12))
        .await
        .unwrap()
    {
        IdempotencyClaim::Existing(row) => assert_eq!(
            (row.status, row.body, row.location.as_deref()),
            (Some(201), Some(b"{}".to_vec()), Some("/v1/subjects/bob"))
        ),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        store
            .claim_idempotency(&claim("y", "fp", 20))
            .await
            .unwrap(),
        IdempotencyClaim::Claimed
    );
    assert!(matches!(
        store
            .claim_idempotency(&claim("y", "fp", 50))
            .await
            .unwrap(),
        IdempotencyClaim::Existing(_)
    ));
    assert_eq!(
        store
            .claim_idempotency(&claim("y", "fp", 500))
            .await
            .unwrap(),
        IdempotencyClaim::Claimed,
        "a lapsed claim is taken over"
    );
    store.release_idempotency("k1", "y").await.unwrap();
    assert_eq!(
        store
            .claim_idempotency(&claim("y", "fp", 501))
            .await
            .unwrap(),
        IdempotencyClaim::Claimed
    );
    assert_eq!(store.prune_idempotency(15).await.unwrap(), 1);

    // Erasure: everything of the subject, in one transaction.
    let erased = store.erase_subject("bob").await.unwrap();
    assert_eq!((erased.models, erased.jobs), (1, 1));
    assert_eq!(
        store
            .claim_idempotency(&claim("y", "other", 502))
            .await
            .unwrap(),
        IdempotencyClaim::Claimed,
        "the subject's idempotency records went with it"
    );
    assert!(matches!(
        store.erase_subject("bob").await,
        Err(StoreError::NotFound)
    ));
    let erased = store.erase_subject("alice").await.unwrap();
    assert_eq!((erased.samples, erased.models), (1, 2));
    assert!(store.sample_blobs("alice").await.unwrap().is_empty());
    let entries: Vec<_> = store.active_scoring().try_collect().await.unwrap();
    assert!(
        entries.iter().all(|e| e.subject_id != "alice"),
        "erasure removes the scoring entry"
    );
    assert_eq!(store.active_versions().await.unwrap().len(), entries.len());
    store.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn store_contract_on_sqlite() {
    contract(&backends::sqlite_url("store-contract")).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn store_contract_on_postgres() {
    let Some(url) = backends::postgres_url("store_contract").await else {
        return;
    };
    contract(&url).await;
}

/// Two claimers racing for the same jobs never get the same one.
async fn claims_are_exclusive(url: &str) {
    let store = Store::connect(url).await.expect("connect");
    store.migrate().await.unwrap();
    for i in 0..20 {
        store
            .insert_subject(&subject(&format!("s{i:02}")))
            .await
            .unwrap();
        store
            .insert_job(&job(&format!("j{i:02}"), &format!("s{i:02}"), i))
            .await
            .unwrap();
    }
    let mut tasks = Vec::new();
    for r in 0..4 {
        let store = store.clone();
        tasks.push(tokio::spawn(async move {
            let mut got = Vec::new();
            while let Some(job) = store
                .claim_job(&format!("r{r}"), 50, 1_000_000, 3)
                .await
                .unwrap()
            {
                got.push(job.id);
            }
            got
        }));
    }
    let mut all = Vec::new();
    for task in tasks {
        all.extend(task.await.unwrap());
    }
    all.sort();
    let before = all.len();
    all.dedup();
    assert_eq!((before, all.len()), (20, 20));
    store.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_claims_are_exclusive_on_sqlite() {
    claims_are_exclusive(&backends::sqlite_url("claims")).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_claims_are_exclusive_on_postgres() {
    let Some(url) = backends::postgres_url("claims").await else {
        return;
    };
    claims_are_exclusive(&url).await;
}
