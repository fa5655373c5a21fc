//! A sweep's `summary.parquet` as figures need it: numeric columns, grid axes (numbers, or
//! choices written as text such as `noise_scheme`), title.

use std::path::{Path, PathBuf};

use arrow::array::{Array, RecordBatch, StringArray};
use arrow::datatypes::DataType;
use flocksweep_model::params::PARAMS;
use flocksweep_model::{ModelKind, OBSERVABLES};
use flocksweep_sweep::Sweep;
use flocksweep_sweep::folder::SweepDir;
use flocksweep_sweep::folder::store::{f64_column, read_parquet};
use flocksweep_sweep::spec::PARAM_NAMES;

use crate::error::{PlotError, Result};
use crate::style::{fmt_num, obs_label, obs_symbol, param_symbol};

/// A parameter that varies over the sweep: a number, or a choice written as text.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Axis {
    /// Column name (`r`, `k`, `noise`, `noise_scheme`, …).
    pub(crate) name: String,
    /// Its distinct values, ascending; empty on a text axis.
    pub(crate) values: Vec<f64>,
    /// A text axis's distinct values (`drift-d`, …), in the order the rows first hold them
    /// (the spec's); empty on a numeric axis.
    pub(crate) texts: Vec<String>,
}

impl Axis {
    /// How many values it has.
    pub(crate) fn count(&self) -> usize {
        if self.is_text() {
            self.texts.len()
        } else {
            self.values.len()
        }
    }

    /// Whether its values are text, so that it can be a series or held, but not drawn along.
    pub(crate) fn is_text(&self) -> bool {
        !self.texts.is_empty()
    }

    /// Value `i` as figures write it: `0.04`, `drift-d`.
    pub(crate) fn show(&self, i: usize) -> String {
        if self.is_text() {
            self.texts[i].clone()
        } else {
            fmt_num(self.values[i], 4)
        }
    }

    /// Value `i` with the parameter's symbol, for subtitles and legends: "K = 0.2", "noise
    /// scheme = drift-d".
    pub(crate) fn describe(&self, i: usize) -> String {
        if self.is_text() {
            format!("{} = {}", param_symbol(&self.name), self.texts[i])
        } else {
            Summary::describe(&self.name, self.values[i])
        }
    }

    /// The values `levels` (indices), as a list: "0.04, 0.08", "drift-d, drift-sqrt2d".
    pub(crate) fn list(&self, levels: &[usize]) -> String {
        let shown: Vec<String> = levels.iter().map(|&i| self.show(i)).collect();
        shown.join(", ")
    }
}

/// The contents of `summary.parquet`.
#[derive(Debug, Clone)]
pub(crate) struct Summary {
    /// The file read.
    pub(crate) path: PathBuf,
    /// A refining sweep's mesh written after a level while the next runs: (that level, the
    /// finest level).
    pub(crate) partial: Option<(u8, u8)>,
    /// The summary of a sweep still running, made from its checkpoints: (jobs done, jobs).
    pub(crate) running: Option<(u64, u64)>,
    /// The spec's `name`.
    pub(crate) name: String,
    /// The spec's `description`.
    pub(crate) description: String,
    /// The model of the first row (flocking where the file has no model column).
    pub(crate) model: ModelKind,
    /// Number of rows (grid points).
    pub(crate) rows: usize,
    /// Every numeric column, cast to f64.
    columns: Vec<(String, Vec<Option<f64>>)>,
    /// Every text column (a choice parameter such as `noise_scheme`, the model).
    texts: Vec<(String, Vec<Option<String>>)>,
    /// Varying parameters, in canonical order.
    pub(crate) axes: Vec<Axis>,
}

/// Statistics stored per observable, in column-name order.
pub(crate) const STATS: [&str; 5] = ["mean", "std", "sem", "min", "max"];

/// Which error bars to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ErrorBars {
    /// Standard error of the mean over realizations.
    Sem,
    /// Standard deviation over realizations.
    Std,
    /// None.
    None,
}

/// An observable to draw: the column with its values and the column of its error bars.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Obs {
    /// Base name (`theta_err`), for symbols and scale choices.
    pub(crate) base: String,
    /// Column drawn (`theta_err_mean`).
    pub(crate) column: String,
    /// Column of the error bars (`theta_err_sem`), if any.
    pub(crate) err: Option<String>,
    /// Without an `err` column, on a refining sweep's mesh: the columns of each computed
    /// node's interval of the mean (`theta_err_mean_lo`, `theta_err_mean_hi`), whose half-width
    /// is the error bar.
    pub(crate) bounds: Option<(String, String)>,
    /// Axis label.
    pub(crate) label: String,
    /// Short symbol.
    pub(crate) symbol: String,
}

impl Summary {
    /// Reads `DIR/mesh.parquet` when a refining sweep wrote one (every point of the full
    /// mesh), else `DIR/summary.parquet`, or the file itself when given one.
    pub(crate) fn read(dir: &Path) -> Result<Summary> {
        let path = if dir.extension().is_some_and(|e| e == "parquet") {
            dir.to_path_buf()
        } else if SweepDir::of(dir).mesh().is_file() {
            SweepDir::of(dir).mesh()
        } else {
            SweepDir::of(dir).summary()
        };
        if !path.is_file() {
            return Err(PlotError::NoSummary {
                path,
                dir: dir.to_path_buf(),
            });
        }
        let (batches, meta) = read_parquet(&path).map_err(PlotError::Read)?;
        Summary::from_batches(path, &batches, &meta)
    }

    /// The summary held in `batches` (a `summary.parquet` or `mesh.parquet` in memory, with
    /// its key-value metadata); `path` is where it stands for, for messages and the spec.
    pub(crate) fn from_batches(
        path: PathBuf,
        batches: &[RecordBatch],
        meta: &[(String, String)],
    ) -> Result<Summary> {
        let rows: usize = batches.iter().map(|b| b.num_rows()).sum();
        if rows == 0 {
            return Err(PlotError::Empty { path, what: "rows" });
        }
        let schema = batches[0].schema();
        let mut columns = Vec::new();
        let mut texts = Vec::new();
        for field in schema.fields() {
            if !field.data_type().is_numeric() {
                texts.extend(text_column(batches, field.name()).map(|t| (field.name().clone(), t)));
                continue;
            }
            let mut all = Vec::with_capacity(rows);
            for b in batches {
                let col = f64_column(b, field.name()).ok_or_else(|| PlotError::Column {
                    path: path.clone(),
                    column: field.name().clone(),
                    problem: "cannot be read as numbers",
                })?;
                all.extend(col);
            }
            columns.push((field.name().clone(), all));
        }
        let model = batches[0]
            .column_by_name("model")
            .and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned())
            .filter(|a| !a.is_empty() && a.is_valid(0))
            .map_or(
                Some(flocksweep_model::Params::paper_defaults().model),
                |a| ModelKind::from_name(a.value(0)),
            )
            .ok_or_else(|| PlotError::Column {
                path: path.clone(),
                column: "model".into(),
                problem: "names a model this build does not know",
            })?;
        let spec_text = meta
            .iter()
            .find(|(k, _)| k == "flocksweep.spec")
            .map(|(_, v)| v.clone())
            .or_else(|| {
                std::fs::read_to_string(path.with_file_name(flocksweep_sweep::folder::SPEC_FILE))
                    .ok()
            });
        let sweep = spec_text.and_then(|t| Sweep::from_str(&t, &path.display().to_string()).ok());
        let folder = path
            .parent()
            .and_then(|p| p.file_name())
            .map_or_else(|| "sweep".to_string(), |n| n.to_string_lossy().into_owned());
        let (name, description) = match sweep {
            Some(s) => (s.name, s.description),
            None => (folder, String::new()),
        };
        let meta_value = |key: &str| meta.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str());
        let partial = match (
            meta_value("flocksweep.mesh_complete"),
            meta_value("flocksweep.mesh_level").and_then(|v| v.parse().ok()),
            meta_value("flocksweep.mesh_levels").and_then(|v| v.parse().ok()),
        ) {
            (Some("false"), Some(l), Some(n)) => Some((l, n)),
            _ => None,
        };
        let running = meta_value(flocksweep_sweep::inspect::live::JOBS_SO_FAR)
            .and_then(|v| v.split_once('/'))
            .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)));
        let mut summary = Summary {
            path,
            partial,
            running,
            name,
            description,
            model,
            rows,
            columns,
            texts,
            axes: Vec::new(),
        };
        summary.axes = PARAM_NAMES
            .iter()
            .filter_map(|&p| {
                let (values, texts) = match summary.column(p) {
                    Some(col) => (distinct(col), Vec::new()),
                    None if is_choice(p) => (Vec::new(), summary.distinct_texts(p)?),
                    None => return None,
                };
                let axis = Axis {
                    name: p.to_string(),
                    values,
                    texts,
                };
                (axis.count() > 1).then_some(axis)
            })
            .collect();
        Ok(summary)
    }

    /// The distinct values of the text column `name`, in the order the rows first hold them.
    fn distinct_texts(&self, name: &str) -> Option<Vec<String>> {
        let mut seen: Vec<String> = Vec::new();
        for t in self.text(name)?.iter().flatten() {
            if !seen.contains(t) {
                seen.push(t.clone());
            }
        }
        Some(seen)
    }

    /// Each row's value of `axis` as an index into its values (None where a row has none).
    pub(crate) fn levels(&self, axis: &Axis) -> Vec<Option<usize>> {
        if axis.is_text() {
            let col = self.text(&axis.name).unwrap_or_default();
            col.iter()
                .map(|t| axis.texts.iter().position(|v| Some(v) == t.as_ref()))
                .collect()
        } else {
            let col = self.column(&axis.name).unwrap_or_default();
            col.iter().map(|v| index_of(&axis.values, (*v)?)).collect()
        }
    }

    /// Whether a grid axis with numeric values varies, so that a figure has something to be
    /// drawn along.
    pub(crate) fn has_numeric_axis(&self) -> bool {
        self.axes.iter().any(|a| !a.is_text())
    }

    /// A column by name.
    pub(crate) fn column(&self, name: &str) -> Option<&[Option<f64>]> {
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// A text column by name (`noise_scheme`).
    pub(crate) fn text(&self, name: &str) -> Option<&[Option<String>]> {
        self.texts
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// A grid axis by name.
    pub(crate) fn axis(&self, name: &str) -> Option<&Axis> {
        self.axes.iter().find(|a| a.name == name)
    }

    /// Observables that have statistics columns (`theta_err`, `clusters`, …), then the other
    /// per-point columns that are not parameters.
    pub(crate) fn observables(&self) -> Vec<String> {
        // Columns without a single value (the aggregation radius of a flocking sweep) are
        // not offered.
        let has_data = |v: &[Option<f64>]| v.iter().any(Option::is_some);
        let mut out: Vec<String> = self
            .columns
            .iter()
            .filter(|(_, v)| has_data(v))
            .filter_map(|(n, _)| n.strip_suffix("_mean").map(str::to_string))
            .collect();
        for (n, v) in &self.columns {
            let is_stat = STATS.iter().any(|s| {
                n.strip_suffix(&format!("_{s}"))
                    .is_some_and(|b| out.iter().any(|o| o == b))
            });
            // The ends of mesh.parquet's intervals go with their column.
            let is_bound = ["_lo", "_hi"]
                .iter()
                .any(|s| n.strip_suffix(s).is_some_and(|b| self.column(b).is_some()));
            if !is_stat
                && !is_bound
                && !PARAM_NAMES.contains(&n.as_str())
                && n != "point"
                && has_data(v)
            {
                out.push(n.clone());
            }
        }
        out
    }

    /// The range of the `realizations` column, for notes.
    pub(crate) fn realizations(&self) -> Option<(f64, f64)> {
        let vals: Vec<f64> = self
            .column("realizations")?
            .iter()
            .flatten()
            .copied()
            .collect();
        let lo = vals.iter().copied().reduce(f64::min)?;
        let hi = vals.iter().copied().reduce(f64::max)?;
        Some((lo, hi))
    }

    /// A value of parameter `name` that is the same on every row, for subtitles.
    pub(crate) fn fixed_value(&self, name: &str) -> Option<f64> {
        let values = distinct(self.column(name)?);
        (values.len() == 1).then(|| values[0])
    }

    /// A value of the numeric or text parameter `name` that is the same on every row, as
    /// written: `0.1`, `drift-d`.
    fn fixed_shown(&self, name: &str) -> Option<String> {
        if let Some(v) = self.fixed_value(name) {
            return Some(v.to_string());
        }
        let texts = self.distinct_texts(name)?;
        (texts.len() == 1).then(|| texts[0].clone())
    }

    /// Resolves an observable given on the command line: a base name (`theta_err`, with the
    /// aliases `C_a` and `lambda2`), or a column such as `theta_err_max` or `sync_fraction`.
    pub(crate) fn obs(&self, name: &str, errors: ErrorBars) -> Result<Obs> {
        let lower = name.to_ascii_lowercase();
        let base = OBSERVABLES
            .iter()
            .find(|def| def.aliases.contains(&lower.as_str()))
            .map_or(lower.as_str(), |def| def.name);
        if self.column(&format!("{base}_mean")).is_some() {
            let err = match errors {
                ErrorBars::Sem => Some(format!("{base}_sem")),
                ErrorBars::Std => Some(format!("{base}_std")),
                ErrorBars::None => None,
            }
            .filter(|c| self.column(c).is_some());
            let (lo, hi) = (format!("{base}_mean_lo"), format!("{base}_mean_hi"));
            let bounds = (err.is_none()
                && errors != ErrorBars::None
                && self.column(&lo).is_some()
                && self.column(&hi).is_some())
            .then_some((lo, hi));
            return Ok(Obs {
                base: base.to_string(),
                column: format!("{base}_mean"),
                err,
                bounds,
                label: obs_label(base),
                symbol: obs_symbol(base).to_string(),
            });
        }
        if self.column(base).is_some() && !PARAM_NAMES.contains(&base) {
            let (stem, stat) = STATS
                .iter()
                .find_map(|s| base.strip_suffix(&format!("_{s}")).map(|b| (b, *s)))
                .unwrap_or((base, ""));
            let what = match stat {
                "std" => " (std. dev.)",
                "sem" => " (s.e.m.)",
                "min" => " (min.)",
                "max" => " (max.)",
                _ => "",
            };
            return Ok(Obs {
                base: stem.to_string(),
                column: base.to_string(),
                err: None,
                bounds: None,
                label: format!("{}{what}", obs_label(stem)),
                symbol: format!("{}{what}", obs_symbol(stem)),
            });
        }
        Err(PlotError::UnknownObservable {
            path: self.path.clone(),
            name: name.to_string(),
            known: self.observables(),
        })
    }

    /// Resolves a parameter given on the command line (`r`, `K`, `D`, `noise`, …) to a grid
    /// axis; `flag` names the option in the error.
    pub(crate) fn param(&self, name: &str, flag: &str) -> Result<String> {
        let lower = name.to_ascii_lowercase();
        let p = PARAMS
            .iter()
            .find(|def| def.aliases.contains(&lower.as_str()))
            .map_or(lower.as_str(), |def| def.name);
        if self.axis(p).is_some() {
            return Ok(p.to_string());
        }
        let why = match self.fixed_shown(p) {
            Some(v) => format!("{p} is fixed at {v} in this sweep"),
            // The model is text too, but plot draws no axis of it.
            None if self.text(p).is_some() => format!("plot draws no axis of {p}"),
            None => format!(
                "no such parameter{}",
                flocksweep_model::suggest::did_you_mean(name, PARAMS.iter().map(|d| d.name))
            ),
        };
        Err(PlotError::NotAnAxis {
            path: self.path.clone(),
            flag: flag.to_string(),
            name: name.to_string(),
            why,
            axes: self.axis_names(),
        })
    }

    /// The grid axes, comma separated, or "none": what a flag may name.
    pub(crate) fn axis_names(&self) -> String {
        let axes: Vec<&str> = self.axes.iter().map(|a| a.name.as_str()).collect();
        if axes.is_empty() {
            "none".to_string()
        } else {
            axes.join(", ")
        }
    }

    /// "K = 0.2" for a parameter value.
    pub(crate) fn describe(name: &str, v: f64) -> String {
        format!("{} = {}", param_symbol(name), fmt_num(v, 4))
    }
}

/// Whether the parameter `name` is a choice written as text (`noise_scheme`), which can be a
/// grid axis; the model, also text, is not one.
fn is_choice(name: &str) -> bool {
    flocksweep_model::params::param(name)
        .is_some_and(|def| matches!(def.field, flocksweep_model::params::ParamField::Choice(..)))
}

/// The column `name` of every batch as text, where it reads as text.
fn text_column(batches: &[RecordBatch], name: &str) -> Option<Vec<Option<String>>> {
    let mut all = Vec::new();
    for b in batches {
        let cast = arrow::compute::cast(b.column_by_name(name)?, &DataType::Utf8).ok()?;
        let a = cast.as_any().downcast_ref::<StringArray>()?;
        all.extend((0..a.len()).map(|i| a.is_valid(i).then(|| a.value(i).to_string())));
    }
    Some(all)
}

/// Distinct non-null values, ascending.
pub(crate) fn distinct(col: &[Option<f64>]) -> Vec<f64> {
    let mut v: Vec<f64> = col
        .iter()
        .flatten()
        .copied()
        .filter(|x| !x.is_nan())
        .collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// Index of `v` in ascending `values` (exact match, as grid values are computed once).
pub(crate) fn index_of(values: &[f64], v: f64) -> Option<usize> {
    values.binary_search_by(|x| x.total_cmp(&v)).ok()
}
