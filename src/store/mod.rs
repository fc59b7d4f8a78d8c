//! Persistence of the service: subjects, samples, model versions, jobs, keys, audit and idempotency
//! records, in SQL through the sqlx `Any` driver so one code path serves SQLite and PostgreSQL.
//!
//! The store knows nothing of HTTP or of the recognition maths: models travel as JSON text, motion
//! as the uploaded bytes.

mod audit;
mod bundle_keys;
mod deflated;
mod files;
mod idempotency;
mod imports;
mod jobs;
mod keys;
mod models;
mod samples;
mod scoring_mirror;
mod subjects;

pub use audit::AuditRow;
pub use bundle_keys::BundleKeyRow;
pub use idempotency::{IdempotencyClaim, IdempotencyRow, NewClaim};
pub use imports::{BatchError, ImportedSubject};
pub use jobs::JobRow;
pub use keys::KeyRow;
pub use models::{ModelRow, ScoringRow, StoredModel};
pub use samples::{SampleBlob, SampleRow};
pub use subjects::{Erasure, NewSubject, SubjectRow};

use sqlx::any::{AnyPoolOptions, install_default_drivers};
use sqlx::migrate::{Migration, MigrationType, Migrator};
use sqlx::{AnyPool, SqlSafeStr};
use std::borrow::Cow;

/// Why a store operation failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The row to create exists already (unique key).
    #[error("already exists")]
    Conflict,
    /// A row the operation needs does not exist.
    #[error("not found")]
    NotFound,
    /// A training job's lease passed to another replica before this one committed.
    #[error("the job's lease was lost")]
    LeaseLost,
    /// Schema migration failed.
    #[error("migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// The database failed.
    #[error("database error: {0}")]
    Database(sqlx::Error),
}

impl From<sqlx::Error> for StoreError {
    fn from(error: sqlx::Error) -> Self {
        match &error {
            sqlx::Error::RowNotFound => StoreError::NotFound,
            sqlx::Error::Database(db) if db.is_unique_violation() => StoreError::Conflict,
            _ => StoreError::Database(error),
        }
    }
}

/// The migrations in `migrations/`, embedded in the binary in order.
const MIGRATIONS: &[(i64, &str, &str)] = &[
    (
        1,
        "initial",
        include_str!("../../migrations/0001_initial.sql"),
    ),
    (
        2,
        "scale out",
        include_str!("../../migrations/0002_scale_out.sql"),
    ),
    (
        3,
        "compact models",
        include_str!("../../migrations/0003_compact_models.sql"),
    ),
    (
        4,
        "hardening",
        include_str!("../../migrations/0004_hardening.sql"),
    ),
    (
        5,
        "sample content",
        include_str!("../../migrations/0005_sample_content.sql"),
    ),
    (
        6,
        "active models",
        include_str!("../../migrations/0006_active_models.sql"),
    ),
    (
        7,
        "retention index",
        include_str!("../../migrations/0007_retention_index.sql"),
    ),
    (
        8,
        "deflated models",
        include_str!("../../migrations/0008_deflated_models.sql"),
    ),
];

/// The PostgreSQL channel on which committed changes of a subject's registry entry are announced
/// (payload: the subject id).
pub const SUBJECT_CHANNEL: &str = "gaitkeeper_subjects";

/// Which database engine is behind the `Any` pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// Embedded SQLite (one machine, one server process).
    Sqlite,
    /// PostgreSQL (several replicas).
    Postgres,
}

fn migrator() -> Migrator {
    let migrations = MIGRATIONS
        .iter()
        .map(|&(version, description, sql)| {
            Migration::new(
                version,
                Cow::Borrowed(description),
                MigrationType::Simple,
                sql.into_sql_str(),
                false,
            )
        })
        .collect::<Vec<_>>();
    Migrator {
        migrations: Cow::Owned(migrations),
        ..Migrator::DEFAULT
    }
}

/// A handle on the database; cheap to clone.
#[derive(Debug, Clone)]
pub struct Store {
    pool: AnyPool,
    backend: Backend,
    /// The SQLite file, when there is one.
    file: Option<std::path::PathBuf>,
}

impl Store {
    /// Connects to `url` (`sqlite://path?mode=rwc`, `sqlite::memory:`, `postgres://...`). A
    /// SQLite file is made readable by its owner only (0600, and so are its WAL and shared
    /// memory files), every SQLite connection overwrites deleted content (`secure_delete`), and
    /// a SQLite file gets its scoring mirror `<file>-scoring` beside it (attached as `scoring`).
    pub async fn connect(url: &str) -> Result<Store, StoreError> {
        Store::connect_with(url, 8).await
    }

    /// [`Store::connect`] with a pool of at most `max_connections` PostgreSQL connections
    /// (SQLite always uses one).
    pub async fn connect_with(url: &str, max_connections: u32) -> Result<Store, StoreError> {
        install_default_drivers();
        // SQLite has one writer: one connection serialises writes (no SQLITE_BUSY on a read
        // transaction upgrading to a write) and keeps an in-memory database alive.
        let sqlite = url.starts_with("sqlite");
        let backend = if sqlite {
            Backend::Sqlite
        } else if url.starts_with("postgres") {
            Backend::Postgres
        } else {
            return Err(StoreError::Database(sqlx::Error::Configuration(
                "unsupported database URL scheme (use sqlite: or postgres:)".into(),
            )));
        };
        let file = sqlite_file(url);
        let mirror = file.as_deref().map(scoring_mirror::path_for);
        for path in file.iter().chain(&mirror) {
            files::make_private(path).map_err(|e| {
                StoreError::Database(sqlx::Error::Configuration(
                    format!("cannot prepare {}: {e}", path.display()).into(),
                ))
            })?;
        }
        let mut options = AnyPoolOptions::new()
            .max_connections(if sqlite { 1 } else { max_connections.max(2) })
            .min_connections(if sqlite { 1 } else { 0 })
            .idle_timeout(None);
        if sqlite {
            // Every connection the pool ever opens gets the same settings (a recycled
            // connection would otherwise lose them).
            let attached = mirror.clone();
            options = options.after_connect(move |conn, _| {
                let mirror = attached.clone();
                Box::pin(async move {
                    // The scoring mirror first, so the settings below apply to both files.
                    if let Some(mirror) = &mirror {
                        scoring_mirror::attach(&mut *conn, mirror).await?;
                    }
                    // WAL: other processes (the `keys` CLI) can read and write while the server
                    // runs.
                    sqlx::query("PRAGMA journal_mode = WAL")
                        .execute(&mut *conn)
                        .await
                        .ok();
                    // FULL: a commit is on disk (WAL fsynced) before the caller hears 2xx, so an
                    // answered write survives a power cut as well as a killed process.
                    for pragma in [
                        "PRAGMA synchronous = FULL",
                        "PRAGMA busy_timeout = 5000",
                        "PRAGMA foreign_keys = ON",
                        // Deleted rows and freed pages are overwritten with zeros, so an erased
                        // subject's bytes do not linger in free pages.
                        "PRAGMA secure_delete = ON",
                    ] {
                        sqlx::query(pragma).execute(&mut *conn).await?;
                    }
                    Ok(())
                })
            });
        }
        let pool = options.connect(url).await?;
        for path in file.iter().chain(&mirror) {
            files::make_companions_private(path);
        }
        Ok(Store {
            pool,
            backend,
            file,
        })
    }

    /// After an erasure on SQLite: copies every page into the database file and truncates the
    /// WAL, so no earlier version of an erased page survives in the WAL. Nothing on PostgreSQL
    /// (dead rows stay until `VACUUM`; see the README).
    pub async fn purge_erased(&self) -> Result<(), StoreError> {
        if self.backend == Backend::Sqlite {
            sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
                .fetch_all(&self.pool)
                .await?;
        }
        Ok(())
    }

    /// Applies every migration not yet applied. Several processes may do it at once: on
    /// PostgreSQL the migrator takes an advisory lock; on SQLite (which has none) a lock file
    /// beside the database serialises them.
    pub async fn migrate(&self) -> Result<(), StoreError> {
        let _lock = match &self.file {
            Some(path) => Some(files::lock_migrations(path).await.map_err(|e| {
                StoreError::Database(sqlx::Error::Configuration(
                    format!("cannot lock migrations of {}: {e}", path.display()).into(),
                ))
            })?),
            None => None,
        };
        migrator().run(&self.pool).await?;
        if self.file.is_some() {
            // The connection that ran the migrations had no `active_models` to watch yet.
            let mut conn = self.pool.acquire().await?;
            scoring_mirror::prepare(&mut conn).await?;
        }
        Ok(())
    }

    /// Checks that the database answers.
    pub async fn ping(&self) -> Result<(), StoreError> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }

    /// Closes every connection.
    pub async fn close(&self) {
        self.pool.close().await;
    }

    /// The SQLite file of the scoring mirror (see the README), when there is one.
    pub fn scoring_mirror_file(&self) -> Option<std::path::PathBuf> {
        self.file.as_deref().map(scoring_mirror::path_for)
    }

    /// The engine behind this store.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// Inside a transaction: announces to every replica that `subject_id`'s registry entry
    /// changed. PostgreSQL delivers the notification only if and when the transaction commits;
    /// on SQLite (a single server) it does nothing.
    pub(crate) async fn announce(
        &self,
        conn: &mut sqlx::AnyConnection,
        subject_id: &str,
    ) -> Result<(), StoreError> {
        if self.backend == Backend::Postgres {
            sqlx::query("SELECT pg_notify($1, $2)")
                .bind(SUBJECT_CHANNEL)
                .bind(subject_id)
                .execute(conn)
                .await?;
        }
        Ok(())
    }

    pub(crate) fn pool(&self) -> &AnyPool {
        &self.pool
    }
}

/// The file behind a SQLite URL (`sqlite://path?...`, `sqlite:path`); `None` in memory.
fn sqlite_file(url: &str) -> Option<std::path::PathBuf> {
    let rest = url
        .strip_prefix("sqlite://")
        .or_else(|| url.strip_prefix("sqlite:"))?;
    let path = rest.split('?').next().unwrap_or_default();
    if path.is_empty() || path.starts_with(":memory:") || url.contains("mode=memory") {
        return None;
    }
    Some(std::path::PathBuf::from(path))
}
