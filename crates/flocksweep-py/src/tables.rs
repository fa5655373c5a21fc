//! The model's tables as the Python package reads them: the parameters (with their kinds and
//! defaults, from which `run`'s signature is built), the models, the kernels, and the one
//! suggestion rule for a misspelt name.

use flocksweep_model::params::{PARAMS, ParamValue};
use flocksweep_model::{Kernel, ModelKind, ParamKind};
use pyo3::prelude::*;

/// One row of the parameter table as Python sees it: (name, kind, default, help).
type ParamRow = (String, String, Py<PyAny>, String);

/// The parameter table: (name, kind, default, help) per row, kind `"model"`, `"choice"`,
/// `"int"` or `"float"`. The package builds `run`'s signature from it.
#[pyfunction]
pub(crate) fn param_table(py: Python<'_>) -> PyResult<Vec<ParamRow>> {
    PARAMS
        .iter()
        .map(|def| {
            let kind = match def.kind() {
                ParamKind::Model => "model",
                ParamKind::Choice(_) => "choice",
                ParamKind::Count => "int",
                ParamKind::Real => "float",
            };
            Ok((
                def.name.to_string(),
                kind.to_string(),
                param_to_py(py, def.default_value())?,
                def.help.to_string(),
            ))
        })
        .collect()
}

/// `"; did you mean `t_end`?"` for the name among `known` nearest to `word`, or `""` (the
/// model's one suggestion rule, as specs and the command line use it).
#[pyfunction]
pub(crate) fn did_you_mean(word: &str, known: Vec<String>) -> String {
    flocksweep_model::suggest::did_you_mean(word, known.iter().map(String::as_str))
}

/// The model names, in the table's order.
#[pyfunction]
pub(crate) fn model_names() -> Vec<&'static str> {
    ModelKind::ALL.iter().map(|m| m.name()).collect()
}

/// The kernel families, in the model's table order: (name, what it needs of the CPU, whether
/// this CPU runs it).
#[pyfunction]
pub(crate) fn kernel_table() -> Vec<(&'static str, &'static str, bool)> {
    Kernel::ALL
        .iter()
        .map(|k| (k.name(), k.needs(), k.is_supported()))
        .collect()
}

/// The names of the models whose agents carry headings (an initial state needs theta).
#[pyfunction]
pub(crate) fn heading_models() -> Vec<&'static str> {
    ModelKind::ALL
        .iter()
        .filter(|m| m.def().headings)
        .map(|m| m.name())
        .collect()
}

/// A parameter's value as the Python object it reads as.
pub(crate) fn param_to_py(py: Python<'_>, v: ParamValue) -> PyResult<Py<PyAny>> {
    Ok(match v {
        ParamValue::Model(m) => m.name().into_pyobject(py)?.into_any().unbind(),
        ParamValue::Choice(name) => name.into_pyobject(py)?.into_any().unbind(),
        ParamValue::Count(n) => n.into_pyobject(py)?.into_any().unbind(),
        ParamValue::Real(x) => x.into_pyobject(py)?.into_any().unbind(),
    })
}
