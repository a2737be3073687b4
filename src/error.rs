//! The crate's error type, as the command line reports it: bad input the user must change
//! (exit code 2: a config, campaign, flag or folder, named with its key, value and allowed
//! range) or a failure while running (exit code 1: I/O, a full disk, a simulation that
//! could not finish). A failed sample in a dataset is a row with its status, not an error.

/// See the module documentation.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Error {
    Input(String),
    Failure(String),
}

impl Error {
    /// The process exit code of this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => 2,
            Error::Failure(_) => 1,
        }
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Error::Input(s) | Error::Failure(s) => f.write_str(s),
        }
    }
}

impl std::error::Error for Error {}
