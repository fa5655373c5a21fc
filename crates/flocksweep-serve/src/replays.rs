//! Replays of a sweep's jobs and their images, kept in the server's cache folder (never in
//! the sweep folder): `CACHE/<job key>/run/` is the replay's run folder (as `flocksweep
//! replay` writes it), `snapshot.png` and `animation.gif` beside it. A job key names the
//! job's parameters, seed and realization, so a cached replay is the job's whatever folder
//! asked for it. At most `max` replays or renderings run at once; a request beyond that is
//! refused with 503 and a message, never queued without bound. A job the sweep does not have
//! is a 404; a folder or cache that cannot be read or written, or a replay that fails, a 500.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use axum::http::StatusCode;
use flocksweep_model::Kernel;
use flocksweep_plot::{AnimateArgs, SnapshotArgs, ViewMode};
use flocksweep_sweep::inspect::replay::{ReplayError, Target, locate, replay_into};
use tokio::sync::Semaphore;

use crate::error::ApiError;
use crate::views::blocking;

/// Frames an animation aims at: the replay records every `steps / FRAMES`-th step.
const FRAMES: u64 = 60;

/// What to show of a replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Image {
    /// The final state, agents coloured by cluster.
    Snapshot,
    /// Every recorded state as a GIF.
    Animation,
}

impl Image {
    fn file(self) -> &'static str {
        match self {
            Image::Snapshot => "snapshot.png",
            Image::Animation => "animation.gif",
        }
    }

    /// The content type of the file.
    pub(crate) fn content_type(self) -> &'static str {
        match self {
            Image::Snapshot => "image/png",
            Image::Animation => "image/gif",
        }
    }
}

/// The replay cache.
pub(crate) struct Replays {
    cache: PathBuf,
    permits: Arc<Semaphore>,
    max: usize,
}

impl Replays {
    /// A cache in `cache`, made and checked already (`cache::prepare`); unfinished folders
    /// of an earlier server are cleared.
    pub(crate) fn new(cache: PathBuf, max: usize) -> Replays {
        if let Ok(read) = std::fs::read_dir(&cache) {
            for e in read.flatten() {
                if e.file_name().to_string_lossy().starts_with(".tmp-") {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        Replays {
            cache,
            permits: Arc::new(Semaphore::new(max.max(1))),
            max: max.max(1),
        }
    }

    /// The image of job (`point`, `realization`) of the sweep in `dir`: from the cache, or
    /// replayed and drawn now.
    pub(crate) async fn image(
        &self,
        dir: &Path,
        point: u32,
        realization: u32,
        image: Image,
    ) -> Result<Vec<u8>, ApiError> {
        let d = dir.to_path_buf();
        let target = Target::Point { point, realization };
        let replay = blocking(move || locate(&d, &target))
            .await?
            .map_err(located)?;
        let folder = self.cache.join(replay.job.key.to_string());
        let file = folder.join(image.file());
        match tokio::fs::read(&file).await {
            Ok(bytes) => return Ok(bytes),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io_error(e)),
        }
        let Ok(permit) = self.permits.clone().try_acquire_owned() else {
            return Err(ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                format!(
                    "this server runs at most {} replay{} at once and as many are running; try \
                     again when one has finished",
                    self.max,
                    if self.max == 1 { "" } else { "s" }
                ),
            ));
        };
        let cache = self.cache.clone();
        blocking(move || {
            let _permit = permit;
            let run = folder.join("run");
            if !run.join("observables.json").is_file() {
                let steps = replay.params.steps();
                // Removed when dropped, so a failed replay leaves nothing behind.
                let tmp = tempfile::Builder::new()
                    .prefix(".tmp-")
                    .tempdir_in(&cache)
                    .map_err(io_error)?;
                let out = tmp.path().join("run");
                replay_into(
                    &replay,
                    &out,
                    Some((steps / FRAMES).max(1)),
                    Kernel::detect(),
                    false,
                    &mut |_, _| {},
                )
                .map_err(|e| ApiError::internal(format!("the replay failed: {e}")))?;
                std::fs::create_dir_all(&folder).map_err(io_error)?;
                // Another request may have finished the same replay first: keep that one.
                if std::fs::rename(&out, &run).is_err() && !run.join("observables.json").is_file() {
                    return Err(ApiError::internal("cannot move the replay into the cache"));
                }
            }
            draw(&run, &file, image)?;
            std::fs::read(&file).map_err(io_error)
        })
        .await?
    }
}

/// Draws `image` of the run folder `run` into `file`, through a temporary file.
fn draw(run: &Path, file: &Path, image: Image) -> Result<(), ApiError> {
    // A name of its own, so that two requests drawing the same image do not share a file
    // (removed if drawing fails; after the rename there is nothing left to remove).
    let tmp = tempfile::Builder::new()
        .prefix(".tmp-")
        .suffix(image.file())
        .tempfile_in(file.parent().unwrap_or(Path::new(".")))
        .map_err(io_error)?
        .into_temp_path();
    let drawn = match image {
        Image::Snapshot => flocksweep_plot::snapshot(&SnapshotArgs {
            run_dir: run.to_path_buf(),
            step: None,
            graph: false,
            no_arrows: false,
            out: Some(tmp.to_path_buf()),
            width: 640,
        }),
        Image::Animation => flocksweep_plot::animate(
            &AnimateArgs {
                run_dir: run.to_path_buf(),
                out: Some(tmp.to_path_buf()),
                fps: 12,
                every: 1,
                view: ViewMode::Fixed,
                graph: false,
                width: 480,
            },
            |_| {},
        ),
    };
    drawn.map_err(|e| ApiError::internal(format!("cannot draw the replay: {e}")))?;
    std::fs::rename(&tmp, file).map_err(io_error)
}

/// A job that cannot be located: 404 where the sweep has no such point, realization or job,
/// 500 where its folder cannot be read.
fn located(e: ReplayError) -> ApiError {
    match e {
        ReplayError::NotASweep { .. }
        | ReplayError::PointOutOfRange { .. }
        | ReplayError::RealizationOutOfRange { .. }
        | ReplayError::UnknownKey { .. } => ApiError::not_found(e.to_string()),
        e => ApiError::internal(format!("cannot find the job to replay: {e}")),
    }
}

fn io_error(e: std::io::Error) -> ApiError {
    ApiError::internal(format!("the replay cache: {e}"))
}
