//! The job vocabulary of DexFlyWheel, in one place: what a run is ([`RunKind`], [`Preset`],
//! [`AepObjects`]), what it is scored on ([`SetId`]), the stages it reports ([`Stage`]), the
//! export formats ([`ExportFormat`]) and the typed payloads of the jobs that ask for them
//! ([`JobKind`], [`JobPayload`] and the per-kind overrides).
//!
//! No physics, no torch, no I/O. The store, the server, the worker, the CLI and the flywheel all
//! parse into these types; the names users type are derived from the variants (serde and strum
//! with the same `snake_case` rule), so no crate keeps a list of names of its own.

/// Defines a vocabulary: a `Copy` enum whose names (serde, strum `Display`/`IntoStaticStr`,
/// `FromStr`, the OpenAPI schema) all derive from its variants in `snake_case`, with `as_str`,
/// and a `FromStr` whose error lists every accepted name. `aliases` adds names that parse but
/// are never written. `into Other` declares the enum a subset of `Other` (same variant names)
/// and derives `From<Self> for Other`.
macro_rules! vocabulary {
    (
        $(#[$meta:meta])*
        pub enum $name:ident as $what:literal {
            $($(#[$vmeta:meta])* $variant:ident,)*
        }
        $(#[$smeta:meta])*
        and its subset pub enum $sub:ident as $swhat:literal {
            $($(#[$svmeta:meta])* $svariant:ident,)*
        }
    ) => {
        vocabulary! {
            $(#[$meta])*
            pub enum $name as $what {
                $($(#[$vmeta])* $variant,)*
                $($(#[$svmeta])* $svariant,)*
            }
        }

        vocabulary! {
            $(#[$smeta])*
            pub enum $sub as $swhat into $name {
                $($(#[$svmeta])* $svariant,)*
            }
        }
    };
    (
        $(#[$meta:meta])*
        pub enum $name:ident as $what:literal into $sup:ident {
            $($(#[$vmeta:meta])* $variant:ident,)*
        }
    ) => {
        vocabulary! {
            $(#[$meta])*
            pub enum $name as $what {
                $($(#[$vmeta])* $variant,)*
            }
        }

        impl From<$name> for $sup {
            fn from(v: $name) -> $sup {
                match v {
                    $($name::$variant => $sup::$variant,)*
                }
            }
        }
    };
    (
        $(#[$meta:meta])*
        pub enum $name:ident as $what:literal {
            $($(#[$vmeta:meta])* $variant:ident,)*
        }
        $(aliases { $($alias:literal => $target:ident),* $(,)? })?
    ) => {
        $(#[$meta])*
        #[derive(
            Debug,
            Clone,
            Copy,
            PartialEq,
            Eq,
            Hash,
            serde::Serialize,
            serde::Deserialize,
            utoipa::ToSchema,
            strum::EnumIter,
            strum::IntoStaticStr,
            strum::Display,
        )]
        #[serde(rename_all = "snake_case")]
        #[strum(serialize_all = "snake_case")]
        pub enum $name {
            $($(#[$vmeta])* $variant,)*
        }

        impl $name {
            /// The variant's name, as serde and the command line write it.
            pub fn as_str(self) -> &'static str {
                self.into()
            }
        }

        impl std::str::FromStr for $name {
            type Err = $crate::ParseError;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                $($(if s == $alias {
                    return Ok($name::$target);
                })*)?
                <$name as strum::IntoEnumIterator>::iter()
                    .find(|v| v.as_str() == s)
                    .ok_or_else(|| $crate::ParseError {
                        what: $what,
                        given: s.to_owned(),
                        expected: $crate::names::<$name>(),
                    })
            }
        }
    };
}

mod eval;
mod export;
mod job;
mod overrides;
mod run;
mod stage;

pub use eval::SetId;
pub use export::{DEFAULT_IMAGE_SIZE, EXPORT_IMAGE_SIZES, ExportFormat, ExportOverrides};
pub use job::{
    ImportOverrides, JobKind, JobPayload, PrepareObjectOverrides, RecordingFormat,
    ReplayFailureOverrides, RetargetSeedOverrides, TELEOP_IDLE_S, TeleopOverrides,
};
pub use overrides::{
    AugmentOverrides, BaselineOverrides, EvaluateOverrides, FlywheelOverrides, SourceSelect,
};
pub use run::{Ablation, AepObjects, BaselineKind, Preset, RunKind};
pub use stage::Stage;

/// A name that is not one of a vocabulary's: what was expected, what was given, and every name
/// that would have been accepted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} `{given}` (one of: {})", .expected.join(", "))]
pub struct ParseError {
    pub what: &'static str,
    pub given: String,
    pub expected: Vec<&'static str>,
}

/// Names of every variant of a strum enum, in declaration order.
pub fn names<E>() -> Vec<&'static str>
where
    E: strum::IntoEnumIterator + Into<&'static str>,
{
    E::iter().map(Into::into).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// serde and strum derive a vocabulary's names from the same rule; this keeps them equal.
    fn serde_names_match<E>()
    where
        E: strum::IntoEnumIterator + Into<&'static str> + serde::Serialize + std::fmt::Debug + Copy,
    {
        for v in E::iter() {
            let json = serde_json::to_value(v).unwrap();
            let name: &'static str = v.into();
            assert_eq!(json, serde_json::Value::String(name.into()), "{v:?}");
        }
    }

    #[test]
    fn every_vocabulary_serialises_as_its_name() {
        serde_names_match::<RunKind>();
        serde_names_match::<BaselineKind>();
        serde_names_match::<Ablation>();
        serde_names_match::<Preset>();
        serde_names_match::<AepObjects>();
        serde_names_match::<Stage>();
        serde_names_match::<ExportFormat>();
        serde_names_match::<JobKind>();
        serde_names_match::<SourceSelect>();
    }

    #[test]
    fn a_bad_name_lists_the_good_ones() {
        let e = "fast".parse::<Preset>().unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown preset `fast` (one of: smoke, quick, paper)"
        );
        assert_eq!("paper".parse::<Preset>(), Ok(Preset::Paper));
    }
}
