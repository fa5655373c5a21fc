//! Which folders under the roots are sweep folders (they hold a `spec.toml`), and the id by
//! which a request names each. A request never names a path: it names an id, which is looked
//! up here, so `..`, percent-encoded or otherwise, cannot reach outside the roots. A symlink
//! is followed only where it resolves inside a root.

use std::collections::HashSet;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use tokio::sync::RwLock;

use crate::error::ServeError;

/// How deep under a root sweep folders are looked for.
pub(crate) const MAX_DEPTH: usize = 4;

/// Folders visited per scan at most, so a root such as `/` cannot stall the server.
const MAX_VISITS: usize = 20_000;

/// A catalog is scanned again when asked after this long.
const RESCAN_AFTER: Duration = Duration::from_secs(2);

/// A lookup that misses rescans when the scan is older than this.
const RESCAN_ON_MISS: Duration = Duration::from_millis(250);

/// Folder names never descended into (a sweep's own subfolders and hidden ones).
const SKIPPED: [&str; 3] = [flocksweep_sweep::folder::PARTS_DIR, "figures", "logs"];

/// One sweep folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Entry {
    /// Its id in URLs: the path under its root, `/`-separated (with the root's name in front
    /// when several roots are served).
    pub(crate) id: String,
    /// The folder, canonical.
    pub(crate) dir: PathBuf,
}

/// The sweep folders found by one scan.
#[derive(Debug, Clone, Default)]
pub(crate) struct Found {
    /// By id.
    pub(crate) entries: Vec<Entry>,
}

impl Found {
    /// The entry of `id`.
    pub(crate) fn get(&self, id: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.id == id)
    }
}

/// The catalog: the roots and the latest scan of them.
pub(crate) struct Catalog {
    roots: Vec<(String, PathBuf)>,
    /// The roots as a response names them ([`shown_root`]).
    shown: Vec<String>,
    found: RwLock<(Instant, Arc<Found>)>,
}

impl Catalog {
    /// A catalog of `roots`, each of which must be a folder.
    pub(crate) fn new(roots: &[PathBuf]) -> Result<Catalog, ServeError> {
        let mut named = Vec::new();
        let mut names = HashSet::new();
        for root in roots {
            let canonical = root.canonicalize().map_err(|e| ServeError::Root {
                path: root.clone(),
                problem: format!("cannot be served: {e}"),
            })?;
            if !canonical.is_dir() {
                return Err(ServeError::Root {
                    path: root.clone(),
                    problem: "is not a folder".into(),
                });
            }
            let base = canonical
                .file_name()
                .map_or("root".to_string(), |n| n.to_string_lossy().into_owned());
            let mut name = base.clone();
            let mut k = 2;
            while !names.insert(name.clone()) {
                name = format!("{base}-{k}");
                k += 1;
            }
            named.push((name, canonical));
        }
        let found = scan(&named);
        Ok(Catalog {
            roots: named,
            shown: roots.iter().map(|r| shown_root(r)).collect(),
            found: RwLock::new((Instant::now(), Arc::new(found))),
        })
    }

    /// The latest scan, rescanned if it is older than [`RESCAN_AFTER`].
    pub(crate) async fn snapshot(&self) -> Arc<Found> {
        self.scanned_within(RESCAN_AFTER).await
    }

    /// The entry of `id`; a miss rescans if the scan is older than [`RESCAN_ON_MISS`], so a
    /// sweep started a moment ago is found.
    pub(crate) async fn find(&self, id: &str) -> Option<Entry> {
        if let Some(e) = self.snapshot().await.get(id) {
            return Some(e.clone());
        }
        self.scanned_within(RESCAN_ON_MISS).await.get(id).cloned()
    }

    async fn scanned_within(&self, age: Duration) -> Arc<Found> {
        {
            let found = self.found.read().await;
            if found.0.elapsed() < age {
                return found.1.clone();
            }
        }
        let mut found = self.found.write().await;
        if found.0.elapsed() >= age {
            let roots = self.roots.clone();
            let fresh = tokio::task::spawn_blocking(move || scan(&roots))
                .await
                .unwrap_or_default();
            *found = (Instant::now(), Arc::new(fresh));
        }
        found.1.clone()
    }

    /// The roots, as given names and canonical paths.
    pub(crate) fn roots(&self) -> &[(String, PathBuf)] {
        &self.roots
    }

    /// The roots as a response names them: as given if relative, else their last name.
    pub(crate) fn shown_roots(&self) -> &[String] {
        &self.shown
    }
}

/// Whether an id is one a catalog could hold: relative, `/`-separated, without `.` or `..`
/// segments. Others are refused before any lookup.
pub(crate) fn plausible_id(id: &str) -> bool {
    !id.is_empty()
        && !id.contains('\\')
        && !id.contains('\0')
        && id
            .split('/')
            .all(|seg| !seg.is_empty() && seg != "." && seg != "..")
}

/// The name a response gives a served folder: as given if relative, else its last
/// component (`/` where it has none).
pub(crate) fn shown_root(given: &Path) -> String {
    if given.is_relative() {
        return given.display().to_string();
    }
    given
        .file_name()
        .map_or("/".to_string(), |n| n.to_string_lossy().into_owned())
}

/// Every sweep folder under the roots, sorted by id.
fn scan(roots: &[(String, PathBuf)]) -> Found {
    let several = roots.len() > 1;
    let mut entries = Vec::new();
    let mut visits = 0usize;
    for (name, root) in roots {
        let prefix = several.then_some(name.as_str());
        if is_sweep(root) {
            let id = prefix.unwrap_or(name).to_string();
            entries.push((
                Entry {
                    id,
                    dir: root.clone(),
                },
                false,
            ));
            continue;
        }
        walk(root, root, prefix, 0, &mut visits, &mut entries);
    }
    // A folder reached both directly and through a symlink is listed once, by its own path.
    entries.sort_by(|a, b| (&a.0.dir, a.1, &a.0.id).cmp(&(&b.0.dir, b.1, &b.0.id)));
    entries.dedup_by(|a, b| a.0.dir == b.0.dir);
    let mut entries: Vec<Entry> = entries.into_iter().map(|(e, _)| e).collect();
    entries.sort_by(|a, b| a.id.cmp(&b.id));
    Found { entries }
}

fn is_sweep(dir: &Path) -> bool {
    dir.join(flocksweep_sweep::folder::SPEC_FILE).is_file()
}

fn walk(
    root: &Path,
    dir: &Path,
    prefix: Option<&str>,
    depth: usize,
    visits: &mut usize,
    out: &mut Vec<(Entry, bool)>,
) {
    if depth >= MAX_DEPTH {
        return;
    }
    let Ok(read) = std::fs::read_dir(dir) else {
        return;
    };
    let mut children: Vec<PathBuf> = read.filter_map(|e| Some(e.ok()?.path())).collect();
    children.sort();
    for child in children {
        *visits += 1;
        if *visits > MAX_VISITS {
            return;
        }
        let Some(name) = child.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        if name.starts_with('.') || SKIPPED.contains(&name) {
            continue;
        }
        // A symlink counts only where it resolves inside the root.
        let Ok(real) = child.canonicalize() else {
            continue;
        };
        if !real.starts_with(root) || !real.is_dir() {
            continue;
        }
        if is_sweep(&real) {
            let Some(id) = id_of(root, &child, prefix) else {
                continue;
            };
            let via_link = child.symlink_metadata().is_ok_and(|m| m.is_symlink());
            out.push((Entry { id, dir: real }, via_link));
        } else {
            walk(root, &child, prefix, depth + 1, visits, out);
        }
    }
}

/// The id of `dir` under `root`: its path from the root, `/`-separated.
fn id_of(root: &Path, dir: &Path, prefix: Option<&str>) -> Option<String> {
    let rel = dir.strip_prefix(root).ok()?;
    let mut segs: Vec<String> = prefix.into_iter().map(str::to_string).collect();
    for c in rel.components() {
        match c {
            Component::Normal(s) => segs.push(s.to_str()?.to_string()),
            _ => return None,
        }
    }
    let id = segs.join("/");
    plausible_id(&id).then_some(id)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep_at(dir: &Path) {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(
            dir.join(flocksweep_sweep::folder::SPEC_FILE),
            "name = \"x\"\n",
        )
        .unwrap();
    }

    #[test]
    fn sweeps_are_found_by_their_spec_and_named_by_their_path() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("results");
        sweep_at(&root.join("a"));
        sweep_at(&root.join("runs/b"));
        sweep_at(&root.join("a/parts/c")); // inside a sweep: not looked at
        sweep_at(&root.join(".hidden"));
        std::fs::create_dir_all(root.join("empty")).unwrap();
        let c = Catalog::new(std::slice::from_ref(&root)).unwrap();
        let found = c.found.try_read().unwrap().1.clone();
        let ids: Vec<&str> = found.entries.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["a", "runs/b"]);
        assert_eq!(
            found.get("runs/b").unwrap().dir,
            root.join("runs/b").canonicalize().unwrap()
        );
        // A root that is itself a sweep folder is served under its own name.
        let single = Catalog::new(&[root.join("a")]).unwrap();
        let ids: Vec<String> = single
            .found
            .try_read()
            .unwrap()
            .1
            .entries
            .iter()
            .map(|e| e.id.clone())
            .collect();
        assert_eq!(ids, ["a"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_symlink_out_of_the_root_is_not_followed_and_one_inside_is() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("results");
        let outside = tmp.path().join("secret");
        sweep_at(&outside);
        sweep_at(&root.join("inside"));
        std::os::unix::fs::symlink(&outside, root.join("escape")).unwrap();
        std::os::unix::fs::symlink(root.join("inside"), root.join("alias")).unwrap();
        let c = Catalog::new(std::slice::from_ref(&root)).unwrap();
        let found = c.found.try_read().unwrap().1.clone();
        let ids: Vec<&str> = found.entries.iter().map(|e| e.id.as_str()).collect();
        // The alias resolves to the same folder as `inside`, which is listed once, by its
        // own path.
        assert_eq!(ids, ["inside"]);
        assert!(
            found
                .entries
                .iter()
                .all(|e| e.dir.starts_with(root.canonicalize().unwrap()))
        );
    }

    #[test]
    fn ids_with_dot_segments_or_separators_are_not_plausible() {
        for bad in ["", "..", "a/../b", "./a", "/a", "a//b", "a\\b", "a\0"] {
            assert!(!plausible_id(bad), "{bad:?}");
        }
        for good in ["a", "runs/b", "fig5_k_r_33", "a.b"] {
            assert!(plausible_id(good), "{good:?}");
        }
    }

    #[test]
    fn a_root_is_shown_as_given_if_relative_else_by_its_last_name() {
        assert_eq!(shown_root(Path::new("results/fig5")), "results/fig5");
        assert_eq!(shown_root(Path::new("/scratch/me/sweeps")), "sweeps");
        assert_eq!(shown_root(Path::new("/")), "/");
    }
}
