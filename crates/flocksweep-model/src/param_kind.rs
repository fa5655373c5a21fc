//! One parse and one format per kind of parameter value ([`ParamKind`]), shared by every
//! front end: the spec (TOML), the command line (clap) and Python (PyO3) read names and counts
//! through these, and write values through [`ParamValue`]'s `Display`.

use crate::models::ModelKind;
use crate::params::{ParamDef, ParamField, ParamValue};

/// The kind of a parameter's values, as every front end reads and writes them: a name (a
/// model, or one of a fixed list), a whole number, or a real.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// A model's name ([`MODELS`](crate::MODELS)).
    Model,
    /// A whole number (u32 or u64 in [`Params`]).
    Count,
    /// A real number.
    Real,
    /// One of the names listed.
    Choice(&'static [&'static str]),
}

impl ParamDef {
    /// The kind of its values.
    pub fn kind(&self) -> ParamKind {
        match self.field {
            ParamField::Model(..) => ParamKind::Model,
            ParamField::U32(..) | ParamField::U64(..) => ParamKind::Count,
            ParamField::F64(..) => ParamKind::Real,
            ParamField::Choice(names, ..) => ParamKind::Choice(names),
        }
    }

    /// The names a model or choice parameter takes, in order (empty for a number).
    pub fn names(&self) -> Vec<&'static str> {
        match self.kind() {
            ParamKind::Model => ModelKind::ALL.iter().map(|m| m.name()).collect(),
            ParamKind::Choice(names) => names.to_vec(),
            ParamKind::Count | ParamKind::Real => Vec::new(),
        }
    }

    /// The value a name stands for, for a model or choice parameter: the one parse of a name,
    /// shared by the spec, the command line and Python. `None` for a name not listed (or a
    /// parameter that takes a number).
    pub fn value_of_name(&self, name: &str) -> Option<ParamValue> {
        match self.kind() {
            ParamKind::Model => ModelKind::from_name(name).map(ParamValue::Model),
            ParamKind::Choice(names) => names
                .iter()
                .find(|&&n| n == name)
                .map(|&n| ParamValue::Choice(n)),
            ParamKind::Count | ParamKind::Real => None,
        }
    }

    /// The count a number stands for: a whole number >= 0 up to 2^53, where every whole f64
    /// is exactly the count it says; otherwise the requirement, as every front end says it.
    pub fn count_of(&self, x: f64) -> Result<ParamValue, &'static str> {
        if x >= 0.0 && x.fract() == 0.0 && x <= 9.007_199_254_740_992e15 {
            Ok(ParamValue::Count(x as u64))
        } else {
            Err(self.domain.count_requirement())
        }
    }

    /// The value a command-line word stands for: a name, a whole number or a real, by the
    /// parameter's kind; otherwise what it must be.
    pub fn parse_text(&self, text: &str) -> Result<ParamValue, String> {
        match self.kind() {
            ParamKind::Model | ParamKind::Choice(_) => self
                .value_of_name(text)
                .ok_or_else(|| format!("{} is one of {}", self.name, self.names().join(", "))),
            ParamKind::Count => text.parse::<u64>().map(ParamValue::Count).map_err(|_| {
                format!(
                    "{} = {text} is invalid: {}",
                    self.name,
                    self.domain.count_requirement()
                )
            }),
            ParamKind::Real => text
                .parse::<f64>()
                .map(ParamValue::Real)
                .map_err(|_| format!("{} = {text} is invalid: give a number", self.name)),
        }
    }
}
