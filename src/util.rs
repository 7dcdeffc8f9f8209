//! Small helpers shared by the stages.

pub mod components;
pub mod names;
pub mod output;
pub mod progress;

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files and folders this process is writing now: what a signal that ends it
/// (SIGINT, SIGTERM, SIGHUP) must not leave behind ([`remove_in_flight`]).
static IN_FLIGHT: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

/// Records a temporary file or folder as being written (see [`remove_in_flight`]).
pub fn track_in_flight(path: &Path) {
    let mut set = IN_FLIGHT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    set.insert(path.to_path_buf());
}

/// The temporary file or folder is done with (renamed into place or removed).
pub fn untrack_in_flight(path: &Path) {
    let mut set = IN_FLIGHT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    set.remove(path);
}

/// Removes every temporary file and folder this process is writing: the binary calls it when
/// a signal ends the program, before it exits.
pub fn remove_in_flight() {
    let mut set = IN_FLIGHT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    for p in std::mem::take(&mut *set) {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(&p);
        } else {
            let _ = std::fs::remove_file(&p);
        }
    }
}

/// The median of `v` (the middle element, the upper one of an even count), 0 for none;
/// reorders `v`.
#[must_use]
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// sqrt(x^2 + y^2) of finite f32 values, evaluated in f64 (the squares of f32 values are
/// exact there) and rounded once to f32: what glibc's `hypotf` computes for finite
/// arguments, as plain arithmetic that the compiler inlines and vectorises instead of a call
/// a pixel. Not for infinities or NaN (`f32::hypot` gives infinity where either is infinite).
#[must_use]
#[inline]
pub fn hypot_finite(x: f32, y: f32) -> f32 {
    (f64::from(x) * f64::from(x) + f64::from(y) * f64::from(y)).sqrt() as f32
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, flushed to disk, then
/// renamed over the target, so a failure never leaves a half-written file behind. A link is
/// written through (its target replaced, the link kept); a file replaced keeps its
/// permissions. The process's own streams (`/dev/stdout`, `/dev/stderr`, `/dev/fd/1`) are
/// written to as streams, whatever they are redirected to (a pipe, a file appended to); any
/// other path under `/dev` or `/proc`, a pipe or a character device is written to in place,
/// never replaced; a folder, socket or block device is refused.
///
/// Inside a folder the program fills ([`fill_folder`]) nothing is followed: a link (or a
/// pipe) where an output goes is replaced by the file, and a link among the folders between
/// the filled folder and the file is refused, naming it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    match std_stream(path) {
        Some(1) => return std::io::stdout().lock().write_all(bytes),
        Some(_) => return std::io::stderr().lock().write_all(bytes),
        None => {}
    }
    if let Some(root) = filled_root(path) {
        check_no_links_below(&root, path)?;
        if std::fs::symlink_metadata(path).is_ok_and(|m| m.is_dir()) {
            return Err(std::io::Error::other("is a folder, expected a file"));
        }
        return replace_file(path, bytes);
    }
    let special = path.starts_with("/dev") || path.starts_with("/proc");
    if let Ok(meta) = std::fs::metadata(path) {
        let kind = meta.file_type();
        if kind.is_dir() {
            return Err(std::io::Error::other("is a folder, expected a file"));
        }
        if !kind.is_file() || special {
            return write_stream(path, kind, bytes);
        }
    }
    replace_file(&link_target(path)?, bytes)
}

/// The folders the program fills (it chooses the names of the files in them), absolute but
/// with their links unresolved, as the command was given them.
static FILLED: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// `path` made absolute (from the current folder), links not resolved.
fn absolute(path: &Path) -> std::path::PathBuf {
    if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().map_or_else(|_| path.to_path_buf(), |d| d.join(path))
    }
}

/// Declares `root` a folder the program fills: from now on, writes below it replace a link
/// where a file goes instead of following it, and refuse a link among its subfolders
/// ([`write_atomic`], [`create_dir_below`]). `root` itself was named by the user and may be
/// a link; its target is returned then, so that the command can say where it writes.
pub fn fill_folder(root: &Path) -> Option<std::path::PathBuf> {
    let abs = absolute(root);
    let mut filled = FILLED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if !filled.contains(&abs) {
        filled.push(abs);
    }
    drop(filled);
    std::fs::symlink_metadata(root)
        .is_ok_and(|m| m.file_type().is_symlink())
        .then(|| std::fs::canonicalize(root).unwrap_or_else(|_| root.to_path_buf()))
}

/// The filled folder `path` lies in (the innermost), if any.
fn filled_root(path: &Path) -> Option<std::path::PathBuf> {
    let abs = absolute(path);
    let filled = FILLED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    filled
        .iter()
        .filter(|r| abs.starts_with(r) && abs != **r)
        .max_by_key(|r| r.components().count())
        .cloned()
}

/// An error naming the first link among the folders strictly between `root` and `path`.
fn check_no_links_below(root: &Path, path: &Path) -> std::io::Result<()> {
    let abs = absolute(path);
    let Ok(rest) = abs.strip_prefix(root) else {
        return Ok(());
    };
    let mut at = root.to_path_buf();
    let parts: Vec<_> = rest.components().collect();
    for part in parts.iter().take(parts.len().saturating_sub(1)) {
        at.push(part);
        if std::fs::symlink_metadata(&at).is_ok_and(|m| m.file_type().is_symlink()) {
            return Err(std::io::Error::other(format!(
                "{} is a link inside the output folder {}, which the program fills; refusing \
                 to follow it (remove it)",
                at.display(),
                root.display()
            )));
        }
    }
    Ok(())
}

/// `std::fs::create_dir_all`, but below a filled folder ([`fill_folder`]) a link among the
/// folders is refused, naming it, instead of followed.
pub fn create_dir_below(dir: &Path) -> std::io::Result<()> {
    if let Some(root) = filled_root(dir) {
        check_no_links_below(&root, &dir.join("x"))?;
    }
    std::fs::create_dir_all(dir)
}

/// 1 or 2 where `path` names this process's standard output or error.
fn std_stream(path: &Path) -> Option<u8> {
    match path.to_str()? {
        "/dev/stdout" | "/dev/fd/1" | "/proc/self/fd/1" => Some(1),
        "/dev/stderr" | "/dev/fd/2" | "/proc/self/fd/2" => Some(2),
        _ => None,
    }
}

/// The file `path` names, following links (to a target that may not exist yet).
fn link_target(path: &Path) -> std::io::Result<std::path::PathBuf> {
    let mut p = path.to_path_buf();
    // A bounded walk: a loop of links ends in an error, not a hang.
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let to = std::fs::read_link(&p)?;
                p = match p.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                };
            }
            _ => return Ok(p),
        }
    }
    Err(std::io::Error::other("too many levels of links"))
}

/// Writes to a pipe or character device (or a file under `/dev` or `/proc`) in place;
/// anything else that is not a regular file is refused.
fn write_stream(path: &Path, kind: std::fs::FileType, bytes: &[u8]) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() || kind.is_char_device() || kind.is_file() {
            let mut f = std::fs::OpenOptions::new().write(true).open(path)?;
            return f.write_all(bytes);
        }
    }
    let _ = kind;
    Err(std::io::Error::other(
        "is not a regular file, a pipe or a terminal (a socket or device); refusing to replace it",
    ))
}

/// Whether process `pid` is running: `Some` only where that can be told (Linux's `/proc`).
#[must_use]
pub fn process_alive(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return None;
    }
    Some(proc.join(pid.to_string()).exists())
}

/// The process id in a temporary name `{prefix}{PID}-{rest}`, if it has that form.
#[must_use]
pub fn temporary_pid(name: &str, prefix: &str) -> Option<u32> {
    let rest = name.strip_prefix(prefix)?;
    let (pid, k) = rest.split_once('-')?;
    (!k.is_empty()).then_some(())?;
    pid.parse().ok()
}

/// Removes from `dir` the temporary files of [`write_atomic`] (`.NAME.tmp-PID-K`) that a
/// process no longer running left (killed mid-write); each folder once per process, as it
/// is first written to. Files of running processes, and anything else, stay.
fn remove_stale_temporaries(dir: &Path) {
    static SWEPT: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());
    let mut swept = SWEPT
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if swept.iter().any(|d| d == dir) {
        return;
    }
    swept.push(dir.to_path_buf());
    drop(swept);
    if process_alive(std::process::id()) != Some(true) {
        return;
    }
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.filter_map(Result::ok) {
        let name = e.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(at) = name.rfind(".tmp-") else {
            continue;
        };
        let stale = name.starts_with('.')
            && temporary_pid(&name[at..], ".tmp-")
                .is_some_and(|pid| process_alive(pid) == Some(false));
        if stale && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The temporary file, then the rename; the old file's permissions carried over.
fn replace_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| Path::new("."));
    remove_stale_temporaries(dir);
    // The temporary name stays short (a long target name would make it too long for the
    // file system) and differs between threads of this process.
    let name: String = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned())
        .chars()
        .take(64)
        .collect();
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp-{}-{k}", std::process::id()));
    // A link or pipe replaced gives no permissions to keep.
    let old = std::fs::symlink_metadata(path)
        .ok()
        .filter(std::fs::Metadata::is_file)
        .map(|m| m.permissions());
    track_in_flight(&tmp);
    let result = (|| {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        if let Some(p) = old {
            file.set_permissions(p)?;
        }
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    untrack_in_flight(&tmp);
    result
}

/// `f(0..n)` on every core, results in index order. `threads` 0 means all cores.
pub fn parallel_map<T: Send>(n: usize, threads: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
    } else {
        threads
    };
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut all: Vec<(usize, T)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads.min(n.max(1)))
            .map(|_| {
                s.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if k >= n {
                            break;
                        }
                        out.push((k, f(k)));
                    }
                    out
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    all.sort_by_key(|(k, _)| *k);
    all.into_iter().map(|(_, v)| v).collect()
}

/// The current time in RFC 3339, UTC, to the second ("2026-12-14T18:57:36Z").
#[must_use]
pub fn now_rfc3339() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    rfc3339(secs)
}

/// Seconds since 1970 in RFC 3339, UTC (days to civil date after Howard Hinnant's algorithm).
#[must_use]
pub fn rfc3339(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod in_flight_tests {
    use super::*;

    #[test]
    fn what_is_in_flight_is_removed_and_what_is_done_is_not() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b, c) = (
            dir.path().join("a"),
            dir.path().join("b"),
            dir.path().join("c"),
        );
        std::fs::write(&a, b"x").expect("write");
        std::fs::create_dir(&b).expect("mkdir");
        std::fs::write(b.join("inside"), b"y").expect("write");
        std::fs::write(&c, b"z").expect("write");
        track_in_flight(&a);
        track_in_flight(&b);
        track_in_flight(&c);
        untrack_in_flight(&c);
        remove_in_flight();
        assert!(!a.exists() && !b.exists() && c.exists());
    }
}

#[cfg(test)]
mod tests {
    /// The f64 evaluation is the system's `hypotf` bit for bit on finite values (glibc
    /// evaluates it the same way; other C libraries may differ in the last bit): random
    /// pairs over many magnitudes, signed zeros, subnormals and the largest values.
    #[test]
    fn the_finite_hypot_is_the_system_one() {
        let mut rng = crate::synth::rng::Rng::new(5);
        let mut pairs = vec![
            (0.0_f32, 0.0_f32),
            (-0.0, 0.0),
            (f32::MAX, f32::MAX),
            (f32::MIN_POSITIVE, 1e-45),
            (3.0, 4.0),
        ];
        for _ in 0..100_000 {
            let scale = 10_f64.powf(rng.range(-40.0, 38.0));
            pairs.push((
                (rng.range(-1.0, 1.0) * scale) as f32,
                (rng.range(-1.0, 1.0) * scale * rng.range(0.0, 2.0)) as f32,
            ));
        }
        for (x, y) in pairs {
            let (got, want) = (super::hypot_finite(x, y), x.hypot(y));
            if cfg!(all(target_os = "linux", target_env = "gnu")) {
                assert_eq!(got.to_bits(), want.to_bits(), "hypot({x}, {y})");
            } else {
                assert!(
                    (got - want).abs() <= want * 2.0 * f32::EPSILON,
                    "hypot({x}, {y})"
                );
            }
        }
    }

    /// A link is written through and kept, a replaced file keeps its mode, a FIFO is written
    /// to in place (not replaced by a file), a folder is refused.
    #[cfg(unix)]
    #[test]
    fn atomic_writes_keep_links_modes_and_pipes() {
        use std::io::Read;
        use std::os::unix::fs::{FileTypeExt, PermissionsExt};
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let target = dir.path().join("target.json");
        std::fs::write(&target, b"old").unwrap_or_else(|e| panic!("{e}"));
        let link = dir.path().join("link.json");
        std::os::unix::fs::symlink("target.json", &link).unwrap_or_else(|e| panic!("{e}"));
        super::write_atomic(&link, b"new").unwrap_or_else(|e| panic!("{e}"));
        assert!(std::fs::symlink_metadata(&link).is_ok_and(|m| m.file_type().is_symlink()));
        assert_eq!(std::fs::read(&target).unwrap_or_default(), b"new");
        // A link to a file not made yet makes its target.
        let dangling = dir.path().join("dangling.json");
        std::os::unix::fs::symlink("later.json", &dangling).unwrap_or_else(|e| panic!("{e}"));
        super::write_atomic(&dangling, b"x").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            std::fs::read(dir.path().join("later.json")).unwrap_or_default(),
            b"x"
        );
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o600))
            .unwrap_or_else(|e| panic!("{e}"));
        super::write_atomic(&target, b"again").unwrap_or_else(|e| panic!("{e}"));
        let mode = std::fs::metadata(&target).map_or(0, |m| m.permissions().mode());
        assert_eq!(mode & 0o777, 0o600);
        assert!(super::write_atomic(dir.path(), b"x").is_err());
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            eprintln!("skipped the FIFO case: mkfifo is not available");
            return;
        }
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || {
                let mut got = Vec::new();
                std::fs::File::open(&fifo)
                    .and_then(|mut f| f.read_to_end(&mut got))
                    .map(|_| got)
            })
        };
        super::write_atomic(&fifo, b"streamed").unwrap_or_else(|e| panic!("{e}"));
        let got = reader.join().ok().and_then(Result::ok).unwrap_or_default();
        assert_eq!(got, b"streamed");
        assert!(std::fs::symlink_metadata(&fifo).is_ok_and(|m| m.file_type().is_fifo()));
    }

    #[test]
    fn rfc3339_of_known_instants() {
        assert_eq!(super::rfc3339(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::rfc3339(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(super::rfc3339(1_797_274_656), "2026-12-14T18:57:36Z");
    }
}
