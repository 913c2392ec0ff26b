//! The authors' configuration names, e.g. `amb3_o2_r1_m`, `o1_r2_li5_2`,
//! `amb4_o3_li1_^`: class `ambK` (none when absent), object count `oN`, then
//! row and position.

use super::class::AmbiguityClass;

/// Ambiguity class and object count read from a name; `None` where the name
/// does not say.
pub fn parse_name(name: &str) -> (Option<AmbiguityClass>, Option<usize>) {
    let mut class = None;
    let mut objects = None;
    for part in name.split('_') {
        if let Some(k) = part.strip_prefix("amb") {
            class = match k {
                "1" => Some(AmbiguityClass::A1),
                "2" => Some(AmbiguityClass::A2),
                "3" => Some(AmbiguityClass::A3),
                "4" => Some(AmbiguityClass::A4),
                _ => class,
            };
        } else if let Some(n) = part.strip_prefix('o').and_then(|n| n.parse::<usize>().ok()) {
            objects = objects.or(Some(n));
        }
    }
    // A single object is never ambiguous.
    if class.is_none() && objects == Some(1) {
        class = Some(AmbiguityClass::None);
    }
    (class, objects)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn authors_names() {
        assert_eq!(parse_name("amb3_o2_r1_m"), (Some(AmbiguityClass::A3), Some(2)));
        assert_eq!(parse_name("amb4_o3_li1_^"), (Some(AmbiguityClass::A4), Some(3)));
        assert_eq!(parse_name("o1_r2_li5_2"), (Some(AmbiguityClass::None), Some(1)));
        assert_eq!(parse_name("wave_3"), (None, None));
    }
}
