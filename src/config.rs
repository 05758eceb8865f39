//! Loading and validating TOML configuration documents.
//!
//! Every configuration document (airframe, and later scenarios and campaigns) is plain serde data.
//! This module turns the three ways such a document can be wrong — unreadable, not valid TOML for
//! its type, or valid but physically meaningless — into one error type that always names the file,
//! the field and the offending value, so a user can fix the input without reading code.

use serde::de::DeserializeOwned;
use std::path::Path;

/// A configuration problem, always naming the document it was found in.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read file: {message}")]
    Io { file: String, message: String },
    /// The text is not valid TOML, or does not have the expected shape (unknown field, wrong type…).
    #[error("{file}: line {line}: field `{field}` = {value}: {message}")]
    Parse {
        file: String,
        line: usize,
        field: String,
        value: String,
        message: String,
    },
    /// The document parsed, but a value is out of its physical range.
    #[error("{file}: field `{field}` = {value}: {reason}")]
    Invalid {
        file: String,
        field: String,
        value: String,
        reason: String,
    },
}

/// Parse a TOML document into `T`, turning errors into [`ConfigError::Parse`] with the offending
/// line's key and value extracted from the error span.
pub fn parse_toml<T: DeserializeOwned>(file: &str, text: &str) -> Result<T, ConfigError> {
    toml::from_str::<T>(text).map_err(|e| {
        let message = e.message().trim().to_string();
        let (line, field, value) = match e.span() {
            Some(span) => locate(text, span.start),
            None => (0, String::from("?"), String::from("?")),
        };
        // serde reports unknown fields by name; prefer that name over the span's key.
        let field = unknown_field_name(&message).unwrap_or(field);
        ConfigError::Parse {
            file: file.to_string(),
            line,
            field,
            value,
            message,
        }
    })
}

/// Read a file and parse it with [`parse_toml`].
pub fn load_toml<T: DeserializeOwned>(path: &Path) -> Result<(T, String), ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        file: file.clone(),
        message: e.to_string(),
    })?;
    let value = parse_toml(&file, &text)?;
    Ok((value, text))
}

pub fn unknown_field_name(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    let end = rest.find('`')?;
    Some(rest[..end].to_string())
}

/// Line number (1-based), the key (`a.b` for the enclosing table + key) and the raw value text of
/// the line holding byte offset `pos`.
fn locate(text: &str, pos: usize) -> (usize, String, String) {
    let pos = pos.min(text.len());
    let line_start = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[pos..].find('\n').map_or(text.len(), |i| pos + i);
    let line_no = text[..line_start].matches('\n').count() + 1;
    let line = text[line_start..line_end].trim();
    // The innermost [table] header above this line, for a dotted field path.
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && !l.starts_with("[["))
        .map(|l| l.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    match line.split_once('=') {
        Some((key, value)) => {
            let key = key.trim();
            let field = match table {
                Some(t) if !t.is_empty() => format!("{t}.{key}"),
                _ => key.to_string(),
            };
            (line_no, field, value.trim().to_string())
        }
        None => (
            line_no,
            table.unwrap_or_else(|| String::from("?")),
            line.to_string(),
        ),
    }
}

/// Field-by-field validation helper that names the file in every error.
pub struct Validator<'a> {
    file: &'a str,
}

impl<'a> Validator<'a> {
    pub fn new(file: &'a str) -> Self {
        Self { file }
    }

    /// An [`ConfigError::Invalid`] for `field` with the given value and reason.
    pub fn error(&self, field: &str, value: impl std::fmt::Display, reason: &str) -> ConfigError {
        ConfigError::Invalid {
            file: self.file.to_string(),
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }

    /// The value must be a finite number.
    pub fn finite(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.error(field, v, "must be a finite number"))
        }
    }

    /// The value must be finite and strictly positive.
    pub fn positive(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        self.finite(field, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.error(field, v, "must be > 0"))
        }
    }

    /// The value must be finite and >= 0.
    pub fn non_negative(&self, field: &str, v: f64) -> Result<f64, ConfigError> {
        self.finite(field, v)?;
        if v >= 0.0 {
            Ok(v)
        } else {
            Err(self.error(field, v, "must be >= 0"))
        }
    }

    /// The value must lie in the closed range `[lo, hi]`.
    pub fn in_range(&self, field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ConfigError> {
        self.finite(field, v)?;
        if (lo..=hi).contains(&v) {
            Ok(v)
        } else {
            Err(self.error(field, v, &format!("must lie in [{lo}, {hi}]")))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locate_names_table_key_and_value() {
        let text = "a = 1\n[mass]\nmass_kg = \"heavy\"\n";
        let pos = text.find("\"heavy\"").unwrap();
        let (line, field, value) = locate(text, pos);
        assert_eq!(line, 3);
        assert_eq!(field, "mass.mass_kg");
        assert_eq!(value, "\"heavy\"");
    }
}
