//! Axis values: lists, `linspace`, `logspace` and `range`, each value computed from its index.
//!
//! This module knows TOML values, not spec files: its errors say what is wrong with a value,
//! and the spec adds the file and key.

/// The most values one axis may have; larger ones are almost certainly a typo.
pub const MAX_AXIS_LEN: usize = 10_000_000;

/// One value of a parameter: a number or a model name.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A numeric parameter.
    Number(f64),
    /// The `model` parameter.
    Text(String),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Number(v) => write!(f, "{v}"),
            Value::Text(s) => write!(f, "{s:?}"),
        }
    }
}

/// A value that is not a usable axis: the value at fault, as written, and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct GridError {
    /// The value at fault (the whole axis, or the one item of a list that is wrong).
    pub value: String,
    /// What is wrong and what to do.
    pub message: String,
}

impl GridError {
    fn new(value: impl std::fmt::Display, message: &str) -> GridError {
        GridError {
            value: value.to_string(),
            message: message.to_string(),
        }
    }
}

fn number(value: &toml::Value) -> Option<f64> {
    match value {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// A scalar TOML value as a parameter value.
pub fn scalar(value: &toml::Value) -> Result<Value, GridError> {
    match value {
        toml::Value::String(s) => Ok(Value::Text(s.clone())),
        other => number(other)
            .map(Value::Number)
            .ok_or_else(|| GridError::new(other, "expected a number or a string")),
    }
}

/// Whether a TOML value describes an axis (several values) rather than one fixed value.
pub fn is_axis(value: &toml::Value) -> bool {
    matches!(value, toml::Value::Array(_) | toml::Value::Table(_))
}

/// The values of an axis: a list, `{ linspace = [start, stop, num] }`,
/// `{ logspace = [start, stop, num] }` (10^linspace) or `{ range = [start, stop, step] }`
/// (start + i·step for every i with start + i·step ≤ stop, up to a 1e-9·step tolerance).
pub fn axis_values(value: &toml::Value) -> Result<Vec<Value>, GridError> {
    let values = match value {
        toml::Value::Array(items) => items.iter().map(scalar).collect::<Result<Vec<_>, _>>()?,
        toml::Value::Table(table) => {
            if table.len() != 1 {
                return Err(GridError::new(
                    value,
                    "an axis table needs exactly one of linspace, logspace or range",
                ));
            }
            let (kind, args) = table.iter().next().expect("one entry");
            let args: Vec<f64> = match args
                .as_array()
                .map(|a| a.iter().map(number).collect::<Option<Vec<_>>>())
            {
                Some(Some(a)) if a.len() == 3 => a,
                _ => {
                    return Err(GridError::new(
                        value,
                        "expected three numbers, e.g. [start, stop, num]",
                    ));
                }
            };
            if args.iter().any(|a| !a.is_finite()) {
                return Err(GridError::new(value, "axis bounds must be finite"));
            }
            let [start, stop, third] = [args[0], args[1], args[2]];
            match kind.as_str() {
                "linspace" | "logspace" => {
                    if third < 1.0 || third.fract() != 0.0 || third > MAX_AXIS_LEN as f64 {
                        return Err(GridError::new(
                            value,
                            "num must be a whole number from 1 to 10000000",
                        ));
                    }
                    let lin = linspace(start, stop, third as usize);
                    let vals = if kind == "logspace" {
                        lin.into_iter().map(|e| 10f64.powf(e)).collect()
                    } else {
                        lin
                    };
                    vals.into_iter().map(Value::Number).collect()
                }
                "range" => {
                    if third.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || stop < start
                    {
                        return Err(GridError::new(
                            value,
                            "range needs step > 0 and stop >= start",
                        ));
                    }
                    let count = ((stop - start) / third + 1e-9).floor() + 1.0;
                    if count > MAX_AXIS_LEN as f64 {
                        return Err(GridError::new(value, "range has more than 10000000 values"));
                    }
                    (0..count as usize)
                        .map(|i| Value::Number(start + i as f64 * third))
                        .collect()
                }
                _ => {
                    return Err(GridError::new(
                        value,
                        "unknown axis kind: use linspace, logspace or range",
                    ));
                }
            }
        }
        other => vec![scalar(other)?],
    };
    if values.is_empty() {
        return Err(GridError::new(value, "the axis is empty"));
    }
    if let Some(bad) = values
        .iter()
        .find(|v| matches!(v, Value::Number(x) if !x.is_finite()))
    {
        return Err(GridError::new(value, &format!("value {bad} is not finite")));
    }
    Ok(values)
}

/// numpy's linspace: start + i·(stop − start)/(num − 1), with the last value exactly `stop`.
pub fn linspace(start: f64, stop: f64, num: usize) -> Vec<f64> {
    if num == 1 {
        return vec![start];
    }
    let step = (stop - start) / (num - 1) as f64;
    (0..num)
        .map(|i| {
            if i == num - 1 {
                stop
            } else {
                start + i as f64 * step
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<f64>, GridError> {
        let table: toml::Table = toml::from_str(&format!("x = {text}")).unwrap();
        axis_values(&table["x"]).map(|v| {
            v.into_iter()
                .map(|v| match v {
                    Value::Number(x) => x,
                    Value::Text(_) => f64::NAN,
                })
                .collect()
        })
    }

    #[test]
    fn axes_are_computed_from_the_index_not_a_running_sum() {
        assert_eq!(parse("[1, 2.5]").unwrap(), vec![1.0, 2.5]);
        assert_eq!(
            parse("{ linspace = [0, 1, 5] }").unwrap(),
            vec![0.0, 0.25, 0.5, 0.75, 1.0]
        );
        assert_eq!(
            parse("{ logspace = [0, 2, 3] }").unwrap(),
            vec![1.0, 10.0, 100.0]
        );
        let r = parse("{ range = [0.5, 5.0, 0.1] }").unwrap();
        assert_eq!(r.len(), 46);
        assert_eq!(r[45], 0.5 + 45.0 * 0.1);
        assert_eq!(r[3], 0.5 + 3.0 * 0.1);
        assert_eq!(parse("{ linspace = [3, 3, 1] }").unwrap(), vec![3.0]);
    }

    #[test]
    fn a_bad_list_item_is_named_alone_and_a_bad_table_whole() {
        let table: toml::Table =
            toml::from_str("x = [1, true]\ny = { range = [0, 1, 0] }").unwrap();
        let item = axis_values(&table["x"]).unwrap_err();
        assert_eq!(item.value, "true");
        assert_eq!(item.message, "expected a number or a string");
        let whole = axis_values(&table["y"]).unwrap_err();
        assert_eq!(whole.value.trim(), "{ range = [0, 1, 0] }");
    }
}
