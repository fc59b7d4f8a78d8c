//! The scoring mirror of a SQLite store (`<file>-scoring`): it follows every change of the
//! active models in the same transaction, and a mirror that is not in step with the database
//! (a change made without it, a crash between the two files' commits, a lost or foreign file)
//! is detected and rebuilt from the database before the start-up reads it.

#[path = "support/backends.rs"]
mod backends;

use futures_util::TryStreamExt;
use gaitkeeper::store::{ImportedSubject, ModelRow, NewSubject, Store};
use sqlx::{Connection, Row, SqliteConnection};
use std::path::{Path, PathBuf};

fn imported(id: &str, compact: &[u8]) -> ImportedSubject {
    ImportedSubject {
        subject: NewSubject {
            id: id.into(),
            display_name: format!("Subject {id}"),
            consent_ref: "consent/1".into(),
            retain_until: None,
            created_at: 1_700_000_000_000,
        },
        skeleton_asf: None,
        models: vec![ModelRow {
            subject_id: id.into(),
            version: 1,
            created_at: 1_700_000_000_500,
            pipeline: "test".into(),
            sample_ids: "[]".into(),
            model_json: "{}".into(),
            fit_report_json: "{}".into(),
            compact: Some(compact.to_vec()),
        }],
        active_version: Some(1),
    }
}

/// A migrated store in a new folder with `alice` (compact [1]) and `bob` (compact [2]).
async fn store_with_two() -> (Store, PathBuf) {
    let url = backends::sqlite_url("scoring-mirror");
    let file = PathBuf::from(
        url.trim_start_matches("sqlite://")
            .trim_end_matches("?mode=rwc"),
    );
    let store = Store::connect(&url).await.expect("connect");
    store.migrate().await.expect("migrate");
    store
        .import_subjects(&[imported("alice", &[1]), imported("bob", &[2])], &[])
        .await
        .expect("import");
    (store, file)
}

/// `(subject, version, compact)` of every entry the start-up reads, sorted.
async fn scoring(store: &Store) -> Vec<(String, i64, Option<Vec<u8>>)> {
    let rows: Vec<_> = store.active_scoring().try_collect().await.expect("scoring");
    let mut rows: Vec<_> = rows
        .into_iter()
        .map(|r| (r.subject_id, r.version, r.compact))
        .collect();
    rows.sort();
    rows
}

/// A plain connection to one file, without the store's mirror and triggers.
async fn raw(path: &Path) -> SqliteConnection {
    SqliteConnection::connect(&format!("sqlite://{}", path.display()))
        .await
        .expect("raw connection")
}

/// `(subject, compact)` of the mirror file's entries, sorted.
async fn mirror_entries(mirror: &Path) -> Vec<(String, Option<Vec<u8>>)> {
    let mut conn = raw(mirror).await;
    let rows = sqlx::query("SELECT subject_id, compact FROM mirror_entries ORDER BY subject_id")
        .fetch_all(&mut conn)
        .await
        .expect("mirror rows");
    rows.iter()
        .map(|r| (r.get("subject_id"), r.get("compact")))
        .collect()
}

fn entry(id: &str, version: i64, compact: &[u8]) -> (String, i64, Option<Vec<u8>>) {
    (id.into(), version, Some(compact.to_vec()))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_mirror_follows_every_change_in_the_same_transaction() {
    let (store, file) = store_with_two().await;
    let mirror = store.scoring_mirror_file().expect("a file has a mirror");
    assert_eq!(mirror, PathBuf::from(format!("{}-scoring", file.display())));
    assert_eq!(
        mirror_entries(&mirror).await,
        vec![
            ("alice".into(), Some(vec![1])),
            ("bob".into(), Some(vec![2]))
        ],
        "an import writes the entries to the mirror"
    );
    let mut row = imported("alice", &[7]).models.remove(0);
    row.version = 0;
    assert_eq!(store.insert_active_model(&row).await.unwrap(), 2);
    store.set_compact("bob", 1, &[5]).await.unwrap();
    assert_eq!(
        mirror_entries(&mirror).await,
        vec![
            ("alice".into(), Some(vec![7])),
            ("bob".into(), Some(vec![5]))
        ],
        "a new active version and a stored compact form reach the mirror"
    );
    store.erase_subject("bob").await.unwrap();
    assert_eq!(
        mirror_entries(&mirror).await,
        vec![("alice".into(), Some(vec![7]))],
        "an erasure (a cascaded delete) removes the mirror's entry"
    );
    assert_eq!(scoring(&store).await, vec![entry("alice", 2, &[7])]);
    store.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_change_the_mirror_missed_is_detected_and_rebuilt() {
    let (store, file) = store_with_two().await;
    let mirror = store.scoring_mirror_file().unwrap();
    store.close().await;
    // Another program (or an older build) changes the database without the mirror: as if the
    // database's commit landed and the mirror's did not.
    let mut conn = raw(&file).await;
    sqlx::query("UPDATE active_models SET compact = x'09' WHERE subject_id = 'alice'")
        .execute(&mut conn)
        .await
        .unwrap();
    conn.close().await.unwrap();
    assert_eq!(
        mirror_entries(&mirror).await[0],
        ("alice".into(), Some(vec![1])),
        "the mirror missed it"
    );
    let store = Store::connect(&format!("sqlite://{}", file.display()))
        .await
        .unwrap();
    assert_eq!(
        scoring(&store).await,
        vec![entry("alice", 1, &[9]), entry("bob", 1, &[2])],
        "the start-up reads the database's state"
    );
    assert_eq!(
        mirror_entries(&mirror).await[0],
        ("alice".into(), Some(vec![9]))
    );
    store.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mirror_ahead_of_the_database_is_rebuilt() {
    let (store, file) = store_with_two().await;
    let mirror = store.scoring_mirror_file().unwrap();
    store.close().await;
    // The mirror's commit landed and the database's did not (an erasure of bob that never
    // happened, counted).
    let mut conn = raw(&mirror).await;
    for statement in [
        "DELETE FROM mirror_entries WHERE subject_id = 'bob'",
        "UPDATE mirror_generation SET generation = generation + 1",
    ] {
        sqlx::query(statement).execute(&mut conn).await.unwrap();
    }
    conn.close().await.unwrap();
    let store = Store::connect(&format!("sqlite://{}", file.display()))
        .await
        .unwrap();
    assert_eq!(
        scoring(&store).await,
        vec![entry("alice", 1, &[1]), entry("bob", 1, &[2])]
    );
    store.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lost_or_foreign_mirror_file_is_rebuilt() {
    let (store, file) = store_with_two().await;
    let mirror = store.scoring_mirror_file().unwrap();
    store.close().await;
    let url = format!("sqlite://{}", file.display());

    for suffix in ["", "-wal", "-shm"] {
        std::fs::remove_file(format!("{}{suffix}", mirror.display())).ok();
    }
    let store = Store::connect(&url).await.unwrap();
    assert_eq!(
        scoring(&store).await,
        vec![entry("alice", 1, &[1]), entry("bob", 1, &[2])],
        "a lost mirror is rebuilt"
    );
    store.close().await;

    // The mirror of another database, with as many changes counted (the same generation).
    let (other, _) = store_with_two().await;
    let mut row = imported("alice", &[4]).models.remove(0);
    row.version = 0;
    other.insert_active_model(&row).await.unwrap();
    let foreign = other.scoring_mirror_file().unwrap();
    other.close().await;
    let store = Store::connect(&url).await.unwrap();
    let mut row = imported("bob", &[6]).models.remove(0);
    row.version = 0;
    store.insert_active_model(&row).await.unwrap();
    store.close().await;
    std::fs::copy(&foreign, &mirror).unwrap();
    let store = Store::connect(&url).await.unwrap();
    assert_eq!(
        scoring(&store).await,
        vec![entry("alice", 1, &[1]), entry("bob", 2, &[6])],
        "another database's mirror is not read"
    );
    store.close().await;
}
