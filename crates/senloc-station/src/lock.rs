//! One station per database: an advisory lock (`flock`, exclusive, not waiting) on a
//! sidecar file beside the database, `<db>.station-lock`, which holds the pid and the
//! address of the station that holds it. Two stations on one file would each keep their
//! own memory of it, so that a report posted to one never reached the other's estimates.
//!
//! The kernel releases the lock when the station's process ends however it ends (a
//! SIGKILL too), so a lock file left behind never blocks a start; its text only names
//! the holder for the refusal. `export` and `backup` do not take it: they read the
//! database through SQLite's own locking, beside a running station.
//!
//! The file is the station's own: it is opened, never created over, and refused when it is
//! a symbolic link or anything but a plain file (a device, a FIFO), so that a link planted
//! there cannot make the station write elsewhere.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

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
        /// The holder's pid, as its lock file says (`?` if unreadable).
        pid: String,
        /// The holder's address, as its lock file says.
        addr: String,
    },
    /// The lock file is not a plain file of its own.
    #[error(
        "{}: the station's lock file is {what}: remove it (the station makes its own)",
        path.display()
    )]
    NotAFile { path: PathBuf, what: &'static str },
    #[error("{}: {message}", path.display())]
    Io { path: PathBuf, message: String },
}

/// The sidecar lock file of a database.
pub fn lock_path(db: &Path) -> PathBuf {
    let mut s = db.as_os_str().to_os_string();
    s.push(".station-lock");
    PathBuf::from(s)
}

/// A held lock; dropping it releases it.
#[derive(Debug)]
pub struct StationLock {
    #[cfg(target_os = "linux")]
    file: std::fs::File,
    path: PathBuf,
}

impl StationLock {
    /// Takes the lock of `db` for a station listening on `addr`, or says who holds it.
    #[cfg(target_os = "linux")]
    pub fn take(db: &Path, addr: SocketAddr) -> Result<StationLock, LockError> {
        use rustix::fs::{FileType, FlockOperation, Mode, OFlags};
        let path = lock_path(db);
        let io = |e: std::io::Error| LockError::Io {
            path: path.clone(),
            message: e.to_string(),
        };
        // NOFOLLOW: a link is refused (ELOOP) rather than followed; NONBLOCK: a FIFO
        // planted there does not hang the open; no TRUNC: an open never destroys a file.
        let fd = rustix::fs::open(
            &path,
            OFlags::RDWR | OFlags::CREATE | OFlags::NOFOLLOW | OFlags::NONBLOCK | OFlags::CLOEXEC,
            Mode::from_raw_mode(0o644),
        )
        .map_err(|e| {
            if e == rustix::io::Errno::LOOP {
                LockError::NotAFile {
                    path: path.clone(),
                    what: "a symbolic link",
                }
            } else if e == rustix::io::Errno::ISDIR {
                LockError::NotAFile {
                    path: path.clone(),
                    what: "a folder",
                }
            } else {
                io(e.into())
            }
        })?;
        let st = rustix::fs::fstat(&fd).map_err(|e| io(e.into()))?;
        let kind = FileType::from_raw_mode(st.st_mode);
        if kind != FileType::RegularFile {
            return Err(LockError::NotAFile {
                path: path.clone(),
                what: match kind {
                    FileType::Directory => "a folder",
                    FileType::Fifo => "a FIFO",
                    FileType::CharacterDevice | FileType::BlockDevice => "a device",
                    FileType::Socket => "a socket",
                    _ => "not a plain file",
                },
            });
        }
        let mut file = std::fs::File::from(fd);
        match rustix::fs::flock(&file, FlockOperation::NonBlockingLockExclusive) {
            Ok(()) => {}
            Err(e) if e == rustix::io::Errno::WOULDBLOCK => {
                let mut text = String::new();
                let _ = std::io::Read::read_to_string(&mut file, &mut text);
                let mut words = text.split_whitespace();
                return Err(LockError::Held {
                    db: db.to_path_buf(),
                    pid: words.next().unwrap_or("?").to_string(),
                    addr: words.next().unwrap_or("?").to_string(),
                });
            }
            Err(e) => return Err(io(e.into())),
        }
        let lock = StationLock { file, path };
        lock.name(addr)?;
        Ok(lock)
    }

    /// Where locks are not `flock`'s, none is taken.
    #[cfg(not(target_os = "linux"))]
    pub fn take(db: &Path, _addr: SocketAddr) -> Result<StationLock, LockError> {
        Ok(StationLock {
            path: lock_path(db),
        })
    }

    /// Writes the holder's pid and address into the file (the address once the socket is
    /// bound: the port chosen when 0 was asked).
    #[cfg(target_os = "linux")]
    pub fn name(&self, addr: SocketAddr) -> Result<(), LockError> {
        use std::io::{Seek, Write};
        let io = |e: std::io::Error| LockError::Io {
            path: self.path.clone(),
            message: e.to_string(),
        };
        let mut f = &self.file;
        f.set_len(0).map_err(io)?;
        f.seek(std::io::SeekFrom::Start(0)).map_err(io)?;
        writeln!(f, "{} {addr}", std::process::id()).map_err(io)
    }

    #[cfg(not(target_os = "linux"))]
    pub fn name(&self, _addr: SocketAddr) -> Result<(), LockError> {
        Ok(())
    }

    /// The lock file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
