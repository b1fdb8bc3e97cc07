//! The command's failures and their exit codes.

use std::fmt;

/// Why a command stopped without finishing.
#[derive(Debug)]
pub enum CliError {
    /// Bad input: a job file that does not load (any `ConfigError`), a refused output folder, a
    /// missing or foreign checkpoint, a specimen the test cannot use. Exit code 2; printed as
    /// one line `error: <message>`.
    Input(String),
    /// A failure while running: an unstable engine, an I/O error writing results. Exit code 1.
    Runtime(String),
    /// Stopped by SIGINT/SIGTERM (or `--stop-after-steps`) after writing a checkpoint. Exit code
    /// 130; the message says how to continue.
    Interrupted(String),
}

impl CliError {
    /// The process exit code of this failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Runtime(_) => 1,
            CliError::Interrupted(_) => 130,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Runtime(m) => write!(f, "error: {m}"),
            CliError::Interrupted(m) => write!(f, "interrupted: {m}"),
        }
    }
}

impl From<feldspar_config::ConfigError> for CliError {
    fn from(e: feldspar_config::ConfigError) -> Self {
        CliError::Input(e.to_string())
    }
}

impl From<feldspar_report::ReportError> for CliError {
    fn from(e: feldspar_report::ReportError) -> Self {
        CliError::Runtime(e.to_string())
    }
}

/// An I/O failure on `path`, as a runtime error naming the file.
pub fn io_error(path: &std::path::Path, e: std::io::Error) -> CliError {
    CliError::Runtime(format!("{}: {e}", path.display()))
}
