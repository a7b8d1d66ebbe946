//! Infrastructure every stage of DexFlyWheel shares, written once: files are replaced atomically
//! and durably ([`fs`]), every random choice derives from a run seed through one registry of
//! streams ([`seeds`]), and the binaries log the same way ([`init_tracing`], feature `tracing`).

pub mod fs;
pub mod seeds;

/// Logs to stderr, filtered by `RUST_LOG` (default: `default_filter`, e.g. `info`, with
/// PostgreSQL's notices such as "relation already exists, skipping" at every start left out).
#[cfg(feature = "tracing")]
pub fn init_tracing(default_filter: &str) {
    use tracing_subscriber::EnvFilter;
    tracing_subscriber::fmt()
        .with_env_filter(EnvFilter::try_from_default_env().unwrap_or_else(|_| {
            EnvFilter::new(format!("{default_filter},sqlx::postgres::notice=warn"))
        }))
        .with_writer(std::io::stderr)
        .init();
}
