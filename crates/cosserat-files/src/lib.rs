//! `cosserat-files`: the TOML files of `cosserat` — rod scenarios ([`Scenario`]) and
//! concentric-tube robots ([`RobotScenario`]) — parsed into the core's validated models.
//!
//! This is the file-format edge the CLI and the Python package share: the core crate does no
//! I/O, so reading and parsing live here. Unknown keys are errors (a typo never silently falls
//! back to a default); invalid values are the core's typed errors ([`FileError::Model`],
//! [`FileError::Ctr`]), which name the parameter and value. The formats are documented in the
//! README.
//!
//! # Example
//! ```
//! use cosserat_files::Scenario;
//!
//! let text = r#"
//!     [rod]
//!     length = 0.2
//!     section = { shape = "solid", radius = 1e-3 }
//!     material = { youngs_modulus = 70e9, poisson_ratio = 0.3 }
//! "#;
//! let scenario = Scenario::parse(text, "nitinol")?;
//! assert_eq!((scenario.name.as_str(), scenario.rod.length()), ("nitinol", 0.2));
//! # Ok::<(), cosserat_files::FileError>(())
//! ```

mod robot;
mod scenario;
mod tdcr;

pub use robot::RobotScenario;
pub use scenario::{
    BaseSpec, GravitySpec, MaterialSpec, RodSpec, Scenario, ScenarioFile, SectionSpec, WrenchSpec,
};
pub use tdcr::TdcrScenario;

use cosserat::ModelError;
use cosserat::ctr::CtrError;
use std::path::PathBuf;

/// Why a scenario or robot file could not be turned into a model.
///
/// `Display` gives the outermost part only; the causes follow through
/// [`std::error::Error::source`] (anyhow's `{:#}` prints the chain on one line:
/// `scenario x.toml: radius must be finite and > 0, got -0.001`).
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read.
    #[error("cannot read {kind} {}", path.display())]
    Read {
        /// `"scenario"` or `"robot"`.
        kind: &'static str,
        /// The path given.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file was read but its contents are invalid (the cause says why).
    #[error("{kind} {}", path.display())]
    InFile {
        /// `"scenario"` or `"robot"`.
        kind: &'static str,
        /// The path given.
        path: PathBuf,
        /// What is wrong with its contents.
        #[source]
        source: Box<FileError>,
    },
    /// Not valid TOML, an unknown key or a value of the wrong type.
    #[error("{message}{}", line.map(|l| format!(" (line {l})")).unwrap_or_default())]
    Syntax {
        /// The parser's message (its first line).
        message: String,
        /// The 1-based line of the offending text, when known.
        line: Option<usize>,
    },
    /// Keys that contradict each other (e.g. both `shear_modulus` and `poisson_ratio`).
    #[error("{0}")]
    Conflict(String),
    /// A rod or load value out of range.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A tube value out of range.
    #[error(transparent)]
    Ctr(#[from] CtrError),
    /// A tendon-driven robot's value out of range.
    #[error(transparent)]
    Tdcr(#[from] cosserat::tdcr::TdcrError),
}

impl FileError {
    /// Whether the file could not be read (as opposed to read and found invalid).
    pub fn is_read_error(&self) -> bool {
        matches!(self, Self::Read { .. })
    }
}

/// Reads `path` and parses it with `parse` (given the file's stem as default name), wrapping
/// failures in [`FileError::Read`] / [`FileError::InFile`].
fn load<T>(
    kind: &'static str,
    path: &std::path::Path,
    parse: impl FnOnce(&str, &str) -> Result<T, FileError>,
) -> Result<T, FileError> {
    let text = std::fs::read_to_string(path).map_err(|source| FileError::Read {
        kind,
        path: path.to_path_buf(),
        source,
    })?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    parse(&text, &stem).map_err(|e| FileError::InFile {
        kind,
        path: path.to_path_buf(),
        source: Box::new(e),
    })
}

/// Deserialises TOML `text`, keeping the first line of toml's message and the line number so
/// that a caller can print one line.
fn from_toml<T: serde::de::DeserializeOwned>(text: &str) -> Result<T, FileError> {
    toml::from_str(text).map_err(|e| FileError::Syntax {
        message: e.message().to_string(),
        line: e
            .span()
            .map(|span| text[..span.start].matches('\n').count() + 1),
    })
}
