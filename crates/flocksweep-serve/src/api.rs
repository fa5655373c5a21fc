//! The routes. Pages are HTML (`pages`); the page scripts read the JSON routes under
//! `/api/`. Every route takes the sweep's catalog id, never a path, and answers an unknown
//! sweep, figure or point with a 404, a malformed query with a 400 and a file that cannot be
//! read with a 500, each with a message. Every route, the fallback too, is behind the token
//! and Host checks (`auth`), and its text answers' paths are redacted (`redact`).

use std::sync::Arc;

use arrow::array::RecordBatch;
use arrow::util::display::{ArrayFormatter, FormatOptions};
use axum::extract::{Path as UrlPath, Query, State};
use axum::http::header;
use axum::response::{Html, IntoResponse, Response};
use axum::routing::{MethodRouter, get};
use axum::{Router, middleware};
use flocksweep_plot::{Diagram, Diagrams};
use flocksweep_sweep::inspect::status::{format_secs, time_left};
use serde::Deserialize;
use serde_json::{Value, json};
use strum::IntoEnumIterator;

use crate::auth::{self, Guard};
use crate::catalog::{Catalog, Entry, plausible_id};
use crate::error::ApiError;
use crate::pages;
use crate::redact::{Redactor, redact};
use crate::replays::{Image, Replays};
use crate::views::{FigureView, StatusView, Views, ago, blocking};

/// What every handler shares.
pub(crate) struct AppState {
    pub(crate) catalog: Catalog,
    pub(crate) views: Views,
    pub(crate) replays: Replays,
}

impl AppState {
    pub(crate) fn new(catalog: Catalog, replays: Replays) -> AppState {
        AppState {
            catalog,
            views: Views::new(),
            replays,
        }
    }

    /// The entry of `id`, or a 400 (an id no catalog could hold: `..`, separators) or 404.
    async fn entry(&self, id: &str) -> Result<Entry, ApiError> {
        if !plausible_id(id) {
            return Err(ApiError::bad_request(format!(
                "{id:?} is not a sweep id: ids are folder names under the served folders, \
                 without `.` or `..` segments"
            )));
        }
        self.catalog
            .find(id)
            .await
            .ok_or_else(|| ApiError::not_found(format!("no sweep {id:?} under the served folders")))
    }
}

impl AppState {
    /// The figures' view of sweep `id`.
    async fn figures(&self, id: &str) -> Result<Arc<FigureView>, ApiError> {
        let entry = self.entry(id).await?;
        self.views.figures(&entry.dir).await
    }
}

/// The diagrams of a view, or a 404 (none yet) or 500 (unreadable) saying why.
fn diagrams_of<'a>(view: &'a FigureView, id: &str) -> Result<&'a Diagrams, ApiError> {
    view.diagrams_of(id)
}

type Shared = State<Arc<AppState>>;

/// Every route of the server, in the order the guide lists them: the router is built from
/// this table, and a test holds the guide (docs/guide/serve.md) and the README to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, strum::EnumIter)]
pub(crate) enum Route {
    /// The index of the sweeps served.
    Index,
    /// A sweep's page.
    Sweep,
    /// The index rows, as JSON.
    Sweeps,
    /// The index table's rows, as HTML.
    IndexRows,
    /// What a sweep page polls.
    State,
    /// One figure of a sweep (SVG).
    Figure,
    /// The grid point under a click.
    Pick,
    /// A grid point's realizations.
    Point,
    /// A job's replay, as an image.
    Replay,
    /// A file of the sweep folder, to save.
    Download,
    /// The page script.
    AppJs,
    /// The style sheet.
    StyleCss,
}

impl Route {
    /// The route as axum matches it.
    pub(crate) fn path(self) -> &'static str {
        match self {
            Route::Index => "/",
            Route::Sweep => "/sweep/{*id}",
            Route::Sweeps => "/api/sweeps",
            Route::IndexRows => "/api/index-rows",
            Route::State => "/api/state",
            Route::Figure => "/api/figure",
            Route::Pick => "/api/pick",
            Route::Point => "/api/point",
            Route::Replay => "/api/replay",
            Route::Download => "/api/download",
            Route::AppJs => "/assets/app.js",
            Route::StyleCss => "/assets/style.css",
        }
    }

    /// The route as the docs write it: its path with an example of its query.
    #[cfg(test)]
    pub(crate) fn usage(self) -> &'static str {
        match self {
            Route::Sweep => "/sweep/ID",
            Route::State => "/api/state?id=ID",
            Route::Figure => "/api/figure?id=ID&n=N&obs=OBS&format=svg|png&download=true",
            Route::Pick => "/api/pick?id=ID&n=N&px=X&py=Y&obs=OBS",
            Route::Point => "/api/point?id=ID&point=P",
            Route::Replay => "/api/replay?id=ID&point=P&realization=R&what=snapshot|animation",
            Route::Download => {
                "/api/download?id=ID&file=spec.toml|runs.parquet|summary.parquet|mesh.parquet"
            }
            other => other.path(),
        }
    }

    fn handler(self) -> MethodRouter<Arc<AppState>> {
        match self {
            Route::Index => get(index),
            Route::Sweep => get(sweep_page),
            Route::Sweeps => get(api_sweeps),
            Route::IndexRows => get(api_index_rows),
            Route::State => get(api_state),
            Route::Figure => get(api_figure),
            Route::Pick => get(api_pick),
            Route::Point => get(api_point),
            Route::Replay => get(api_replay),
            Route::Download => get(api_download),
            Route::AppJs => get(app_js),
            Route::StyleCss => get(style_css),
        }
    }
}

/// The router of every route of [`Route`], behind the Host and token checks and with every
/// text answer's paths redacted (the fallback's too).
pub(crate) fn router(state: Arc<AppState>, guard: Arc<Guard>, redactor: Arc<Redactor>) -> Router {
    Route::iter()
        .fold(Router::new(), |router, route| {
            router.route(route.path(), route.handler())
        })
        .fallback(|| async { ApiError::not_found("no such page") })
        .with_state(state)
        .layer(middleware::from_fn_with_state(redactor, redact))
        .layer(middleware::from_fn_with_state(guard, auth::guard))
}

async fn app_js() -> Response {
    (
        [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
        include_str!("../assets/app.js"),
    )
        .into_response()
}

async fn style_css() -> Response {
    (
        [(header::CONTENT_TYPE, "text/css; charset=utf-8")],
        include_str!("../assets/style.css"),
    )
        .into_response()
}

/// The index row of one sweep, as JSON.
fn status_json(entry: &Entry, view: &StatusView) -> Value {
    let running = flocksweep_sweep::folder::lock::live_holder(&entry.dir).map(|(_, h)| {
        format!(
            "{} (pid {} on {}, since {})",
            h.what, h.pid, h.host, h.since
        )
    });
    let mut row = json!({
        "id": entry.id,
        "name": view.name,
        "description": view.description,
        "version": view.version.to_string(),
        "running": running,
    });
    match &view.report {
        Ok((saved, level)) => {
            // The jobs running shards finished since their last checkpoint, read now.
            let r = &saved.clone().with_live(&entry.dir);
            row["done"] = json!(r.done);
            row["unsaved"] = json!(r.unsaved);
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64());
            let next = r
                .live
                .iter()
                .filter_map(|p| p.next_checkpoint)
                .min_by(f64::total_cmp);
            row["next_checkpoint_in"] = json!(next.map(|t| (t - now).max(0.0)));
            row["checkpoint_every"] = json!(r.live.first().map(|p| p.checkpoint_every_s));
            row["total"] = json!(r.total);
            row["failed"] = json!(r.failed);
            row["final"] = json!(r.finalized);
            row["throughput"] = json!(r.throughput);
            let eta = time_left(r, level.as_ref());
            row["eta_s"] = json!(eta);
            row["eta"] = json!(eta.map(format_secs));
            row["last_checkpoint_ago"] = json!(r.last_checkpoint.map(|t| format_secs(ago(t))));
            row["level"] = json!(level.as_ref().map(|l| json!({
                "level": l.level,
                "levels": l.levels,
                "level_jobs": l.level_jobs,
                "outstanding": l.outstanding,
                "jobs_so_far": l.jobs_so_far,
                "later_jobs": l.later_jobs,
                "complete": l.complete,
            })));
        }
        Err(e) => row["error"] = json!(e),
    }
    row
}

/// Every sweep's index row.
async fn rows(state: &AppState) -> Vec<Value> {
    let found = state.catalog.snapshot().await;
    let mut out = Vec::new();
    for e in &found.entries {
        match state.views.status(&e.dir).await {
            Ok(v) => out.push(status_json(e, &v)),
            Err(err) => out.push(json!({"id": e.id, "name": e.id, "error": err.message})),
        }
    }
    out
}

async fn index(State(state): Shared) -> Html<String> {
    let rows = rows(&state).await;
    Html(pages::index(state.catalog.shown_roots(), &rows).into_string())
}

async fn api_sweeps(State(state): Shared) -> Response {
    axum::Json(json!({ "sweeps": rows(&state).await })).into_response()
}

async fn api_index_rows(State(state): Shared) -> Html<String> {
    Html(pages::index_rows(&rows(&state).await).into_string())
}

async fn sweep_page(
    State(state): Shared,
    UrlPath(id): UrlPath<String>,
) -> Result<Html<String>, ApiError> {
    let entry = state.entry(&id).await?;
    let status = state.views.status(&entry.dir).await?;
    let figures = state.views.figures(&entry.dir).await?;
    let row = status_json(&entry, &status);
    Ok(Html(
        pages::sweep(&entry, &status, &figures, &row).into_string(),
    ))
}

#[derive(Debug, Deserialize)]
struct IdQuery {
    id: String,
}

/// The state a sweep page polls: the fingerprint, the status row and the figures' sizes.
async fn api_state(State(state): Shared, Query(q): Query<IdQuery>) -> Result<Response, ApiError> {
    let entry = state.entry(&q.id).await?;
    let status = state.views.status(&entry.dir).await?;
    let figures = state.views.figures(&entry.dir).await?;
    let mut row = status_json(&entry, &status);
    row["status_html"] = json!(pages::status_line(&row).into_string());
    row["figures"] = pages::figure_list(&figures);
    row["observables"] = pages::observable_list(&figures);
    row["figures_version"] = json!(figures.version.to_string());
    Ok(axum::Json(row).into_response())
}

/// The image format of a figure.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Format {
    /// SVG text (what the page shows).
    #[default]
    Svg,
    /// A PNG, as `flocksweep plot` draws it.
    Png,
}

#[derive(Debug, Deserialize)]
struct FigureQuery {
    id: String,
    n: usize,
    /// Draw figure `n` for this observable instead of its own.
    obs: Option<String>,
    #[serde(default)]
    format: Format,
    /// Answer as a file to save (`Content-Disposition: attachment`).
    #[serde(default)]
    download: bool,
}

/// Figure `n` of sweep `id` (drawn for `obs` where one is asked for): a 404 for no such
/// figure, a 400 for an observable the table lacks (naming the ones it has).
async fn figure_of(
    view: Arc<FigureView>,
    id: &str,
    n: usize,
    obs: Option<String>,
) -> Result<Arc<Diagram>, ApiError> {
    let id = id.to_string();
    blocking(move || {
        let diagrams = view.diagrams_of(&id)?;
        let count = diagrams.figures().len();
        diagrams
            .figure(n, obs.as_deref())
            .map_err(|e| ApiError::bad_request(e.to_string()))?
            .ok_or_else(|| {
                ApiError::not_found(format!(
                    "{id} has {count} figure(s); there is no figure {n}"
                ))
            })
    })
    .await?
}

async fn api_figure(
    State(state): Shared,
    Query(q): Query<FigureQuery>,
) -> Result<Response, ApiError> {
    let view = state.figures(&q.id).await?;
    let fig = figure_of(view, &q.id, q.n, q.obs).await?;
    let (body, content_type, extension) = match q.format {
        Format::Svg => (fig.svg.clone().into_bytes(), "image/svg+xml", "svg"),
        Format::Png => {
            let f = fig.clone();
            let png = blocking(move || f.png())
                .await?
                .map_err(|e| ApiError::internal(e.to_string()))?;
            (png, "image/png", "png")
        }
    };
    let mut response = (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response();
    if q.download {
        let name = format!("{}-{}.{extension}", file_stem(&q.id), fig.name);
        response
            .headers_mut()
            .insert(header::CONTENT_DISPOSITION, attachment(&name));
    }
    Ok(response)
}

/// The last segment of a sweep id, as the start of a downloaded file's name.
fn file_stem(id: &str) -> &str {
    id.rsplit('/').next().unwrap_or(id)
}

/// `attachment; filename="…"` for a name of letters, digits and `-_.` (anything else becomes
/// `_`).
fn attachment(name: &str) -> header::HeaderValue {
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    header::HeaderValue::from_str(&format!("attachment; filename=\"{safe}\""))
        .expect("a header of safe characters")
}

#[derive(Debug, Deserialize)]
struct PickQuery {
    id: String,
    n: usize,
    px: f64,
    py: f64,
    /// The observable figure `n` is drawn for, if not its own.
    obs: Option<String>,
}

/// The grid point under a click or the pointer on figure `n` (pixels of the figure), with
/// the value drawn there (± its standard error) and its realizations.
async fn api_pick(State(state): Shared, Query(q): Query<PickQuery>) -> Result<Response, ApiError> {
    if !q.px.is_finite() || !q.py.is_finite() {
        return Err(ApiError::bad_request(format!(
            "({}, {}) is no pixel: give finite numbers",
            q.px, q.py
        )));
    }
    let view = state.figures(&q.id).await?;
    let fig = figure_of(view.clone(), &q.id, q.n, q.obs).await?;
    let diagrams = diagrams_of(&view, &q.id)?;
    let picked = diagrams.pick_in(&fig, q.px, q.py).ok_or_else(|| {
        ApiError::not_found("no computed point there: click inside the plot box, on a coloured cell or a drawn point")
    })?;
    let values: Vec<Value> = picked
        .values
        .iter()
        .map(|(n, v)| json!({"name": n, "value": v}))
        .collect();
    let v = &picked.value;
    Ok(axum::Json(json!({
        "point": picked.point,
        "values": values,
        "snapped": picked.snapped,
        "at": [picked.at.0, picked.at.1],
        "observable": {
            "name": v.name,
            "label": v.label,
            "value": v.value,
            "sem": v.sem,
            "realizations": v.realizations,
            "failed": v.failed,
        },
    }))
    .into_response())
}

#[derive(Debug, Deserialize)]
struct DownloadQuery {
    id: String,
    file: String,
}

/// A file of a sweep folder to save: `spec.toml`, `runs.parquet`, `summary.parquet` or
/// `mesh.parquet`; while the sweep runs, the two tables of the jobs finished so far.
async fn api_download(
    State(state): Shared,
    Query(q): Query<DownloadQuery>,
) -> Result<Response, ApiError> {
    use flocksweep_sweep::folder::{MESH_FILE, RUNS_FILE, SPEC_FILE, SUMMARY_FILE};
    let files = [SPEC_FILE, RUNS_FILE, SUMMARY_FILE, MESH_FILE];
    if !files.contains(&q.file.as_str()) {
        return Err(ApiError::bad_request(format!(
            "file={:?}: the files to download are {}",
            q.file,
            files.join(", ")
        )));
    }
    let entry = state.entry(&q.id).await?;
    let view = state.figures(&q.id).await?;
    let (id, file) = (q.id.clone(), q.file.clone());
    let bytes = blocking(move || {
        let Some((sweep, live)) = &view.folder else {
            return Err(ApiError::internal(format!(
                "{id}: its folder cannot be read"
            )));
        };
        live.download(&entry.dir, sweep, &file)
            .map_err(|e| ApiError::internal(e.to_string()))?
            .ok_or_else(|| {
                ApiError::not_found(format!(
                    "{id} has no {file} yet (no job has finished, or the sweep has no mesh)"
                ))
            })
    })
    .await??;
    let content_type = if q.file.ends_with(".toml") {
        "text/plain; charset=utf-8"
    } else {
        "application/vnd.apache.parquet"
    };
    let mut response = (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        bytes,
    )
        .into_response();
    response.headers_mut().insert(
        header::CONTENT_DISPOSITION,
        attachment(&format!("{}-{}", file_stem(&q.id), q.file)),
    );
    Ok(response)
}

#[derive(Debug, Deserialize)]
struct PointQuery {
    id: String,
    point: u32,
}

/// The rows of a grid point's realizations: column names and, per realization, its values
/// as text.
async fn api_point(
    State(state): Shared,
    Query(q): Query<PointQuery>,
) -> Result<Response, ApiError> {
    let entry = state.entry(&q.id).await?;
    let view = state.views.figures(&entry.dir).await?;
    let (id, point) = (q.id.clone(), q.point);
    // The view is shared, not copied: a running sweep's holds every record read so far.
    let (batch, realizations) =
        blocking(move || point_rows(&view, &entry.dir, &id, point)).await??;
    let (columns, rows) = table_text(&batch)?;
    Ok(axum::Json(json!({
        "point": q.point,
        "realizations": realizations,
        "columns": columns,
        "rows": rows,
    }))
    .into_response())
}

/// The `runs.parquet` rows of grid point `point` of the folder `dir` (sweep `id`), and the
/// sweep's realizations.
fn point_rows(
    view: &FigureView,
    dir: &std::path::Path,
    id: &str,
    point: u32,
) -> Result<(RecordBatch, u32), ApiError> {
    let Some((sweep, live)) = &view.folder else {
        let why = view.diagrams.as_ref().err().map(ToString::to_string);
        return Err(ApiError::internal(format!(
            "{id}: its folder cannot be read: {}",
            why.unwrap_or_default()
        )));
    };
    let points = sweep.points.len();
    if point as usize >= points {
        return Err(ApiError::not_found(format!(
            "{id} has {points} grid points (0 to {}); there is no point {point}",
            points.saturating_sub(1),
        )));
    }
    let rows = live
        .point_rows(dir, sweep, point)
        .map_err(|e| ApiError::internal(e.to_string()))?;
    Ok((rows, sweep.realizations))
}

/// A batch as column names and rows of display text (nulls empty).
fn table_text(batch: &RecordBatch) -> Result<(Vec<String>, Vec<Vec<String>>), ApiError> {
    let options = FormatOptions::default().with_null("");
    let formatters = batch
        .columns()
        .iter()
        .map(|c| ArrayFormatter::try_new(c.as_ref(), &options))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| ApiError::internal(e.to_string()))?;
    let columns = batch
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    let rows = (0..batch.num_rows())
        .map(|i| formatters.iter().map(|f| f.value(i).to_string()).collect())
        .collect();
    Ok((columns, rows))
}

#[derive(Debug, Deserialize)]
struct ReplayQuery {
    id: String,
    point: u32,
    realization: u32,
    what: Image,
}

/// A job's replay as an image: its snapshot (PNG) or animation (GIF).
async fn api_replay(
    State(state): Shared,
    Query(q): Query<ReplayQuery>,
) -> Result<Response, ApiError> {
    let entry = state.entry(&q.id).await?;
    let bytes = state
        .replays
        .image(&entry.dir, q.point, q.realization, q.what)
        .await?;
    Ok((
        [
            (header::CONTENT_TYPE, q.what.content_type()),
            (header::CACHE_CONTROL, "max-age=3600"),
        ],
        bytes,
    )
        .into_response())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The docs name every route of the router, with its query: the guide's serve page in
    /// full, the README by path.
    #[test]
    fn the_guide_and_the_readme_name_every_route() {
        // A table cell writes the `|` of a query as `\|`.
        let guide = include_str!("../../../docs/guide/serve.md").replace("\\|", "|");
        let readme = include_str!("../../../README.md");
        for route in Route::iter() {
            assert!(
                guide.contains(&format!("`{}`", route.usage())),
                "docs/guide/serve.md does not list `{}`",
                route.usage()
            );
            let path = route.usage().split('?').next().unwrap();
            assert!(readme.contains(path), "README.md does not name {path}");
        }
    }
}
