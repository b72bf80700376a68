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
    /// A command-line value that does not parse, named by its flag.
    #[error("{flag} `{value}`: {message}")]
    Flag {
        /// The flag (`--require`).
        flag: &'static str,
        /// The value as given.
        value: String,
        /// What is wrong and what would do.
        message: String,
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
            value: shown(&compact_numbers(&value.to_string())),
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

/// A value a user gave, as an error message quotes it: control characters (a newline, a tab, a
/// NUL) written as escapes, so that the message stays one line and shows what was there (the
/// fuzz target `require_expr` found a `--require` value with a newline splitting its error in
/// two).
pub fn shown(value: &str) -> String {
    if !value.chars().any(char::is_control) {
        return value.to_string();
    }
    value
        .chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A message with its numbers as a person would write them: Rust prints an `f64` such as 1e300
/// or 1e-300 in full, hundreds of digits, so every number in `text` of more than 24 characters
/// (longer than any integer's, or any `f64` Rust prints short) is written in exponent form;
/// the rest of the text is unchanged.
pub fn compact_numbers(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit() || c == '-' || c == '.') {
        out.push_str(&rest[..start]);
        let tail = &rest[start..];
        let end = tail
            .find(|c: char| !(c.is_ascii_digit() || c == '-' || c == '.'))
            .unwrap_or(tail.len())
            .max(1);
        let token = &tail[..end];
        // Only a number standing alone, not digits inside a name or a path.
        let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || "_/\\".contains(c));
        let alone = !word(out.chars().next_back()) && !word(tail[end..].chars().next());
        match token.parse::<f64>() {
            Ok(x) if alone && token.len() > 24 && x.is_finite() => out.push_str(&format!("{x:e}")),
            _ => out.push_str(token),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_and_tiny_numbers_are_written_short() {
        let e = |v: f64| Error::invalid("motion", "turn", v, "use less").to_string();
        assert!(e(1e300).contains("1e300"), "{}", e(1e300));
        assert!(e(-2.5e-300).contains("-2.5e-300"), "{}", e(-2.5e-300));
        assert!(e(1e300).len() < 80, "{}", e(1e300));
        // Ordinary values, integers (even u64's largest) and other text are kept as they are.
        assert!(e(0.30000000000000004).contains("0.30000000000000004"));
        assert!(e(720.5).contains("720.5"));
        let big = Error::invalid("dataset", "count", u64::MAX, "").to_string();
        assert!(big.contains("18446744073709551615"), "{big}");
        let word = Error::invalid("scene", "kind", "a-rather-long-name-of-thirty-chars", "");
        assert!(word
            .to_string()
            .contains("a-rather-long-name-of-thirty-chars"));
        // Inside any message: each long number shortened, the words and short numbers kept.
        let long = format!("--minutes {}: use more than 0 and at most 1440", 1e300);
        assert_eq!(
            compact_numbers(&long),
            "--minutes 1e300: use more than 0 and at most 1440"
        );
        let two = format!("`{}` and {} at 2026-12-13", -1e-300, 3e40);
        assert_eq!(compact_numbers(&two), "`-1e-300` and 3e40 at 2026-12-13");
        assert_eq!(compact_numbers(""), "");
        assert_eq!(compact_numbers("---..."), "---...");
        let path = "/data/1234567890123456789012345.png and run_12345678901234567890123456";
        assert_eq!(compact_numbers(path), path);
    }
}
