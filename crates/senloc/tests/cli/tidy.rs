//! The invariants of ARCHITECTURE.md as checks, in the spirit of rust-analyzer's tidy:
//! what each crate may depend on, what it may do, that every source file is on the code
//! map and every module says what it is.

use crate::util::root;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Every `.rs` file under `dir`, recursively.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// The crates of the workspace, by folder name.
fn crates() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(root().join("crates"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().join("Cargo.toml").exists())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The names in a crate's `[dependencies]` table.
fn dependencies(krate: &str) -> Vec<String> {
    let text =
        std::fs::read_to_string(root().join("crates").join(krate).join("Cargo.toml")).unwrap();
    let mut out = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        let l = line.trim();
        if l.starts_with('[') {
            inside = l == "[dependencies]";
            continue;
        }
        if inside && !l.is_empty() && !l.starts_with('#') {
            if let Some((name, _)) = l.split_once(['=', '.']) {
                out.push(name.trim().to_string());
            }
        }
    }
    out
}

/// A source file's code, its comments and test modules left out (a `#[cfg(test)]` module
/// runs to the end of the file in this code base).
fn code_of(text: &str) -> String {
    let body = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    body.lines()
        .filter(|l| {
            let t = l.trim_start();
            !(t.starts_with("//") || t.starts_with("///") || t.starts_with("//!"))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn core_depends_on_thiserror_and_libm_only() {
    let mut deps = dependencies("senloc-core");
    deps.sort();
    assert_eq!(deps, ["libm", "thiserror"]);
}

#[test]
fn each_outside_world_has_one_crate() {
    // (the dependency, the only crate that may have it)
    let owners: &[(&str, &str)] = &[
        ("plotters", "senloc-plot"),
        ("clap", "senloc"),
        ("tokio", "senloc-station"),
        ("axum", "senloc-station"),
        ("rusqlite", "senloc-station"),
        ("utoipa", "senloc-station"),
        ("pyo3", "senloc-py"),
        ("numpy", "senloc-py"),
    ];
    for krate in crates() {
        let deps = dependencies(&krate);
        for (dep, owner) in owners {
            if deps.iter().any(|d| d == dep) {
                assert_eq!(
                    &krate, owner,
                    "{krate} depends on {dep}, which only {owner} may"
                );
            }
        }
    }
}

#[test]
fn libraries_do_no_file_io_or_printing_where_they_must_not() {
    let prints = ["println!", "eprintln!", "print!(", "eprint!(", "dbg!("];
    for krate in [
        "senloc-core",
        "senloc-sim",
        "senloc-io",
        "senloc-app",
        "senloc-plot",
    ] {
        for f in rust_files(&root().join("crates").join(krate).join("src")) {
            let code = code_of(&std::fs::read_to_string(&f).unwrap());
            for p in prints {
                assert!(!code.contains(p), "{} prints ({p})", f.display());
            }
            // The model reads no file; the simulator reads its scenario file only.
            let fs_allowed = match krate {
                "senloc-core" | "senloc-app" => false,
                "senloc-sim" => f.ends_with("scenario.rs"),
                _ => true,
            };
            if !fs_allowed {
                for io in ["std::fs", "std::net", "std::process", "File::"] {
                    assert!(!code.contains(io), "{} does I/O ({io})", f.display());
                }
            }
        }
    }
}

#[test]
fn core_io_and_app_name_no_flag() {
    // A flag in a string: a space (or quote) then `--` then a letter.
    for krate in ["senloc-core", "senloc-io", "senloc-app"] {
        for f in rust_files(&root().join("crates").join(krate).join("src")) {
            let code = code_of(&std::fs::read_to_string(&f).unwrap());
            for line in code.lines() {
                let t = line.trim();
                let bytes = t.as_bytes();
                let flag = t.match_indices("--").any(|(i, _)| {
                    let before = i.checked_sub(1).map(|k| bytes[k]);
                    let after = bytes.get(i + 2).copied();
                    matches!(before, Some(b' ' | b'"' | b'('))
                        && after.is_some_and(|c| c.is_ascii_lowercase())
                });
                assert!(!flag, "{}: a flag in a message: {t}", f.display());
            }
        }
    }
}

#[test]
fn every_module_starts_with_its_doc_line() {
    for krate in crates() {
        let dir = root().join("crates").join(&krate);
        for sub in ["src", "tests", "benches", "examples"] {
            for f in rust_files(&dir.join(sub)) {
                let text = std::fs::read_to_string(&f).unwrap();
                assert!(
                    text.trim_start().starts_with("//!"),
                    "{} does not start with a //! line",
                    f.display()
                );
            }
        }
    }
}

#[test]
fn every_source_file_is_on_the_code_map() {
    let arch = std::fs::read_to_string(root().join("ARCHITECTURE.md")).unwrap();
    let map = arch
        .split("```")
        .nth(1)
        .expect("ARCHITECTURE.md has a code map in a fenced block");
    // Each crate's part of the map: from its line ("  senloc-core/") to the next crate's.
    let mut sections: BTreeMap<String, String> = BTreeMap::new();
    let mut current: Option<String> = None;
    for line in map.lines() {
        let t = line.trim_start();
        let indent = line.len() - t.len();
        if indent == 2 && t.starts_with("senloc") {
            let name = t.split('/').next().unwrap_or("").to_string();
            current = Some(name);
            continue;
        }
        if indent <= 2 {
            current = None;
        }
        if let Some(c) = &current {
            let s = sections.entry(c.clone()).or_default();
            s.push_str(t);
            s.push('\n');
        }
    }
    for krate in crates() {
        let section = sections
            .get(&krate)
            .unwrap_or_else(|| panic!("crate {krate} is not on the code map"));
        let dir = root().join("crates").join(&krate);
        for sub in ["src", "tests", "benches", "examples"] {
            for f in rust_files(&dir.join(sub)) {
                let name = f.file_stem().unwrap().to_string_lossy().into_owned();
                let file = f.file_name().unwrap().to_string_lossy().into_owned();
                // A test is named without its `.rs` in the tests line; a source file with it.
                let named = section.contains(&file)
                    || (sub != "src"
                        && section
                            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                            .any(|w| w == name));
                assert!(
                    named,
                    "{} is not on ARCHITECTURE.md's code map under {krate}",
                    f.strip_prefix(root()).unwrap_or(&f).display()
                );
            }
        }
    }
}

#[test]
fn each_crate_has_one_test_binary() {
    // Cargo makes a binary of every `tests/*.rs` and every `tests/*/main.rs`: one each
    // links once, and helpers live in its `util` module instead of copies.
    for krate in crates() {
        let Ok(entries) = std::fs::read_dir(root().join("crates").join(&krate).join("tests"))
        else {
            continue;
        };
        let binaries: Vec<String> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                (p.is_file() && p.extension().is_some_and(|x| x == "rs"))
                    || p.join("main.rs").is_file()
            })
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert!(
            binaries.len() <= 1,
            "{krate} has {} test binaries ({binaries:?}): one, with modules",
            binaries.len()
        );
    }
}

/// The module a source file is, as the README names it: its file stem, or its folder's
/// name for a `mod.rs`.
fn module_of(p: &Path) -> String {
    let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
    if stem == "mod" {
        let dir = p.parent().unwrap().file_name().unwrap();
        return dir.to_string_lossy().into_owned();
    }
    stem
}

#[test]
fn every_limit_is_in_the_readme() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let start = readme
        .find("### Limits")
        .expect("README has a Limits section");
    let section = &readme[start..];
    let section = &section[..section[4..].find("\n### ").map_or(section.len(), |i| i + 4)];
    let mut missing = Vec::new();
    for krate in crates() {
        for f in rust_files(&root().join("crates").join(&krate).join("src")) {
            let code = code_of(&std::fs::read_to_string(&f).unwrap());
            for line in code.lines() {
                let l = line.trim_start();
                let Some(rest) = l
                    .strip_prefix("pub const ")
                    .or_else(|| l.strip_prefix("pub(crate) const "))
                else {
                    continue;
                };
                let name = rest.split(':').next().unwrap_or("").trim();
                if !name.starts_with("MAX_") {
                    continue;
                }
                let named = format!("{}::{name}", module_of(&f));
                if !section.contains(&format!("`{named}`")) {
                    missing.push(format!("{named} ({})", f.display()));
                }
            }
        }
    }
    assert!(
        missing.is_empty(),
        "README's Limits section does not list: {missing:#?}"
    );
}
