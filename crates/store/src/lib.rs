//! The service's store: sqlx repositories (one per table) over SQLite (the embedded default) or
//! PostgreSQL (production), chosen by the URL, and the job queue with leases. The server writes seeds, jobs and tokens; workers claim jobs, report progress and
//! register what a job produced (datasets, trajectories, replay results) in the same transaction
//! that finishes the job, so a job's artifacts appear exactly once or not at all.

pub mod callbacks;
pub mod datasets;
pub mod events;
pub mod failures;
pub mod jobs;
pub mod objects;
pub mod seeds;
pub mod sql;
pub mod teleop;
pub mod testing;
pub mod tokens;

use std::time::Duration;

use sqlx::AnyPool;
use sqlx::any::AnyPoolOptions;
use sqlx::{Connection, Executor};

pub use callbacks::{Callback, Callbacks, DueCallback};
pub use datasets::{
    Dataset, DatasetSummary, Datasets, Deleted, Deletion, Derived, Lineage, NewDataset, NewDerived,
    NewScenario, NewTrajectory, Operation, ParentRef, ScenarioRow, TrajectoryFilter,
    TrajectoryRecord,
};
pub use events::{JobEvent, JobEvents};
pub use failures::{Failure, FailureCount, FailureFilter, Failures, NewFailure};
pub use jobs::{
    CancelOutcome, Claimed, DatasetArtifacts, Finish, Heartbeat, Job, JobStatus, Jobs, Lane,
    MadeReplay, NewJob, Progress, SeedMade, SeedReplay,
};
pub use objects::{NewObject, ObjectPrepared, Objects, UserObject, object_key};
pub use seeds::{NewSeed, Seed, Seeds};
pub use spec::{
    AugmentOverrides, BaselineOverrides, EvaluateOverrides, ExportOverrides, FlywheelOverrides,
    JobKind, JobPayload,
};
pub use sql::Backend;
pub use teleop::{LiveCapacity, Teleop};
pub use tokens::{ApiToken, Tokens};

/// The job vocabulary lives in `dexfly-spec`; the store re-exports it for its callers.
pub use dexfly_spec as spec;

/// Errors of the store. `Corrupt` means a row holds a value this build cannot read (an unknown
/// status, bad JSON): a bug or a newer schema, never user input.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Db(#[from] sqlx::Error),
    #[error("migrations: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("corrupt row: {0}")]
    Corrupt(String),
    #[error("unsupported database URL `{0}`: use sqlite://PATH, sqlite::memory: or postgres://…")]
    Url(String),
}

pub type Result<T, E = StoreError> = std::result::Result<T, E>;

/// Unix time in milliseconds, the store's clock.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// Connection settings.
#[derive(Debug, Clone)]
pub struct StoreOptions {
    /// `sqlite://PATH` (created if missing), `sqlite::memory:`, or `postgres://USER@HOST:PORT/DB`
    /// (the database must exist; its tables are made by the migrations).
    pub url: String,
    pub max_connections: u32,
    /// SQLite: how long a statement waits for another writer's lock.
    pub busy_timeout: Duration,
}

impl StoreOptions {
    pub fn new(url: impl Into<String>) -> Self {
        StoreOptions {
            url: url.into(),
            max_connections: 8,
            busy_timeout: Duration::from_secs(10),
        }
    }
}

/// The database handle: a pool plus one repository per table.
#[derive(Debug, Clone)]
pub struct Store {
    pool: AnyPool,
    backend: Backend,
}

/// The repositories' view of a store.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Db<'a> {
    pub(crate) pool: &'a AnyPool,
    pub(crate) backend: Backend,
}

impl Db<'_> {
    /// A transaction that writes. On SQLite it takes the write lock at its start (`BEGIN
    /// IMMEDIATE`, waiting up to the busy timeout): a deferred transaction that reads before it
    /// writes fails at once with `SQLITE_BUSY_SNAPSHOT` when another connection committed in
    /// between (a worker's live-lane heartbeat every few seconds is enough), whatever the busy
    /// timeout. PostgreSQL's row locks need nothing of the kind.
    pub(crate) async fn begin(&self) -> Result<sqlx::Transaction<'static, sqlx::Any>> {
        Ok(match self.backend {
            Backend::Sqlite => self.pool.begin_with("BEGIN IMMEDIATE").await?,
            Backend::Postgres => self.pool.begin().await?,
        })
    }
}

impl Store {
    /// Opens the database and runs the migrations of its backend (`migrations/` for SQLite,
    /// `migrations/postgres/` for PostgreSQL: the same tables in each dialect). SQLite is
    /// created if missing and opened with WAL, a busy timeout, foreign keys on and
    /// `synchronous = NORMAL`.
    pub async fn open(opts: &StoreOptions) -> Result<Store> {
        sqlx::any::install_default_drivers();
        let backend =
            Backend::of_url(&opts.url).ok_or_else(|| StoreError::Url(opts.url.clone()))?;
        let mut pool_opts = AnyPoolOptions::new().max_connections(opts.max_connections);
        if backend == Backend::Sqlite && opts.url.contains(":memory:") {
            // Through the `Any` driver every connection parses the URL again, and each parse of
            // `sqlite::memory:` names a new database: one connection, kept open, is the database.
            pool_opts = pool_opts
                .max_connections(1)
                .min_connections(1)
                .idle_timeout(None)
                .max_lifetime(None);
        }
        let pool = match backend {
            Backend::Sqlite => {
                let busy_ms = opts.busy_timeout.as_millis();
                pool_opts
                    .after_connect(move |conn, _| {
                        Box::pin(async move {
                            conn.execute(sqlx::AssertSqlSafe(format!(
                                "PRAGMA busy_timeout = {busy_ms}; PRAGMA journal_mode = WAL; \
                                 PRAGMA synchronous = NORMAL; PRAGMA foreign_keys = ON;"
                            )))
                            .await?;
                            Ok(())
                        })
                    })
                    .connect(&sqlite_url(&opts.url))
                    .await?
            }
            Backend::Postgres => {
                // One connection first: the pool would only say it timed out, this says why
                // (refused, no such database, authentication).
                sqlx::AnyConnection::connect(&opts.url)
                    .await?
                    .close()
                    .await?;
                pool_opts.connect(&opts.url).await?
            }
        };
        match backend {
            Backend::Sqlite => sqlx::migrate!("../../migrations").run(&pool).await?,
            Backend::Postgres => {
                sqlx::migrate!("../../migrations/postgres")
                    .run(&pool)
                    .await?
            }
        }
        Ok(Store { pool, backend })
    }

    /// The pool, for tests and tools that read the tables directly.
    pub fn pool(&self) -> &AnyPool {
        &self.pool
    }

    pub fn backend(&self) -> Backend {
        self.backend
    }

    fn db(&self) -> Db<'_> {
        Db {
            pool: &self.pool,
            backend: self.backend,
        }
    }

    pub fn tokens(&self) -> Tokens<'_> {
        Tokens { db: self.db() }
    }

    pub fn jobs(&self) -> Jobs<'_> {
        Jobs { db: self.db() }
    }

    pub fn events(&self) -> JobEvents<'_> {
        JobEvents { db: self.db() }
    }

    pub fn seeds(&self) -> Seeds<'_> {
        Seeds { db: self.db() }
    }

    pub fn objects(&self) -> Objects<'_> {
        Objects { db: self.db() }
    }

    pub fn datasets(&self) -> Datasets<'_> {
        Datasets { db: self.db() }
    }

    pub fn callbacks(&self) -> Callbacks<'_> {
        Callbacks { db: self.db() }
    }

    pub fn failures(&self) -> Failures<'_> {
        Failures { db: self.db() }
    }

    pub fn teleop(&self) -> Teleop<'_> {
        Teleop { db: self.db() }
    }

    /// A cheap round trip for `/healthz`.
    pub async fn ping(&self) -> Result<()> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }

    pub async fn close(&self) {
        self.pool.close().await;
    }
}

/// A SQLite URL that creates its file when missing (`mode=rwc`, as `create_if_missing`).
fn sqlite_url(url: &str) -> String {
    if url.contains(":memory:") || url.contains("mode=") {
        url.to_string()
    } else if url.contains('?') {
        format!("{url}&mode=rwc")
    } else {
        format!("{url}?mode=rwc")
    }
}

/// `url` with its password replaced by `***`, for messages and logs
/// (`postgres://dexfly:secret@db:5432/dexfly` → `postgres://dexfly:***@db:5432/dexfly`).
pub fn redact_url(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else {
        return url.to_string();
    };
    let end = rest.find(['/', '?']).unwrap_or(rest.len());
    let (authority, tail) = rest.split_at(end);
    match authority.rsplit_once('@') {
        Some((user_info, host)) => match user_info.split_once(':') {
            Some((user, _password)) => format!("{scheme}://{user}:***@{host}{tail}"),
            None => url.to_string(),
        },
        None => url.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_urls_password_is_redacted_and_nothing_else() {
        assert_eq!(
            redact_url("postgres://dexfly:s3cr@t@db.lab:5432/dexfly?sslmode=require"),
            "postgres://dexfly:***@db.lab:5432/dexfly?sslmode=require"
        );
        assert_eq!(
            redact_url("postgres://dexfly@db/x"),
            "postgres://dexfly@db/x"
        );
        assert_eq!(
            redact_url("sqlite://out/service.db"),
            "sqlite://out/service.db"
        );
        assert_eq!(redact_url("sqlite::memory:"), "sqlite::memory:");
    }
}
