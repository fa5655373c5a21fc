//! A sweep folder read once per fingerprint: its status (what the index shows) and its
//! diagrams (what its page shows), each kept until the folder changes. The fingerprint is
//! the names, sizes and times of the files that change as a sweep runs: its checkpoints,
//! final files, mesh and spec. Lock files are left out (their heartbeat touches them every
//! few seconds); whether the sweep is running is read from the lock on every request.

use std::collections::HashMap;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::SystemTime;

use flocksweep_plot::Diagrams;
use flocksweep_sweep::folder::{MESH_FILE, RUNS_FILE, SUMMARY_FILE, SweepDir};
use flocksweep_sweep::inspect::live::{Live, is_final};
use flocksweep_sweep::inspect::status::{LevelReport, StatusReport, refine_status, saved_status};
use flocksweep_sweep::spec::Sweep;
use tokio::sync::Mutex;

use crate::error::ApiError;

/// The folder's fingerprint: it changes whenever a checkpoint, level mesh or final file is
/// written, or the spec is replaced.
pub(crate) fn fingerprint(dir: &Path) -> u64 {
    let mut h = DefaultHasher::new();
    let stamp = |path: &Path, h: &mut DefaultHasher| {
        if let Ok(m) = std::fs::metadata(path) {
            m.len().hash(h);
            m.modified().ok().hash(h);
        }
    };
    for f in [
        flocksweep_sweep::folder::SPEC_FILE,
        RUNS_FILE,
        SUMMARY_FILE,
        MESH_FILE,
    ] {
        f.hash(&mut h);
        stamp(&dir.join(f), &mut h);
    }
    if let Ok(read) = std::fs::read_dir(SweepDir::of(dir).parts()) {
        let mut names: Vec<PathBuf> = read.filter_map(|e| Some(e.ok()?.path())).collect();
        names.sort();
        for p in names {
            p.file_name().hash(&mut h);
            stamp(&p, &mut h);
        }
    }
    h.finish()
}

/// What the index shows of a sweep.
#[derive(Debug, Clone)]
pub(crate) struct StatusView {
    pub(crate) version: u64,
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) spec_text: String,
    /// The report, or why it could not be made (a spec this build refuses, a foreign part).
    pub(crate) report: Result<(StatusReport, Option<LevelReport>), String>,
    /// The provenance record of the final files.
    pub(crate) provenance: Option<String>,
}

/// What a sweep's page draws.
pub(crate) struct FigureView {
    pub(crate) version: u64,
    /// The sweep and what its folder holds; None where either cannot be read (`diagrams`
    /// says why).
    pub(crate) folder: Option<(Sweep, Live)>,
    /// The diagrams, or why there are none.
    pub(crate) diagrams: Result<Diagrams, NoDiagrams>,
}

/// Why a sweep has no diagrams: none yet (a 404 for a route that asks for one), or its
/// folder or table cannot be read (a 500).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum NoDiagrams {
    /// No job has finished yet.
    NotYet(String),
    /// Its spec, checkpoints or final files cannot be read, or its table drawn.
    Unreadable(String),
}

impl std::fmt::Display for NoDiagrams {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoDiagrams::NotYet(m) | NoDiagrams::Unreadable(m) => f.write_str(m),
        }
    }
}

impl FigureView {
    /// The diagrams of sweep `id`, or a 404 (none yet) or 500 (unreadable) saying why.
    pub(crate) fn diagrams_of(&self, id: &str) -> Result<&Diagrams, ApiError> {
        self.diagrams.as_ref().map_err(|e| match e {
            NoDiagrams::NotYet(m) => ApiError::not_found(format!("{id}: no diagrams yet: {m}")),
            NoDiagrams::Unreadable(m) => {
                ApiError::internal(format!("{id}: its diagrams cannot be drawn: {m}"))
            }
        })
    }
}

/// A view read at a fingerprint.
trait Versioned {
    /// The fingerprint it was read at.
    fn version(&self) -> u64;
}

impl Versioned for StatusView {
    fn version(&self) -> u64 {
        self.version
    }
}

impl Versioned for FigureView {
    fn version(&self) -> u64 {
        self.version
    }
}

/// One folder's view, while it is read: held locked so that concurrent requests wait for
/// one reading.
type Slot<V> = Arc<Mutex<Option<Arc<V>>>>;

/// Views of one kind, by folder, each kept with the fingerprint it was read at.
struct Cached<V> {
    slots: Mutex<HashMap<PathBuf, Slot<V>>>,
}

impl<V: Versioned + Send + Sync + 'static> Cached<V> {
    fn new() -> Cached<V> {
        Cached {
            slots: Mutex::new(HashMap::new()),
        }
    }

    /// The view of `dir`, read again by `read(dir, fingerprint)` if the folder changed.
    async fn get(&self, dir: &Path, read: fn(&Path, u64) -> V) -> Result<Arc<V>, ApiError> {
        let slot = self
            .slots
            .lock()
            .await
            .entry(dir.to_path_buf())
            .or_default()
            .clone();
        let mut held = slot.lock().await;
        let d = dir.to_path_buf();
        let version = blocking(move || fingerprint(&d)).await?;
        if let Some(v) = held.as_ref().filter(|v| v.version() == version) {
            return Ok(v.clone());
        }
        let d = dir.to_path_buf();
        let view = Arc::new(blocking(move || read(&d, version)).await?);
        *held = Some(view.clone());
        Ok(view)
    }
}

/// The cached views of every sweep.
pub(crate) struct Views {
    status: Cached<StatusView>,
    figures: Cached<FigureView>,
}

impl Views {
    pub(crate) fn new() -> Views {
        Views {
            status: Cached::new(),
            figures: Cached::new(),
        }
    }

    /// The status of `dir`, read again if the folder changed.
    pub(crate) async fn status(&self, dir: &Path) -> Result<Arc<StatusView>, ApiError> {
        self.status.get(dir, read_status).await
    }

    /// The diagrams of `dir`, drawn again if the folder changed. Concurrent requests for one
    /// folder wait for one drawing.
    pub(crate) async fn figures(&self, dir: &Path) -> Result<Arc<FigureView>, ApiError> {
        self.figures.get(dir, read_figures).await
    }
}

/// Runs blocking file work off the async threads.
pub(crate) async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| ApiError::internal(format!("a worker failed: {e}")))
}

fn load_sweep(dir: &Path) -> Result<Sweep, String> {
    Sweep::from_file(&dir.join(flocksweep_sweep::folder::SPEC_FILE)).map_err(|e| e.to_string())
}

fn read_status(dir: &Path, version: u64) -> StatusView {
    let spec_text =
        std::fs::read_to_string(dir.join(flocksweep_sweep::folder::SPEC_FILE)).unwrap_or_default();
    let folder = dir
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let sweep = load_sweep(dir);
    let (name, description) = match &sweep {
        Ok(s) => (s.name.clone(), s.description.clone()),
        Err(_) => (folder, String::new()),
    };
    let report = sweep.and_then(|s| {
        // The checkpoints' counts: kept with the fingerprint; each request adds the running
        // shards' progress files (`StatusReport::with_live`).
        let report = saved_status(dir, &s).map_err(|e| e.to_string())?;
        let level = refine_status(dir, &s).map_err(|e| e.to_string())?;
        Ok((report, level))
    });
    StatusView {
        version,
        name,
        description,
        spec_text,
        report,
        provenance: provenance(dir),
    }
}

/// The provenance record of the final files, pretty-printed.
fn provenance(dir: &Path) -> Option<String> {
    if !is_final(dir) {
        return None;
    }
    let (_, meta) =
        flocksweep_sweep::folder::store::read_parquet(&SweepDir::of(dir).summary()).ok()?;
    let text = meta
        .iter()
        .find(|(k, _)| k == flocksweep_sweep::folder::finalize::PROVENANCE_KEY)
        .map(|(_, v)| v.clone())?;
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    serde_json::to_string_pretty(&value).ok()
}

fn read_figures(dir: &Path, version: u64) -> FigureView {
    let folder = load_sweep(dir).and_then(|sweep| {
        let live = Live::read(dir, &sweep).map_err(|e| e.to_string())?;
        Ok((sweep, live))
    });
    let diagrams = match &folder {
        Err(e) => Err(NoDiagrams::Unreadable(e.clone())),
        Ok((_, live)) => match &live.table {
            None => Err(NoDiagrams::NotYet("no job is checkpointed yet (a run writes its first checkpoint 3 s after its jobs start)".to_string())),
            Some(t) => Diagrams::of_table(&t.path, &t.batches, &t.meta)
                .map_err(|e| NoDiagrams::Unreadable(e.to_string())),
        },
    };
    FigureView {
        version,
        folder: folder.ok(),
        diagrams,
    }
}

/// Seconds since `t`, for "last checkpoint … ago".
pub(crate) fn ago(t: SystemTime) -> f64 {
    SystemTime::now()
        .duration_since(t)
        .map_or(0.0, |d| d.as_secs_f64())
}
