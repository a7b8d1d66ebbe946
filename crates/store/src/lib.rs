//! The service's store: sqlx repositories (one per table) over SQLite and the job queue with
//! leases. The server writes seeds, jobs and tokens; workers claim jobs, report progress and
//! register what a job produced (datasets, trajectories, replay results) in the same transaction
//! that finishes the job, so a job's artifacts appear exactly once or not at all.

pub mod callbacks;
pub mod datasets;
pub mod events;
pub mod failures;
pub mod jobs;
pub mod objects;
pub mod seeds;
pub mod teleop;
pub mod tokens;

use std::str::FromStr;
use std::time::Duration;

use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};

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
pub use teleop::{LiveCapacity, Teleop};
pub use tokens::{ApiToken, Tokens};

/// The job vocabulary lives in `dexfly-spec`; the store re-exports it for its callers.
pub use dexfly_spec as spec;

pub use sqlx::SqlitePool;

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
    /// `sqlite://PATH` (created if missing) or `sqlite::memory:`.
    pub url: String,
    pub max_connections: u32,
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
    pool: SqlitePool,
}

impl Store {
    /// Opens (creating if missing) the database with WAL, a busy timeout, foreign keys on and
    /// `synchronous = NORMAL`, and runs the migrations in `migrations/`.
    pub async fn open(opts: &StoreOptions) -> Result<Store> {
        let connect = SqliteConnectOptions::from_str(&opts.url)?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .foreign_keys(true)
            .busy_timeout(opts.busy_timeout);
        let pool = SqlitePoolOptions::new()
            .max_connections(opts.max_connections)
            .connect_with(connect)
            .await?;
        sqlx::migrate!("../../migrations").run(&pool).await?;
        Ok(Store { pool })
    }

    pub fn pool(&self) -> &SqlitePool {
        &self.pool
    }

    pub fn tokens(&self) -> Tokens<'_> {
        Tokens { pool: &self.pool }
    }

    pub fn jobs(&self) -> Jobs<'_> {
        Jobs { pool: &self.pool }
    }

    pub fn events(&self) -> JobEvents<'_> {
        JobEvents { pool: &self.pool }
    }

    pub fn seeds(&self) -> Seeds<'_> {
        Seeds { pool: &self.pool }
    }

    pub fn objects(&self) -> Objects<'_> {
        Objects { pool: &self.pool }
    }

    pub fn datasets(&self) -> Datasets<'_> {
        Datasets { pool: &self.pool }
    }

    pub fn callbacks(&self) -> Callbacks<'_> {
        Callbacks { pool: &self.pool }
    }

    pub fn failures(&self) -> Failures<'_> {
        Failures { pool: &self.pool }
    }

    pub fn teleop(&self) -> Teleop<'_> {
        Teleop { pool: &self.pool }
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
