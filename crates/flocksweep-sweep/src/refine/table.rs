//! Reading the `[refine]` table: serde with `deny_unknown_fields`, each value checked by the
//! type it is read into, every error naming its key (the path `serde_path_to_error` reports)
//! and its value as written.

use serde::Deserialize;
use serde_path_to_error::Segment;

use super::{Criterion, MAX_LEVELS, RefineError, RefineTable, Rule, Split, criterion_observables};
use flocksweep_model::obs_table::observable;

fn refused(key: &str, value: impl std::fmt::Display, message: impl Into<String>) -> RefineError {
    RefineError {
        key: key.to_string(),
        value: value.to_string(),
        message: message.into(),
    }
}

/// `[refine]` as written. Missing keys are `None` here, refused below with their own message.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableSpec {
    axes: Option<Axes>,
    levels: Option<Levels>,
    halo: Option<Halo>,
    split: Option<SplitSpec>,
    on: Option<Vec<EntrySpec>>,
}

/// One `[[refine.on]]` entry as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a [[refine.on]] table")]
struct EntrySpec {
    obs: Option<ObsName>,
    threshold: Option<Finite>,
    delta: Option<Finite>,
    tolerance: Option<Finite>,
    confidence: Option<Confidence>,
}

/// A value type read from any TOML value, refusing the others with `$message` (a
/// `format!` argument list).
macro_rules! checked_value {
    ($(#[$doc:meta])* $name:ident($inner:ty), |$v:ident| $read:expr, $($message:tt)+) => {
        $(#[$doc])*
        #[derive(Debug, Deserialize)]
        #[serde(try_from = "toml::Value")]
        struct $name($inner);

        impl TryFrom<toml::Value> for $name {
            type Error = String;

            fn try_from($v: toml::Value) -> Result<Self, String> {
                let read: Option<$inner> = $read;
                read.map($name).ok_or_else(|| format!($($message)+))
            }
        }
    };
}

checked_value!(
    /// The one or two grid axes of a line or a plane.
    Axes(Vec<String>),
    |v| v
        .as_array()
        .and_then(|a| a.iter().map(|x| x.as_str().map(String::from)).collect::<Option<Vec<_>>>())
        .filter(|n| n.len() == 1 || n.len() == 2),
    "give the two grid axes of a plane, e.g. [\"k\", \"r\"], or the one of a line, e.g. [\"r\"]"
);

checked_value!(
    /// Levels, 1 to [`MAX_LEVELS`].
    Levels(u8),
    |v| v
        .as_integer()
        .filter(|l| (1..=MAX_LEVELS as i64).contains(l))
        .map(|l| l as u8),
    "give a whole number from 1 to {MAX_LEVELS}"
);

checked_value!(
    /// The halo, in cells.
    Halo(u32),
    |v| v
        .as_integer()
        .filter(|h| (0..=1000).contains(h))
        .map(|h| h as u32),
    "give a whole number >= 0"
);

checked_value!(
    /// How a cell splits.
    SplitSpec(Split),
    |v| match v.as_str() {
        Some("both") => Some(Split::Both),
        Some("as-needed") => Some(Split::AsNeeded),
        _ => None,
    },
    "give \"both\" (halve both axes of a cell) or \"as-needed\" (halve the axes along which \
     the cell is not resolved)"
);

checked_value!(
    /// An observable's name (checked against the observables below).
    ObsName(String),
    |v| v.as_str().map(String::from),
    "give an observable name"
);

checked_value!(
    /// A finite number, integer or float.
    Finite(f64),
    |v| finite(&v),
    "give a finite number"
);

checked_value!(
    /// A confidence level, strictly between 0 and 1.
    Confidence(f64),
    |v| finite(&v).filter(|c| *c > 0.0 && *c < 1.0),
    "give a confidence between 0 and 1 (exclusive), e.g. 0.95"
);

fn finite(v: &toml::Value) -> Option<f64> {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .filter(|x| x.is_finite())
}

/// Reads a `[refine]` table (its keys named `refine.…` in errors).
pub fn parse_table(table: &toml::Table) -> Result<RefineTable, RefineError> {
    let spec: TableSpec = serde_path_to_error::deserialize(toml::Value::Table(table.clone()))
        .map_err(|e| {
            let key = match e.path().iter().next() {
                None => "refine".to_string(),
                Some(_) => format!("refine.{}", e.path()),
            };
            let value =
                value_at(table, e.path()).map_or("(missing)".to_string(), |v| v.to_string());
            refused(&key, value, e.into_inner().message())
        })?;
    let Some(Levels(levels)) = spec.levels else {
        return Err(refused("refine.levels", "(missing)", "give levels >= 1"));
    };
    let entries = match spec.on {
        Some(entries) if !entries.is_empty() => entries,
        Some(_) => {
            return Err(refused(
                "refine.on",
                "[]",
                "give at least one [[refine.on]] criterion",
            ));
        }
        None => {
            return Err(refused(
                "refine.on",
                "(missing)",
                "give at least one [[refine.on]] criterion",
            ));
        }
    };
    let criteria = entries
        .into_iter()
        .enumerate()
        .map(|(n, entry)| criterion(n, entry))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RefineTable {
        axes: spec.axes.map(|a| a.0),
        levels,
        halo: spec.halo.map_or(1, |h| h.0),
        split: spec.split.map_or_else(Split::default, |s| s.0),
        criteria,
    })
}

/// The value at `path` in `table`, if there is one.
fn value_at<'t>(
    table: &'t toml::Table,
    path: &serde_path_to_error::Path,
) -> Option<&'t toml::Value> {
    let mut segments = path.iter();
    let Some(Segment::Map { key }) = segments.next() else {
        return None;
    };
    segments.try_fold(table.get(key)?, |v, s| match s {
        Segment::Seq { index } => v.get(*index),
        Segment::Map { key } => v.get(key.as_str()),
        _ => None,
    })
}

/// Checks entry `n` of `[[refine.on]]`: one rule, a rule's bound, an observable a criterion
/// can compare.
fn criterion(n: usize, entry: EntrySpec) -> Result<Criterion, RefineError> {
    let at = |k: &str| format!("refine.on[{n}].{k}");
    let Some(ObsName(obs)) = entry.obs else {
        return Err(refused(&at("obs"), "(missing)", "give an observable name"));
    };
    let rules: Vec<(&str, f64)> = [
        ("threshold", entry.threshold),
        ("delta", entry.delta),
        ("tolerance", entry.tolerance),
    ]
    .into_iter()
    .filter_map(|(k, v)| v.map(|v| (k, v.0)))
    .collect();
    check_observable(&obs, &at, rules.first().map(|r| r.0))?;
    let rule = match rules.as_slice() {
        [("threshold", t)] => Rule::Threshold(*t),
        [(key, d)] if *d < 0.0 => return Err(refused(&at(key), d, format!("give a {key} >= 0"))),
        [("delta", d)] => Rule::Delta(*d),
        [(_, d)] => Rule::Tolerance(*d),
        [] => {
            return Err(refused(
                &format!("refine.on[{n}]"),
                format!("{obs:?}"),
                "give threshold, delta or tolerance",
            ));
        }
        [_, (second, v), ..] => {
            return Err(refused(
                &at(second),
                v,
                format!(
                    "give one of threshold, delta and tolerance, not {} (use two [[refine.on]] \
                     entries)",
                    rules.iter().map(|r| r.0).collect::<Vec<_>>().join(" and ")
                ),
            ));
        }
    };
    let column = if super::is_fraction(&obs) {
        obs.clone()
    } else {
        format!("{obs}_mean")
    };
    Ok(Criterion {
        obs,
        column,
        rule,
        confidence: entry.confidence.map(|c| c.0),
    })
}

/// Refuses an observable a criterion cannot compare (`rule_key`: the rule given, to name in
/// the error when the observable exists but has no per-point mean).
fn check_observable(
    obs: &str,
    at: &dyn Fn(&str) -> String,
    rule_key: Option<&str>,
) -> Result<(), RefineError> {
    let known = criterion_observables();
    if known.contains(&obs) {
        return Ok(());
    }
    let flag = observable(obs).is_some_and(|o| !o.field.has_stats());
    let message = if flag {
        format!(
            "{obs} has no per-point mean to compare (it is not a numeric observable); use one \
             of: {}",
            known.join(", ")
        )
    } else {
        format!(
            "unknown observable{} (known: {})",
            flocksweep_model::suggest::did_you_mean(obs, known.iter().copied()),
            known.join(", ")
        )
    };
    let key = match rule_key {
        Some(k) if flag => at(k),
        _ => at("obs"),
    };
    Err(refused(&key, format!("{obs:?}"), message))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Result<RefineTable, RefineError> {
        parse_table(&toml::from_str(text).unwrap())
    }

    #[test]
    fn bad_tables_are_refused_naming_the_key() {
        let ok = "levels = 2\n[[on]]\nobs = \"clusters\"\ndelta = 0.5\n";
        let t = table(ok).unwrap();
        assert_eq!(
            (t.levels, t.halo, t.axes.clone(), t.split),
            (2, 1, None, Split::Both)
        );
        assert_eq!(
            t.criteria[0].column,
            format!("{}_mean", flocksweep_model::obs::CLUSTERS)
        );
        let new = "levels = 2\naxes = [\"r\"]\nsplit = \"as-needed\"\n[[on]]\n\
                   obs = \"sync_fraction\"\nthreshold = 0.5\nconfidence = 0.95\n\
                   [[on]]\nobs = \"clusters\"\ntolerance = 0.5\n";
        let t = table(new).unwrap();
        assert_eq!(t.axes, Some(vec!["r".to_string()]));
        assert_eq!(t.split, Split::AsNeeded);
        assert_eq!(t.criteria[0].confidence, Some(0.95));
        assert_eq!(
            Some(t.criteria[0].column.as_str()),
            flocksweep_model::obs::SYNCHRONIZED
                .def()
                .fraction
                .map(|f| f.column)
        );
        assert_eq!(t.criteria[1].rule, Rule::Tolerance(0.5));
        let on = |body: &str| format!("levels = 2\n[[on]]\nobs = \"clusters\"\n{body}\n");
        for (text, key) in [
            (
                on("delta = 0.5").replace("levels = 2", "levels = 0"),
                "refine.levels",
            ),
            ("levels = 2\n".into(), "refine.on"),
            ("levels = 2\non = []\n".into(), "refine.on"),
            (
                "levels = 2\n[[on]]\nobs = \"nope\"\ndelta = 0.5\n".into(),
                "refine.on[0].obs",
            ),
            (
                "levels = 2\n[[on]]\nobs = \"synchronized\"\nthreshold = 0.5\n".into(),
                "refine.on[0].threshold",
            ),
            (on("delta = -0.5"), "refine.on[0].delta"),
            (on(""), "refine.on[0]"),
            (on("tolerance = -0.1"), "refine.on[0].tolerance"),
            (
                on("threshold = 1\ntolerance = 0.5"),
                "refine.on[0].tolerance",
            ),
            (on("delta = 1\ntolerance = 0.5"), "refine.on[0].tolerance"),
            (on("delta = 1\nconfidence = 1.0"), "refine.on[0].confidence"),
            (on("delta = 1\nconfidence = 0"), "refine.on[0].confidence"),
            (
                on("delta = 1\nconfidence = -0.5"),
                "refine.on[0].confidence",
            ),
            (on("delta = 1\nconfidence = 95"), "refine.on[0].confidence"),
            (on("delta = 1\nbogus = 1"), "refine.on[0].bogus"),
            (
                on("delta = 1").replace("levels = 2", "levels = 2\nsplit = \"x\""),
                "refine.split",
            ),
            (
                on("delta = 1").replace("levels = 2", "levels = 2\naxes = [\"k\", \"r\", \"n\"]"),
                "refine.axes",
            ),
            (
                on("delta = 1").replace("levels = 2", "levels = 2\naxes = []"),
                "refine.axes",
            ),
            (
                on("delta = 1").replace("levels = 2", "levels = 2\nbogus = 1"),
                "refine.bogus",
            ),
        ] {
            let e = table(&text).unwrap_err();
            assert_eq!(e.key, key, "{text}: {e:?}");
        }
    }
}
