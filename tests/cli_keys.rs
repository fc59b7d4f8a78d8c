//! `gaitkeeper keys` and the data folder as an operator meets them: the README's first-key
//! command in its natural order, a private data folder, no job worker when run against a shared
//! store, and a bootstrap key that must be strong.

#[path = "support/backends.rs"]
mod backends;

use gaitkeeper::store::{JobRow, NewSubject, Store};
use std::process::Command;

fn gaitkeeper() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_gaitkeeper"));
    command
        .env_remove("GAITKEEPER_DATABASE_URL")
        .env_remove("DATABASE_URL")
        .env_remove("GAITKEEPER_ADMIN_KEY");
    command
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn first_key_in_a_private_folder_without_touching_jobs() {
    let dir = backends::temp_dir("cli-keys").join("data");
    let out = gaitkeeper()
        .args([
            "keys", "create", "--scope", "admin", "--name", "ops", "--data",
        ])
        .arg(&dir)
        .output()
        .expect("run keys create");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let key = String::from_utf8_lossy(&out.stdout).trim().to_string();
    assert!(key.starts_with("gk_") && key.len() > 70, "{key}");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&dir), 0o700, "the data folder is private");
        for entry in std::fs::read_dir(&dir).unwrap().flatten() {
            assert_eq!(mode(&entry.path()), 0o600, "{}", entry.path().display());
        }
    }

    // A queued training job in the store stays queued, unclaimed, with no attempt counted.
    let url = format!("sqlite://{}?mode=rwc", dir.join("gaitkeeper.db").display());
    let store = Store::connect(&url).await.expect("store");
    store
        .insert_subject(&NewSubject {
            id: "s1".into(),
            display_name: "S".into(),
            consent_ref: "c".into(),
            retain_until: None,
            created_at: 1,
        })
        .await
        .expect("subject");
    store
        .insert_job(&JobRow {
            id: "j1".into(),
            subject_id: "s1".into(),
            state: "queued".into(),
            progress: 0.0,
            created_at: 1,
            updated_at: 1,
            model_version: None,
            error: None,
        })
        .await
        .expect("job");
    for args in [vec!["keys", "list"], vec!["keys", "bundle-key"]] {
        let out = gaitkeeper()
            .args(&args)
            .arg("--data")
            .arg(&dir)
            .output()
            .expect("run keys");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(store.job("j1").await.expect("job").state, "queued");
    assert_eq!(store.job_lease("j1").await.expect("lease"), (None, None, 0));
    store.close().await;

    // A bootstrap admin key weaker than a generated one is refused at start.
    let weak = gaitkeeper()
        .args(["serve", "--bind", "127.0.0.1:0", "--data"])
        .arg(backends::temp_dir("cli-weak"))
        .env(
            "GAITKEEPER_ADMIN_KEY",
            "gk_admin_0123456789abcdef0123456789abcdef",
        )
        .output()
        .expect("run serve");
    assert!(!weak.status.success());
    assert!(
        String::from_utf8_lossy(&weak.stderr).contains("GAITKEEPER_ADMIN_KEY"),
        "{}",
        String::from_utf8_lossy(&weak.stderr)
    );
}
