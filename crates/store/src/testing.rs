//! Databases for tests: the store suite and the service's end-to-end tests run on SQLite and on
//! PostgreSQL. `DEXFLY_TEST_POSTGRES` names a cluster's admin URL (`scripts/pg.sh start` makes a
//! throw-away one and exports it); each test gets a database of its own there.

use std::sync::atomic::{AtomicU64, Ordering};

use sqlx::{Connection, Executor};

use crate::{Result, StoreError};

/// The environment variable naming the test cluster, e.g. `postgres://dexfly@127.0.0.1:54329/postgres`.
pub const POSTGRES_ENV: &str = "DEXFLY_TEST_POSTGRES";

/// The test cluster's admin URL. `None` when it is not set, so a developer without PostgreSQL
/// runs the SQLite half; under CI (`CI` set) a missing cluster is an error, so the PostgreSQL
/// half cannot be skipped there unseen.
pub fn postgres_admin_url() -> Option<String> {
    match std::env::var(POSTGRES_ENV) {
        Ok(url) if !url.is_empty() => Some(url),
        _ if std::env::var_os("CI").is_some() => {
            panic!(
                "{POSTGRES_ENV} is not set under CI: scripts/test.sh starts the cluster with scripts/pg.sh"
            )
        }
        _ => None,
    }
}

/// Creates an empty database in the cluster at `admin_url` and returns its URL (the admin URL
/// with the new database's name as its path). Names are unique per process and call.
pub async fn fresh_postgres_database(admin_url: &str) -> Result<String> {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    sqlx::any::install_default_drivers();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let name = format!(
        "dexfly_t{}_{}_{nanos}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    );
    let mut conn = sqlx::AnyConnection::connect(admin_url).await?;
    conn.execute(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .await?;
    conn.close().await?;
    let (base, query) = match admin_url.split_once('?') {
        Some((b, q)) => (b, format!("?{q}")),
        None => (admin_url, String::new()),
    };
    let slash = base
        .rfind('/')
        .filter(|&i| i > "postgres://".len())
        .ok_or_else(|| StoreError::Url(admin_url.to_string()))?;
    Ok(format!("{}/{name}{query}", &base[..slash]))
}
