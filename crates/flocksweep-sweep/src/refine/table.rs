//! Reading the `[refine]` table: every key and value checked, every error naming its key.

use super::{Criterion, MAX_LEVELS, RefineError, RefineTable, Rule, Split, criterion_observables};
use flocksweep_model::obs_table::observable;

fn refused(key: &str, value: impl std::fmt::Display, message: impl Into<String>) -> RefineError {
    RefineError {
        key: key.to_string(),
        value: value.to_string(),
        message: message.into(),
    }
}

/// The keys of `[refine]` and of each `[[refine.on]]` entry.
const TABLE_KEYS: [&str; 5] = ["axes", "levels", "halo", "split", "on"];
const ENTRY_KEYS: [&str; 5] = ["obs", "threshold", "delta", "tolerance", "confidence"];

/// Reads a `[refine]` table (its keys named `refine.…` in errors).
pub fn parse_table(table: &toml::Table) -> Result<RefineTable, RefineError> {
    for (key, value) in table {
        if !TABLE_KEYS.contains(&key.as_str()) {
            return Err(refused(
                &format!("refine.{key}"),
                value,
                format!("unknown key (known: {})", TABLE_KEYS.join(", ")),
            ));
        }
    }
    let axes = match table.get("axes") {
        None => None,
        Some(v) => {
            let names: Option<Vec<String>> = v
                .as_array()
                .map(|a| a.iter().map(|x| x.as_str().map(String::from)).collect())
                .unwrap_or(None);
            match names {
                Some(n) if n.len() == 1 || n.len() == 2 => Some(n),
                _ => {
                    return Err(refused(
                        "refine.axes",
                        v,
                        "give the two grid axes of a plane, e.g. [\"k\", \"r\"], or the one of \
                         a line, e.g. [\"r\"]",
                    ));
                }
            }
        }
    };
    let levels = match table.get("levels") {
        None => return Err(refused("refine.levels", "(missing)", "give levels >= 1")),
        Some(v) => match v.as_integer() {
            Some(l) if (1..=MAX_LEVELS as i64).contains(&l) => l as u8,
            _ => {
                return Err(refused(
                    "refine.levels",
                    v,
                    format!("give a whole number from 1 to {MAX_LEVELS}"),
                ));
            }
        },
    };
    let halo = match table.get("halo") {
        None => 1,
        Some(v) => match v.as_integer() {
            Some(h) if (0..=1000).contains(&h) => h as u32,
            _ => return Err(refused("refine.halo", v, "give a whole number >= 0")),
        },
    };
    let split = match table.get("split") {
        None => Split::default(),
        Some(v) => match v.as_str() {
            Some("both") => Split::Both,
            Some("as-needed") => Split::AsNeeded,
            _ => {
                return Err(refused(
                    "refine.split",
                    v,
                    "give \"both\" (halve both axes of a cell) or \"as-needed\" (halve the \
                     axes along which the cell is not resolved)",
                ));
            }
        },
    };
    let entries = match table.get("on") {
        None => {
            return Err(refused(
                "refine.on",
                "(missing)",
                "give at least one [[refine.on]] criterion",
            ));
        }
        Some(toml::Value::Array(a)) if !a.is_empty() => a,
        Some(v) => {
            return Err(refused(
                "refine.on",
                v,
                "give at least one [[refine.on]] criterion",
            ));
        }
    };
    let criteria = entries
        .iter()
        .enumerate()
        .map(|(n, entry)| criterion(n, entry))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RefineTable {
        axes,
        levels,
        halo,
        split,
        criteria,
    })
}

/// Reads entry `n` of `[[refine.on]]`.
fn criterion(n: usize, entry: &toml::Value) -> Result<Criterion, RefineError> {
    let at = |k: &str| format!("refine.on[{n}].{k}");
    let Some(t) = entry.as_table() else {
        return Err(refused(
            &format!("refine.on[{n}]"),
            entry,
            "expected a table",
        ));
    };
    for (key, value) in t {
        if !ENTRY_KEYS.contains(&key.as_str()) {
            return Err(refused(
                &at(key),
                value,
                format!("unknown key (known: {})", ENTRY_KEYS.join(", ")),
            ));
        }
    }
    let obs = match t.get("obs") {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => return Err(refused(&at("obs"), v, "give an observable name")),
        None => return Err(refused(&at("obs"), "(missing)", "give an observable name")),
    };
    let number = |key: &str| -> Result<Option<f64>, RefineError> {
        match t.get(key) {
            None => Ok(None),
            Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                Some(x) if x.is_finite() => Ok(Some(x)),
                _ => Err(refused(&at(key), v, "give a finite number")),
            },
        }
    };
    let rules: Vec<(&str, f64)> = ["threshold", "delta", "tolerance"]
        .into_iter()
        .map(|k| number(k).map(|v| v.map(|v| (k, v))))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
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
    let confidence = match number("confidence")? {
        None => None,
        Some(c) if c > 0.0 && c < 1.0 => Some(c),
        Some(c) => {
            return Err(refused(
                &at("confidence"),
                c,
                "give a confidence between 0 and 1 (exclusive), e.g. 0.95",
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
        confidence,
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
        format!("unknown observable (known: {})", known.join(", "))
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
        assert_eq!(t.criteria[0].column, "clusters_mean");
        let new = "levels = 2\naxes = [\"r\"]\nsplit = \"as-needed\"\n[[on]]\n\
                   obs = \"sync_fraction\"\nthreshold = 0.5\nconfidence = 0.95\n\
                   [[on]]\nobs = \"clusters\"\ntolerance = 0.5\n";
        let t = table(new).unwrap();
        assert_eq!(t.axes, Some(vec!["r".to_string()]));
        assert_eq!(t.split, Split::AsNeeded);
        assert_eq!(t.criteria[0].confidence, Some(0.95));
        assert_eq!(t.criteria[0].column, "sync_fraction");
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
