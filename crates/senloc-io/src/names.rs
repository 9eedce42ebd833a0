//! File names made from ids (sensor and target names come from the field and may hold any
//! character): a safe form of one id, and distinct names for a set of them.

use std::collections::HashSet;

/// A file-name-safe form of an id: letters, digits, '-', '_' and '.' are kept, anything
/// else becomes '_'; a name of dots only (or none) gets a leading '_', so that it never
/// means this folder or the one above.
///
/// ```
/// use senloc_io::names::sanitise;
/// assert_eq!(sanitise("DR 100/a"), "DR_100_a");
/// assert_eq!(sanitise(".."), "_..");
/// ```
pub fn sanitise(id: &str) -> String {
    let s: String = id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.chars().all(|c| c == '.') {
        format!("_{s}")
    } else {
        s
    }
}

/// Names handed out so far, so that two ids that sanitise alike ("a/b" and "a_b", or "A"
/// and "a" on a file system that ignores case) never write over each other.
#[derive(Debug, Clone, Default)]
pub struct UniqueNames {
    /// Lower-cased, for file systems that ignore case.
    taken: HashSet<String>,
}

impl UniqueNames {
    pub fn new() -> UniqueNames {
        UniqueNames::default()
    }

    /// `stem` when it is free, else `stem-2`, `stem-3` ...; the name returned is taken.
    ///
    /// ```
    /// use senloc_io::names::UniqueNames;
    /// let mut names = UniqueNames::new();
    /// assert_eq!(names.claim("sensor-a"), "sensor-a");
    /// assert_eq!(names.claim("sensor-A"), "sensor-A-2");
    /// ```
    pub fn claim(&mut self, stem: &str) -> String {
        let mut name = stem.to_string();
        let mut k = 2;
        while !self.taken.insert(name.to_lowercase()) {
            name = format!("{stem}-{k}");
            k += 1;
        }
        name
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanitised_names() {
        assert_eq!(sanitise("DR100"), "DR100");
        assert_eq!(sanitise("a/b c"), "a_b_c");
        assert_eq!(sanitise("sensor-DR1.5"), "sensor-DR1.5");
        assert_eq!(sanitise(".."), "_..");
        assert_eq!(sanitise("."), "_.");
        assert_eq!(sanitise(""), "_");
        assert_eq!(sanitise("é"), "_");
    }

    #[test]
    fn names_are_unique_ignoring_case() {
        let mut names = UniqueNames::new();
        assert_eq!(names.claim("sensor-a"), "sensor-a");
        assert_eq!(names.claim("sensor-A"), "sensor-A-2");
        assert_eq!(names.claim("sensor-a"), "sensor-a-3");
        // A name that an earlier suffix took is stepped over too.
        assert_eq!(names.claim("sensor-a-2"), "sensor-a-2-2");
        assert_eq!(names.claim("field"), "field");
    }
}
