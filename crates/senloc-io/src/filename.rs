//! File names made from ids (sensor and target names): every file senloc names after an
//! id is written inside the folder it was given, whatever the id holds (`../x`, `/tmp/y`,
//! `a\b`, `..`), and two ids never share a file.

use std::collections::{HashMap, HashSet};

/// The longest name [`sanitise`] gives (bytes): far under the 255 bytes file systems take,
/// with room for a prefix, a `-k` suffix and an extension.
pub const MAX_STEM: usize = 100;

/// Windows device names, which name no file there whatever the extension.
const DEVICES: [&str; 22] = [
    "con", "prn", "aux", "nul", "com1", "com2", "com3", "com4", "com5", "com6", "com7", "com8",
    "com9", "lpt1", "lpt2", "lpt3", "lpt4", "lpt5", "lpt6", "lpt7", "lpt8", "lpt9",
];

/// A file-name-safe form of an id: ASCII letters, digits, '-', '_' and '.' are kept,
/// anything else (path separators included) becomes '_'; a name of dots only, an empty one
/// and a Windows device name get a leading '_'; at most [`MAX_STEM`] bytes are kept. Two
/// ids may give the same name: [`UniqueNames`] tells them apart.
pub fn sanitise(id: &str) -> String {
    let s: String = id
        .chars()
        .take(MAX_STEM - 1)
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let base = s.split('.').next().unwrap_or_default().to_ascii_lowercase();
    if s.chars().all(|c| c == '.') || DEVICES.contains(&base.as_str()) {
        format!("_{s}")
    } else {
        s
    }
}

/// Names handed out so far: [`UniqueNames::name`] gives `stem`, or `stem-2`, `stem-3` ...
/// where the name is taken, comparing without case (file systems that ignore case would
/// let "A" and "a" overwrite each other). Each stem remembers where its count stopped, so
/// n ids that sanitise alike cost O(n) in all, not O(n^2).
#[derive(Debug, Default)]
pub struct UniqueNames {
    taken: HashSet<String>,
    next: HashMap<String, usize>,
    /// Names tried, for the test of linear work.
    probes: u64,
}

impl UniqueNames {
    /// A name not handed out before, made from `stem`.
    pub fn name(&mut self, stem: &str) -> String {
        let key = stem.to_lowercase();
        self.probes += 1;
        if self.taken.insert(key.clone()) {
            return stem.to_string();
        }
        let mut k = self.next.get(&key).copied().unwrap_or(2);
        loop {
            let name = format!("{stem}-{k}");
            k += 1;
            self.probes += 1;
            if self.taken.insert(name.to_lowercase()) {
                self.next.insert(key, k);
                return name;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sanitised_names_stay_in_the_folder() {
        assert_eq!(sanitise("DR100"), "DR100");
        assert_eq!(sanitise("a/b c"), "a_b_c");
        assert_eq!(sanitise("../x"), ".._x");
        assert_eq!(sanitise("/tmp/y"), "_tmp_y");
        assert_eq!(sanitise("a\\b"), "a_b");
        assert_eq!(sanitise(".."), "_..");
        assert_eq!(sanitise("."), "_.");
        assert_eq!(sanitise(""), "_");
        assert_eq!(sanitise("CON"), "_CON");
        assert_eq!(sanitise("nul.txt"), "_nul.txt");
        assert_eq!(sanitise("console"), "console");
        assert_eq!(sanitise(&"x".repeat(10_000)).len(), MAX_STEM - 1);
        for id in ["../x", "/tmp/y", "a\\b", "..", "C:\\t", "a/../../b"] {
            let s = sanitise(id);
            assert!(
                !s.contains(['/', '\\', ':']) && s != "." && s != "..",
                "{id}: {s}"
            );
        }
    }

    #[test]
    fn unique_names_differ_without_case() {
        let mut names = UniqueNames::default();
        assert_eq!(names.name("sensor-a"), "sensor-a");
        assert_eq!(names.name("sensor-A"), "sensor-A-2");
        assert_eq!(names.name("sensor-a-3"), "sensor-a-3");
        // "sensor-a-3" is taken by an id of its own: the count goes on past it.
        assert_eq!(names.name("sensor-a"), "sensor-a-4");
    }

    #[test]
    fn many_ids_alike_cost_linear_work() {
        // 20,000 ids that all sanitise to "_": a count restarted at 2 for each would probe
        // 2 * 10^8 names; the remembered count probes each name once.
        let mut names = UniqueNames::default();
        let mut seen = HashSet::new();
        for _ in 0..20_000 {
            assert!(seen.insert(names.name(&sanitise("é"))));
        }
        assert_eq!(names.taken.len(), 20_000);
        assert_eq!(names.next.len(), 1);
        assert!(names.probes < 2 * 20_000, "{} probes", names.probes);
    }
}
