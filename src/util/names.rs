//! File names made from data (frame names, class names): each is one plain path component
//! that cannot leave the folder it is joined to, and different names give different files.

use std::collections::BTreeSet;

/// The longest file stem made from a name, in bytes; longer names are cut and keep a hash.
pub const MAX_STEM_BYTES: usize = 100;

/// FNV-1a, 64 bits: a stable hash (the same in every build) to keep changed names apart.
fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

fn plain_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.')
}

/// A file stem for `name`: the name itself where it is already a plain component (ASCII
/// letters, digits, `-`, `_`, `.`, not starting with a dot, at most [`MAX_STEM_BYTES`]);
/// otherwise every other character (`/`, `\`, NUL, spaces, non-ASCII) becomes `_`, leading
/// dots become `_`, the result is cut to length and a hash of the whole name is appended, so
/// that `a/b` and `a_b` (or `数据` and `客厅`) stay two files. Never empty, never `.` or `..`.
#[must_use]
pub fn file_stem(name: &str) -> String {
    let plain = !name.is_empty()
        && name.len() <= MAX_STEM_BYTES
        && !name.starts_with('.')
        && name.chars().all(plain_char);
    if plain {
        return name.to_owned();
    }
    let mut s: String = name
        .chars()
        .take(MAX_STEM_BYTES - 17)
        .map(|c| if plain_char(c) { c } else { '_' })
        .collect();
    let dots = s.len() - s.trim_start_matches('.').len();
    s.replace_range(..dots, &"_".repeat(dots));
    if s.is_empty() {
        s.push_str("frame");
    }
    format!("{s}-{:016x}", fnv1a(name))
}

/// Hands out file stems for a run's frames: [`file_stem`] of each name, with `-2`, `-3`...
/// added where two frames have the same name, so that no frame's files overwrite another's.
#[derive(Clone, Debug, Default)]
pub struct UniqueStems {
    used: BTreeSet<String>,
}

impl UniqueStems {
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The stem for the next frame named `name`, and whether it had to differ from
    /// [`file_stem`] because an earlier frame took that one.
    pub fn claim(&mut self, name: &str) -> (String, bool) {
        let base = file_stem(name);
        if self.used.insert(base.clone()) {
            return (base, false);
        }
        let mut k = 2usize;
        loop {
            let s = format!("{base}-{k}");
            if self.used.insert(s.clone()) {
                return (s, true);
            }
            k += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{UniqueStems, file_stem};

    #[test]
    fn stems_are_one_plain_component() {
        for name in [
            "../../escaped",
            "/etc/passwd",
            "..",
            ".",
            "",
            ".hidden",
            "a\\b",
            "nul\0byte",
            "数据",
            "客厅-1",
            "...",
        ] {
            let s = file_stem(name);
            assert!(!s.is_empty(), "{name:?}");
            assert!(!s.starts_with('.'), "{name:?} -> {s:?}");
            assert!(
                s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)),
                "{name:?} -> {s:?}"
            );
            let p = std::path::Path::new("out").join(format!("{s}.graph.json"));
            assert_eq!(p.parent(), Some(std::path::Path::new("out")), "{name:?}");
        }
    }

    #[test]
    fn plain_names_stay_and_changed_names_stay_apart() {
        assert_eq!(file_stem("nyu-0433"), "nyu-0433");
        assert_eq!(file_stem("synth-7.0"), "synth-7.0");
        assert_ne!(file_stem("a/b"), file_stem("a_b"));
        assert_ne!(file_stem("数据"), file_stem("客厅"));
        let long = "x".repeat(10_000_000);
        assert!(file_stem(&long).len() <= super::MAX_STEM_BYTES);
        assert_ne!(file_stem(&long), file_stem(&"x".repeat(9_999_999)));
    }

    #[test]
    fn duplicate_names_get_distinct_stems() {
        let mut u = UniqueStems::new();
        assert_eq!(u.claim("room"), ("room".into(), false));
        assert_eq!(u.claim("room-2"), ("room-2".into(), false));
        assert_eq!(u.claim("room"), ("room-3".into(), true));
        assert_eq!(u.claim("room"), ("room-4".into(), true));
    }
}
