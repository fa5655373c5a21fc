//! One process per output folder and shard: the lock file `<dir>/.lock-<shard tag>`.
//!
//! The lock is a small JSON file (host, pid, the process's start time, when it was taken),
//! made whole under a unique temporary name and then hard-linked to the lock's name. A hard
//! link fails when the name exists, atomically, also on NFS (where `O_EXCL` and `flock` have
//! not always been reliable), so of two processes exactly one gets the lock. While it is held,
//! a thread touches the file's modification time every [`HEARTBEAT`]; it is removed when the
//! holder ends.
//!
//! A lock is stale, and is taken over, when its holder is on this host and its process is
//! gone (no process of that pid, or one that started at another second: the process table
//! as `sysinfo` reads it, on Linux and macOS), or when
//! its heartbeat is older than the timeout ([`DEFAULT_TIMEOUT`], or
//! `FLOCKSWEEP_LOCK_TIMEOUT` seconds). Across hosts this assumes that the clocks agree to well
//! within the timeout (NTP) and that the file system updates modification times (NFS, Lustre
//! and GPFS do). A takeover renames the stale file to a unique name first, so of two
//! processes taking over at once only one succeeds; the other is refused as if the lock were
//! live.

use std::fmt;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::exec::events::RunnerEvent;

/// How often a holder refreshes its lock.
pub const HEARTBEAT: Duration = Duration::from_secs(10);

/// A lock whose heartbeat is older than this is stale, whichever host holds it.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(120);

/// What a lock file says about its holder.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    /// Host name.
    pub host: String,
    /// Process id on that host.
    pub pid: u32,
    /// The process's start time in seconds since the Unix epoch, telling a reused pid apart;
    /// absent where unknown. (The release before issue 26 wrote `start_ticks`, clock ticks
    /// since boot, instead: its locks have no `start_time`, so only their pid is checked, and
    /// it reads this release's locks the same way.)
    #[serde(default)]
    pub start_time: Option<u64>,
    /// When the lock was taken (RFC 3339).
    pub since: String,
    /// What holds it: `sweep` or `merge`.
    pub what: String,
}

/// Who holds a lock that another process asked for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Held {
    /// The output folder.
    pub dir: PathBuf,
    /// The lock file.
    pub path: PathBuf,
    /// ` (shard i/n)` or empty.
    pub shard: String,
    /// The holder.
    pub holder: Holder,
}

impl fmt::Display for Held {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let h = &self.holder;
        write!(
            f,
            "{}: another flocksweep {} is running on this folder{} (host {}, pid {}, since {}; lock file {}); wait for it to end or stop it",
            self.dir.display(),
            h.what,
            self.shard,
            h.host,
            h.pid,
            h.since,
            self.path.display()
        )
    }
}

/// A lock that cannot be taken.
#[derive(Debug, Error)]
pub enum LockError {
    /// Another live process holds it.
    #[error("{0}")]
    Held(Box<Held>),
    /// The lock file cannot be written or read.
    #[error("{path}: cannot take the folder lock: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
}

/// A held lock; dropping it stops the heartbeat and removes the file.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
    holder: Holder,
    stop: Arc<(Mutex<bool>, std::sync::Condvar)>,
    heartbeat: Option<std::thread::JoinHandle<()>>,
    /// Set when a stale lock was taken over: who held it.
    pub took_over: Option<Holder>,
}

impl FolderLock {
    /// Tells `on_event` whose stale lock was taken over, if one was.
    pub fn report_takeover(&self, on_event: &(dyn Fn(RunnerEvent) + Sync)) {
        if let Some(h) = &self.took_over {
            on_event(RunnerEvent::StaleLock {
                path: self.path().to_path_buf(),
                holder: format!("host {}, pid {}, since {}", h.host, h.pid, h.since),
            });
        }
    }
}

/// The lock file of `dir` for `tag` (a shard tag such as `1of1`, or `merge`).
pub fn lock_path(dir: &Path, tag: &str) -> PathBuf {
    dir.join(format!(".lock-{tag}"))
}

/// The start time of process `pid` in seconds since the Unix epoch, or None when no such
/// process runs (or the process table cannot be read on this system).
fn start_time(pid: u32) -> Option<u64> {
    use sysinfo::{Pid, ProcessRefreshKind, ProcessesToUpdate, System};
    let pid = Pid::from_u32(pid);
    let mut system = System::new();
    system.refresh_processes_specifics(
        ProcessesToUpdate::Some(&[pid]),
        false,
        ProcessRefreshKind::nothing(),
    );
    system.process(pid).map(|p| p.start_time())
}

fn host() -> String {
    gethostname::gethostname().to_string_lossy().into_owned()
}

/// The lock timeout: `FLOCKSWEEP_LOCK_TIMEOUT` seconds, else [`DEFAULT_TIMEOUT`].
pub fn timeout() -> Duration {
    std::env::var("FLOCKSWEEP_LOCK_TIMEOUT")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .map_or(DEFAULT_TIMEOUT, Duration::from_secs_f64)
}

/// Whether the holder of a lock whose file was last touched at `touched` is alive.
fn is_live(holder: &Holder, touched: SystemTime, timeout: Duration) -> bool {
    // Same host, and a process table that shows this process (not so without /proc, or where
    // sysinfo cannot read one): the process table decides, whatever the heartbeat says.
    if holder.host == host() && start_time(std::process::id()).is_some() {
        return match start_time(holder.pid) {
            None => false,
            Some(t) => holder.start_time.is_none_or(|want| want == t),
        };
    }
    let age = SystemTime::now()
        .duration_since(touched)
        .unwrap_or(Duration::ZERO);
    age < timeout
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> LockError + '_ {
    move |source| LockError::Io {
        path: path.to_path_buf(),
        error: source,
    }
}

/// Reads a lock file: its holder (None when unreadable: a lock being written or damaged) and
/// its modification time.
fn read_lock(path: &Path) -> std::io::Result<(Option<Holder>, SystemTime)> {
    let text = std::fs::read_to_string(path)?;
    let touched = std::fs::metadata(path)?.modified()?;
    Ok((serde_json::from_str(&text).ok(), touched))
}

/// Whether the lock of `dir` for `tag` is held by a live process.
pub fn is_held(dir: &Path, tag: &str) -> bool {
    read_lock(&lock_path(dir, tag))
        .is_ok_and(|(holder, touched)| holder.is_some_and(|h| is_live(&h, touched, timeout())))
}

/// The first live holder of any lock of `dir` (any shard, or a merge), if one is running.
pub fn live_holder(dir: &Path) -> Option<(PathBuf, Holder)> {
    let entries = std::fs::read_dir(dir).ok()?;
    let mut names: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(".lock-") && !n[6..].contains('.'))
        })
        .collect();
    names.sort();
    names.into_iter().find_map(|path| {
        let (holder, touched) = read_lock(&path).ok()?;
        let holder = holder?;
        is_live(&holder, touched, timeout()).then_some((path, holder))
    })
}

impl FolderLock {
    /// Takes the lock of `dir` for `tag`, taking over a stale one. `what` (`sweep` or
    /// `merge`) and `shard` (for the message) describe the holder.
    pub fn acquire(
        dir: &Path,
        tag: &str,
        what: &str,
        shard: &str,
    ) -> Result<FolderLock, LockError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let path = lock_path(dir, tag);
        let pid = std::process::id();
        let holder = Holder {
            host: host(),
            pid,
            start_time: start_time(pid),
            since: humantime::format_rfc3339_seconds(SystemTime::now()).to_string(),
            what: what.to_string(),
        };
        let text = serde_json::to_string(&holder).expect("a holder serializes");
        let tmp = dir.join(format!(".lock-{tag}.{}.{pid}.tmp", holder.host));
        {
            let mut f = File::create(&tmp).map_err(io_err(&tmp))?;
            f.write_all(text.as_bytes()).map_err(io_err(&tmp))?;
            f.sync_all().map_err(io_err(&tmp))?;
        }
        let result = Self::link(dir, &tmp, &path, &text, shard);
        let _ = std::fs::remove_file(&tmp);
        let took_over = result?;
        let stop = Arc::new((Mutex::new(false), std::sync::Condvar::new()));
        let heartbeat = {
            let (stop, beat) = (stop.clone(), path.clone());
            std::thread::Builder::new()
                .name("flocksweep-lock".into())
                .spawn(move || {
                    let (flag, cv) = &*stop;
                    let mut done = flag.lock().expect("no panics under the lock");
                    while !*done {
                        let (d, _) = cv
                            .wait_timeout(done, HEARTBEAT)
                            .expect("no panics under the lock");
                        done = d;
                        if !*done && let Ok(f) = File::options().append(true).open(&beat) {
                            let _ = f.set_modified(SystemTime::now());
                        }
                    }
                })
                .map_err(io_err(&path))?
        };
        Ok(FolderLock {
            path,
            holder,
            stop,
            heartbeat: Some(heartbeat),
            took_over,
        })
    }

    /// Links `tmp` to `path`; on a stale lock, sets it aside and tries once more.
    fn link(
        dir: &Path,
        tmp: &Path,
        path: &Path,
        text: &str,
        shard: &str,
    ) -> Result<Option<Holder>, LockError> {
        let mut took_over = None;
        for attempt in 0..2 {
            match std::fs::hard_link(tmp, path) {
                Ok(()) => {
                    // Some NFS servers report a failed link as done: trust the content only.
                    let back = std::fs::read_to_string(path).map_err(io_err(path))?;
                    if back == text {
                        return Ok(took_over);
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(io_err(path)(e)),
            }
            let (holder, touched) = match read_lock(path) {
                Ok(h) => h,
                // Removed in between: try again.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(io_err(path)(e)),
            };
            let held = |h: &Holder| {
                LockError::Held(Box::new(Held {
                    dir: dir.to_path_buf(),
                    path: path.to_path_buf(),
                    shard: shard.to_string(),
                    holder: h.clone(),
                }))
            };
            let unknown = Holder {
                host: "unknown".into(),
                pid: 0,
                start_time: None,
                since: humantime::format_rfc3339_seconds(touched).to_string(),
                what: "process".into(),
            };
            let live = match &holder {
                Some(h) => is_live(h, touched, timeout()),
                // Unreadable: being written, or damaged; the heartbeat decides.
                None => SystemTime::now()
                    .duration_since(touched)
                    .is_ok_and(|age| age < timeout()),
            };
            let h = holder.unwrap_or(unknown);
            if live || attempt == 1 {
                return Err(held(&h));
            }
            // Stale: set it aside under a unique name; only one of several racing takers can.
            let aside = dir.join(format!(
                ".lock-stale.{}.{}.{}",
                host(),
                std::process::id(),
                path.file_name().and_then(|n| n.to_str()).unwrap_or("lock")
            ));
            match std::fs::rename(path, &aside) {
                Ok(()) => {
                    let _ = std::fs::remove_file(&aside);
                    took_over = Some(h);
                }
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io_err(path)(e)),
            }
        }
        unreachable!("the loop returns on its second attempt")
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// This process as the lock records it.
    pub fn holder(&self) -> &Holder {
        &self.holder
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        {
            let (flag, cv) = &*self.stop;
            *flag.lock().expect("no panics under the lock") = true;
            cv.notify_all();
        }
        if let Some(h) = self.heartbeat.take() {
            let _ = h.join();
        }
        // Remove only a lock that is still ours (a takeover after a long stall may have
        // replaced it).
        if let Ok((Some(h), _)) = read_lock(&self.path)
            && h == self.holder
        {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn take(dir: &Path) -> Result<FolderLock, LockError> {
        FolderLock::acquire(dir, "1of1", "sweep", "")
    }

    #[test]
    fn a_second_taker_is_refused_with_host_and_pid_and_may_take_it_once_released() {
        let dir = tempfile::tempdir().unwrap();
        let lock = take(dir.path()).unwrap();
        assert!(lock.took_over.is_none());
        let e = take(dir.path()).unwrap_err();
        let text = e.to_string();
        assert!(matches!(&e, LockError::Held(h) if h.holder.pid == std::process::id()));
        assert!(
            text.contains(&format!("pid {}", std::process::id())),
            "{text}"
        );
        assert!(text.contains(&host()), "{text}");
        // Another shard's lock is another file.
        let other = FolderLock::acquire(dir.path(), "1of2", "sweep", " (shard 1/2)").unwrap();
        drop(other);
        drop(lock);
        assert!(!lock_path(dir.path(), "1of1").exists());
        let again = take(dir.path()).unwrap();
        assert!(again.took_over.is_none());
        // No temporary file is left beside it.
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        assert_eq!(names, [".lock-1of1"]);
    }

    fn plant(dir: &Path, holder: &Holder, age: Duration) {
        let path = lock_path(dir, "1of1");
        std::fs::write(&path, serde_json::to_string(holder).unwrap()).unwrap();
        let f = File::options().append(true).open(&path).unwrap();
        f.set_modified(SystemTime::now() - age).unwrap();
    }

    #[test]
    fn a_lock_of_a_dead_process_on_this_host_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        // A pid beyond the kernel's pid_max is never alive.
        let dead = Holder {
            host: host(),
            pid: 4_194_305,
            start_time: Some(1),
            since: "2020-01-01T00:00:00Z".into(),
            what: "sweep".into(),
        };
        plant(dir.path(), &dead, Duration::ZERO);
        let lock = take(dir.path()).unwrap();
        assert_eq!(lock.took_over.as_ref(), Some(&dead));
        // Our own pid with another start time is a reused pid: dead as well.
        drop(lock);
        let reused = Holder {
            pid: std::process::id(),
            start_time: Some(start_time(std::process::id()).unwrap() + 1),
            ..dead.clone()
        };
        plant(dir.path(), &reused, Duration::ZERO);
        assert_eq!(take(dir.path()).unwrap().took_over, Some(reused));
    }

    #[test]
    fn another_hosts_lock_counts_as_live_until_its_heartbeat_is_older_than_the_timeout() {
        let dir = tempfile::tempdir().unwrap();
        let far = Holder {
            host: "some-other-node".into(),
            pid: 1,
            start_time: None,
            since: "2020-01-01T00:00:00Z".into(),
            what: "sweep".into(),
        };
        plant(dir.path(), &far, Duration::from_secs(5));
        let e = take(dir.path()).unwrap_err().to_string();
        assert!(e.contains("host some-other-node, pid 1"), "{e}");
        plant(dir.path(), &far, DEFAULT_TIMEOUT + Duration::from_secs(1));
        assert_eq!(take(dir.path()).unwrap().took_over, Some(far));
    }

    /// The start time of `pid` read from `/proc` by hand, as the lock did before `sysinfo`:
    /// field 22 of `/proc/<pid>/stat` (clock ticks since boot) over `_SC_CLK_TCK`, plus
    /// `btime` of `/proc/stat`.
    #[cfg(target_os = "linux")]
    fn proc_start_time(pid: u32) -> Option<u64> {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
        // The command name (field 2) is in parentheses and may hold spaces: count after it.
        let rest = &stat[stat.rfind(')')? + 1..];
        let ticks: u64 = rest.split_whitespace().nth(19)?.parse().ok()?;
        let btime: u64 = std::fs::read_to_string("/proc/stat")
            .ok()?
            .lines()
            .find_map(|l| l.strip_prefix("btime "))?
            .trim()
            .parse()
            .ok()?;
        // SAFETY: sysconf only reads a configuration value.
        let per_second = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as u64;
        Some(btime + ticks / per_second)
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn on_linux_pid_liveness_and_start_time_agree_with_proc() {
        // This process: alive, with the start time /proc gives.
        let me = std::process::id();
        assert!(proc_start_time(me).is_some());
        assert_eq!(start_time(me), proc_start_time(me));
        // A child that has ended and been reaped: gone from /proc, and not alive here.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        assert_eq!(proc_start_time(pid), None);
        assert_eq!(start_time(pid), None);
        let dead = Holder {
            host: host(),
            pid,
            start_time: None,
            since: "2020-01-01T00:00:00Z".into(),
            what: "sweep".into(),
        };
        assert!(!is_live(&dead, SystemTime::now(), DEFAULT_TIMEOUT));
        let alive = Holder {
            pid: me,
            start_time: proc_start_time(me),
            ..dead
        };
        assert!(is_live(&alive, SystemTime::now(), DEFAULT_TIMEOUT));
    }

    #[test]
    fn a_lock_file_of_the_release_before_sysinfo_reads_with_an_unknown_start_time() {
        // Written by the release before issue 26, whose start time was in clock ticks.
        let text = r#"{"host":"n1","pid":7,"start_ticks":123,"since":"2020-01-01T00:00:00Z","what":"sweep"}"#;
        let h: Holder = serde_json::from_str(text).unwrap();
        assert_eq!((h.pid, h.start_time), (7, None));
    }

    #[test]
    fn a_live_holder_on_this_host_wins_whatever_its_heartbeat() {
        let dir = tempfile::tempdir().unwrap();
        let lock = take(dir.path()).unwrap();
        // Age the file: the heartbeat is old, but the holder is this live process.
        let f = File::options().append(true).open(lock.path()).unwrap();
        f.set_modified(SystemTime::now() - 2 * DEFAULT_TIMEOUT)
            .unwrap();
        assert!(matches!(take(dir.path()), Err(LockError::Held(_))));
    }
}
