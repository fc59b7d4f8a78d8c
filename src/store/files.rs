//! Files of a SQLite store: the database and its WAL and shared-memory files are readable and
//! writable by the service's user only, and a lock file serialises migrations between processes.

use std::path::Path;

/// Creates `path` (mode 0600) when it is missing, or restricts it to 0600 when it exists.
pub(super) fn make_private(path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
        if path.exists() {
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600))?;
        } else {
            std::fs::OpenOptions::new()
                .write(true)
                .create(true)
                .truncate(false)
                .mode(0o600)
                .open(path)?;
        }
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

/// Restricts the `-wal` and `-shm` files beside `path` to 0600 (SQLite gives them the
/// database's mode; this covers files left by an older version).
pub(super) fn make_companions_private(path: &Path) {
    #[cfg(unix)]
    for suffix in ["-wal", "-shm", "-journal"] {
        use std::os::unix::fs::PermissionsExt;
        let mut name = path.as_os_str().to_os_string();
        name.push(suffix);
        let companion = std::path::PathBuf::from(name);
        if companion.exists()
            && let Err(error) =
                std::fs::set_permissions(&companion, std::fs::Permissions::from_mode(0o600))
        {
            tracing::warn!(%error, "cannot restrict a database file to its owner");
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

/// Takes the migration lock beside `path` (`<file>-migrate.lock`, 0600), waiting for another
/// process that holds it; released when the returned file is dropped.
pub(super) async fn lock_migrations(path: &Path) -> std::io::Result<std::fs::File> {
    let mut name = path.as_os_str().to_os_string();
    name.push("-migrate.lock");
    let lock = std::path::PathBuf::from(name);
    tokio::task::spawn_blocking(move || {
        make_private(&lock)?;
        let file = std::fs::OpenOptions::new().write(true).open(&lock)?;
        file.lock()?;
        Ok(file)
    })
    .await
    .map_err(std::io::Error::other)?
}
