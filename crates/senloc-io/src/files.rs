//! Writing output files safely, by one rule every command calls: a regular file is replaced
//! atomically (a temporary file in the same folder, then a rename, so a write that fails
//! part-way never leaves a truncated file where the old one was); a symbolic link is
//! followed and its target replaced, the link kept; a FIFO, a device or a socket is opened
//! and written in place, never replaced; and no output lands on an input or on another
//! output of the same run.

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// How many symbolic links an output path may pass through (Linux's own limit, ELOOP).
pub const MAX_LINK_HOPS: usize = 40;

/// Where an output goes, once its path is resolved.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Destination {
    /// A regular file, or none yet: replaced (or created) atomically at this path, which is
    /// the end of any chain of symbolic links (so the links are kept and their target
    /// replaced).
    Replace(PathBuf),
    /// Not a regular file (a FIFO, a character or block device, a socket), or a descriptor
    /// the process holds other than its standard output and error (`/dev/fd/63` of a
    /// shell's `>(...)`): opened at this path and written in place, never replaced.
    InPlace {
        /// The path to open.
        path: PathBuf,
        /// Whether to append: a regular file reached through a descriptor is written at its
        /// end, where its holder's writes go, never truncated.
        append: bool,
    },
    /// The process's own standard output or error (`/dev/stdout`, `/dev/fd/1`,
    /// `/proc/self/fd/2`): written through the handle it inherited, so that the output lands
    /// where the caller's redirection puts it (`>> log`, `{ echo a; senloc ...; } > f`), as a
    /// shell's own writes would.
    Inherited(Stream),
}

/// One of the process's standard streams.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Standard output.
    Stdout,
    /// Standard error.
    Stderr,
}

/// Whether a path lies in the kernel's descriptor folders, whose links are not paths to
/// follow by hand but descriptors to reopen (`/dev/stdout` is `/proc/self/fd/1`, which may
/// name `pipe:[123]`, or a file the shell holds open: replacing that file would leave the
/// shell writing to a deleted one).
fn is_descriptor_path(p: &Path) -> bool {
    p.starts_with("/proc") || p.starts_with("/dev/fd")
}

/// The standard stream a descriptor path names, if it names one of this process's.
fn standard_stream(p: &Path) -> Option<Stream> {
    for dir in ["/proc/self/fd", "/proc/thread-self/fd", "/dev/fd"] {
        if let Ok(rest) = p.strip_prefix(dir) {
            return match rest.to_str() {
                Some("1") => Some(Stream::Stdout),
                Some("2") => Some(Stream::Stderr),
                _ => None,
            };
        }
    }
    None
}

/// Resolves `path` to where an output is to be written: follows its symbolic links (at most
/// [`MAX_LINK_HOPS`]) and tells a regular file (or none) from anything else. A folder is
/// refused.
pub fn destination(path: &Path) -> std::io::Result<Destination> {
    use std::io::{Error, ErrorKind};
    let mut p = path.to_path_buf();
    for _ in 0..=MAX_LINK_HOPS {
        if is_descriptor_path(&p) {
            if let Some(stream) = standard_stream(&p) {
                return Ok(Destination::Inherited(stream));
            }
            let append = std::fs::metadata(path).is_ok_and(|m| m.is_file());
            return Ok(Destination::InPlace {
                path: path.to_path_buf(),
                append,
            });
        }
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p)?;
                p = if target.is_absolute() {
                    target
                } else {
                    match p.parent() {
                        Some(d) => d.join(target),
                        None => target,
                    }
                };
            }
            Ok(m) if m.is_file() => return Ok(Destination::Replace(p)),
            Ok(m) if m.is_dir() => {
                return Err(Error::new(
                    ErrorKind::IsADirectory,
                    format!("{} is a folder, not a file", path.display()),
                ));
            }
            Ok(_) => {
                return Ok(Destination::InPlace {
                    path: p,
                    append: false,
                });
            }
            Err(e) if e.kind() == ErrorKind::NotFound => return Ok(Destination::Replace(p)),
            Err(e) => return Err(e),
        }
    }
    Err(Error::other(format!(
        "the path passes through more than {MAX_LINK_HOPS} symbolic links (a loop?)"
    )))
}

/// Why an output cannot be written at `path`, found before anything is written: a folder,
/// a loop of links, a name ending in `/`, a folder that is a file (or lies below one).
/// Folders not made yet are no reason: the commands that write into a folder make it
/// (`--out DIR`), after checking; [`folder_missing`] is the check of those that do not.
/// [`check_outputs`] leaves out paths that are folders (a command's output folders).
/// What only the write itself can tell (no permission, a full disk) is an error of the
/// write.
pub fn unwritable(path: &Path) -> Option<String> {
    if path.as_os_str().to_string_lossy().ends_with('/') {
        return Some(format!("{} names a folder, not a file", path.display()));
    }
    match destination(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotADirectory => Some(format!(
            "{}: a part of its folder is a file, not a folder",
            path.display()
        )),
        Err(e) if e.kind() == std::io::ErrorKind::IsADirectory => Some(e.to_string()),
        Err(e) => Some(format!("{}: {e}", path.display())),
        Ok(Destination::Replace(real)) => {
            // The nearest folder that exists must be a folder.
            let mut dir = folder_of(&real);
            loop {
                match std::fs::metadata(dir) {
                    Ok(m) if m.is_dir() => return None,
                    Ok(_) => {
                        return Some(format!(
                            "{}: {} is a file, not a folder",
                            path.display(),
                            dir.display()
                        ));
                    }
                    Err(_) => match dir.parent() {
                        Some(up) if !up.as_os_str().is_empty() => dir = up,
                        _ => return None,
                    },
                }
            }
        }
        Ok(_) => None,
    }
}

/// The folder a file at `path` lies in (`.` for a bare name).
fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Why the file output `path` of a command that makes no folders cannot be written: it is a
/// folder, or its folder does not exist (said before anything is written, rather than by
/// the write).
pub fn folder_missing(path: &Path) -> Option<String> {
    let real = match destination(path) {
        Ok(Destination::Replace(real)) => real,
        Ok(_) => return None,
        Err(e) if e.kind() == std::io::ErrorKind::IsADirectory => return Some(e.to_string()),
        Err(_) => return unwritable(path),
    };
    let dir = folder_of(&real);
    (!dir.is_dir()).then(|| {
        format!(
            "{}: the folder {} does not exist",
            path.display(),
            dir.display()
        )
    })
}

/// Writes `bytes` to the output `path` by the rule of this module: a regular file (or a new
/// one, or the target of a symbolic link) is replaced atomically, keeping the mode of the
/// file it replaces; a FIFO or device is written in place. On any failure of an atomic
/// write the temporary file is removed and the file is as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_with(path, |w| w.write_all(bytes))
}

/// Writes an output produced piece by piece by `fill` (a buffered writer is passed to it),
/// by the same rule as [`write_atomic`]: the output is streamed to its temporary file (or
/// to the FIFO or device), never held whole in memory.
pub fn write_with<F>(path: &Path, fill: F) -> std::io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    match destination(path)? {
        Destination::Replace(real) => replace_with(&real, fill),
        Destination::InPlace { path, append } => {
            let file = std::fs::OpenOptions::new()
                .write(true)
                .append(append)
                .open(&path)?;
            stream(file, fill)
        }
        Destination::Inherited(Stream::Stdout) => stream(std::io::stdout().lock(), fill),
        Destination::Inherited(Stream::Stderr) => stream(std::io::stderr().lock(), fill),
    }
}

/// `fill` run on `sink` through one buffer, flushed.
fn stream<W, F>(sink: W, fill: F) -> std::io::Result<()>
where
    W: Write,
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let mut w = BufWriter::with_capacity(1 << 16, sink);
    fill(&mut w)?;
    w.flush()
}

/// The atomic replacement of a regular file at `path` (no link in its last component).
fn replace_with<F>(path: &Path, fill: F) -> std::io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let dir = folder_of(path);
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
    let mut tmp = builder.tempfile_in(dir).map_err(|e| {
        // The temporary file's name means nothing to the user: the folder does.
        std::io::Error::new(e.kind(), format!("{} in {}", e.kind(), dir.display()))
    })?;
    stream(tmp.as_file_mut(), fill)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Whether `path` is where an output goes to a character device (`/dev/null`, a terminal),
/// which several outputs of one run may share.
fn is_char_device(path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        std::fs::metadata(path).is_ok_and(|m| m.file_type().is_char_device())
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        false
    }
}

/// The identity of a file for comparing paths: its canonical path where it exists (so
/// `a/../b` and symbolic links compare equal), else its folder's canonical path joined
/// with its name.
fn identity(p: &Path) -> PathBuf {
    // A link to a file not made yet names that file: two outputs, one through a dangling
    // link, are the same file once the first is written.
    let resolved = match destination(p) {
        Ok(Destination::Replace(real)) => real,
        _ => p.to_path_buf(),
    };
    let p = resolved.as_path();
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let name = p.file_name().map(PathBuf::from).unwrap_or_default();
    std::fs::canonicalize(folder_of(p)).map_or_else(|_| p.to_path_buf(), |d| d.join(name))
}

/// What makes two paths the same file: the device and inode of a file that exists (a hard
/// link too, on Unix), else the [`identity`] of its path.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
enum FileKey {
    Inode(u64, u64),
    Path(PathBuf),
}

fn file_key(p: &Path) -> FileKey {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let Ok(m) = std::fs::metadata(p) {
            return FileKey::Inode(m.dev(), m.ino());
        }
    }
    FileKey::Path(identity(p))
}

/// Whether two paths name the same file (a hard link too, on Unix).
pub fn same_file(a: &Path, b: &Path) -> bool {
    file_key(a) == file_key(b)
}

/// Refuses outputs that would overwrite an input, or each other, or that cannot be written
/// at all ([`unwritable`]): `inputs` and `outputs` are (what it is, path) pairs, e.g.
/// ("--reports", "r.csv"). The error says which two. Every command calls it before it
/// writes anything, so that such a run writes nothing and exits 2. Each path is looked at
/// once (an export of thousands of track files is no quadratic check).
pub fn check_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<(), String> {
    use std::collections::HashMap;
    let mut taken: HashMap<FileKey, (bool, &str, &Path)> = HashMap::new();
    for &(what, inp) in inputs {
        taken.entry(file_key(inp)).or_insert((true, what, inp));
    }
    for &(what, out) in outputs {
        // A folder among the outputs is a command's output folder (`--plot DIR`); whether a
        // file output may be a folder is the command's check ([`folder_missing`]).
        if !out.is_dir() {
            if let Some(why) = unwritable(out) {
                return Err(format!("{what} {why}"));
            }
        }
        let key = file_key(out);
        match taken.get(&key) {
            Some(&(true, iw, inp)) => {
                return Err(format!(
                    "{what} {} is the same file as {iw} {}: senloc never writes over an input",
                    out.display(),
                    inp.display()
                ));
            }
            // Several outputs of one run may share a character device (`/dev/null`).
            Some(&(false, ow, other)) if !is_char_device(out) => {
                return Err(format!(
                    "{what} {} is the same file as {ow} {}: each output needs its own file",
                    out.display(),
                    other.display()
                ));
            }
            Some(_) => {}
            None => {
                taken.insert(key, (false, what, out));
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
