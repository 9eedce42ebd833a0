//! The one output rule on every kind of path: a regular file replaced atomically, a symbolic
//! link followed (the link kept, its target replaced), a FIFO and a device node written in
//! place and never replaced, a folder or a loop of links refused. The device nodes are made
//! by the test (root only: CI runs as root), private to its temporary folder.

use std::io::Read;
use std::os::unix::fs::FileTypeExt;
use std::path::Path;

use senloc_io::files::{Destination, check_outputs, destination, write_atomic, write_with};

fn kind(p: &Path) -> &'static str {
    let t = std::fs::symlink_metadata(p).unwrap().file_type();
    if t.is_symlink() {
        "symlink"
    } else if t.is_file() {
        "file"
    } else if t.is_fifo() {
        "fifo"
    } else if t.is_char_device() {
        "char device"
    } else {
        "other"
    }
}

/// Whether this process runs as root: a file it makes is owned by uid 0.
fn is_root(dir: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    let probe = dir.join(".owner");
    std::fs::write(&probe, "").unwrap();
    let root = std::fs::metadata(&probe).unwrap().uid() == 0;
    std::fs::remove_file(probe).unwrap();
    root
}

/// A character device node at `path` with the given numbers (1,3 is null, 1,7 full).
fn mknod(path: &Path, major: u32, minor: u32) -> bool {
    std::process::Command::new("mknod")
        .arg(path)
        .arg("c")
        .arg(major.to_string())
        .arg(minor.to_string())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn a_symlink_is_followed_its_target_replaced_and_the_link_kept() {
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("real.json");
    std::fs::write(&target, "old").unwrap();
    // A relative link, through a second link: the whole chain is followed.
    let sub = d.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    let first = sub.join("first.json");
    std::os::unix::fs::symlink("../real.json", &first).unwrap();
    let link = d.path().join("link.json");
    std::os::unix::fs::symlink("sub/first.json", &link).unwrap();
    assert_eq!(
        destination(&link).unwrap(),
        Destination::Replace(sub.join("../real.json"))
    );
    write_atomic(&link, b"new").unwrap();
    assert_eq!(kind(&link), "symlink");
    assert_eq!(kind(&first), "symlink");
    assert_eq!(kind(&target), "file");
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
    // No temporary left beside the target or the links.
    let names = |p: &Path| {
        std::fs::read_dir(p)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|n| n.starts_with(".senloc-"))
            .count()
    };
    assert_eq!(names(d.path()) + names(&sub), 0);
}

#[test]
fn a_dangling_symlink_gets_its_target_made() {
    let d = tempfile::tempdir().unwrap();
    let link = d.path().join("link.json");
    std::os::unix::fs::symlink("made.json", &link).unwrap();
    write_atomic(&link, b"x").unwrap();
    assert_eq!(kind(&link), "symlink");
    assert_eq!(
        std::fs::read_to_string(d.path().join("made.json")).unwrap(),
        "x"
    );
}

#[test]
fn a_loop_of_links_and_a_folder_are_refused_and_nothing_is_made() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a");
    let b = d.path().join("b");
    std::os::unix::fs::symlink("b", &a).unwrap();
    std::os::unix::fs::symlink("a", &b).unwrap();
    let e = write_atomic(&a, b"x").unwrap_err();
    assert!(e.to_string().contains("symbolic links"), "{e}");
    let e = write_atomic(d.path(), b"x").unwrap_err();
    assert!(e.to_string().contains("is a folder"), "{e}");
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 2);
}

#[test]
fn a_fifo_is_written_in_place_and_stays_a_fifo() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(
        made.is_ok_and(|s| s.success()),
        "mkfifo is part of coreutils"
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut got = String::new();
            std::fs::File::open(&fifo)
                .unwrap()
                .read_to_string(&mut got)
                .unwrap();
            got
        })
    };
    // Streamed in pieces, as the long outputs are.
    write_with(&fifo, |w| {
        for i in 0..1000 {
            writeln!(w, "line {i}")?;
        }
        Ok(())
    })
    .unwrap();
    let got = reader.join().unwrap();
    assert_eq!(got.lines().count(), 1000);
    assert!(got.ends_with("line 999\n"));
    assert_eq!(kind(&fifo), "fifo");
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
}

#[test]
fn a_device_node_is_written_in_place_never_replaced() {
    let d = tempfile::tempdir().unwrap();
    if !is_root(d.path()) {
        eprintln!("not root: the private device nodes cannot be made here (CI runs as root)");
        return;
    }
    let null = d.path().join("null");
    let full = d.path().join("full");
    assert!(mknod(&null, 1, 3) && mknod(&full, 1, 7), "mknod as root");
    assert!(matches!(
        destination(&null).unwrap(),
        Destination::InPlace { append: false, .. }
    ));
    write_atomic(&null, b"{\"a\": 1}\n").unwrap();
    assert_eq!(kind(&null), "char device");
    // Through a link too.
    let link = d.path().join("out.json");
    std::os::unix::fs::symlink(&null, &link).unwrap();
    write_atomic(&link, b"x").unwrap();
    assert_eq!(kind(&link), "symlink");
    assert_eq!(kind(&null), "char device");
    // A device that refuses the bytes is an error, and the node stays.
    let e = write_atomic(&full, &[b'x'; 100_000]).unwrap_err();
    assert_eq!(e.raw_os_error(), Some(28), "ENOSPC: {e}");
    assert_eq!(kind(&full), "char device");
    // Only the nodes and the link: no temporary file was made.
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 3);
    // Two outputs of one run may share a character device (`--output /dev/null
    // --residuals /dev/null`), never a file.
    assert!(check_outputs(&[], &[("--output", &null), ("--residuals", &link)]).is_ok());
    let file = d.path().join("r.csv");
    std::fs::write(&file, "x").unwrap();
    assert!(check_outputs(&[], &[("--output", &file), ("--residuals", &file)]).is_err());
    // A device as an input is still not an output.
    assert!(check_outputs(&[("--reports", &null)], &[("--output", &link)]).is_err());
}

#[test]
fn the_standard_streams_are_written_through_their_handles() {
    // /dev/stdout and /proc/self/fd/N name what the process holds open: replacing a file
    // behind one would leave the holder writing to a deleted file, and reopening it would
    // write at another offset than the caller's (`>> log`).
    use senloc_io::files::Stream;
    for (p, want) in [
        ("/dev/stdout", Stream::Stdout),
        ("/dev/fd/1", Stream::Stdout),
        ("/proc/self/fd/1", Stream::Stdout),
        ("/dev/stderr", Stream::Stderr),
        ("/proc/self/fd/2", Stream::Stderr),
    ] {
        assert_eq!(
            destination(Path::new(p)).unwrap(),
            Destination::Inherited(want),
            "{p}"
        );
    }
    // Through a link of the user's too.
    let d = tempfile::tempdir().unwrap();
    let link = d.path().join("out.json");
    std::os::unix::fs::symlink("/dev/stdout", &link).unwrap();
    assert_eq!(
        destination(&link).unwrap(),
        Destination::Inherited(Stream::Stdout)
    );
}

#[test]
fn two_outputs_through_a_dangling_link_are_one_file() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a.json");
    let link = d.path().join("al.json");
    std::os::unix::fs::symlink("a.json", &link).unwrap();
    let e = check_outputs(&[], &[("--output", &a), ("--residuals", &link)]).unwrap_err();
    assert!(e.contains("each output needs its own file"), "{e}");
    // And an input reached through a dangling link's folder chain is still no output.
    let sub = d.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    std::os::unix::fs::symlink("../a.json", sub.join("b.json")).unwrap();
    assert!(check_outputs(&[], &[("--output", &a), ("--plot", &sub.join("b.json"))]).is_err());
}

#[test]
fn an_output_that_cannot_be_written_is_refused_before_anything() {
    use senloc_io::files::unwritable;
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("afile");
    std::fs::write(&file, "x").unwrap();
    let loop_a = d.path().join("la");
    std::os::unix::fs::symlink("lb", &loop_a).unwrap();
    std::os::unix::fs::symlink("la", d.path().join("lb")).unwrap();
    let trailing = format!("{}/out.json/", d.path().display());
    for (p, says) in [
        (file.join("sub/out.json"), "not a folder"),
        (file.join("out.json"), "not a folder"),
        (loop_a, "symbolic links"),
        (Path::new(&trailing).to_path_buf(), "names a folder"),
    ] {
        let why = unwritable(&p).unwrap_or_else(|| panic!("{} taken", p.display()));
        assert!(why.contains(says), "{}: {why}", p.display());
        let e = check_outputs(&[], &[("--output", &p)]).unwrap_err();
        assert!(e.starts_with("--output "), "{e}");
    }
    assert_eq!(unwritable(&d.path().join("new.json")), None);
    // A folder not made yet is the business of the commands that make it.
    let later = d.path().join("nodir/out.json");
    assert_eq!(unwritable(&later), None);
    let why = senloc_io::files::folder_missing(&later).unwrap();
    assert!(why.contains("does not exist"), "{why}");
    assert_eq!(senloc_io::files::folder_missing(&file), None);
    let why = senloc_io::files::folder_missing(d.path()).unwrap();
    assert!(why.contains("is a folder"), "{why}");
    // A folder is an output folder to check_outputs, which the command makes or fills.
    assert!(check_outputs(&[], &[("--plot", d.path())]).is_ok());
    assert_eq!(unwritable(&file), None);
}

#[test]
fn an_output_linked_to_an_input_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("reports.csv");
    std::fs::write(&input, "sensor,time,bearing\n").unwrap();
    let link = d.path().join("out.json");
    std::os::unix::fs::symlink("reports.csv", &link).unwrap();
    let e = check_outputs(&[("--reports", &input)], &[("--output", &link)]).unwrap_err();
    assert!(e.contains("never writes over an input"), "{e}");
}
