//! Jobs (grid point × realization), their stable keys and their seeds.

use flocksweep_model::params::{InKey, PARAMS, ParamDef, ParamValue};
use flocksweep_model::{Params, Seeds};
use sha2::{Digest, Sha256};

pub use crate::spec::key::JobKey;
use crate::spec::{Seeding, Sweep};

/// Version of the job-key scheme; bump it when the meaning of a job's results changes.
pub const KEY_SCHEMA: u32 = 1;

/// One unit of work.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    /// Position in the sweep's expansion order: point · realizations + realization.
    pub index: u64,
    /// Grid point index.
    pub point: u32,
    /// Realization index.
    pub realization: u32,
    /// The seed given to the model: `flocksweep run --seed SEED --realization R` with the
    /// point's parameters reproduces the job exactly.
    pub seed: u64,
    /// The stable job key.
    pub key: JobKey,
}

/// The canonical text of a parameter set: every parameter of the model's table, sorted by
/// name, with exact f64 bits (−0 as +0), the model kind by name and the key schema version.
/// Never built from rounded decimal strings. Existing folders' job keys hash this text, so it
/// must stay byte for byte what it is; a test holds it to a copy written out by hand. A
/// parameter marked [`InKey::UnlessDefault`] is left out while it holds its default, so adding
/// one to the table keeps every existing key.
pub fn canonical_params(p: &Params) -> String {
    canonical_text(&PARAMS, p)
}

/// The canonical text of what sets a trajectory: [`canonical_params`] without the rows that
/// only read it ([`ParamDef::reading`]: t_end, window, sample_every). Two points with the same
/// text integrate the same steps from the same seeds.
pub(crate) fn trajectory_text(p: &Params) -> String {
    let table: Vec<ParamDef> = PARAMS.iter().filter(|def| !def.reading).copied().collect();
    canonical_text(&table, p)
}

/// [`canonical_params`] over the rows `table`.
fn canonical_text(table: &[ParamDef], p: &Params) -> String {
    let mut rows: Vec<_> = table
        .iter()
        .filter(|def| def.in_key == InKey::Always || def.get(p) != def.default_value())
        .collect();
    rows.sort_by_key(|def| def.name);
    let body: Vec<String> = rows
        .iter()
        .map(|def| {
            let value = match def.get(p) {
                ParamValue::Real(v) => {
                    format!("{:016x}", if v == 0.0 { 0u64 } else { v.to_bits() })
                }
                other => other.to_string(),
            };
            format!("{}={value}", def.name)
        })
        .collect();
    format!("flocksweep-params/v{KEY_SCHEMA};{}", body.join(";"))
}

fn digest(text: &str) -> [u8; 32] {
    Sha256::digest(text.as_bytes()).into()
}

/// The key of the job with these parameters, model seed and realization.
pub fn job_key(p: &Params, seed: u64, realization: u32) -> JobKey {
    let d = digest(&format!(
        "{};seed={seed};realization={realization}",
        canonical_params(p)
    ));
    JobKey(u128::from_be_bytes(d[..16].try_into().expect("16 bytes")))
}

/// The model seed of a point: the sweep seed under common seeding; under independent seeding
/// a hash of the sweep seed and the point's canonical parameters.
pub fn point_seed(sweep_seed: u64, seeding: Seeding, p: &Params) -> u64 {
    match seeding {
        Seeding::Common => sweep_seed,
        Seeding::Independent => {
            let d = digest(&format!(
                "independent;seed={sweep_seed};{}",
                canonical_params(p)
            ));
            u64::from_be_bytes(d[..8].try_into().expect("8 bytes"))
        }
    }
}

impl Job {
    /// The model's seeds for this job.
    pub fn seeds(&self) -> Seeds {
        Seeds::common(self.seed, self.realization as u64)
    }
}

impl Sweep {
    /// The job at `index` of the expansion order.
    pub fn job(&self, index: u64) -> Job {
        let r = self.realizations as u64;
        let point = (index / r) as u32;
        let realization = (index % r) as u32;
        let params = &self.points.params(point as usize);
        let seed = point_seed(self.seed, self.seeding, params);
        Job {
            index,
            point,
            realization,
            seed,
            key: job_key(params, seed, realization),
        }
    }

    /// The jobs of grid point `point`, by realization.
    pub fn jobs_of_point(&self, point: u32) -> impl Iterator<Item = Job> + '_ {
        let r = self.realizations as u64;
        (point as u64 * r..(point as u64 + 1) * r).map(|i| self.job(i))
    }

    /// Every job, in expansion order (point-major, realization fastest).
    pub fn jobs(&self) -> impl Iterator<Item = Job> + '_ {
        (0..self.job_count()).map(|i| self.job(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_change_with_every_input_and_only_then() {
        let p = Params::paper_defaults();
        let k = job_key(&p, 1, 0);
        assert_eq!(k, job_key(&p.clone(), 1, 0));
        assert_ne!(k, job_key(&p, 2, 0));
        assert_ne!(k, job_key(&p, 1, 1));
        let nudged = Params {
            radius: f64::from_bits(p.radius.to_bits() + 1),
            ..p.clone()
        };
        assert_ne!(
            k,
            job_key(&nudged, 1, 0),
            "one ulp of r must change the key"
        );
        let neg_zero = Params {
            noise: -0.0,
            ..p.clone()
        };
        assert_eq!(k, job_key(&neg_zero, 1, 0));
        assert_eq!(k.to_string().len(), 32);
        assert_eq!(k.to_string().parse::<JobKey>().unwrap(), k);
    }

    #[test]
    fn independent_seeds_depend_on_the_point() {
        let p = Params::paper_defaults();
        let q = Params {
            coupling: 2.0,
            ..p.clone()
        };
        assert_eq!(
            point_seed(5, Seeding::Common, &p),
            point_seed(5, Seeding::Common, &q)
        );
        assert_ne!(
            point_seed(5, Seeding::Independent, &p),
            point_seed(5, Seeding::Independent, &q)
        );
    }

    /// `canonical_params` as it was written before the parameter table, field by field.
    fn canonical_params_before_the_table(p: &Params) -> String {
        let bits = |v: f64| format!("{:016x}", if v == 0.0 { 0u64 } else { v.to_bits() });
        let mut fields = [
            ("a", bits(p.attraction)),
            ("b", bits(p.repulsion)),
            ("dt", bits(p.dt)),
            ("k", bits(p.coupling)),
            ("l", bits(p.box_side)),
            ("model", p.model.name().to_string()),
            ("n", p.n_agents.to_string()),
            ("noise", bits(p.noise)),
            ("r", bits(p.radius)),
            ("sample_every", p.sample_every.to_string()),
            ("t_end", bits(p.t_end)),
            ("v", bits(p.speed)),
        ];
        fields.sort();
        let body: Vec<String> = fields.iter().map(|(k, v)| format!("{k}={v}")).collect();
        format!("flocksweep-params/v{KEY_SCHEMA};{}", body.join(";"))
    }

    #[test]
    fn a_row_added_later_enters_the_key_text_only_away_from_its_default() {
        // A made-up later row (it reads the noise field) beside the real table.
        let mut table = PARAMS.to_vec();
        table.push(ParamDef {
            name: "later",
            in_key: InKey::UnlessDefault,
            ..PARAMS[6]
        });
        let d = Params::paper_defaults();
        assert_eq!(canonical_text(&table, &d), canonical_params(&d));
        let set = Params { noise: 0.25, ..d };
        let text = canonical_text(&table, &set);
        assert_ne!(text, canonical_params(&set));
        assert!(text.contains(";later=3fd0000000000000;"), "{text}");
    }

    #[test]
    fn noise_scheme_and_window_enter_the_key_only_away_from_their_defaults() {
        let d = Params::paper_defaults();
        let before = canonical_params(&d);
        assert!(!before.contains("noise_scheme") && !before.contains("window"));
        let scheme = Params {
            noise_scheme: flocksweep_model::NoiseScheme::DriftD,
            ..d.clone()
        };
        let text = canonical_params(&scheme);
        assert!(text.contains(";noise_scheme=drift-d;"), "{text}");
        let window = Params {
            window: 0.5,
            ..d.clone()
        };
        let text = canonical_params(&window);
        assert!(text.ends_with(";window=3fe0000000000000"), "{text}");
        let keys = [
            job_key(&d, 1, 0),
            job_key(&scheme, 1, 0),
            job_key(&window, 1, 0),
        ];
        assert!(keys[0] != keys[1] && keys[0] != keys[2] && keys[1] != keys[2]);
    }

    #[test]
    fn the_key_text_is_byte_for_byte_the_text_before_the_table() {
        let d = Params::paper_defaults();
        let sets = [
            d.clone(),
            Params {
                noise: -0.0,
                coupling: -0.0,
                attraction: 0.0,
                ..d.clone()
            },
            Params {
                model: flocksweep_model::ModelKind::Aggregation,
                n_agents: 1000,
                attraction: 2.5,
                repulsion: 0.1 + 0.2,
                t_end: 20.0,
                ..d.clone()
            },
            Params {
                n_agents: usize::MAX,
                sample_every: u64::MAX,
                radius: f64::from_bits(2f64.to_bits() + 1),
                speed: -1e-300,
                dt: f64::MIN_POSITIVE / 2.0,
                box_side: f64::INFINITY,
                coupling: f64::NAN,
                ..d.clone()
            },
        ];
        for p in &sets {
            assert_eq!(canonical_params(p), canonical_params_before_the_table(p));
        }
        assert_eq!(
            canonical_params(&d),
            "flocksweep-params/v1;a=3ff0000000000000;b=3ff0000000000000;dt=3f847ae147ae147b;\
             k=3ff0000000000000;l=4024000000000000;model=flocking;n=100;noise=0000000000000000;\
             r=4000000000000000;sample_every=10;t_end=407f400000000000;v=3fb999999999999a"
        );
    }
}
