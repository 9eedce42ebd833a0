//! One writer per database, a station or an import: an advisory lock (`flock`, exclusive,
//! not waiting) on the database file itself, so that it holds whatever name leads there (a
//! symbolic link, a hard link). Two stations on one file would each keep their own memory
//! of it, so that a report posted to one never reached the other's estimates; through a
//! hard link SQLite would even keep a second write-ahead log (named after the link), and
//! reports one station acknowledged would be lost.
//!
//! `flock` and SQLite's own locks do not meet: SQLite's unix VFS locks with `fcntl`
//! (POSIX record locks), and on Linux flock(2) says "there is no interaction between the
//! types of lock placed by flock() and fcntl(2)". The exception is NFS, where flock is
//! emulated with fcntl locks on the whole file; SQLite's WAL mode, the station's, works on
//! a local file system only anyway. One caution from SQLite's "How to corrupt" page: closing
//! any descriptor of a file drops the POSIX locks the process holds on it, so the lock is
//! released (its descriptor closed) only after the holder's own connections are closed
//! ([`crate::Engine::stop`] does so), and a process that embeds the library should not hold
//! connections to a database while a second station in it is refused on the same file.
//!
//! Who holds the lock is written in a note beside the database's real name (its symbolic
//! links resolved), `<real name>.station-lock`: the pid, what it is (a station and its
//! address, or an import) and the database's identity (device and inode), which a refused
//! start checks, so that a note left by a killed station is not taken for the holder's.
//! Through a hard link the note is under the other name and cannot be found: the refusal
//! still names the database and says another station or import holds it.
//!
//! The kernel releases the lock when the holder's process ends however it ends (a SIGKILL
//! too), so a note left behind never blocks a start. `export` and `backup` do not take the
//! lock: they read the database through SQLite's own locking, beside a running station.
//!
//! The database is opened as it is (created if missing, never truncated), its links
//! followed, but refused unless it is a plain file (a FIFO, a device). The note is the
//! station's own: it is never followed through a link, and refused when it is a link or
//! anything but a plain file, so that a link planted there cannot make the station write
//! elsewhere.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// Who takes the lock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Holder {
    /// A station (its address written once its socket is bound, see [`StationLock::name`]).
    Station,
    /// `station import`.
    Import,
}

/// Why the lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another station serves this database.
    #[error(
        "another station serves the database {} (pid {pid}, listening on {addr}): stop it \
         first, or give this one another --db",
        db.display()
    )]
    Held {
        db: PathBuf,
        /// The holder's pid, as its note says.
        pid: String,
        /// The holder's address, as its note says (`not yet` before its socket is bound).
        addr: String,
    },
    /// An import is writing to this database.
    #[error(
        "an import (pid {pid}) is writing to the database {}: wait for it to end",
        db.display()
    )]
    Importing { db: PathBuf, pid: String },
    /// Another station or import holds the database, and its note is not where this name
    /// leads (it holds the file under another name: a hard link).
    #[error(
        "another station (or an import) holds the database {}, under another name (a hard \
         link?): its note is not beside this name; stop it first, or give this one \
         another --db",
        db.display()
    )]
    HeldElsewhere { db: PathBuf },
    /// The database path leads to something other than a plain file.
    #[error("{}: the database is {what}, not a file: give the path of a database file", path.display())]
    NotADatabase { path: PathBuf, what: &'static str },
    /// The lock's note is not a plain file of its own.
    #[error(
        "{}: the station's lock file is {what}: remove it (the station makes its own)",
        path.display()
    )]
    NotAFile { path: PathBuf, what: &'static str },
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
}

/// The note of a database: beside its real name (its links resolved), else (before the
/// database exists) beside the real name of its folder.
pub fn lock_path(db: &Path) -> PathBuf {
    let real = std::fs::canonicalize(db).unwrap_or_else(|_| match (db.parent(), db.file_name()) {
        (Some(dir), Some(name)) => {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            std::fs::canonicalize(dir)
                .map(|d| d.join(name))
                .unwrap_or_else(|_| db.to_path_buf())
        }
        _ => db.to_path_buf(),
    });
    let mut s = real.into_os_string();
    s.push(".station-lock");
    PathBuf::from(s)
}

/// A held lock; dropping it empties the note and releases the lock.
#[derive(Debug)]
pub struct StationLock {
    /// The database file, flock'ed.
    #[cfg(target_os = "linux")]
    _db: std::fs::File,
    #[cfg(target_os = "linux")]
    note: std::fs::File,
    #[cfg(target_os = "linux")]
    identity: (u64, u64),
    holder: Holder,
    path: PathBuf,
}

#[cfg(target_os = "linux")]
fn kind_name(kind: rustix::fs::FileType) -> &'static str {
    use rustix::fs::FileType;
    match kind {
        FileType::Directory => "a folder",
        FileType::Fifo => "a FIFO",
        FileType::CharacterDevice | FileType::BlockDevice => "a device",
        FileType::Socket => "a socket",
        FileType::Symlink => "a symbolic link",
        _ => "not a plain file",
    }
}

/// Opens the database file to lock it, made if missing (never truncated), links followed;
/// and whether this open made it.
#[cfg(target_os = "linux")]
fn open_db(db: &Path) -> Result<(std::fs::File, bool), LockError> {
    use rustix::fs::{FileType, Mode, OFlags};
    let io = |e: std::io::Error| LockError::Io {
        path: db.to_path_buf(),
        message: e.to_string(),
    };
    let refuse = |kind: FileType| LockError::NotADatabase {
        path: db.to_path_buf(),
        what: kind_name(kind),
    };
    // Looked at before the open: opening a device may do something by itself.
    match rustix::fs::stat(db) {
        Ok(st) => {
            let kind = FileType::from_raw_mode(st.st_mode);
            if kind != FileType::RegularFile {
                return Err(refuse(kind));
            }
        }
        Err(e) if e == rustix::io::Errno::NOENT => {}
        Err(e) => return Err(io(e.into())),
    }
    // Read only: flock needs no more, and a database the station may not write is then
    // refused by SQLite with its own words. NONBLOCK: a FIFO put there since does not
    // hang the open.
    let flags = OFlags::RDONLY | OFlags::NONBLOCK | OFlags::CLOEXEC;
    let (fd, made) = match rustix::fs::open(db, flags, Mode::empty()) {
        Ok(fd) => (fd, false),
        Err(e) if e == rustix::io::Errno::NOENT => {
            match rustix::fs::open(
                db,
                flags | OFlags::CREATE | OFlags::EXCL,
                Mode::from_raw_mode(0o644),
            ) {
                Ok(fd) => (fd, true),
                // Made by another meanwhile: open it as it is.
                Err(e) if e == rustix::io::Errno::EXIST => (
                    rustix::fs::open(db, flags, Mode::empty()).map_err(|e| io(e.into()))?,
                    false,
                ),
                Err(e) => return Err(io(e.into())),
            }
        }
        Err(e) if e == rustix::io::Errno::ISDIR => {
            return Err(refuse(FileType::Directory));
        }
        Err(e) => return Err(io(e.into())),
    };
    let st = rustix::fs::fstat(&fd).map_err(|e| io(e.into()))?;
    let kind = FileType::from_raw_mode(st.st_mode);
    if kind != FileType::RegularFile {
        return Err(refuse(kind));
    }
    Ok((std::fs::File::from(fd), made))
}

/// Opens the note, never through a link, never truncating on open.
#[cfg(target_os = "linux")]
fn open_note(path: &Path) -> Result<std::fs::File, LockError> {
    use rustix::fs::{FileType, Mode, OFlags};
    let io = |e: std::io::Error| LockError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let not_a_file = |what| LockError::NotAFile {
        path: path.to_path_buf(),
        what,
    };
    // NOFOLLOW: a link is refused (ELOOP) rather than followed; NONBLOCK: a FIFO planted
    // there does not hang the open.
    let fd = rustix::fs::open(
        path,
        OFlags::RDWR | OFlags::CREATE | OFlags::NOFOLLOW | OFlags::NONBLOCK | OFlags::CLOEXEC,
        Mode::from_raw_mode(0o644),
    )
    .map_err(|e| {
        if e == rustix::io::Errno::LOOP {
            not_a_file("a symbolic link")
        } else if e == rustix::io::Errno::ISDIR {
            not_a_file("a folder")
        } else {
            io(e.into())
        }
    })?;
    let st = rustix::fs::fstat(&fd).map_err(|e| io(e.into()))?;
    let kind = FileType::from_raw_mode(st.st_mode);
    if kind != FileType::RegularFile {
        return Err(not_a_file(kind_name(kind)));
    }
    Ok(std::fs::File::from(fd))
}

/// The holder as its note says, if the note is of this database (its identity) and its
/// pid still runs.
#[cfg(target_os = "linux")]
fn read_note(db: &Path, identity: (u64, u64)) -> LockError {
    let text = std::fs::read_to_string(lock_path(db)).unwrap_or_default();
    let mut words = text.split_whitespace();
    let (pid, id, what, addr) = (words.next(), words.next(), words.next(), words.next());
    let ours = id == Some(format!("{}:{}", identity.0, identity.1).as_str());
    match (pid, ours, what) {
        (Some(pid), true, Some(what)) if Path::new("/proc").join(pid).exists() => match what {
            "import" => LockError::Importing {
                db: db.to_path_buf(),
                pid: pid.to_string(),
            },
            _ => LockError::Held {
                db: db.to_path_buf(),
                pid: pid.to_string(),
                addr: addr.unwrap_or("not yet").to_string(),
            },
        },
        _ => LockError::HeldElsewhere {
            db: db.to_path_buf(),
        },
    }
}

impl StationLock {
    /// Takes the lock of `db` for `holder`, or says who holds it.
    #[cfg(target_os = "linux")]
    pub fn take(db: &Path, holder: Holder) -> Result<StationLock, LockError> {
        use rustix::fs::FlockOperation;
        let (file, made) = open_db(db)?;
        let st = rustix::fs::fstat(&file).map_err(|e| LockError::Io {
            path: db.to_path_buf(),
            message: e.to_string(),
        })?;
        let identity = (st.st_dev, st.st_ino);
        match rustix::fs::flock(&file, FlockOperation::NonBlockingLockExclusive) {
            Ok(()) => {}
            Err(e) if e == rustix::io::Errno::WOULDBLOCK => return Err(read_note(db, identity)),
            Err(e) => {
                return Err(LockError::Io {
                    path: db.to_path_buf(),
                    message: e.to_string(),
                });
            }
        }
        let path = lock_path(db);
        let taken = open_note(&path).and_then(|note| {
            let lock = StationLock {
                _db: file,
                note,
                identity,
                holder,
                path,
            };
            lock.write_note(None)?;
            Ok(lock)
        });
        if taken.is_err() && made {
            // A refused start leaves no new, empty database behind (it is locked: no
            // one else uses it).
            let _ = std::fs::remove_file(db);
        }
        taken
    }

    /// Where locks are not `flock`'s, none is taken.
    #[cfg(not(target_os = "linux"))]
    pub fn take(db: &Path, holder: Holder) -> Result<StationLock, LockError> {
        Ok(StationLock {
            holder,
            path: lock_path(db),
        })
    }

    #[cfg(target_os = "linux")]
    fn write_note(&self, addr: Option<SocketAddr>) -> Result<(), LockError> {
        use std::io::{Seek, Write};
        let io = |e: std::io::Error| LockError::Io {
            path: self.path.clone(),
            message: e.to_string(),
        };
        let what = match self.holder {
            Holder::Station => "station",
            Holder::Import => "import",
        };
        let mut line = format!(
            "{} {}:{} {what}",
            std::process::id(),
            self.identity.0,
            self.identity.1
        );
        if let Some(a) = addr {
            line.push_str(&format!(" {a}"));
        }
        let mut f = &self.note;
        f.set_len(0).map_err(io)?;
        f.seek(std::io::SeekFrom::Start(0)).map_err(io)?;
        writeln!(f, "{line}").map_err(io)
    }

    /// Writes the holder's address into the note once its socket is bound (the port
    /// chosen when 0 was asked).
    #[cfg(target_os = "linux")]
    pub fn name(&self, addr: SocketAddr) -> Result<(), LockError> {
        self.write_note(Some(addr))
    }

    #[cfg(not(target_os = "linux"))]
    pub fn name(&self, _addr: SocketAddr) -> Result<(), LockError> {
        Ok(())
    }

    /// The note's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// The note is emptied before the lock goes, so that it never names a holder that ended
/// (or never listened: a start that failed to bind).
#[cfg(target_os = "linux")]
impl Drop for StationLock {
    fn drop(&mut self) {
        let _ = self.note.set_len(0);
    }
}
