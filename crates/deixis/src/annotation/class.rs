//! The paper's ambiguity classes (Table 1): none, and a1 (far apart) to a4
//! (overlapping across rows). The document and the naming scheme both use
//! them; neither depends on the other for it.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AmbiguityClass {
    #[default]
    None,
    A1,
    A2,
    A3,
    A4,
}

impl AmbiguityClass {
    pub const ALL: [AmbiguityClass; 5] = [Self::None, Self::A1, Self::A2, Self::A3, Self::A4];
    pub fn key(self) -> &'static str {
        ["none", "a1", "a2", "a3", "a4"][self as usize]
    }
}
