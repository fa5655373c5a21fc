//! Every preset in `sweeps/` parses, and its design matches the paper's (docs/MODEL.md §5).

use flocksweep_sweep::Sweep;

fn preset(name: &str) -> Sweep {
    Sweep::from_file(&crate::common::repo_root().join("sweeps").join(name))
        .unwrap_or_else(|e| panic!("{e}"))
}

fn distinct(s: &Sweep, get: fn(&flocksweep_model::Params) -> f64) -> Vec<f64> {
    let mut v: Vec<f64> = s.points.iter().map(|p| get(&p.params)).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

#[test]
fn every_preset_parses() {
    let dir = crate::common::repo_root().join("sweeps");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "fig2_g0.toml",
            "fig3_headings.toml",
            "fig3_r.toml",
            "fig4_r.toml",
            "fig4_r_refined.toml",
            "fig5_k_r.toml",
            "fig5_k_r_25.toml",
            "fig5_k_r_33.toml",
            "fig5_k_r_33_adaptive.toml",
            "fig5_k_r_33_adaptive_delta.toml",
            "fig5_k_r_33_reseeded.toml",
            "fig5_k_r_adaptive.toml",
            "fig6_v_r.toml",
            "fig8_noise_k.toml",
            "fig8_noise_k_drift_d.toml",
            "fig8_noise_k_drift_sqrt2d.toml",
            "finite_size.toml",
            "finite_size_g0.toml",
            "noise_criticality.toml",
            "noise_criticality_drift.toml",
            "quick.toml",
            "spread_r.toml",
            "threshold.toml",
            "weak_coupling_t_end.toml",
            "weak_coupling_window.toml"
        ]
    );
    for name in names {
        let s = preset(&name);
        assert_eq!(format!("{}.toml", s.name), name, "the name is the file's");
        // The paper's N and dt, except where an experiment beyond the paper varies them.
        if !BEYOND.contains(&name.as_str()) {
            assert!(
                s.points
                    .iter()
                    .all(|p| p.params.n_agents == 100 && p.params.dt == 0.01),
                "{name}"
            );
        }
    }
}

/// The presets of the experiments beyond the paper that vary N or dt.
const BEYOND: [&str; 5] = [
    "finite_size.toml",
    "finite_size_g0.toml",
    "noise_criticality.toml",
    "noise_criticality_drift.toml",
    "threshold.toml",
];

#[test]
fn the_experiments_beyond_the_paper_keep_its_density_and_vary_what_they_say() {
    // (e) and (f): N varies with L = √N, so that N/L² stays the paper's 100/10².
    for name in ["threshold.toml", "finite_size.toml", "finite_size_g0.toml"] {
        let s = preset(name);
        for p in s.points.iter() {
            let density = p.params.n_agents as f64 / (p.params.box_side * p.params.box_side);
            assert!((density - 1.0).abs() < 1e-12, "{name}: N/L² = {density}");
        }
    }
    let fs = preset("finite_size.toml");
    let ns: Vec<f64> = distinct(&fs, |p| p.n_agents as f64);
    assert_eq!(ns, [50.0, 100.0, 200.0, 500.0, 1000.0]);
    let th = preset("threshold.toml");
    assert_eq!(distinct(&th, |p| p.t_end), [150.0, 200.0, 300.0, 500.0]);
    assert_eq!(th.job_count(), 26 * 4 * 3 * 10);
    // (d): K = 0 … 0.3 in steps of 0.01, the paper's three D, three dt, 20 realizations, r = 5.
    let nc = preset("noise_criticality.toml");
    assert_eq!(distinct(&nc, |p| p.coupling).len(), 31);
    assert_eq!(distinct(&nc, |p| p.noise), [0.01, 0.04, 0.08]);
    assert_eq!(distinct(&nc, |p| p.dt), [0.005, 0.01, 0.02]);
    assert_eq!((nc.realizations, nc.job_count()), (20, 31 * 3 * 3 * 20));
    assert!(nc.points.iter().all(|p| p.params.radius == 5.0
        && p.params.noise_scheme == flocksweep_model::NoiseScheme::EulerMaruyama));
    let drift = preset("noise_criticality_drift.toml");
    assert!(
        drift
            .points
            .iter()
            .all(|p| p.params.noise_scheme != flocksweep_model::NoiseScheme::EulerMaruyama)
    );
}

#[test]
fn presets_follow_the_papers_design() {
    let fig4 = preset("fig4_r.toml");
    assert_eq!(distinct(&fig4, |p| p.coupling), [0.05, 0.2]);
    assert_eq!(fig4.realizations, 20);
    assert!(
        fig4.points
            .iter()
            .all(|p| p.params.t_end == 500.0 && p.params.speed == 0.1)
    );
    assert_eq!(distinct(&fig4, |p| p.radius).len(), 46);
    assert_eq!(fig4.job_count(), 2 * 46 * 20);

    // The refined Fig. 4: the same lines at 0.01 spacing, refined on r alone.
    let fine = preset("fig4_r_refined.toml");
    assert_eq!(distinct(&fine, |p| p.coupling), [0.05, 0.2]);
    assert_eq!(distinct(&fine, |p| p.radius).len(), 451);
    let refine = fine.refine.as_ref().unwrap();
    assert_eq!((refine.axes.clone(), refine.planes.len()), (vec!["r"], 2));
    // The refinement check: the three 33 × 33 meshes are the same mesh and seeds but one.
    let full = preset("fig5_k_r_33.toml");
    for name in [
        "fig5_k_r_33_reseeded.toml",
        "fig5_k_r_33_adaptive.toml",
        "fig5_k_r_33_adaptive_delta.toml",
    ] {
        let other = preset(name);
        assert_eq!(other.job_count(), full.job_count(), "{name}");
        assert_eq!(
            (other.seed == full.seed, other.refine.is_some()),
            (name.contains("adaptive"), name.contains("adaptive")),
            "{name}"
        );
        for i in 0..full.points.len() {
            assert_eq!(
                other.points.params(i),
                full.points.params(i),
                "{name}, point {i}"
            );
        }
    }
    let adaptive = preset("fig5_k_r_adaptive.toml").refine.unwrap();
    let check = preset("fig5_k_r_33_adaptive.toml").refine.unwrap();
    assert_eq!(
        adaptive.criteria, check.criteria,
        "the check tests the preset's criteria"
    );

    let spread = preset("spread_r.toml");
    assert_eq!(distinct(&spread, |p| p.coupling), [0.05, 1.0, 2.0]);
    assert_eq!(
        (spread.realizations, spread.points.params(0).t_end),
        (10, 300.0)
    );
    assert_eq!(spread.job_count(), 3 * 46 * 10);

    let fig5 = preset("fig5_k_r.toml");
    assert_eq!(distinct(&fig5, |p| p.coupling).len(), 100);
    assert_eq!(distinct(&fig5, |p| p.radius).len(), 100);
    assert_eq!(
        (fig5.realizations, fig5.points.params(0).t_end),
        (10, 500.0)
    );
    assert_eq!(fig5.job_count(), 100_000);

    // The reduced Fig. 5 of docs/REPRODUCTION.md: the same ranges and settings, 25 × 25.
    let fig5_25 = preset("fig5_k_r_25.toml");
    for (get, full) in [
        (
            (|p| p.coupling) as fn(&flocksweep_model::Params) -> f64,
            100,
        ),
        (|p| p.radius, 100),
    ] {
        let (a, b) = (distinct(&fig5_25, get), distinct(&fig5, get));
        assert_eq!((a.len(), b.len()), (25, full));
        assert_eq!((a[0], a[24]), (b[0], b[99]), "the same range");
    }
    assert_eq!(
        (
            fig5_25.realizations,
            fig5_25.seed,
            fig5_25.points.params(0).t_end
        ),
        (fig5.realizations, fig5.seed, 500.0)
    );
    assert_eq!(fig5_25.job_count(), 6_250);

    // The adaptive Fig. 5 refines the full preset's mesh: the same jobs, keys and seeds.
    let adaptive = preset("fig5_k_r_adaptive.toml");
    let refine = adaptive.refine.as_ref().expect("a [refine] table");
    assert_eq!(refine.axes, ["k", "r"]);
    assert_eq!(refine.shape, (100, 100));
    assert_eq!(adaptive.job_count(), fig5.job_count());
    for i in (0..fig5.job_count()).step_by(997) {
        assert_eq!(adaptive.job(i), fig5.job(i));
    }
    let level0 = flocksweep_sweep::refine::mesh::level0_jobs(&adaptive, refine);
    assert_eq!(
        level0,
        8 * 8 * 10,
        "every 16th value and both ends of each axis"
    );

    let fig6 = preset("fig6_v_r.toml");
    assert_eq!(distinct(&fig6, |p| p.coupling), [1.0]);
    assert!(distinct(&fig6, |p| p.speed).len() > 1 && distinct(&fig6, |p| p.radius).len() > 1);
    assert_eq!(fig6.realizations, 10);
    assert_eq!(fig6.job_count(), 20 * 19 * 10);

    let fig8 = preset("fig8_noise_k.toml");
    assert_eq!(distinct(&fig8, |p| p.noise), [0.01, 0.04, 0.08]);
    assert_eq!(distinct(&fig8, |p| p.radius), [5.0]);
    assert_eq!(
        (fig8.realizations, fig8.points.params(0).t_end),
        (20, 500.0)
    );
    let ks = distinct(&fig8, |p| p.coupling);
    assert!(
        ks.contains(&0.1) && ks.iter().any(|&k| (k - 1.5).abs() < 1e-12),
        "the paper's snapshot K values"
    );
    assert_eq!(fig8.job_count(), 3 * 21 * 20);

    let quick = preset("quick.toml");
    assert_eq!(quick.axes, ["r", "k"]);
    assert!(quick.job_count() <= 500);
}

#[test]
fn the_reproductions_experiments_vary_only_what_they_test() {
    // Experiment (a): Fig. 8a's grid under each noise scheme, nothing else changed.
    let base = preset("fig8_noise_k.toml");
    for (name, scheme) in [
        (
            "fig8_noise_k_drift_d.toml",
            flocksweep_model::NoiseScheme::DriftD,
        ),
        (
            "fig8_noise_k_drift_sqrt2d.toml",
            flocksweep_model::NoiseScheme::DriftSqrt2D,
        ),
    ] {
        let s = preset(name);
        assert_eq!(
            (s.seed, s.realizations),
            (base.seed, base.realizations),
            "{name}"
        );
        assert_eq!(s.points.len(), base.points.len(), "{name}");
        for (a, b) in s.points.iter().zip(base.points.iter()) {
            assert_eq!(a.params.noise_scheme, scheme, "{name}");
            let same = flocksweep_model::Params {
                noise_scheme: b.params.noise_scheme,
                ..a.params.clone()
            };
            assert_eq!(same, b.params, "{name}");
        }
    }
    // Experiment (c): K from 0.02 to 0.2 at r = 2.5 and 5, the run length or the window.
    let t = preset("weak_coupling_t_end.toml");
    assert_eq!(
        distinct(&t, |p| p.t_end),
        [100.0, 200.0, 500.0, 1000.0, 2000.0]
    );
    assert_eq!(distinct(&t, |p| p.radius), [2.5, 5.0]);
    let w = preset("weak_coupling_window.toml");
    assert_eq!(distinct(&w, |p| p.window)[0], 0.05);
    assert_eq!(distinct(&w, |p| p.window).last(), Some(&1.0));
    for s in [&t, &w] {
        let ks = distinct(s, |p| p.coupling);
        assert_eq!((ks[0], ks[ks.len() - 1]), (0.02, 0.2));
    }
}
