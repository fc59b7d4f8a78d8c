//! The audit trail: who did what to which subject, when, under which request id. Never motion data.

use super::{Store, StoreError};
use sqlx::Row;

/// One audit event.
#[derive(Debug, Clone, PartialEq)]
pub struct AuditRow {
    /// Event id.
    pub id: String,
    /// Time, Unix milliseconds.
    pub at: i64,
    /// Key id of the caller (or `cli`, `system`).
    pub actor: String,
    /// `subject.create`, `sample.enroll`, `model.train`, `identify`, `verify`, `export`, `import`,
    /// `erase`, `key.create`, ...
    pub action: String,
    /// The subject concerned, when one is.
    pub subject_id: Option<String>,
    /// The request id.
    pub request_id: Option<String>,
    /// The outcome (e.g. `match`, `unknown`, `ok`, or counts erased).
    pub outcome: String,
}

/// Inside a transaction (or on any connection): appends an event.
pub(super) async fn insert_audit_on(
    conn: &mut sqlx::AnyConnection,
    event: &AuditRow,
) -> Result<(), StoreError> {
    sqlx::query(
        "INSERT INTO audit_events (id, at, actor, action, subject_id, request_id, outcome) \
         VALUES ($1, $2, $3, $4, $5, $6, $7)",
    )
    .bind(&event.id)
    .bind(event.at)
    .bind(&event.actor)
    .bind(&event.action)
    .bind(&event.subject_id)
    .bind(&event.request_id)
    .bind(&event.outcome)
    .execute(conn)
    .await?;
    Ok(())
}

impl Store {
    /// Appends an event.
    pub async fn insert_audit(&self, event: &AuditRow) -> Result<(), StoreError> {
        let mut conn = self.pool().acquire().await?;
        insert_audit_on(&mut conn, event).await
    }

    /// The newest events first, before time `before` (exclusive), at most `limit`.
    pub async fn audit_page(&self, before: i64, limit: i64) -> Result<Vec<AuditRow>, StoreError> {
        let rows = sqlx::query(
            "SELECT id, at, actor, action, subject_id, request_id, outcome FROM audit_events \
             WHERE at < $1 ORDER BY at DESC, id DESC LIMIT $2",
        )
        .bind(before)
        .bind(limit)
        .fetch_all(self.pool())
        .await?;
        rows.iter()
            .map(|row| {
                Ok(AuditRow {
                    id: row.try_get("id")?,
                    at: row.try_get("at")?,
                    actor: row.try_get("actor")?,
                    action: row.try_get("action")?,
                    subject_id: row.try_get("subject_id")?,
                    request_id: row.try_get("request_id")?,
                    outcome: row.try_get("outcome")?,
                })
            })
            .collect::<Result<_, sqlx::Error>>()
            .map_err(StoreError::from)
    }
}
