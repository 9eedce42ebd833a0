//! Writing output files safely: atomically (a temporary file in the same folder, then a
//! rename, so a write that fails part-way never leaves a truncated file where the old one
//! was), and never over an input or another output of the same run.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: into a temporary file beside it, flushed to disk,
/// then renamed over `path`. On any failure the temporary file is removed and `path` is
/// as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".senloc-").suffix(".tmp");
    // A temporary file is private (0600); the output is not: it keeps the mode of the file
    // it replaces, or gets a new file's (0666 less the umask, which open applies).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path).map_or(0o666, |m| m.permissions().mode() & 0o7777);
        builder.permissions(std::fs::Permissions::from_mode(mode));
    }
    let mut tmp = builder.tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// The identity of a file for comparing paths: its canonical path where it exists (so
/// `a/../b` and symbolic links compare equal), else its folder's canonical path joined
/// with its name.
fn identity(p: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let name = p.file_name().map(PathBuf::from).unwrap_or_default();
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    std::fs::canonicalize(dir).map_or_else(|_| p.to_path_buf(), |d| d.join(name))
}

/// Whether two paths name the same file (a hard link too, on Unix).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    identity(a) == identity(b)
}

/// Refuses outputs that would overwrite an input, or each other: `inputs` and `outputs`
/// are (what it is, path) pairs, e.g. ("--reports", "r.csv"). The error says which two.
pub fn check_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), String> {
    for (i, (what, out)) in outputs.iter().enumerate() {
        for (iw, inp) in inputs {
            if same_file(out, inp) {
                return Err(format!(
                    "{what} {} is the same file as {iw} {}: senloc never writes over an input",
                    out.display(),
                    inp.display()
                ));
            }
        }
        for (ow, other) in &outputs[..i] {
            if same_file(out, other) {
                return Err(format!(
                    "{what} {} is the same file as {ow} {}: each output needs its own file",
                    out.display(),
                    other.display()
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_whole_files_and_leaves_no_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("out.json");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second, longer").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second, longer");
        let names: Vec<_> = std::fs::read_dir(d.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
        // A folder that cannot be written leaves the old file as it was.
        let missing = d.path().join("no/such/out.json");
        assert!(write_atomic(&missing, b"x").is_err());
    }

    #[test]
    fn outputs_over_inputs_or_each_other_are_refused() {
        let d = tempfile::tempdir().unwrap();
        let r = d.path().join("r.csv");
        std::fs::write(&r, "x").unwrap();
        let other = d.path().join("sub/../r.csv");
        std::fs::create_dir(d.path().join("sub")).unwrap();
        let e = check_outputs(&[("--reports", &r)], &[("--output", &other)]).unwrap_err();
        assert!(e.starts_with("--output") && e.contains("--reports"), "{e}");
        let a = d.path().join("a.json");
        let e = check_outputs(&[], &[("--output", &a), ("--residuals", &a)]).unwrap_err();
        assert!(e.contains("each output needs its own file"), "{e}");
        #[cfg(unix)]
        {
            let link = d.path().join("hard.csv");
            std::fs::hard_link(&r, &link).unwrap();
            assert!(check_outputs(&[("--reports", &r)], &[("--output", &link)]).is_err());
        }
        assert!(check_outputs(&[("--reports", &r)], &[("--output", &a)]).is_ok());
    }
}
