//! The error type of this crate: one line per error, naming the file, the dotted key, what is
//! allowed and where (line and column, or the `--set` override that gave the value).

use std::fmt;

use thiserror::Error;

/// Where in the input a faulty value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// Not known (a preset or default value, or a [`crate::Config`] built in code).
    Unknown,
    /// A position in the job file; both numbers start at 1 (the column counts characters).
    File {
        /// Line number, from 1.
        line: usize,
        /// Column number in characters, from 1.
        column: usize,
    },
    /// A `--set` override, as the user wrote it.
    Override(String),
}

impl fmt::Display for Location {
    /// Writes " (line L, column C)", " (from --set K=V)" or nothing; meant to end a message.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Unknown => Ok(()),
            Location::File { line, column } => write!(f, " (line {line}, column {column})"),
            Location::Override(text) => write!(f, " (from --set {text})"),
        }
    }
}

/// What is wrong with a key's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// A key that the schema does not have (the message lists the allowed keys).
    UnknownKey,
    /// A value of the wrong TOML type (a boolean where a length is expected, ...).
    WrongType,
    /// A value of the right type that is not allowed: a wrong unit, an unknown choice, an unknown
    /// material or preset name.
    InvalidValue,
    /// A required value is missing.
    Missing,
    /// A number outside its allowed range.
    OutOfRange,
    /// Two values that may not be given together, or that contradict each other.
    Conflict,
}

/// Everything that can go wrong while loading a job file.
///
/// Each variant displays as one line such as
/// `jobs/ucs.toml: key test.loading_rate: "5 MPa" is not a velocity; use m/s, mm/s or mm/min (line 12, column 16)`.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{path}: cannot read the job file: {source}")]
    Io {
        /// The path as given.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not valid TOML.
    #[error("{}TOML syntax error: {message}{location}", prefix(origin))]
    Syntax {
        /// The file name (or other origin) given to the parser.
        origin: String,
        /// What the TOML parser reported, on one line.
        message: String,
        /// Where.
        location: Location,
    },
    /// A `--set` override that cannot be applied (no `=`, a bad key, a key below a non-table).
    #[error("{}malformed override {text:?}: {message}", prefix(origin))]
    BadOverride {
        /// The file the override applies to.
        origin: String,
        /// The override as given.
        text: String,
        /// What is wrong.
        message: String,
    },
    /// A key with a problem: unknown, wrong type or unit, missing, out of range, in conflict.
    #[error("{}key {key}: {message}{location}", prefix(origin))]
    Key {
        /// The file name (or other origin); empty from [`crate::Config::validate`].
        origin: String,
        /// The dotted key, e.g. `test.loading_rate` (empty for the document as a whole).
        key: String,
        /// The category.
        kind: ErrorKind,
        /// What is wrong and what is allowed.
        message: String,
        /// Where.
        location: Location,
    },
}

fn prefix(origin: &str) -> String {
    if origin.is_empty() {
        String::new()
    } else {
        format!("{origin}: ")
    }
}

impl ConfigError {
    /// The dotted key the error is about, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            ConfigError::Key { key, .. } => Some(key),
            _ => None,
        }
    }

    /// The category of a key error, if this is one.
    pub fn kind(&self) -> Option<ErrorKind> {
        match self {
            ConfigError::Key { kind, .. } => Some(*kind),
            _ => None,
        }
    }

    /// Where the error is, if known.
    pub fn location(&self) -> &Location {
        match self {
            ConfigError::Syntax { location, .. } | ConfigError::Key { location, .. } => location,
            _ => &Location::Unknown,
        }
    }
}

/// An error found while resolving or validating, before it is tied to a file.
#[derive(Debug, Clone)]
pub(crate) struct Fault {
    pub kind: ErrorKind,
    pub key: String,
    pub message: String,
    /// Another key whose position in the file best shows the problem (e.g. `material` for
    /// "no minerals given").
    pub near: Option<String>,
}

impl Fault {
    pub fn new(kind: ErrorKind, key: impl Into<String>, message: impl Into<String>) -> Self {
        Fault {
            kind,
            key: key.into(),
            message: message.into(),
            near: None,
        }
    }

    pub fn near(mut self, key: impl Into<String>) -> Self {
        self.near = Some(key.into());
        self
    }

    pub fn into_error(self, origin: &str, location: Location) -> ConfigError {
        ConfigError::Key {
            origin: origin.to_string(),
            key: self.key,
            kind: self.kind,
            message: self.message,
            location,
        }
    }
}
