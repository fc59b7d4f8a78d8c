//! Persistence of the service: subjects, samples, model versions, jobs, keys, audit and idempotency
//! records, in SQL through the sqlx `Any` driver so one code path serves SQLite and PostgreSQL.
//!
//! The store knows nothing of HTTP or of the recognition maths: models travel as JSON text, motion
//! as the uploaded bytes.

mod audit;
mod idempotency;
mod jobs;
mod keys;
mod models;
mod samples;
mod subjects;

pub use audit::AuditRow;
pub use idempotency::{IdempotencyClaim, IdempotencyRow};
pub use jobs::JobRow;
pub use keys::KeyRow;
pub use models::ModelRow;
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
const MIGRATIONS: &[(i64, &str, &str)] = &[(
    1,
    "initial",
    include_str!("../../migrations/0001_initial.sql"),
)];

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
}

impl Store {
    /// Connects to `url` (`sqlite://path?mode=rwc`, `sqlite::memory:`, `postgres://...`).
    pub async fn connect(url: &str) -> Result<Store, StoreError> {
        install_default_drivers();
        // SQLite has one writer: one connection serialises writes (no SQLITE_BUSY on a read
        // transaction upgrading to a write) and keeps an in-memory database alive.
        let sqlite = url.starts_with("sqlite");
        let pool = AnyPoolOptions::new()
            .max_connections(if sqlite { 1 } else { 8 })
            .min_connections(if sqlite { 1 } else { 0 })
            .idle_timeout(None)
            .connect(url)
            .await?;
        if sqlite {
            // WAL: other processes (the `keys` CLI) can read and write while the server runs.
            sqlx::query("PRAGMA journal_mode = WAL")
                .execute(&pool)
                .await
                .ok();
            sqlx::query("PRAGMA synchronous = NORMAL")
                .execute(&pool)
                .await?;
            sqlx::query("PRAGMA busy_timeout = 5000")
                .execute(&pool)
                .await?;
            sqlx::query("PRAGMA foreign_keys = ON")
                .execute(&pool)
                .await?;
        }
        Ok(Store { pool })
    }

    /// Applies every migration not yet applied.
    pub async fn migrate(&self) -> Result<(), StoreError> {
        migrator().run(&self.pool).await?;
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

    pub(crate) fn pool(&self) -> &AnyPool {
        &self.pool
    }
}
