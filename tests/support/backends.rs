//! Database back ends for tests: a fresh SQLite file, or a fresh PostgreSQL database on the
//! server named by `GAITKEEPER_TEST_POSTGRES_URL` (each test its own database, so tests run in
//! parallel). Included by tests with `#[path]`.
#![allow(dead_code)]

use sqlx::Connection;
use std::path::{Path, PathBuf};

/// The variable naming the PostgreSQL server for tests.
pub const POSTGRES_VAR: &str = "GAITKEEPER_TEST_POSTGRES_URL";

/// A fresh temporary directory under the target directory.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!(
        "{name}-{}-{}",
        std::process::id(),
        gaitkeeper::service::random_hex(4)
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// A URL of a new, empty SQLite database.
pub fn sqlite_url(name: &str) -> String {
    format!(
        "sqlite://{}?mode=rwc",
        temp_dir(name).join("gaitkeeper.db").display()
    )
}

/// A URL of a new, empty PostgreSQL database named after `name`, or `None` (with a line saying
/// the test did not run) when `GAITKEEPER_TEST_POSTGRES_URL` is not set.
pub async fn postgres_url(name: &str) -> Option<String> {
    let Ok(base) = std::env::var(POSTGRES_VAR) else {
        println!("SKIPPED {name} on PostgreSQL: {POSTGRES_VAR} is not set (.ci/postgres sets it)");
        return None;
    };
    sqlx::any::install_default_drivers();
    let database = format!(
        "gk_{}_{}_{}",
        name.to_lowercase()
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect::<String>(),
        std::process::id(),
        gaitkeeper::service::random_hex(3)
    );
    let mut admin = sqlx::AnyConnection::connect(&base)
        .await
        .expect("connect to GAITKEEPER_TEST_POSTGRES_URL");
    sqlx::raw_sql(sqlx::AssertSqlSafe(format!("CREATE DATABASE {database}")))
        .execute(&mut admin)
        .await
        .expect("create test database");
    admin.close().await.ok();
    Some(with_database(&base, &database))
}

/// `url` with its database name replaced by `database`.
fn with_database(url: &str, database: &str) -> String {
    let (head, query) = match url.split_once('?') {
        Some((head, query)) => (head, Some(query)),
        None => (url, None),
    };
    let authority_end = head
        .find("://")
        .map(|i| i + 3)
        .and_then(|start| head[start..].find('/').map(|i| start + i))
        .unwrap_or(head.len());
    let mut out = format!("{}/{database}", &head[..authority_end]);
    if let Some(query) = query {
        out.push('?');
        out.push_str(query);
    }
    out
}
