//! SQLite only: a copy of `active_models` in a file of its own (`<database>-scoring`), so that a
//! start-up reads the compact scoring forms from one small file instead of from pages scattered
//! through a database of model JSON (each 4 KiB page of `active_models` lies between the
//! overflow pages of the model rows written with it, and a cold scan reads them one by one).
//!
//! The database file stays the truth; the mirror is derived from it and checked before use:
//! - The mirror is attached to every connection as schema `scoring` (64 KiB pages, WAL, secure
//!   delete, like the main file), and temporary triggers on `main.active_models` copy every
//!   insert, update and delete (cascaded erasures included) into `scoring.mirror_entries` in the
//!   same transaction.
//! - Two counters tell whether the copy is complete: a persistent trigger in the database counts
//!   every change of `active_models` in `active_models_generation` (even by a program without the
//!   mirror), and the temporary triggers count the changes copied in `mirror_generation`. SQLite
//!   commits the two files of a transaction one after the other (atomic per file, not together),
//!   so a crash between them, an older build, a lost or foreign mirror file all show as counters
//!   (or the database's random lineage) that differ.
//! - A start-up that finds them different rebuilds the mirror from `main.active_models` in one
//!   transaction of the mirror file (the slow, scattered read, once).

use std::path::{Path, PathBuf};

/// The mirror file of the database at `database`.
pub(super) fn path_for(database: &Path) -> PathBuf {
    let mut name = database.as_os_str().to_os_string();
    name.push("-scoring");
    PathBuf::from(name)
}

/// Attaches the mirror at `mirror` to a new connection and creates its tables when missing;
/// then, once the database has `active_models` (after migration 6), [`prepare`]. Run for every
/// connection, before the connection's other settings.
pub(super) async fn attach(
    conn: &mut sqlx::AnyConnection,
    mirror: &Path,
) -> Result<(), sqlx::Error> {
    let path = mirror.to_string_lossy().into_owned();
    sqlx::query("ATTACH DATABASE $1 AS scoring")
        .bind(path)
        .execute(&mut *conn)
        .await?;
    // Takes effect only while the file is empty: 64 KiB pages hold about 16 compact forms of
    // 4 kB each, and a compact form of up to 64 KB needs no overflow page.
    sqlx::query("PRAGMA scoring.page_size = 65536")
        .execute(&mut *conn)
        .await?;
    // As for the database: a process opening the files at the same moment may hold the lock
    // this needs; a later connection sets it then.
    sqlx::query("PRAGMA scoring.journal_mode = WAL")
        .execute(&mut *conn)
        .await
        .ok();
    for statement in [
        "PRAGMA scoring.synchronous = FULL",
        "PRAGMA scoring.secure_delete = ON",
        "CREATE TABLE IF NOT EXISTS scoring.mirror_entries (\
         subject_id TEXT PRIMARY KEY, version BIGINT NOT NULL, pipeline TEXT NOT NULL, \
         compact BLOB)",
        "CREATE TABLE IF NOT EXISTS scoring.mirror_generation (\
         id INTEGER PRIMARY KEY CHECK (id = 1), generation BIGINT NOT NULL, lineage TEXT NOT NULL)",
    ] {
        sqlx::query(statement).execute(&mut *conn).await?;
    }
    let migrated: Option<i64> = sqlx::query_scalar(
        "SELECT 1 FROM main.sqlite_schema WHERE type = 'table' AND name = 'active_models'",
    )
    .fetch_optional(&mut *conn)
    .await?;
    if migrated.is_some() {
        prepare(conn).await?;
    }
    Ok(())
}

/// Creates the database's change counter with its triggers (once) and this connection's
/// temporary triggers that copy `active_models` into the mirror. Needs `active_models`.
pub(super) async fn prepare(conn: &mut sqlx::AnyConnection) -> Result<(), sqlx::Error> {
    for statement in [
        "CREATE TABLE IF NOT EXISTS main.active_models_generation (\
         id INTEGER PRIMARY KEY CHECK (id = 1), generation BIGINT NOT NULL, lineage TEXT NOT NULL)",
        "INSERT OR IGNORE INTO main.active_models_generation (id, generation, lineage) \
         VALUES (1, 0, lower(hex(randomblob(16))))",
        "CREATE TRIGGER IF NOT EXISTS main.active_models_counted_insert AFTER INSERT ON \
         active_models BEGIN UPDATE active_models_generation SET generation = generation + 1; END",
        "CREATE TRIGGER IF NOT EXISTS main.active_models_counted_update AFTER UPDATE ON \
         active_models BEGIN UPDATE active_models_generation SET generation = generation + 1; END",
        "CREATE TRIGGER IF NOT EXISTS main.active_models_counted_delete AFTER DELETE ON \
         active_models BEGIN UPDATE active_models_generation SET generation = generation + 1; END",
        // Trigger bodies may not name a schema: `mirror_*` exist only in `scoring`.
        "CREATE TEMP TRIGGER IF NOT EXISTS mirror_insert AFTER INSERT ON main.active_models BEGIN \
         INSERT OR REPLACE INTO mirror_entries (subject_id, version, pipeline, compact) \
         VALUES (NEW.subject_id, NEW.version, NEW.pipeline, NEW.compact); \
         UPDATE mirror_generation SET generation = generation + 1; END",
        "CREATE TEMP TRIGGER IF NOT EXISTS mirror_update AFTER UPDATE ON main.active_models BEGIN \
         DELETE FROM mirror_entries WHERE subject_id = OLD.subject_id; \
         INSERT OR REPLACE INTO mirror_entries (subject_id, version, pipeline, compact) \
         VALUES (NEW.subject_id, NEW.version, NEW.pipeline, NEW.compact); \
         UPDATE mirror_generation SET generation = generation + 1; END",
        "CREATE TEMP TRIGGER IF NOT EXISTS mirror_delete AFTER DELETE ON main.active_models BEGIN \
         DELETE FROM mirror_entries WHERE subject_id = OLD.subject_id; \
         UPDATE mirror_generation SET generation = generation + 1; END",
    ] {
        sqlx::query(statement).execute(&mut *conn).await?;
    }
    Ok(())
}

/// Whether the mirror holds every change of `active_models`: same lineage, same count.
pub(super) async fn in_step(conn: &mut sqlx::AnyConnection) -> Result<bool, sqlx::Error> {
    let same: Option<i64> = sqlx::query_scalar(
        "SELECT 1 FROM main.active_models_generation d JOIN scoring.mirror_generation m \
         ON m.generation = d.generation AND m.lineage = d.lineage",
    )
    .fetch_optional(&mut *conn)
    .await?;
    Ok(same.is_some())
}

/// Makes sure the mirror matches `active_models`, rebuilding it when it does not; how many
/// entries a rebuild copied (`None` when the mirror was in step).
pub(super) async fn ensure_in_step(pool: &sqlx::AnyPool) -> Result<Option<u64>, sqlx::Error> {
    let mut conn = pool.acquire().await?;
    if in_step(&mut conn).await? {
        return Ok(None);
    }
    // IMMEDIATE: the write lock first (waiting for another process's rebuild), so the
    // transaction never has to upgrade a read snapshot that a commit made stale.
    let mut tx = sqlx::Connection::begin_with(&mut *conn, "BEGIN IMMEDIATE").await?;
    // Checked again inside the transaction: another process may have rebuilt it meanwhile.
    if in_step(&mut tx).await? {
        tx.rollback().await?;
        return Ok(None);
    }
    sqlx::query("DELETE FROM scoring.mirror_entries")
        .execute(&mut *tx)
        .await?;
    let copied = sqlx::query(
        "INSERT INTO scoring.mirror_entries (subject_id, version, pipeline, compact) \
         SELECT subject_id, version, pipeline, compact FROM main.active_models ORDER BY subject_id",
    )
    .execute(&mut *tx)
    .await?
    .rows_affected();
    sqlx::query(
        "INSERT OR REPLACE INTO scoring.mirror_generation (id, generation, lineage) \
         SELECT 1, generation, lineage FROM main.active_models_generation",
    )
    .execute(&mut *tx)
    .await?;
    tx.commit().await?;
    Ok(Some(copied))
}

/// Reads the mirror file (and its WAL) through once in large sequential reads, so that the
/// scan after it finds every page in the page cache, however the pages are ordered in the file.
pub(super) async fn read_ahead(mirror: &Path) -> std::io::Result<u64> {
    let mut wal = mirror.as_os_str().to_os_string();
    wal.push("-wal");
    let files = [mirror.to_path_buf(), PathBuf::from(wal)];
    tokio::task::spawn_blocking(move || {
        use std::io::Read;
        let mut buffer = vec![0u8; 4 << 20];
        let mut total = 0u64;
        for path in files {
            let mut file = match std::fs::File::open(&path) {
                Ok(file) => file,
                Err(error) if error.kind() == std::io::ErrorKind::NotFound => continue,
                Err(error) => return Err(error),
            };
            loop {
                let read = file.read(&mut buffer)?;
                if read == 0 {
                    break;
                }
                total += read as u64;
            }
        }
        Ok(total)
    })
    .await
    .map_err(std::io::Error::other)?
}
