//! The HTML of the index and of a sweep's page (maud escapes every value). The pages work
//! as they load; `assets/app.js` keeps them live and handles clicks.

use flocksweep_sweep::inspect::status::format_rate;
use maud::{DOCTYPE, Markup, html};
use serde_json::{Value, json};

use crate::catalog::Entry;
use crate::views::{FigureView, StatusView};

fn head(title: &str) -> Markup {
    html! {
        head {
            meta charset="utf-8";
            meta name="viewport" content="width=device-width, initial-scale=1";
            title { (title) }
            link rel="stylesheet" href="/assets/style.css";
            script src="/assets/app.js" defer {}
        }
    }
}

/// "12/40" with a bar, "–" where unknown.
fn progress(row: &Value) -> Markup {
    let (Some(done), Some(total)) = (row["done"].as_u64(), row["total"].as_u64()) else {
        return html! { "–" };
    };
    // A refining sweep counts against the jobs of its levels so far, not its full mesh.
    let (of, mesh) = match row["level"]["jobs_so_far"].as_u64() {
        Some(so_far) => (so_far, Some(total)),
        None => (total, None),
    };
    let pct = 100.0 * done as f64 / of.max(1) as f64;
    html! {
        span.count { (done) "/" (of) }
        span.bar { span.fill style=(format!("width:{pct:.1}%")) {} }
        @if let Some(m) = mesh { br; span.mesh { "of a " (m) "-job mesh" } }
    }
}

fn level_text(row: &Value) -> String {
    match &row["level"] {
        Value::Object(l) => format!(
            "{} of {}{}",
            l["level"],
            l["levels"],
            if l["complete"] == json!(true) {
                " (done)"
            } else {
                ""
            }
        ),
        _ => "–".into(),
    }
}

fn throughput_text(row: &Value) -> String {
    row["throughput"]
        .as_f64()
        .map_or("–".into(), |t| format!("{} jobs/s", format_rate(t)))
}

fn eta_text(row: &Value) -> String {
    if row["final"] == json!(true) {
        return "finished".into();
    }
    let eta = row["eta"].as_str().unwrap_or("–");
    match &row["level"] {
        Value::Object(l) if l["complete"] != json!(true) => format!("{eta} (this level)"),
        _ => eta.to_string(),
    }
}

/// The rows of the index table, for the script to swap in.
pub(crate) fn index_rows(rows: &[Value]) -> Markup {
    html! {
        @for row in rows { (index_row(row)) }
        @if rows.is_empty() {
            tr.empty { td colspan="8" { "No sweep folder (a folder with a spec.toml) here yet." } }
        }
    }
}

/// One row of the index table.
fn index_row(row: &Value) -> Markup {
    let id = row["id"].as_str().unwrap_or("");
    html! {
        tr data-id=(id) {
            td.name { a href=(format!("/sweep/{}", urlencode(id))) { (row["name"].as_str().unwrap_or(id)) } br; span.id { (id) } }
            td.description { (row["description"].as_str().unwrap_or("")) }
            td.done { (progress(row)) }
            td.failed { (row["failed"].as_u64().map_or("–".into(), |f| f.to_string())) }
            td.level { (level_text(row)) }
            td.throughput { (throughput_text(row)) }
            td.eta { (eta_text(row)) }
            td.running {
                @if let Some(r) = row["running"].as_str() { span.live title=(r) { "running" } }
                @else if let Some(e) = row["error"].as_str() { span.error title=(e) { "unreadable" } }
                @else { "–" }
            }
        }
    }
}

/// The index: every sweep under the roots (as the command line named them, without a path
/// of this machine: `catalog::shown_root`).
pub(crate) fn index(roots: &[String], rows: &[Value]) -> Markup {
    html! {
        (DOCTYPE)
        html lang="en" {
            (head("flocksweep: sweeps"))
            body data-page="index" {
                header { h1 { "flocksweep" } p.roots { "Sweep folders under " (roots.join(", ")) } }
                main {
                    table #sweeps {
                        thead { tr {
                            th { "sweep" } th { "description" } th { "done / total" } th { "failed" }
                            th { "refine level" } th { "throughput" } th { "time left" } th { "running" }
                        } }
                        tbody { (index_rows(rows)) }
                    }
                    p.note #updated { "Updates by itself every 2 s." }
                }
            }
        }
    }
}

/// The figures' numbers, names and sizes, for the script.
pub(crate) fn figure_list(view: &FigureView) -> Value {
    match &view.diagrams {
        Ok(d) => Value::Array(
            d.figures()
                .iter()
                .enumerate()
                .map(|(n, f)| {
                    json!({
                        "n": n,
                        "name": f.name,
                        "observable": f.observable,
                        "width": f.size.0,
                        "height": f.size.1,
                    })
                })
                .collect(),
        ),
        Err(_) => Value::Array(Vec::new()),
    }
}

/// The observables a figure can be drawn for, for the page's selectors.
pub(crate) fn observable_list(view: &FigureView) -> Value {
    match &view.diagrams {
        Ok(d) => json!(d.observables()),
        Err(_) => json!([]),
    }
}

/// "diagram updates at the next checkpoint (≤ 12 s)" while a running shard holds jobs not
/// yet checkpointed: the count beside it is live, the diagram is not.
fn checkpoint_note(row: &Value) -> Option<String> {
    let next = row["next_checkpoint_in"].as_f64()?;
    Some(format!(
        "diagram updates at the next checkpoint (≤ {} s)",
        next.ceil().max(1.0)
    ))
}

/// The status line of a sweep's page.
pub(crate) fn status_line(row: &Value) -> Markup {
    let finished = row["final"] == json!(true);
    html! {
        span.done { (progress(row)) }
        @if let Some(note) = checkpoint_note(row) { " done, " span.next-checkpoint { (note) } }
        " · failed " span.failed { (row["failed"].as_u64().map_or("–".into(), |f| f.to_string())) }
        @if row["level"].is_object() { " · refine level " span.level { (level_text(row)) } }
        " · " span.throughput { (throughput_text(row)) }
        @if finished { " · " span.eta { "finished" } }
        @else { " · time left " span.eta { (eta_text(row)) } }
        " · " span.running {
            @if let Some(r) = row["running"].as_str() { span.live title=(r) { "running" } }
            @else { "not running" }
        }
    }
}

/// A sweep's page: status, diagrams, the point panel, spec and provenance.
pub(crate) fn sweep(
    entry: &Entry,
    status: &StatusView,
    figures: &FigureView,
    row: &Value,
) -> Markup {
    let title = if status.description.is_empty() {
        status.name.clone()
    } else {
        status.description.clone()
    };
    html! {
        (DOCTYPE)
        html lang="en" {
            (head(&format!("{} · flocksweep", status.name)))
            body data-page="sweep" data-id=(entry.id) data-version=(figures.version.to_string()) {
                header {
                    p.crumbs { a href="/" { "all sweeps" } " / " (entry.id) }
                    h1 { (title) }
                    p #status { (status_line(row)) }
                    @if let Err(e) = &status.report { p.error { (e) } }
                }
                    (downloads(entry, figures))
                main.sweep {
                    section #diagrams data-observables=(observable_list(figures).to_string()) {
                        @match &figures.diagrams {
                            Ok(d) => {
                                @if d.figures().is_empty() { p.empty { "A sweep of one point has no diagram." } }
                                @for (n, f) in d.figures().iter().enumerate() {
                                    figure {
                                        img.diagram data-n=(n) data-obs=(f.observable) alt=(f.name) width=(f.size.0) height=(f.size.1)
                                            src=(format!("/api/figure?id={}&n={n}&v={}", urlencode(&entry.id), figures.version));
                                        figcaption { (f.name) }
                                    }
                                }
                            }
                            Err(e) => { p.empty { "No diagram yet: " (e) } }
                        }
                    }
                    section #point {
                        h2 { "Point" }
                        p #point-hint { "Hover a diagram for its values; click a point to see its realizations and replay one." }
                        div.point-body {
                            div #point-rows {}
                            div #replay {}
                        }
                    }
                    details #spec open {
                        summary { "Spec (" (entry.id) "/" (flocksweep_sweep::folder::SPEC_FILE) ")" }
                        pre { (status.spec_text) }
                    }
                    details #provenance {
                        summary { "Provenance" }
                        @match &status.provenance {
                            Some(p) => pre { (p) },
                            None => p { "Written into the final files when the sweep finishes." },
                        }
                    }
                }
            }
        }
    }
}

/// The links to a sweep's files: its tables (so far, while it runs) and its spec.
fn downloads(entry: &Entry, figures: &FigureView) -> Markup {
    use flocksweep_sweep::folder::{MESH_FILE, RUNS_FILE, SPEC_FILE, SUMMARY_FILE};
    let refining = figures
        .folder
        .as_ref()
        .is_some_and(|(sweep, _)| sweep.refine.is_some());
    let files: Vec<&str> = [SUMMARY_FILE, RUNS_FILE, SPEC_FILE]
        .into_iter()
        .chain(refining.then_some(MESH_FILE))
        .collect();
    html! {
        p #downloads {
            "Download: "
            @for (i, f) in files.iter().enumerate() {
                @if i > 0 { " · " }
                a.download href=(format!("/api/download?id={}&file={f}", urlencode(&entry.id))) data-file=(f) { (f) }
            }
            @if !flocksweep_sweep::inspect::live::is_final(&entry.dir) {
                span.note { " (the tables of the jobs checkpointed so far)" }
            }
        }
    }
}

/// `id` as a query value (ids are folder names: letters, digits and a few signs).
pub(crate) fn urlencode(id: &str) -> String {
    let mut out = String::new();
    for b in id.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~/".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}
