//! The `format` / `version` header every deixis file starts with, checked
//! before the full parse so that a foreign or newer file is named as such
//! instead of failing on its first unknown field.

use serde::Deserialize;

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<u32>,
}

#[derive(Debug, PartialEq, Eq)]
pub enum HeaderError {
    /// Not JSON, or not this kind of file; the reason says which.
    Invalid(String),
    /// This kind of file, in a version this build does not read.
    Version(u32),
}

pub fn check_header(text: &str, format: &str, version: u32) -> Result<(), HeaderError> {
    let h: Header = serde_json::from_str(text).map_err(|e| HeaderError::Invalid(e.to_string()))?;
    if h.format.as_deref() != Some(format) {
        return Err(HeaderError::Invalid(format!("\"format\" must be \"{format}\"")));
    }
    match h.version {
        Some(v) if v == version => Ok(()),
        Some(v) => Err(HeaderError::Version(v)),
        None => Err(HeaderError::Invalid("no \"version\"".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers() {
        assert_eq!(check_header(r#"{"format":"x","version":1}"#, "x", 1), Ok(()));
        assert_eq!(check_header(r#"{"format":"x","version":2}"#, "x", 1), Err(HeaderError::Version(2)));
        assert!(matches!(check_header(r#"{"format":"y","version":1}"#, "x", 1), Err(HeaderError::Invalid(_))));
        assert!(matches!(check_header("[", "x", 1), Err(HeaderError::Invalid(_))));
    }
}
