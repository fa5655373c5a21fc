//! Sweep specs: TOML text → [`SweepSpec`] (serde) → validated, expanded [`Sweep`].

use std::collections::BTreeMap;
use std::path::Path;

use flocksweep_model::ParamKind;
use flocksweep_model::Params;
use flocksweep_model::params::{PARAMS, ParamDef, ParamValue, param};
use flocksweep_model::suggest;
use serde::Deserialize;
use sha2::{Digest, Sha256};
use thiserror::Error;

use crate::refine::{Refine, check_levels, parse_table};
use crate::spec::checks::{as_written, check_distinct, check_names, check_repeats};
use crate::spec::grid::{GridError, Value, axis_values, is_axis, scalar};
pub use crate::spec::points::Point;
use crate::spec::points::Points;

/// The parameters a spec may set or sweep, in canonical order (the rows of the model's
/// parameter table). The grid expands axes in this order, the last one varying fastest.
pub use flocksweep_model::params::PARAM_NAMES;

/// The most jobs one spec may expand to.
pub const MAX_JOBS: u64 = 1_000_000_000;

/// The most grid points one spec may expand to (every case together): checked before
/// expanding, so that no spec allocates more than about 2 GB of points.
pub const MAX_POINTS: u64 = 10_000_000;

/// A spec that cannot be used, with the file, key and value at fault.
#[derive(Debug, Error)]
pub enum SpecError {
    /// The file cannot be read.
    #[error("{file}: cannot read the spec: {error}")]
    Read {
        /// The spec file.
        file: String,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The TOML is malformed, or a top-level key is unknown or of the wrong type.
    #[error("{file}: {message}")]
    Toml {
        /// The spec file.
        file: String,
        /// toml's message, with line and column.
        message: String,
    },
    /// A key has an unusable value.
    #[error("{file}: {key} = {value}: {message}")]
    Invalid {
        /// The spec file.
        file: String,
        /// Dotted key, e.g. `grid.r` or `cases[1].k`.
        key: String,
        /// The value as written.
        value: String,
        /// What is wrong and what to do.
        message: String,
    },
}

impl SpecError {
    pub(crate) fn at(
        file: &str,
        key: &str,
        value: impl std::fmt::Display,
        message: &str,
    ) -> SpecError {
        SpecError::Invalid {
            file: file.to_string(),
            key: key.to_string(),
            value: value.to_string().trim().to_string(),
            message: message.to_string(),
        }
    }

    /// Adds the file and key to an axis that cannot be expanded.
    pub(crate) fn located<'a>(
        file: &'a str,
        key: &'a str,
    ) -> impl FnOnce(GridError) -> SpecError + 'a {
        move |e| SpecError::at(file, key, e.value, &e.message)
    }
}

/// How the random streams of a job are chosen (docs/MODEL.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Seeding {
    /// The initial condition and noise depend on (seed, realization) only.
    #[default]
    Common,
    /// They also depend on the job's parameters.
    Independent,
}

/// A sweep spec as written (schema `version = 1`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Schema version; must be 1.
    pub version: u32,
    /// Name of the sweep: the output folder `results/<name>/`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Sweep seed.
    #[serde(default)]
    pub seed: u64,
    /// Realizations per grid point.
    pub realizations: u32,
    /// `"common"` (default) or `"independent"`.
    #[serde(default)]
    pub seeding: Seeding,
    /// Fixed model parameters.
    #[serde(default)]
    pub model: toml::Table,
    /// Axes whose product is the grid.
    #[serde(default)]
    pub grid: toml::Table,
    /// Sub-grids, each crossed with `[grid]`, concatenated.
    #[serde(default)]
    pub cases: Vec<toml::Table>,
    /// Adaptive refinement of a plane of two grid axes (`crate::refine`).
    #[serde(default)]
    pub refine: Option<toml::Table>,
}

/// A validated, expanded sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// Name (output folder).
    pub name: String,
    /// Free text.
    pub description: String,
    /// Sweep seed.
    pub seed: u64,
    /// Realizations per point.
    pub realizations: u32,
    /// Seeding mode.
    pub seeding: Seeding,
    /// Names of the parameters that vary over the grid, in canonical order.
    pub axes: Vec<&'static str>,
    /// The grid points, in expansion order, decoded on demand.
    pub points: Points,
    /// The spec text as read.
    pub spec_text: String,
    /// SHA-256 of the spec text, hex.
    pub spec_hash: String,
    /// `[refine]`: which points are computed, level by level (`None`: every point).
    pub refine: Option<Refine>,
}

impl Sweep {
    /// Reads and expands a spec file.
    pub fn from_file(path: &Path) -> Result<Sweep, SpecError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SpecError::Read {
            file: file.clone(),
            error: source,
        })?;
        Sweep::from_str(&text, &file)
    }

    /// Parses and expands spec text; `file` names it in errors.
    pub fn from_str(text: &str, file: &str) -> Result<Sweep, SpecError> {
        let spec: SweepSpec = toml::from_str(text).map_err(|e| {
            let message = e.to_string().trim_end().to_string();
            SpecError::Toml {
                file: file.to_string(),
                message: format!("{message}{}", suggest::in_serde_message(&message)),
            }
        })?;
        Sweep::expand(spec, text, file)
    }

    /// Number of jobs: points × realizations.
    pub fn job_count(&self) -> u64 {
        self.points.len() as u64 * self.realizations as u64
    }

    /// One pass in a fixed order: the header, `[model]`, then each case's axes, its points and
    /// their validation, and the refine planes' node indices; every error names where its
    /// value came from (`Case::source`).
    fn expand(spec: SweepSpec, text: &str, file: &str) -> Result<Sweep, SpecError> {
        check_header(&spec, file)?;
        let (base, base_source) = fixed_params(&spec, file)?;
        let refine_table = match &spec.refine {
            None => None,
            Some(t) => Some(refine_axes(t, &spec, file)?),
        };
        let mut planes: Vec<Vec<u32>> = Vec::new();
        let cases = if spec.cases.is_empty() {
            vec![toml::Table::new()]
        } else {
            spec.cases.clone()
        };
        let mut points = Points::new();
        let mut all_axes: Vec<&'static str> = Vec::new();
        for (case_idx, table) in cases.iter().enumerate() {
            let prefix = format!("cases[{case_idx}]");
            check_names(table, file, &prefix)?;
            let case = Case::read(&spec, table, &prefix, &base, &base_source, file)?;
            let count = case.check_size(points.len(), spec.realizations, &prefix, file)?;
            for name in case.axes.iter().map(|a| a.0.name) {
                if !all_axes.contains(&name) {
                    all_axes.push(name);
                }
            }
            let layout = refine_table
                .as_ref()
                .map(|(t, _)| PlaneLayout::new(&t.axes, &case.axes, count, &mut planes));
            for flat in 0..count as u64 {
                let index = case.index_of(flat);
                case.validate_point(&index, file)?;
                if let Some(layout) = &layout {
                    layout.place(&mut planes, &case.axes, &index, points.len() as u64 + flat);
                }
            }
            points.push_block(case_idx as u32, case.params, param_rows(case.axes));
        }
        all_axes.sort_by_key(|n| PARAM_NAMES.iter().position(|p| p == n));
        if cases.len() > 1 {
            check_repeats(&points, &cases, &all_axes, file)?;
        }
        if points.len() > u32::MAX as usize {
            return Err(SpecError::at(
                file,
                "grid",
                points.len(),
                "more than 2^32 points",
            ));
        }
        Ok(Sweep {
            name: spec.name,
            description: spec.description,
            seed: spec.seed,
            realizations: spec.realizations,
            seeding: spec.seeding,
            axes: all_axes,
            points,
            spec_text: text.to_string(),
            spec_hash: hex(&Sha256::digest(text.as_bytes())),
            refine: refine_table.map(|(t, shape)| Refine {
                axes: t.axes,
                levels: t.levels,
                halo: t.halo,
                split: t.split,
                criteria: t.criteria,
                shape,
                planes,
            }),
        })
    }
}

/// Checks `version`, `name` and `realizations`, the names of `[model]` and `[grid]`, and that
/// no parameter is set in both.
fn check_header(spec: &SweepSpec, file: &str) -> Result<(), SpecError> {
    if spec.version != 1 {
        return Err(SpecError::at(
            file,
            "version",
            spec.version,
            "this flocksweep reads version = 1",
        ));
    }
    if spec.name.is_empty()
        || !spec
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "._-".contains(c))
        || spec.name.starts_with('.')
    {
        return Err(SpecError::at(
            file,
            "name",
            format!("{:?}", spec.name),
            "use letters, digits, '.', '_' and '-' only (it names the output folder)",
        ));
    }
    if spec.realizations == 0 {
        return Err(SpecError::at(
            file,
            "realizations",
            0,
            "need at least 1 realization",
        ));
    }
    check_names(&spec.model, file, "model")?;
    check_names(&spec.grid, file, "grid")?;
    if let Some((key, value)) = spec.grid.iter().find(|(k, _)| spec.model.contains_key(*k)) {
        return Err(SpecError::at(
            file,
            &format!("grid.{key}"),
            value,
            &format!(
                "{key} is also fixed in [model] ({key} = {}): set it in one place",
                spec.model[key]
            ),
        ));
    }
    Ok(())
}

/// Where each parameter's value came from (`model.r`, `grid.k`, `cases[1].n`), for messages.
type Sources = BTreeMap<&'static str, String>;

/// The paper's defaults with `[model]` set, and where each set value came from.
fn fixed_params(spec: &SweepSpec, file: &str) -> Result<(Params, Sources), SpecError> {
    let mut base = Params::paper_defaults();
    let mut source = Sources::new();
    for (key, value) in &spec.model {
        let loc = format!("model.{key}");
        if is_axis(value) {
            return Err(SpecError::at(
                file,
                &loc,
                value,
                "[model] holds fixed values; put axes in [grid]",
            ));
        }
        let def = param(key).expect("check_names let only known names through");
        let typed = typed_value(def, &scalar(value).map_err(SpecError::located(file, &loc))?)
            .map_err(|m| SpecError::at(file, &loc, value, &m))?;
        def.set(&mut base, typed);
        source.insert(def.name, loc);
    }
    Ok((base, source))
}

/// An axis: its parameter and typed values.
type Axis = (&'static ParamDef, Vec<ParamValue>);

/// One case crossed with `[grid]`: its fixed parameters, its axes in canonical order, and
/// where each value came from.
struct Case {
    params: Params,
    axes: Vec<Axis>,
    source: Sources,
}

impl Case {
    /// Reads case `table` (`prefix`, e.g. `cases[1]`) over `[grid]` and the fixed `base`.
    fn read(
        spec: &SweepSpec,
        table: &toml::Table,
        prefix: &str,
        base: &Params,
        base_source: &Sources,
        file: &str,
    ) -> Result<Case, SpecError> {
        let mut case = Case {
            params: base.clone(),
            axes: Vec::new(),
            source: base_source.clone(),
        };
        for def in &PARAMS {
            let name = def.name;
            let (loc, value) = match (spec.grid.get(name), table.get(name)) {
                (Some(_), Some(v)) => {
                    return Err(SpecError::at(
                        file,
                        &format!("{prefix}.{name}"),
                        v,
                        "also set in [grid]: set it in one place",
                    ));
                }
                (Some(v), None) => (format!("grid.{name}"), v),
                (None, Some(v)) => (format!("{prefix}.{name}"), v),
                (None, None) => continue,
            };
            // Each value is read and type-checked here, once; the points only copy typed
            // values in.
            let values = axis_values(value)
                .map_err(SpecError::located(file, &loc))?
                .iter()
                .map(|v| typed_value(def, v).map_err(|m| SpecError::at(file, &loc, v, &m)))
                .collect::<Result<Vec<_>, _>>()?;
            check_distinct(name, &values, &loc, value, file)?;
            if values.len() == 1 && !is_axis(value) {
                def.set(&mut case.params, values[0]);
            } else {
                case.axes.push((def, values));
            }
            case.source.insert(name, loc);
        }
        Ok(case)
    }

    /// The case's point count, refused over the job and point limits (`before`: the points of
    /// the cases before it).
    fn check_size(
        &self,
        before: usize,
        realizations: u32,
        prefix: &str,
        file: &str,
    ) -> Result<usize, SpecError> {
        let count: f64 = self.axes.iter().map(|a| a.1.len() as f64).product();
        if count * realizations as f64 > MAX_JOBS as f64 {
            return Err(SpecError::at(
                file,
                prefix,
                format!("{count} points"),
                "more than 1e9 jobs: split the sweep",
            ));
        }
        if before as f64 + count > MAX_POINTS as f64 {
            return Err(SpecError::at(
                file,
                prefix,
                format!("{} points", before as f64 + count),
                "more than 1e7 grid points: split the sweep",
            ));
        }
        Ok(count as usize)
    }

    /// The axis indices of point `flat` of the case (mixed radix, last axis fastest).
    fn index_of(&self, flat: u64) -> Vec<usize> {
        let mut rest = flat;
        let mut index = vec![0usize; self.axes.len()];
        for (d, a) in self.axes.iter().enumerate().rev() {
            index[d] = (rest % a.1.len() as u64) as usize;
            rest /= a.1.len() as u64;
        }
        index
    }

    /// Validates the point at `index`, naming the key its bad value came from and the point.
    fn validate_point(&self, index: &[usize], file: &str) -> Result<(), SpecError> {
        let mut p = self.params.clone();
        for ((def, values), &i) in self.axes.iter().zip(index) {
            def.set(&mut p, values[i]);
        }
        let Err(e) = p.validate() else {
            return Ok(());
        };
        let field = e.field();
        let loc = self
            .source
            .get(field)
            .cloned()
            .unwrap_or_else(|| format!("model.{field} (default)"));
        let at_point: Vec<String> = self
            .axes
            .iter()
            .zip(index)
            .map(|((def, values), &i)| format!("{} = {}", def.name, as_written(&values[i])))
            .collect();
        let value = param_value(&p, field);
        let mut message = e.to_string();
        if !at_point.is_empty() {
            message = format!("{message} (at the point {})", at_point.join(", "));
        }
        Err(SpecError::at(file, &loc, value, &message))
    }
}

/// The rows of `PARAMS` of a case's axes, with their values, as `Points` keeps them.
fn param_rows(axes: Vec<Axis>) -> Vec<(usize, Vec<ParamValue>)> {
    axes.into_iter()
        .map(|(def, values)| {
            let row = PARAMS
                .iter()
                .position(|d| d.name == def.name)
                .expect("axes are rows of PARAMS");
            (row, values)
        })
        .collect()
}

/// Where a case's points go in the refine planes: node (i, j) of plane `rest` (the other
/// axes' flat index) of the case's first plane `first`.
struct PlaneLayout {
    /// The case-axis positions of the plane's axes.
    pos: Vec<usize>,
    /// Nodes along the second axis (1 for a line).
    ny: usize,
    /// The index in `planes` of the case's first plane.
    first: usize,
}

impl PlaneLayout {
    /// Lays out the planes of a case of `count` points and adds them (all zero) to `planes`.
    fn new(
        refine_axes: &[&'static str],
        axes: &[Axis],
        count: usize,
        planes: &mut Vec<Vec<u32>>,
    ) -> PlaneLayout {
        let pos: Vec<usize> = refine_axes
            .iter()
            .map(|&a| {
                axes.iter()
                    .position(|x| x.0.name == a)
                    .expect("refine axes are grid axes")
            })
            .collect();
        let ny = pos.get(1).map_or(1, |&p| axes[p].1.len());
        let per_plane = axes[pos[0]].1.len() * ny;
        let first = planes.len();
        planes.extend((0..count / per_plane).map(|_| vec![0u32; per_plane]));
        PlaneLayout { pos, ny, first }
    }

    /// Records that the point at `index` is grid point `point`.
    fn place(&self, planes: &mut [Vec<u32>], axes: &[Axis], index: &[usize], point: u64) {
        let mut rest = 0usize;
        for (d, a) in axes.iter().enumerate() {
            if !self.pos.contains(&d) {
                rest = rest * a.1.len() + index[d];
            }
        }
        let j = self.pos.get(1).map_or(0, |&p| index[p]);
        planes[self.first + rest][index[self.pos[0]] * self.ny + j] = point as u32;
    }
}

/// The `[refine]` table with its axes resolved against `[grid]`, and the plane's shape.
fn refine_axes(
    table: &toml::Table,
    spec: &SweepSpec,
    file: &str,
) -> Result<(RefineAxes, (usize, usize)), SpecError> {
    let t = parse_table(table).map_err(|e| SpecError::at(file, &e.key, e.value, &e.message))?;
    // Axes of [grid]: entries with more than one value (a one-value list is a fixed value).
    let mut grid_axes = Vec::new();
    for (key, value) in &spec.grid {
        let n = axis_values(value).map(|v| v.len()).unwrap_or(0);
        if n > 1 || is_axis(value) {
            grid_axes.push((key.clone(), n));
        }
    }
    let names: Vec<String> = match t.axes.clone() {
        Some(a) => a,
        None if grid_axes.len() == 2 || grid_axes.len() == 1 => {
            grid_axes.iter().map(|a| a.0.clone()).collect()
        }
        None => {
            return Err(SpecError::at(
                file,
                "refine.axes",
                "(missing)",
                &format!(
                    "[grid] has {} axes: name the two of the plane, e.g. axes = [\"k\", \"r\"], \
                     or the one of a line, e.g. axes = [\"r\"]",
                    grid_axes.len()
                ),
            ));
        }
    };
    let value = format!(
        "[{}]",
        names
            .iter()
            .map(|n| format!("{n:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if names.len() == 2 && names[0] == names[1] {
        return Err(SpecError::at(
            file,
            "refine.axes",
            value,
            "give two different axes",
        ));
    }
    let mut resolved = Vec::new();
    let mut shape = [0usize, 1];
    for (k, name) in names.iter().enumerate() {
        let Some(&(_, n)) = grid_axes.iter().find(|(g, _)| g == name) else {
            let where_ = if spec.cases.iter().any(|c| c.contains_key(name)) {
                "it is set in [[cases]]; refine axes must be [grid] axes"
            } else {
                "not an axis of [grid]"
            };
            return Err(SpecError::at(
                file,
                "refine.axes",
                &value,
                &format!("{name}: {where_}"),
            ));
        };
        check_levels(t.levels, n).map_err(|m| {
            let key = if n < 3 {
                "refine.axes"
            } else {
                "refine.levels"
            };
            let v = if n < 3 {
                value.clone()
            } else {
                t.levels.to_string()
            };
            SpecError::at(file, key, v, &format!("{name}: {m}"))
        })?;
        resolved.push(param(name).expect("grid names are checked").name);
        shape[k] = n;
    }
    Ok((
        RefineAxes {
            axes: resolved,
            levels: t.levels,
            halo: t.halo,
            split: t.split,
            criteria: t.criteria,
        },
        (shape[0], shape[1]),
    ))
}

/// The `[refine]` table with the axes resolved.
struct RefineAxes {
    axes: Vec<&'static str>,
    levels: u8,
    halo: u32,
    split: crate::refine::Split,
    criteria: Vec<crate::refine::Criterion>,
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The value of parameter `def` that a spec writes as `value`, checked against the
/// parameter's type; the message says why not.
pub fn typed_value(def: &ParamDef, value: &Value) -> Result<ParamValue, String> {
    let name = def.name;
    match (def.kind(), value) {
        (kind @ (ParamKind::Model | ParamKind::Choice(_)), value) => match value {
            Value::Text(s) => def.value_of_name(s),
            Value::Number(_) => None,
        }
        .ok_or_else(|| {
            let quoted: Vec<String> = def.names().iter().map(|n| format!("{n:?}")).collect();
            let or = if kind == ParamKind::Model {
                " or "
            } else {
                ", "
            };
            format!("{name} is {}", quoted.join(or))
        }),
        (_, Value::Text(_)) => Err(format!("{name} takes a number")),
        // The same words as a whole number out of the domain (n = 0), so each kind of bad
        // count reads one way.
        (ParamKind::Count, &Value::Number(x)) => def
            .count_of(x)
            .map_err(|requirement| format!("{name} = {x} is invalid: {requirement}")),
        (ParamKind::Real, &Value::Number(x)) => Ok(ParamValue::Real(x)),
    }
}

/// The value of parameter `name` in `p`, for messages and output.
pub fn param_value(p: &Params, name: &str) -> String {
    param(name)
        .map(|def| def.get(p).to_string())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = r#"
        version = 1
        name = "t"
        realizations = 2
        [model]
        n = 20
        t_end = 1.0
        [grid]
        k = [0.5, 1.0]
        r = { linspace = [1, 3, 3] }
    "#;

    #[test]
    fn expansion_order_is_canonical_with_the_last_axis_fastest() {
        let s = Sweep::from_str(SPEC, "t.toml").unwrap();
        assert_eq!(s.axes, vec!["r", "k"]);
        let got: Vec<(f64, f64)> = s
            .points
            .iter()
            .map(|p| (p.params.radius, p.params.coupling))
            .collect();
        assert_eq!(
            got,
            vec![
                (1.0, 0.5),
                (1.0, 1.0),
                (2.0, 0.5),
                (2.0, 1.0),
                (3.0, 0.5),
                (3.0, 1.0)
            ]
        );
        assert_eq!(s.job_count(), 12);
        assert_eq!(s.points.params(0).n_agents, 20);
    }

    #[test]
    fn cases_are_concatenated_and_override_model() {
        let text = r#"
            version = 1
            name = "c"
            realizations = 1
            [model]
            k = 9.0
            [grid]
            v = [0.1, 0.2]
            [[cases]]
            k = 0.05
            r = [1, 2]
            [[cases]]
            k = 0.2
            r = [3]
        "#;
        let s = Sweep::from_str(text, "c.toml").unwrap();
        let got: Vec<(f64, f64, f64, u32)> = s
            .points
            .iter()
            .map(|p| (p.params.speed, p.params.radius, p.params.coupling, p.case))
            .collect();
        assert_eq!(
            got,
            vec![
                (0.1, 1.0, 0.05, 0),
                (0.1, 2.0, 0.05, 0),
                (0.2, 1.0, 0.05, 0),
                (0.2, 2.0, 0.05, 0),
                (0.1, 3.0, 0.2, 1),
                (0.2, 3.0, 0.2, 1),
            ]
        );
        assert_eq!(s.axes, vec!["v", "r"]);
    }

    fn parse(text: &str) -> Result<Vec<Value>, SpecError> {
        let table: toml::Table = toml::from_str(&format!("x = {text}")).unwrap();
        axis_values(&table["x"]).map_err(SpecError::located("t.toml", "grid.x"))
    }

    #[test]
    fn bad_axes_are_refused_with_the_key() {
        for (text, needle) in [
            ("[]", "empty"),
            ("{ linspace = [0, 1, 0] }", "num"),
            ("{ linspace = [0, 1, 2.5] }", "num"),
            ("{ range = [0, 1, 0] }", "step > 0"),
            ("{ range = [2, 1, 0.5] }", "stop >= start"),
            ("{ steps = [0, 1, 2] }", "unknown axis kind"),
            ("{ linspace = [0, 1] }", "three numbers"),
            ("{ logspace = [0, 400, 2] }", "not finite"),
            ("[true]", "expected a number"),
        ] {
            let err = parse(text).unwrap_err().to_string();
            assert!(
                err.contains("t.toml") && err.contains("grid.x") && err.contains(needle),
                "{text}: {err}"
            );
        }
    }

    #[test]
    fn bad_specs_name_file_key_and_value() {
        let cases = [
            (SPEC.replace("version = 1", "version = 2"), "version = 2"),
            (
                SPEC.replace("realizations = 2", "realizations = 0"),
                "realizations = 0",
            ),
            (SPEC.replace("n = 20", "n = 1"), "model.n = 1"),
            (SPEC.replace("k = [0.5, 1.0]", "kk = [0.5]"), "grid.kk"),
            (
                SPEC.replace("k = [0.5, 1.0]", "k = [0.5, -1.0]\nnoise = [-0.5]"),
                "grid.noise = -0.5",
            ),
            (
                SPEC.replace("t_end = 1.0", "t_end = 1.005"),
                "model.t_end = 1.005",
            ),
            (SPEC.replace("[1, 3, 3]", "[-1, 3, 3]"), "grid.r = -1"),
            (
                SPEC.replace("name = \"t\"", "name = \"t\"\nbogus = 1"),
                "unknown field `bogus`",
            ),
            (SPEC.replace("n = 20", "n = 2.5"), "model.n = 2.5"),
        ];
        for (text, needle) in cases {
            let err = Sweep::from_str(&text, crate::folder::SPEC_FILE)
                .unwrap_err()
                .to_string();
            assert!(
                err.starts_with("spec.toml: ") && err.contains(needle),
                "{needle}: {err}"
            );
        }
    }
}
