//! The error of values given as text (command-line options, dialog fields):
//! frame ranges, frame sizes, feature ranges.

/// A value that does not parse: what kind of value, the text given, and
/// what is wrong with it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{kind} {value:?}: {problem}")]
pub struct ValueError {
    /// e.g. `frame range`, `frame size`.
    pub kind: &'static str,
    pub value: String,
    pub problem: String,
}

impl ValueError {
    pub fn new(kind: &'static str, value: &str, problem: impl Into<String>) -> Self {
        ValueError { kind, value: value.into(), problem: problem.into() }
    }
}
