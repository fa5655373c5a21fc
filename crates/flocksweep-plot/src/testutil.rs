//! Test inputs (hand-built `summary.parquet` files and run folders) and image checks.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array, StringArray, UInt32Array, UInt64Array};
use arrow::datatypes::DataType;
use arrow::record_batch::RecordBatch;
use flocksweep_model::{ModelKind, Params, Seeds, State, obs};
use flocksweep_sweep::folder::states::StatesWriter;
use flocksweep_sweep::folder::store::write_parquet;
use flocksweep_sweep::folder::summary::summary_schema;
use flocksweep_sweep::spec::PARAM_NAMES;

/// Writes `dir/summary.parquet` for the product of `axes` (name, values; the last varies
/// fastest), with smooth made-up observables, and the spec as metadata.
pub(crate) fn write_summary(dir: &Path, axes: &[(&str, Vec<f64>)]) {
    write_summary_described(dir, axes, "A made-up sweep for tests");
}

/// [`write_summary`] with the spec's `description`.
pub(crate) fn write_summary_described(dir: &Path, axes: &[(&str, Vec<f64>)], description: &str) {
    let axes: Vec<(&str, Vec<Val>)> = axes.iter().map(|(n, v)| (*n, nums(v))).collect();
    let spec = format!(
        "version = 1\nname = \"test-sweep\"\ndescription = \"{description}\"\n\
         realizations = 4\n\n[grid]\n{}\n",
        spec_lines(&axes, true)
    );
    write_points(dir, &grid_points(&axes), spec);
}

/// A value of a test grid's axis: a number, or a choice's name (`noise_scheme`'s `drift-d`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Val {
    /// A number.
    Num(f64),
    /// A name, written as text.
    Text(&'static str),
}

/// Numbers as axis values.
pub(crate) fn nums(values: &[f64]) -> Vec<Val> {
    values.iter().map(|&v| Val::Num(v)).collect()
}

/// Names as axis values.
pub(crate) fn texts(values: &[&'static str]) -> Vec<Val> {
    values.iter().map(|&v| Val::Text(v)).collect()
}

/// Writes `dir/summary.parquet` for a spec of `[grid]` axes `grid` and the `[[cases]]` blocks
/// `cases` (each a small grid crossed with `grid`, the blocks concatenated in order, as the
/// sweep expands them; none: the grid alone), with the made-up observables of
/// [`write_summary`], scaled by [`scheme_factor`] under a noise scheme.
pub(crate) fn write_cases(dir: &Path, grid: &[(&str, Vec<Val>)], cases: &[Vec<(&str, Vec<Val>)>]) {
    let mut points = Vec::new();
    let mut blocks = String::new();
    let grid_alone = [Vec::new()];
    let cases = if cases.is_empty() {
        &grid_alone[..]
    } else {
        cases
    };
    for case in cases {
        let mut axes: Vec<(&str, Vec<Val>)> = case.iter().chain(grid).cloned().collect();
        axes.sort_by_key(|(n, _)| PARAM_NAMES.iter().position(|p| p == n));
        points.extend(grid_points(&axes));
        if !case.is_empty() {
            blocks.push_str(&format!("\n[[cases]]\n{}\n", spec_lines(case, false)));
        }
    }
    let spec = format!(
        "version = 1\nname = \"test-cases\"\ndescription = \"Cases for tests\"\n\
         realizations = 4\n\n[grid]\n{}\n{blocks}",
        spec_lines(grid, true)
    );
    write_points(dir, &points, spec);
}

/// The spec's lines of `axes`: `name = [values]` (a lone value as a scalar unless `lists`).
fn spec_lines(axes: &[(&str, Vec<Val>)], lists: bool) -> String {
    let lines: Vec<String> = axes
        .iter()
        .map(|(name, values)| {
            let list: Vec<String> = values
                .iter()
                .map(|v| match v {
                    Val::Num(x) => format!("{x:?}"),
                    Val::Text(t) => format!("{t:?}"),
                })
                .collect();
            if list.len() == 1 && !lists {
                format!("{name} = {}", list[0])
            } else {
                format!("{name} = [{}]", list.join(", "))
            }
        })
        .collect();
    lines.join("\n")
}

/// Writes `dir/summary.parquet` with a row per point of `points` (the parameters each sets;
/// the others at their defaults) and `spec` as its metadata.
fn write_points(dir: &Path, points: &[Vec<(String, Val)>], spec: String) {
    std::fs::create_dir_all(dir).unwrap();
    let defaults = [
        ("n", 100.0),
        ("l", 10.0),
        ("v", 0.1),
        ("r", 2.0),
        ("k", 1.0),
        ("noise", 0.0),
        ("dt", 0.01),
        ("t_end", 500.0),
        ("sample_every", 10.0),
        ("a", 1.0),
        ("b", 1.0),
        ("window", 0.05),
    ];
    let param = |p: &[(String, Val)], name: &str| match p.iter().find(|(n, _)| n == name) {
        Some((_, Val::Num(v))) => *v,
        _ => defaults.iter().find(|(n, _)| *n == name).unwrap().1,
    };
    // A parameter written as text (a choice such as noise_scheme): the point's, else its
    // default.
    let text = |p: &[(String, Val)], name: &str| match p.iter().find(|(n, _)| n == name) {
        Some((_, Val::Text(t))) => t.to_string(),
        _ => flocksweep_model::params::param(name)
            .map(|d| d.default_value().to_string())
            .unwrap_or_default(),
    };
    let obs = |p: &[(String, Val)], name: &str| {
        let scheme = text(p, "noise_scheme");
        made_up(name, param(p, "r"), param(p, "k"), param(p, "noise"))
            .map(|v| v * scheme_factor(&scheme))
    };
    let schema = summary_schema();
    let n = points.len();
    let columns: Vec<ArrayRef> = schema
        .fields()
        .iter()
        .map(|f| -> ArrayRef {
            let name = f.name().as_str();
            match (name, f.data_type()) {
                ("model", _) => Arc::new(StringArray::from_iter_values((0..n).map(|_| "flocking"))),
                (_, DataType::Utf8) => Arc::new(StringArray::from_iter_values(
                    points.iter().map(|p| text(p, name)),
                )),
                ("point", _) => Arc::new(UInt32Array::from_iter_values(0..n as u32)),
                ("realizations", _) => Arc::new(UInt32Array::from_iter_values((0..n).map(|_| 4))),
                ("failed", _) => Arc::new(UInt32Array::from_iter_values((0..n).map(|_| 0))),
                (_, DataType::UInt32) => Arc::new(UInt32Array::from_iter_values(
                    points.iter().map(|p| param(p, name) as u32),
                )),
                (_, DataType::UInt64) => Arc::new(UInt64Array::from_iter_values(
                    points.iter().map(|p| param(p, name) as u64),
                )),
                _ if defaults.iter().any(|(d, _)| *d == name) => Arc::new(
                    Float64Array::from_iter_values(points.iter().map(|p| param(p, name))),
                ),
                _ => Arc::new(Float64Array::from(
                    points.iter().map(|p| obs(p, name)).collect::<Vec<_>>(),
                )),
            }
        })
        .collect();
    let batch = RecordBatch::try_new(schema.clone(), columns).unwrap();
    write_parquet(
        &dir.join("summary.parquet"),
        schema,
        [batch],
        &[("flocksweep.spec".to_string(), spec)],
    )
    .unwrap();
}

/// The made-up observables' factor under a noise scheme: 1 under the default, so that the
/// rows of each scheme differ where a test sweeps schemes.
pub(crate) fn scheme_factor(scheme: &str) -> f64 {
    match scheme {
        "drift-d" => 0.5,
        "drift-sqrt2d" => 0.25,
        _ => 1.0,
    }
}

/// Every point of the product of `axes` (the last varies fastest), as (name, value) pairs.
fn grid_points(axes: &[(&str, Vec<Val>)]) -> Vec<Vec<(String, Val)>> {
    let mut points: Vec<Vec<(String, Val)>> = vec![Vec::new()];
    for (name, values) in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push((name.to_string(), v.clone()));
                    q
                })
            })
            .collect();
    }
    points
}

/// A made-up value of the summary column `name` at (r, K, D): synchronized (θ_err ~ 1e-12)
/// where K and r are large, 0 where r is tiny, ~1 elsewhere.
fn made_up(name: &str, r: f64, k: f64, d: f64) -> Option<f64> {
    let base = name.rsplit_once('_').map_or(name, |b| b.0);
    let stat = name.rsplit_once('_').map_or("", |b| b.1);
    let is = |o: flocksweep_model::Obs| base == o.name();
    let mean = match () {
        _ if is(obs::THETA_ERR) || is(obs::THETA_ERR_RAW) => {
            if r < 0.6 {
                0.0
            } else if k * r > 2.0 && d == 0.0 {
                1e-12 * (1.0 + r)
            } else {
                (0.5 + d * 5.0) / (1.0 + k * r)
            }
        }
        _ if is(obs::CLUSTERS) => 1.0 + 30.0 * (-(r - 0.5) * 2.0).exp(),
        _ if is(obs::LAMBDA2_G0) => (r - 1.5).max(0.0).powi(2),
        _ if is(obs::SPREAD) => (6.0 - r).max(0.0),
        _ if is(obs::POLARIZATION) => 1.0 - 1.0 / (1.0 + k * r),
        _ => 1.0,
    };
    match stat {
        "mean" | "min" | "max" => Some(mean),
        "std" => Some(mean * 0.2),
        "sem" => Some(mean * 0.1),
        _ => Some(mean),
    }
}

/// Writes a run folder: `observables.json` and `states.parquet` with the given steps, the
/// agents drifting with their headings from a random start.
pub(crate) fn write_run(dir: &Path, model: ModelKind, n: usize, steps: &[u64]) {
    write_run_sinking(dir, model, n, steps, 0.0)
}

/// [`write_run`] with every agent also moving down at speed `sink`, so the flock travels.
pub(crate) fn write_run_sinking(dir: &Path, model: ModelKind, n: usize, steps: &[u64], sink: f64) {
    std::fs::create_dir_all(dir).unwrap();
    let params = Params {
        model,
        n_agents: n,
        ..Params::paper_defaults()
    };
    let start = State::random(&params, &Seeds::common(0, 0));
    let mut w = StatesWriter::create(&dir.join("states.parquet"), params.dt, &[]).unwrap();
    for &s in steps {
        let t = s as f64 * params.dt;
        let theta: Vec<f64> = start.theta().to_vec();
        let x: Vec<f64> = start
            .x()
            .iter()
            .zip(&theta)
            .map(|(x, th)| x + 0.1 * t * th.cos())
            .collect();
        let y: Vec<f64> = start
            .y()
            .iter()
            .zip(&theta)
            .map(|(y, th)| y + 0.1 * t * th.sin() - sink * t)
            .collect();
        w.write(s, &State::from_columns(x, y, theta).unwrap())
            .unwrap();
    }
    w.finish().unwrap();
    let info = serde_json::json!({
        "model": model.name(), "n": n, "l": params.box_side, "v": params.speed,
        "r": params.radius, "k": params.coupling, "noise": params.noise, "dt": params.dt,
        "t_end": params.t_end, "a": params.attraction, "b": params.repulsion, "status": "ok",
    });
    std::fs::write(dir.join("observables.json"), info.to_string()).unwrap();
}

/// What a rendered image holds.
#[derive(Debug)]
pub(crate) struct Pixels {
    /// Width.
    pub(crate) width: u32,
    /// Height.
    pub(crate) height: u32,
    /// RGB bytes, row-major.
    pub(crate) rgb: Vec<u8>,
}

impl Pixels {
    /// Pixels that differ from the top-left (background) pixel.
    pub(crate) fn non_background(&self) -> usize {
        let bg = &self.rgb[..3];
        self.rgb.chunks(3).filter(|p| *p != bg).count()
    }

    /// Distinct colours.
    pub(crate) fn colours(&self) -> usize {
        let mut set: Vec<[u8; 3]> = self.rgb.chunks(3).map(|p| [p[0], p[1], p[2]]).collect();
        set.sort();
        set.dedup();
        set.len()
    }

    /// Dark pixels (text, frames) in the rows [y0, y1).
    pub(crate) fn dark_in_rows(&self, y0: u32, y1: u32) -> usize {
        let w = self.width as usize * 3;
        self.rgb[y0 as usize * w..y1.min(self.height) as usize * w]
            .chunks(3)
            .filter(|p| p.iter().all(|&c| c < 100))
            .count()
    }

    /// The share of the pixels from `(x0, y0)` to `(x1, y1)` (a row or a column, ends included)
    /// that are `rgb`.
    pub(crate) fn share_of(&self, rgb: [u8; 3], (x0, y0): (u32, u32), (x1, y1): (u32, u32)) -> f64 {
        let mut of = 0;
        let mut all = 0;
        for y in y0..=y1.min(self.height - 1) {
            for x in x0..=x1.min(self.width - 1) {
                let i = (y * self.width + x) as usize * 3;
                all += 1;
                of += usize::from(self.rgb[i..i + 3] == rgb);
            }
        }
        of as f64 / all.max(1) as f64
    }

    /// Asserts the image is a real figure: big enough, not blank, not one colour.
    pub(crate) fn assert_drawn(&self, what: &str) {
        assert!(
            self.width >= 400 && self.height >= 300,
            "{what}: {}×{}",
            self.width,
            self.height
        );
        let area = (self.width * self.height) as usize;
        let drawn = self.non_background();
        assert!(
            drawn > area / 50,
            "{what}: only {drawn} of {area} pixels drawn"
        );
        assert!(self.colours() > 8, "{what}: {} colours", self.colours());
    }
}

/// Decodes a PNG file to RGB.
pub(crate) fn read_png(path: &Path) -> Pixels {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    Pixels {
        width: info.width,
        height: info.height,
        rgb: buf,
    }
}

/// Decodes every frame of a GIF to RGB.
pub(crate) fn read_gif(path: &Path) -> Vec<Pixels> {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let mut decoder = options
        .read_info(std::fs::File::open(path).unwrap())
        .unwrap();
    let (w, h) = (decoder.width() as u32, decoder.height() as u32);
    let mut frames = Vec::new();
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((frame.width as u32, frame.height as u32), (w, h));
        let rgb = frame
            .buffer
            .chunks(4)
            .flat_map(|p| [p[0], p[1], p[2]])
            .collect();
        frames.push(Pixels {
            width: w,
            height: h,
            rgb,
        });
    }
    frames
}

/// The message of a bad-input error, or a panic if the error is of another kind.
pub(crate) fn bad_message(e: crate::PlotError) -> String {
    assert!(e.is_bad_input(), "expected bad input, got: {e}");
    e.to_string()
}
