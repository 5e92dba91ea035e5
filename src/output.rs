//! Writing output files safely: to a temporary name beside the target, then renamed into
//! place, so a failed command never leaves a half-written file behind; temporary files of
//! killed runs are removed by the next run that writes into their folder. And the one check
//! of names (sentence ids) that become file names.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// The temporary name used while `path` is being written. The first call for a folder in
/// a process also removes the temporaries killed runs left there
/// ([`remove_stale_temporaries`]).
pub fn temp_path(path: &Path) -> PathBuf {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    clean_once(dir);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.part{}", std::process::id()))
}

/// The process id a temporary file name `.NAME.partPID` was made by, if it is one.
fn temp_owner(file_name: &str) -> Option<u32> {
    let rest = file_name.strip_prefix('.')?;
    let (_, pid) = rest.rsplit_once(".part")?;
    // ffmpeg's temporaries carry the extension again: `.NAME.EXT.partPID.EXT(.wav)`.
    let pid = pid.split_once('.').map_or(pid, |(p, _)| p);
    if pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` is still running (`/proc/PID` exists). Where there is no `/proc`,
/// every process counts as running, so nothing is removed.
fn process_alive(pid: u32) -> bool {
    let proc_root = Path::new("/proc");
    if !proc_root.join("self").exists() {
        return true;
    }
    proc_root.join(pid.to_string()).exists()
}

/// Removes the temporary files and folders (`.NAME.partPID`) of processes that no longer run
/// from `dir`; returns what it removed. Every atomic write calls it once per folder and
/// process, so a killed run's leftovers go the next time anything is written beside them.
pub fn remove_stale_temporaries(dir: &Path) -> Vec<PathBuf> {
    let me = std::process::id();
    remove_temporaries(dir, |pid| pid != me && !process_alive(pid))
}

/// The temporaries (`.NAME.partPID`) in `dir` made by a process whose id `owner` holds for.
fn temporaries(dir: &Path, owner: impl Fn(u32) -> bool) -> impl Iterator<Item = std::fs::DirEntry> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter(move |e| {
            e.file_name()
                .to_str()
                .and_then(temp_owner)
                .is_some_and(&owner)
        })
}

/// Removes the temporaries in `dir` of processes `owner` holds for (a file of write_atomic,
/// or a folder of media::write_frame_folder); returns what it removed.
fn remove_temporaries(dir: &Path, owner: impl Fn(u32) -> bool) -> Vec<PathBuf> {
    let mut removed = Vec::new();
    for e in temporaries(dir, owner) {
        let p = e.path();
        let gone = match e.file_type() {
            Ok(t) if t.is_file() => std::fs::remove_file(&p).is_ok(),
            Ok(t) if t.is_dir() => std::fs::remove_dir_all(&p).is_ok(),
            _ => false,
        };
        if gone {
            removed.push(p);
        }
    }
    removed
}

/// The set of folders this process has written temporaries into (each cleaned of stale ones
/// on the first write there).
fn cleaned_dirs() -> &'static std::sync::Mutex<Option<std::collections::HashSet<PathBuf>>> {
    static CLEANED: std::sync::Mutex<Option<std::collections::HashSet<PathBuf>>> =
        std::sync::Mutex::new(None);
    &CLEANED
}

/// Cleans `dir` of stale temporaries the first time this process writes into it.
fn clean_once(dir: &Path) {
    let key = dir.to_path_buf();
    {
        let mut g = cleaned_dirs().lock().unwrap_or_else(|e| e.into_inner());
        if !g.get_or_insert_with(Default::default).insert(key) {
            return;
        }
    }
    remove_stale_temporaries(dir);
}

/// The folders this process has written temporaries into, as a list.
fn written_dirs() -> Vec<PathBuf> {
    let g = cleaned_dirs().lock().unwrap_or_else(|e| e.into_inner());
    g.iter().flatten().cloned().collect()
}

/// Removes this process's own temporaries (`.NAME.partPID…`) from every folder it has
/// written into: what an interrupted run would otherwise leave for the next one to clean.
pub fn remove_own_temporaries() -> Vec<PathBuf> {
    let me = std::process::id();
    written_dirs()
        .iter()
        .flat_map(|dir| remove_temporaries(dir, |pid| pid == me))
        .collect()
}

/// Makes an interrupt (SIGINT: Ctrl-C; SIGTERM; SIGHUP: the terminal closed) remove this
/// process's temporaries before it dies of the signal, so a stopped run leaves nothing
/// behind, not even hidden files. The handler only writes the signal's number to a pipe
/// (what a signal handler may safely do); a thread waiting on it does the removing, then
/// dies of the same signal, so the exit status still tells it. Unix only; elsewhere the next
/// run that writes beside them removes them ([`remove_stale_temporaries`]).
pub fn clean_up_when_interrupted() {
    #[cfg(unix)]
    unix_interrupt::install();
}

/// Set when an interrupt arrives: writers stop making files, which the cleaner removes.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether this process has been interrupted ([`clean_up_when_interrupted`]): a writer
/// should stop, and an error that follows is the interrupt's, not one to report.
pub fn interrupted() -> bool {
    INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst)
}

/// Stops writers, then removes this process's temporaries until none is left (a writer
/// finishing its file as the first pass ran leaves one for the next), for at most a second.
fn stop_and_clean() {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
    for _ in 0..50 {
        if remove_own_temporaries().is_empty() && !own_temporaries_left() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Whether any temporary of this process is still in a folder it has written into.
fn own_temporaries_left() -> bool {
    let me = std::process::id();
    written_dirs()
        .iter()
        .any(|dir| temporaries(dir, |pid| pid == me).next().is_some())
}

#[cfg(unix)]
mod unix_interrupt {
    use std::sync::atomic::{AtomicI32, Ordering};

    /// The pipe's write end, for the handler.
    static PIPE: AtomicI32 = AtomicI32::new(-1);
    const SIGNALS: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

    extern "C" fn on_signal(signal: libc::c_int) {
        let fd = PIPE.load(Ordering::Relaxed);
        if fd >= 0 {
            let byte = signal as u8;
            // SAFETY: write(2) is async-signal-safe; the byte outlives the call.
            unsafe { libc::write(fd, (&byte as *const u8).cast(), 1) };
        }
    }

    pub fn install() {
        let mut fds = [-1 as libc::c_int; 2];
        // SAFETY: fds has room for the two descriptors pipe2(2) writes; close-on-exec, so
        // ffmpeg and the other programs run do not inherit them.
        if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
            return;
        }
        if PIPE
            .compare_exchange(-1, fds[1], Ordering::SeqCst, Ordering::SeqCst)
            .is_err()
        {
            // Installed already.
            // SAFETY: both descriptors are ours and unused.
            unsafe {
                libc::close(fds[0]);
                libc::close(fds[1]);
            }
            return;
        }
        let read_end = fds[0];
        let spawned = std::thread::Builder::new()
            .name("interrupt".into())
            .spawn(move || loop {
                let mut byte = 0u8;
                // SAFETY: reads one byte into `byte` from our own pipe.
                let n = unsafe { libc::read(read_end, (&mut byte as *mut u8).cast(), 1) };
                if n == 1 {
                    super::stop_and_clean();
                    let signal = byte as libc::c_int;
                    // SAFETY: back to the default action, then the signal again: the process
                    // ends as it would have without the handler.
                    unsafe {
                        libc::signal(signal, libc::SIG_DFL);
                        libc::raise(signal);
                    }
                    std::process::exit(128 + signal);
                }
                if n == 0
                    || std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted
                {
                    return;
                }
            });
        if spawned.is_err() {
            return;
        }
        let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
        for s in SIGNALS {
            // SAFETY: on_signal only loads an atomic and calls write(2). A signal the parent
            // ignores (a background job's SIGINT, nohup's SIGHUP) stays ignored.
            unsafe {
                if libc::signal(s, handler) == libc::SIG_IGN {
                    libc::signal(s, libc::SIG_IGN);
                }
            }
        }
    }
}

/// A lock on a folder, held while a process rewrites a file there that others may rewrite
/// at the same time (a corpus's `corpus.json`, by concurrent `--append` runs): an exclusive
/// advisory lock (`flock`) on the file `.NAME.lock`, which holds the holder's process id for
/// messages. The system lets go of it when its process ends however it ends, so a killed
/// run's lock file is simply taken by the next; the file is removed when the lock is dropped.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
    // Unlocked when dropped, after `drop` has removed the path.
    _file: File,
}

impl FolderLock {
    /// Takes the lock `.NAME.lock` in `dir`, waiting up to `wait` for another process (or
    /// thread) holding it to let go; after that, an error naming the lock file and its holder.
    pub fn acquire(dir: &Path, name: &str, wait: std::time::Duration) -> io::Result<FolderLock> {
        let path = dir.join(format!(".{name}.lock"));
        let deadline = std::time::Instant::now() + wait;
        loop {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)?;
            match file.try_lock() {
                Ok(()) => {
                    // A holder letting go removes the path before it unlocks; a lock taken on
                    // that removed file guards nothing, so open the path again.
                    if !same_file(&file, &path) {
                        continue;
                    }
                    file.set_len(0)?;
                    write!(file, "{}", std::process::id())?;
                    return Ok(FolderLock { path, _file: file });
                }
                Err(std::fs::TryLockError::WouldBlock) => {
                    if std::time::Instant::now() >= deadline {
                        let holder = std::fs::read_to_string(&path).unwrap_or_default();
                        let who = match holder.trim() {
                            "" => "another process".to_string(),
                            pid => format!("process {pid}"),
                        };
                        return Err(io::Error::new(
                            io::ErrorKind::WouldBlock,
                            format!(
                                "{} is still held by {who}, which is writing there too (waited {:.0} s)",
                                path.display(),
                                wait.as_secs_f64()
                            ),
                        ));
                    }
                    std::thread::sleep(std::time::Duration::from_millis(50));
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(e),
            }
        }
    }
}

/// Whether the open `file` is the file `path` names now.
#[cfg(unix)]
fn same_file(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_file: &File, path: &Path) -> bool {
    path.exists()
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still locked: whoever opens the path next makes a new file.
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Creates folder `dir` and its parents; where one of them is a file, the error says which
/// (the system's own, "File exists", names neither).
pub fn create_folder(dir: &Path) -> io::Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        let file = dir
            .ancestors()
            .find(|a| !a.as_os_str().is_empty() && a.exists() && !a.is_dir());
        match file {
            Some(f) if f == dir => {
                io::Error::new(e.kind(), format!("{} is a file, not a folder", f.display()))
            }
            Some(f) => io::Error::new(
                e.kind(),
                format!(
                    "{} is a file, not a folder, so {} cannot be made",
                    f.display(),
                    dir.display()
                ),
            ),
            None => e,
        }
    })
}

/// Writes `path` through `write`, atomically: on any error the target is untouched and the
/// temporary file removed. The first write into a folder also removes the temporaries that
/// killed runs left there ([`remove_stale_temporaries`]).
pub fn write_atomic<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() {
            create_folder(dir)?;
        }
    }
    let tmp = temp_path(path);
    let result = (|| {
        let mut w = BufWriter::new(File::create(&tmp)?);
        write(&mut w)?;
        w.flush()?;
        w.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// The longest sentence id (in bytes) that may become a file name.
pub const MAX_NAME_BYTES: usize = 128;

/// A name that cannot safely become a file name inside an output folder.
#[derive(Debug, thiserror::Error)]
#[error("{name:?} is not a safe name: {why} (use letters, digits, `_`, `-`, `+` and `.`, not first, at most {MAX_NAME_BYTES} bytes)")]
pub struct UnsafeName {
    /// The name as given.
    pub name: String,
    /// What is wrong with it, in words.
    pub why: &'static str,
}

/// Checks that `name` (a sentence id) is safe as one file or folder name inside an output
/// folder: non-empty, at most [`MAX_NAME_BYTES`], only letters, digits, `_`, `-`, `+` and `.`,
/// not starting with `.` or `-`. So no `/`, `\`, `..`, drive letters, control characters or
/// hidden files. Every place a sentence id becomes a file name checks it with this.
pub fn check_safe_name(name: &str) -> Result<(), UnsafeName> {
    let why = if name.is_empty() {
        Some("it is empty")
    } else if name.len() > MAX_NAME_BYTES {
        Some("it is too long")
    } else if name.starts_with('.') {
        Some("it starts with `.`")
    } else if name.starts_with('-') {
        Some("it starts with `-`")
    } else if name.contains(['/', '\\']) {
        Some("it holds a path separator")
    } else if !name
        .chars()
        .all(|c| c.is_alphanumeric() || matches!(c, '_' | '-' | '+' | '.'))
    {
        Some("it holds a character other than a letter, digit, `_`, `-`, `+` or `.`")
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(why) => Err(UnsafeName {
            name: name.to_string(),
            why,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_folder_lock_makes_others_wait_and_a_left_lock_file_is_taken() {
        use std::time::Duration;
        let dir = std::env::temp_dir().join(format!("mp-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let lock = dir.join(".c.lock");
        let held = FolderLock::acquire(&dir, "c", Duration::ZERO).unwrap();
        assert_eq!(
            std::fs::read_to_string(&lock).unwrap(),
            std::process::id().to_string()
        );
        // Held: a second taker gives up after its wait, naming the file and the holder.
        let e = FolderLock::acquire(&dir, "c", Duration::from_millis(120)).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains(".c.lock") && m.contains(&std::process::id().to_string()),
            "{m}"
        );
        // Threads waiting for it get it in turn once it is let go.
        let waiters: Vec<_> = (0..3)
            .map(|_| {
                let d = dir.clone();
                std::thread::spawn(move || {
                    FolderLock::acquire(&d, "c", Duration::from_secs(20)).map(|l| {
                        std::thread::sleep(Duration::from_millis(20));
                        drop(l)
                    })
                })
            })
            .collect();
        std::thread::sleep(Duration::from_millis(150));
        drop(held);
        for w in waiters {
            w.join().unwrap().unwrap();
        }
        assert!(!lock.exists());
        // A lock file left by a killed run (no process holds its lock) is taken at once,
        // whatever it says; an empty one too.
        for left in ["4000000000", ""] {
            std::fs::write(&lock, left).unwrap();
            drop(FolderLock::acquire(&dir, "c", Duration::ZERO).unwrap());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_leaves_no_file() {
        let dir = std::env::temp_dir().join(format!("mp-atomic-{}", std::process::id()));
        let target = dir.join("out.bin");
        let r = write_atomic(&target, |w| {
            w.write_all(b"half")?;
            Err(io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert!(!target.exists());
        assert!(!temp_path(&target).exists());
        write_bytes_atomic(&target, b"whole").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn names_that_climb_or_hide_are_not_safe() {
        for bad in [
            "",
            "../escaped",
            "a/b",
            "a\\b",
            "..",
            ".hidden",
            "-rf",
            "a b",
            "x\n",
        ] {
            assert!(check_safe_name(bad).is_err(), "{bad:?}");
        }
        for good in ["s001", "take_2", "bbaf2n", "a.b-c+d", "été"] {
            assert!(check_safe_name(good).is_ok(), "{good:?}");
        }
    }

    #[test]
    fn temporaries_of_dead_processes_are_removed_and_live_ones_kept() {
        let dir = std::env::temp_dir().join(format!("mp-stale-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // A pid above the kernel's pid_max (2^22) never runs.
        let dead = dir.join(".out.csv.part4194999");
        let mine = dir.join(format!(".out.csv.part{}", std::process::id()));
        let other = dir.join(".out.csv.partial");
        let frames = dir.join(".frames.part4194998");
        let encoded = dir.join(".v.mp4.part4194997.mp4");
        for p in [&dead, &mine, &other, &encoded] {
            std::fs::write(p, b"half").unwrap();
        }
        std::fs::create_dir_all(&frames).unwrap();
        std::fs::write(frames.join("frame_00000.png"), b"half").unwrap();
        let mut removed = remove_stale_temporaries(&dir);
        removed.sort();
        assert_eq!(removed, vec![frames.clone(), dead.clone(), encoded.clone()]);
        assert!(!dead.exists() && !frames.exists() && mine.exists() && other.exists());
        // write_atomic cleans a folder the first time it writes there.
        std::fs::write(&dead, b"half").unwrap();
        std::fs::remove_file(&mine).unwrap();
        write_bytes_atomic(&dir.join("out.csv"), b"whole").unwrap();
        assert!(!dead.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
