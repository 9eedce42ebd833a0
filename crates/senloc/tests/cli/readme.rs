//! The README's transcripts are run and checked: every fenced `console` block's `$ ...`
//! lines run in a fresh folder holding the repository's `examples/` and `tests/data/`,
//! with `senloc` on the PATH, in order; the lines under each command are its output
//! (standard output, then standard error). A line `...` stands for any lines, and `...`
//! at the end of a line for the rest of that line, so a transcript shows what matters
//! without all of a long output.

use crate::util::root;

use std::path::{Path, PathBuf};
use std::process::Command;

/// A README transcript: its first line in README.md, and its commands with the output
/// each should give.
struct Transcript {
    line: usize,
    steps: Vec<(String, Vec<String>)>,
}

fn transcripts(text: &str) -> Vec<Transcript> {
    let mut out = Vec::new();
    let mut current: Option<Transcript> = None;
    for (i, line) in text.lines().enumerate() {
        if let Some(t) = current.as_mut() {
            if line.trim_end() == "```" {
                out.push(current.take().unwrap_or_else(|| unreachable!()));
                continue;
            }
            if let Some(cmd) = line.strip_prefix("$ ") {
                t.steps.push((cmd.to_string(), Vec::new()));
            } else if let Some(step) = t.steps.last_mut() {
                step.1.push(line.to_string());
            }
        } else if line.trim_end() == "```console" {
            current = Some(Transcript {
                line: i + 1,
                steps: Vec::new(),
            });
        }
    }
    out
}

/// Whether `got` matches the expected lines, `...` lines and line ends as wildcards.
fn matches(expected: &[String], got: &[&str]) -> bool {
    match expected.split_first() {
        None => got.is_empty(),
        Some((e, rest)) if e.trim() == "..." => (0..=got.len()).any(|k| matches(rest, &got[k..])),
        Some((e, rest)) => match got.split_first() {
            None => false,
            Some((g, more)) => {
                let ok = match e.strip_suffix("...") {
                    Some(prefix) => g.starts_with(prefix),
                    None => g.trim_end() == e.trim_end(),
                };
                ok && matches(rest, more)
            }
        },
    }
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let dest = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

#[test]
fn the_readme_transcripts_run_as_shown() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let all = transcripts(&readme);
    assert!(
        all.len() >= 4,
        "the README should show its commands at work"
    );
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_senloc"));
    let bin_dir = bin.parent().unwrap().to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    for t in all {
        let dir = tempfile::tempdir().unwrap();
        copy_dir(&root().join("examples"), &dir.path().join("examples"));
        copy_dir(&root().join("tests/data"), &dir.path().join("tests/data"));
        for (cmd, expected) in &t.steps {
            let o = Command::new("sh")
                .arg("-c")
                .arg(cmd)
                .current_dir(dir.path())
                .env("PATH", &path)
                .output()
                .unwrap();
            let text = format!(
                "{}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
            let got: Vec<&str> = text.lines().collect();
            // Trailing blank lines of the block are layout, not output.
            let mut want = expected.clone();
            while want.last().is_some_and(|l| l.trim().is_empty()) {
                want.pop();
            }
            assert!(
                matches(&want, &got),
                "README.md:{}: `{cmd}` gave\n{text}\nwhere the README shows\n{}",
                t.line,
                want.join("\n")
            );
        }
    }
}

#[test]
fn wildcards_match_as_documented() {
    let e = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    assert!(matches(&e(&["a", "...", "d"]), &["a", "b", "c", "d"]));
    assert!(matches(&e(&["a..."]), &["abc"]));
    assert!(!matches(&e(&["a", "d"]), &["a", "b", "d"]));
    assert!(matches(&e(&["..."]), &[]));
}
