//! The paper exercise of ARCHITECTURE.md, held by a test: a parameter, observable or model is
//! one entry of its table plus its description in docs/MODEL.md. Everything else derives from
//! the tables; this checks the one thing that cannot, that the contract describes each name.

use flocksweep_model::obs_table::fractions;
use flocksweep_model::{MODELS, OBSERVABLES, PARAMS};

fn model_md() -> String {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/MODEL.md");
    std::fs::read_to_string(path).expect("docs/MODEL.md")
}

#[test]
fn every_name_of_the_tables_is_described_in_model_md() {
    let doc = model_md();
    let names = PARAMS
        .iter()
        .map(|p| p.name)
        .chain(OBSERVABLES.iter().map(|o| o.name))
        .chain(fractions().map(|(_, f)| f.column))
        .chain(MODELS.iter().map(|m| m.name));
    let missing: Vec<&str> = names
        .filter(|name| !doc.contains(&format!("`{name}`")))
        .collect();
    assert!(
        missing.is_empty(),
        "docs/MODEL.md does not name (in backticks) {missing:?}: describe each there"
    );
}
