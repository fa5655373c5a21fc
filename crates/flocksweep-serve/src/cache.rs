//! The replay cache's folder. By default it is the user's own (`$XDG_CACHE_HOME/flocksweep/
//! serve`, else `~/.cache/flocksweep/serve`), never a fixed name in a shared folder that
//! another user could make first or plant a symlink at. Whichever folder it is, it is made
//! with mode 0700 (its missing parents as usual) and refused, before anything is written in
//! it, unless it is a folder (not a symlink) of this user's that no other user may read,
//! write or enter, and it lies neither inside a folder served nor around one.

use std::ffi::OsString;
use std::path::{Component, Path, PathBuf};

use crate::error::ServeError;

/// The default replay cache: `$XDG_CACHE_HOME/flocksweep/serve` (where that is an absolute
/// path, as the XDG spec asks), else `$HOME/.cache/flocksweep/serve`.
pub fn default_cache() -> Result<PathBuf, ServeError> {
    cache_under(std::env::var_os("XDG_CACHE_HOME"), std::env::var_os("HOME")).ok_or_else(|| {
        ServeError::UnsafeCache {
            path: PathBuf::from("$HOME/.cache"),
            problem: "there is no cache folder: neither $XDG_CACHE_HOME nor $HOME is set to an \
                      absolute path; give a folder of your own with --cache DIR"
                .into(),
        }
    })
}

/// The default cache for these values of `$XDG_CACHE_HOME` and `$HOME`.
fn cache_under(xdg: Option<OsString>, home: Option<OsString>) -> Option<PathBuf> {
    let absolute = |v: Option<OsString>| v.map(PathBuf::from).filter(|p| p.is_absolute());
    let base = absolute(xdg).or_else(|| absolute(home).map(|h| h.join(".cache")))?;
    Some(base.join("flocksweep").join("serve"))
}

/// Makes the cache `cache` if missing and checks it (the module doc says how) against the
/// canonical folders served, `roots`. Returns its canonical path.
pub(crate) fn prepare(cache: &Path, roots: &[PathBuf]) -> Result<PathBuf, ServeError> {
    let refuse = |problem: String| ServeError::UnsafeCache {
        path: cache.to_path_buf(),
        problem,
    };
    let io = |error: std::io::Error| ServeError::Cache {
        path: cache.to_path_buf(),
        error,
    };
    not_a_symlink(cache)?;
    // Checked before anything is made, so that a refused cache leaves no folder in a root.
    outside_roots(cache, &resolved(cache).map_err(io)?, roots)?;
    if let Some(parent) = cache.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    match make_private_dir(cache) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(io(e)),
    }
    not_a_symlink(cache)?;
    let meta = std::fs::symlink_metadata(cache).map_err(io)?;
    if !meta.is_dir() {
        return Err(refuse(
            "the replay cache is not a folder: give a folder with --cache DIR".into(),
        ));
    }
    let canonical = cache.canonicalize().map_err(io)?;
    outside_roots(cache, &canonical, roots)?;
    #[cfg(unix)]
    owned_and_private(cache, &meta)?;
    Ok(canonical)
}

/// Refuses a cache that is a symbolic link, which another user may have planted.
fn not_a_symlink(cache: &Path) -> Result<(), ServeError> {
    let Ok(meta) = std::fs::symlink_metadata(cache) else {
        return Ok(());
    };
    if !meta.file_type().is_symlink() {
        return Ok(());
    }
    let target = std::fs::read_link(cache).map_or("?".into(), |t| t.display().to_string());
    Err(ServeError::UnsafeCache {
        path: cache.to_path_buf(),
        problem: format!(
            "the replay cache is a symbolic link (to {target}), which another user could have \
             planted to have replays written where they choose: remove it if it is yours, or \
             give a folder of your own with --cache DIR"
        ),
    })
}

/// `path` made absolute with its existing part canonical (the rest, not made yet, cannot be
/// a symlink).
fn resolved(path: &Path) -> std::io::Result<PathBuf> {
    let absolute = std::path::absolute(path)?;
    for existing in absolute.ancestors() {
        match existing.canonicalize() {
            Ok(mut out) => {
                let rest = absolute.strip_prefix(existing).unwrap_or(Path::new(""));
                for c in rest.components() {
                    match c {
                        Component::Normal(name) => out.push(name),
                        Component::ParentDir => {
                            out.pop();
                        }
                        _ => {}
                    }
                }
                return Ok(out);
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(absolute)
}

/// Refuses a cache (canonical: `resolved`) inside a folder served, or around one: replays
/// would then be written among the sweeps, and listed or served with them.
fn outside_roots(cache: &Path, resolved: &Path, roots: &[PathBuf]) -> Result<(), ServeError> {
    for root in roots {
        let problem = if resolved.starts_with(root) {
            format!(
                "the replay cache is inside the folder served {}: replays would be written \
                 among its sweeps; give a cache outside it with --cache DIR",
                root.display()
            )
        } else if root.starts_with(resolved) {
            format!(
                "the folder served {} is inside the replay cache: give a cache outside it with \
                 --cache DIR",
                root.display()
            )
        } else {
            continue;
        };
        return Err(ServeError::UnsafeCache {
            path: cache.to_path_buf(),
            problem,
        });
    }
    Ok(())
}

#[cfg(unix)]
fn make_private_dir(dir: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::DirBuilderExt;
    std::fs::DirBuilder::new().mode(0o700).create(dir)
}

#[cfg(not(unix))]
fn make_private_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir(dir)
}

/// Refuses a cache owned by another user (who could read or replace the replays) or that
/// other users may read, write or enter. One with a loose mode is refused rather than
/// changed: it may be a folder the user shares on purpose.
#[cfg(unix)]
fn owned_and_private(cache: &Path, meta: &std::fs::Metadata) -> Result<(), ServeError> {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    // SAFETY: geteuid(2) takes no argument, cannot fail and touches no memory of ours.
    let me = unsafe { libc::geteuid() };
    let refuse = |problem: String| ServeError::UnsafeCache {
        path: cache.to_path_buf(),
        problem,
    };
    if meta.uid() != me {
        return Err(refuse(format!(
            "the replay cache belongs to uid {}, not to you (uid {me}): another user may have \
             made it to read or replace your replays; give a folder of your own with --cache DIR",
            meta.uid()
        )));
    }
    let mode = meta.permissions().mode() & 0o777;
    if mode & 0o077 != 0 {
        return Err(refuse(format!(
            "the replay cache is open to other users (mode {mode:04o}): make it yours alone \
             with chmod 700 {}, or give another folder with --cache DIR",
            cache.display()
        )));
    }
    Ok(())
}

#[cfg(all(test, unix))]
mod tests {
    use std::os::unix::fs::PermissionsExt;

    use super::*;

    fn refusal(cache: &Path, roots: &[PathBuf]) -> String {
        match prepare(cache, roots) {
            Err(e @ ServeError::UnsafeCache { .. }) => e.to_string(),
            other => panic!("{}: not refused: {other:?}", cache.display()),
        }
    }

    #[test]
    fn the_default_is_under_xdg_cache_home_else_home() {
        let some = |s: &str| Some(OsString::from(s));
        assert_eq!(
            cache_under(some("/x/cache"), some("/home/me")),
            Some(PathBuf::from("/x/cache/flocksweep/serve"))
        );
        // A relative $XDG_CACHE_HOME is ignored, as the XDG spec asks.
        assert_eq!(
            cache_under(some("rel"), some("/home/me")),
            Some(PathBuf::from("/home/me/.cache/flocksweep/serve"))
        );
        assert_eq!(cache_under(None, None), None);
    }

    #[test]
    fn a_missing_cache_is_made_private_with_its_parents() {
        let tmp = tempfile::tempdir().unwrap();
        let cache = tmp.path().join("a/b/cache");
        let canonical = prepare(&cache, &[]).unwrap();
        assert_eq!(canonical, cache.canonicalize().unwrap());
        let mode = std::fs::metadata(&cache).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700);
        // And again, now that it is there.
        prepare(&cache, &[]).unwrap();
    }

    #[test]
    fn a_planted_symlink_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("elsewhere");
        std::fs::create_dir(&target).unwrap();
        std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o700)).unwrap();
        let cache = tmp.path().join("cache");
        std::os::unix::fs::symlink(&target, &cache).unwrap();
        let e = refusal(&cache, &[]);
        assert!(
            e.contains("symbolic link") && e.contains("--cache DIR"),
            "{e}"
        );
        assert!(e.starts_with(&cache.display().to_string()), "{e}");
        // A dangling one too: nothing is made where it points.
        let dangling = tmp.path().join("dangling");
        std::os::unix::fs::symlink(tmp.path().join("nowhere"), &dangling).unwrap();
        assert!(refusal(&dangling, &[]).contains("symbolic link"));
        assert!(!tmp.path().join("nowhere").exists());
    }

    #[test]
    fn a_cache_open_to_others_or_not_a_folder_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        for mode in [0o777, 0o770, 0o755, 0o701] {
            let cache = tmp.path().join(format!("open-{mode:o}"));
            std::fs::create_dir(&cache).unwrap();
            std::fs::set_permissions(&cache, std::fs::Permissions::from_mode(mode)).unwrap();
            let e = refusal(&cache, &[]);
            assert!(
                e.contains(&format!("mode {mode:04o}")) && e.contains("chmod 700"),
                "{e}"
            );
        }
        let file = tmp.path().join("file");
        std::fs::write(&file, "").unwrap();
        assert!(refusal(&file, &[]).contains("not a folder"));
    }

    #[test]
    fn a_cache_of_another_user_is_refused() {
        // SAFETY: geteuid(2) takes no argument and cannot fail.
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("skipped: only root can give a folder to another uid");
            return;
        }
        let tmp = tempfile::tempdir().unwrap();
        let cache = tmp.path().join("theirs");
        std::fs::create_dir(&cache).unwrap();
        std::fs::set_permissions(&cache, std::fs::Permissions::from_mode(0o700)).unwrap();
        std::os::unix::fs::chown(&cache, Some(12345), Some(12345)).unwrap();
        let e = refusal(&cache, &[]);
        assert!(
            e.contains("belongs to uid 12345") && e.contains("--cache DIR"),
            "{e}"
        );
    }

    #[test]
    fn a_cache_inside_a_root_or_around_one_is_refused_before_it_is_made() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("results");
        std::fs::create_dir(&root).unwrap();
        let roots = [root.canonicalize().unwrap()];
        let inside = root.join("sub/cache");
        let e = refusal(&inside, &roots);
        assert!(e.contains("inside the folder served"), "{e}");
        assert!(!root.join("sub").exists(), "nothing made in the root");
        // Reached through `..` or a symlink, it is the same folder.
        let link = tmp.path().join("link");
        std::os::unix::fs::symlink(&root, &link).unwrap();
        for path in [link.join("cache"), tmp.path().join("x/../results/cache")] {
            assert!(refusal(&path, &roots).contains("inside the folder served"));
        }
        let e = refusal(tmp.path(), &roots);
        assert!(e.contains("is inside the replay cache"), "{e}");
    }
}
