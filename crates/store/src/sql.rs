//! What the two backends share and where they differ. The repositories hold one SQL text per
//! query, written in the dialect both accept (`$N` parameters, `RETURNING`, `ON CONFLICT`,
//! `CAST(SUM(..) AS BIGINT)`); where SQLite and PostgreSQL cannot share a text, `Backend::pick`
//! chooses between two static ones (sqlx takes static SQL only). Booleans are 0/1 `BIGINT` on
//! both (`migrations/` and `migrations/postgres/`), bound as `i64` and read through `Flag`,
//! which also reads PostgreSQL's own booleans (what `EXISTS (..)` returns there).

use sqlx::any::{Any, AnyTypeInfo, AnyTypeInfoKind, AnyValueRef};
use sqlx::decode::Decode;
use sqlx::error::BoxDynError;
use sqlx::types::Type;
use sqlx::{Database, ValueRef};

/// The database behind a store, chosen by its URL's scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// `sqlite://PATH` or `sqlite::memory:`: the embedded default.
    Sqlite,
    /// `postgres://…` or `postgresql://…`: the production database.
    Postgres,
}

impl Backend {
    /// The backend a URL names, or `None` for any other scheme.
    pub fn of_url(url: &str) -> Option<Backend> {
        if url.starts_with("sqlite:") {
            Some(Backend::Sqlite)
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Some(Backend::Postgres)
        } else {
            None
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Sqlite => "sqlite",
            Backend::Postgres => "postgres",
        }
    }

    /// One of two texts of the same query.
    pub(crate) fn pick(self, sqlite: &'static str, postgres: &'static str) -> &'static str {
        match self {
            Backend::Sqlite => sqlite,
            Backend::Postgres => postgres,
        }
    }
}

/// A boolean read from either backend: an integer column (0 or 1) or a PostgreSQL boolean.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Flag(pub bool);

impl From<Flag> for bool {
    fn from(f: Flag) -> bool {
        f.0
    }
}

impl Type<Any> for Flag {
    fn type_info() -> AnyTypeInfo {
        <i64 as Type<Any>>::type_info()
    }

    fn compatible(ty: &AnyTypeInfo) -> bool {
        ty.kind().is_integer() || ty.kind() == AnyTypeInfoKind::Bool
    }
}

impl<'r> Decode<'r, Any> for Flag {
    fn decode(value: <Any as Database>::ValueRef<'r>) -> Result<Self, BoxDynError> {
        let value: AnyValueRef<'r> = value;
        if value.type_info().kind() == AnyTypeInfoKind::Bool {
            <bool as Decode<Any>>::decode(value).map(Flag)
        } else {
            <i64 as Decode<Any>>::decode(value).map(|v| Flag(v != 0))
        }
    }
}

/// A nullable [`Flag`] (`Option<bool>` fields of rows).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct OptFlag(pub Option<bool>);

impl From<OptFlag> for Option<bool> {
    fn from(f: OptFlag) -> Option<bool> {
        f.0
    }
}

impl Type<Any> for OptFlag {
    fn type_info() -> AnyTypeInfo {
        <Flag as Type<Any>>::type_info()
    }

    fn compatible(ty: &AnyTypeInfo) -> bool {
        <Flag as Type<Any>>::compatible(ty)
    }
}

impl<'r> Decode<'r, Any> for OptFlag {
    fn decode(value: <Any as Database>::ValueRef<'r>) -> Result<Self, BoxDynError> {
        if value.is_null() {
            return Ok(OptFlag(None));
        }
        <Flag as Decode<Any>>::decode(value).map(|f| OptFlag(Some(f.0)))
    }
}

/// A boolean as both schemas store it.
pub(crate) fn int(b: bool) -> i64 {
    i64::from(b)
}

/// A nullable boolean as both schemas store it.
pub(crate) fn opt_int(b: Option<bool>) -> Option<i64> {
    b.map(i64::from)
}
