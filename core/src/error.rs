//! The one error type of `swarmcam-core`.

use std::path::PathBuf;

/// Everything in `swarmcam-core` that a user's input can make fail.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said (in the message, not chained again as a source).
        reason: std::io::Error,
    },
    /// A TOML scene file did not parse or had an unknown key.
    #[error("{path}: {message}")]
    Toml {
        /// The file (or `<text>` for a string).
        path: PathBuf,
        /// The parser's message, naming the key and line.
        message: String,
    },
    /// A YAML camera file did not parse or had an unknown key.
    #[error("{path}: {message}")]
    Yaml {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// A value parsed but is not allowed.
    #[error("{context}: `{key}` = {value}: {hint}")]
    Invalid {
        /// The file or object the value came from.
        context: String,
        /// The key that holds it.
        key: String,
        /// The value as the user wrote it.
        value: String,
        /// What would be accepted.
        hint: String,
    },
    /// A camera preset name that does not exist.
    #[error("unknown camera `{0}`: use `swarmie`, `gazebo`, or a ROS camera_info YAML file")]
    UnknownCamera(String),
    /// A tag id outside the tag36h11 family.
    #[error("tag id {0} is not in tag36h11: ids run from 0 to 586")]
    TagId(u32),
}

impl Error {
    /// Shorthand for [`Error::Invalid`].
    pub fn invalid(
        context: impl Into<String>,
        key: impl Into<String>,
        value: impl std::fmt::Display,
        hint: impl Into<String>,
    ) -> Self {
        Error::Invalid {
            context: context.into(),
            key: key.into(),
            value: value.to_string(),
            hint: hint.into(),
        }
    }

    /// The same error for a value that came from elsewhere: an [`Error::Invalid`] gets this
    /// context and key (a config file's key for what a library check names by its flag);
    /// any other error is unchanged.
    pub fn rekeyed(self, context: impl Into<String>, key: impl Into<String>) -> Self {
        match self {
            Error::Invalid { value, hint, .. } => Error::Invalid {
                context: context.into(),
                key: key.into(),
                value,
                hint,
            },
            other => other,
        }
    }
}

/// Parses TOML `text` (from `path`) into a `T`; an error is one line naming the file, the key
/// (its whole dotted path, where the error belongs to one) and the line.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &std::path::Path) -> Result<T> {
    serde_path_to_error::deserialize(toml::Deserializer::new(text)).map_err(|e| {
        let key = e.path().to_string();
        toml_error(e.inner(), text, path, &key)
    })
}

/// A TOML parse error of `text` (from `path`) at `key` (a dotted path; `.` or empty for none)
/// as one line naming the file, the key and the line.
fn toml_error(e: &toml::de::Error, text: &str, path: &std::path::Path, key: &str) -> Error {
    let at = if key.is_empty() || key == "." {
        String::new()
    } else {
        format!("`{key}`: ")
    };
    Error::Toml {
        path: path.to_path_buf(),
        message: at
            + &one_line(e.message())
            + &e.span()
                .map(|s| {
                    let line = text[..s.start].matches('\n').count() + 1;
                    format!(" (line {line})")
                })
                .unwrap_or_default(),
    }
}

/// A parser's message on one line: swarmcam reports every error in a single line.
pub fn one_line(message: &str) -> String {
    message
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
