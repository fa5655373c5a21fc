//! The refusals of a spec that reads well but would run badly: an axis holding a value twice,
//! a point that two `[[cases]]` both hold (either would run jobs twice under the same keys),
//! and a key that names no parameter (with the nearest one, "did you mean").

use flocksweep_model::params::{PARAMS, ParamValue};
use flocksweep_model::suggest;

use crate::spec::PARAM_NAMES;
use crate::spec::SpecError;
use crate::spec::points::Points;

/// Refuses an axis that holds a value twice: its points would repeat, and each repeated job
/// would run twice under the same key.
pub(super) fn check_distinct(
    name: &str,
    values: &[ParamValue],
    loc: &str,
    axis: &toml::Value,
    file: &str,
) -> Result<(), SpecError> {
    // The values of one axis are of one kind, so one number tells them apart (0 and -0 as
    // one value).
    let identity = |v: &ParamValue| match *v {
        ParamValue::Real(x) => (x + 0.0).to_bits(),
        ParamValue::Count(n) => n,
        ParamValue::Model(m) => m as u64,
        ParamValue::Choice(name) => {
            use std::hash::{Hash, Hasher};
            let mut h = std::collections::hash_map::DefaultHasher::new();
            name.hash(&mut h);
            h.finish()
        }
    };
    let mut first: std::collections::HashMap<u64, usize> = std::collections::HashMap::new();
    for (i, v) in values.iter().enumerate() {
        let Some(&j) = first.get(&identity(v)) else {
            first.insert(identity(v), i);
            continue;
        };
        return Err(SpecError::at(
            file,
            loc,
            axis,
            &format!(
                "the axis {name} holds {} twice (at positions {} and {}): every value of an axis \
                 must differ, or the same jobs would run twice",
                as_written(v),
                j + 1,
                i + 1
            ),
        ));
    }
    Ok(())
}

/// Refuses a point that two `[[cases]]` both hold: its jobs would run twice under the same
/// keys. Points of one case differ already (its axes' values do).
pub(super) fn check_repeats(
    points: &Points,
    cases: &[toml::Table],
    axes: &[&'static str],
    file: &str,
) -> Result<(), SpecError> {
    use std::hash::{Hash, Hasher};
    let text = |i: usize| crate::spec::job::canonical_params(&points.params(i));
    // A hash of each point's canonical parameters (its job keys' text), confirmed on a hit
    // (two points whose hashes alone collide, one in 2^64, keep the first's slot).
    let mut seen: std::collections::HashMap<u64, usize> = std::collections::HashMap::new();
    for i in 0..points.len() {
        let canonical = text(i);
        let mut h = std::collections::hash_map::DefaultHasher::new();
        canonical.hash(&mut h);
        let j = *seen.entry(h.finish()).or_insert(i);
        if j != i && text(j) == canonical {
            let (a, b) = (points.get(j), points.get(i));
            let shown: Vec<String> = PARAMS
                .iter()
                .filter(|d| axes.contains(&d.name) || cases[b.case as usize].contains_key(d.name))
                .map(|d| format!("{} = {}", d.name, as_written(&d.get(&b.params))))
                .collect();
            return Err(SpecError::at(
                file,
                &format!("cases[{}]", b.case),
                format!("the point {}", shown.join(", ")),
                &format!(
                    "cases[{}] holds this point too: its jobs would run twice under the same \
                     keys; leave it out of one case",
                    a.case
                ),
            ));
        }
    }
    Ok(())
}

/// Refuses a key of `[model]` or `[grid]` that names no parameter, with the nearest name.
pub(super) fn check_names(table: &toml::Table, file: &str, prefix: &str) -> Result<(), SpecError> {
    for (key, value) in table {
        if !PARAM_NAMES.contains(&key.as_str()) {
            return Err(SpecError::at(
                file,
                &format!("{prefix}.{key}"),
                value,
                &format!(
                    "unknown parameter{} (known: {})",
                    suggest::did_you_mean(key, PARAM_NAMES.iter().copied()),
                    PARAM_NAMES.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// A typed value as the spec writes it: model names quoted, numbers as they read back.
pub(super) fn as_written(value: &ParamValue) -> String {
    match value {
        ParamValue::Model(m) => format!("{:?}", m.name()),
        ParamValue::Choice(name) => format!("{name:?}"),
        other => other.to_string(),
    }
}
