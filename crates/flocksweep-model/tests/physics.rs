//! Checks of the integrator and the observables against independent references: a plainly
//! written double loop, analytic limits and known statistics.

use std::f64::consts::TAU;

use flocksweep_model::{
    Event, Kernel, ModelKind, Neighbours, Params, RunOptions, Scratch, Seeds, State,
    rng::STREAM_NOISE, run, step,
};

fn params(n: usize, radius: f64) -> Params {
    Params {
        n_agents: n,
        radius,
        coupling: 1.0,
        t_end: 10.0,
        ..Params::paper_defaults()
    }
}

/// `init` after `steps` steps of `step` without noise, and how many of them used the cell list.
fn stepped(
    init: &State,
    p: &Params,
    kernel: Kernel,
    neighbours: Neighbours,
    steps: usize,
) -> (State, usize) {
    let mut s = init.clone();
    let mut scratch = Scratch::with_neighbours(s.len(), neighbours);
    let mut noise = Seeds::common(0, 0).stream(STREAM_NOISE);
    let mut cells = 0;
    for _ in 0..steps {
        step(p, kernel, &mut s, &mut scratch, &mut noise);
        cells += scratch.used_cells() as usize;
    }
    (s, cells)
}

/// Explicit Euler written as plainly as possible: j ≠ i, sin per pair, no symmetry tricks.
fn reference_step(p: &Params, x: &mut [f64], y: &mut [f64], th: &mut [f64]) {
    let n = x.len();
    let (ox, oy, ot) = (x.to_vec(), y.to_vec(), th.to_vec());
    for i in 0..n {
        let (mut sx, mut sy, mut st, mut count) = (0.0, 0.0, 0.0, 0.0);
        for j in 0..n {
            if j == i {
                continue;
            }
            let (dx, dy) = (ox[j] - ox[i], oy[j] - oy[i]);
            let d = (dx * dx + dy * dy).sqrt();
            if d < p.radius {
                sx += dx * (1.0 / d - 1.0 / (d * d));
                sy += dy * (1.0 / d - 1.0 / (d * d));
                st += (ot[j] - ot[i]).sin();
                count += 1.0;
            }
        }
        if count > 0.0 {
            sx /= count;
            sy /= count;
            st /= count;
        }
        x[i] = ox[i] + p.dt * (p.speed * ot[i].cos() + sx);
        y[i] = oy[i] + p.dt * (p.speed * ot[i].sin() + sy);
        th[i] = ot[i] + p.dt * p.coupling * st;
    }
}

/// Every kernel family this CPU supports (of [`Kernel::ALL`], so a new family is checked
/// without an edit here); the others are named on stderr, past the harness's capture, so
/// that every run on a machine without them shows what it did not check.
fn kernels() -> Vec<Kernel> {
    use std::io::Write;
    Kernel::ALL
        .iter()
        .copied()
        .filter(|k| {
            if !k.is_supported() {
                let line = format!("skipped: this CPU lacks the {} kernel", k.name());
                let _ = writeln!(std::io::stderr(), "{line}");
            }
            k.is_supported()
        })
        .collect()
}

/// Checks 1,000 steps of every kernel with `neighbours` from `init` against 1,000 steps of the
/// plain reference (no noise) to 1e-12; returns, per kernel, the steps that used the cell list.
fn follows_the_reference(
    name: &str,
    init: &State,
    p: &Params,
    neighbours: Neighbours,
) -> Vec<usize> {
    let (mut rx, mut ry, mut rt) = (init.x().to_vec(), init.y().to_vec(), init.theta().to_vec());
    for _ in 0..1000 {
        reference_step(p, &mut rx, &mut ry, &mut rt);
    }
    kernels()
        .into_iter()
        .map(|kernel| {
            let (s, cells) = stepped(init, p, kernel, neighbours, 1000);
            let worst = worst_relative(&s, (&rx, &ry, &rt));
            let r = p.radius;
            assert!(
                worst < 1e-12,
                "{name}, r = {r}, {kernel:?}: worst relative difference {worst:e}"
            );
            cells
        })
        .collect()
}

#[test]
fn fast_kernel_matches_the_plain_reference_after_1000_steps() {
    // r = 0.6 leaves several of the 50 agents without neighbours at the start.
    for radius in [0.6, 1.5, 3.0, 20.0] {
        let p = params(50, radius);
        let init = State::random(&p, &Seeds::common(11, 2));
        let isolated = (0..50)
            .filter(|&i| {
                (0..50).all(|j| {
                    j == i || (init.x()[j] - init.x()[i]).hypot(init.y()[j] - init.y()[i]) >= radius
                })
            })
            .count();
        if radius == 0.6 {
            assert!(
                isolated > 0,
                "the test needs isolated agents at r = {radius}"
            );
        }
        follows_the_reference("uniform", &init, &p, Neighbours::AllPairs);
    }
}

/// The final state of the same noisy run with every kernel this CPU supports.
fn final_state_per_kernel(p: &Params, neighbours: flocksweep_model::Neighbours) -> Vec<State> {
    kernels()
        .into_iter()
        .map(|kernel| {
            let mut last = None;
            let options = RunOptions {
                neighbours,
                ..RunOptions::new(kernel)
            };
            run(p, &Seeds::common(5, 1), options, &mut |e| {
                if let Event::State { state, .. } = e {
                    last = Some(state.clone());
                }
            })
            .unwrap();
            last.unwrap()
        })
        .collect()
}

#[test]
fn kernel_versions_of_one_family_give_the_same_bits() {
    // All-pairs: the portable and AVX2 builds share their arithmetic (bit-level guess of 1/|d|
    // and four Newton steps), so give the same bits; the AVX-512 build starts from
    // `vrsqrt14pd` and agrees with them to rounding (the reference test above), and with its
    // own emulation bit for bit (`tiles::tests`).
    let p = Params {
        noise: 0.05,
        ..params(37, 2.5)
    };
    let kernels = kernels();
    let finals = final_state_per_kernel(&p, Neighbours::AllPairs);
    let portable = &finals[0];
    for (kernel, f) in kernels.iter().zip(&finals) {
        if *kernel != Kernel::Avx512 {
            assert_eq!(f, portable, "{kernel:?}");
        } else {
            let worst = worst_relative(f, (portable.x(), portable.y(), portable.theta()));
            assert!(worst < 1e-9, "{kernel:?}: {worst:e}");
        }
    }
}

/// Collects the recorded states of a run.
fn recorded(p: &Params, seeds: Seeds, options: RunOptions) -> Vec<(u64, State)> {
    let mut states = Vec::new();
    run(p, &seeds, options, &mut |e| {
        if let Event::State { step, state } = e {
            states.push((step, state.clone()));
        }
    })
    .unwrap();
    states
}

#[test]
fn free_rotational_diffusion_has_variance_2dt() {
    // K = 0: θ_i(t) − θ_i(0) is a sum of independent N(0, 2D dt) steps, Var = 2 D t.
    // 25 runs × 200 agents = 5000 samples: the relative standard error of a variance is
    // √(2/5000) = 2 %, so a 10 % tolerance is five standard errors.
    let d = 0.05;
    let p = Params {
        coupling: 0.0,
        noise: d,
        radius: 0.5,
        ..params(200, 0.5)
    };
    let mut sums = [0.0f64; 3];
    let mut count = 0.0;
    for realization in 0..25 {
        let options = RunOptions {
            record_every: Some(250),
            ..RunOptions::new(Kernel::detect())
        };
        let states = recorded(&p, Seeds::common(1, realization), options);
        let theta0 = states[0].1.theta().to_vec();
        for (slot, (step, s)) in states
            .iter()
            .filter(|(k, _)| [250, 500, 1000].contains(k))
            .enumerate()
        {
            assert_eq!(*step, [250, 500, 1000][slot]);
            sums[slot] += s
                .theta()
                .iter()
                .zip(&theta0)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>();
        }
        count += 200.0;
    }
    for (slot, t) in [2.5, 5.0, 10.0].into_iter().enumerate() {
        let var = sums[slot] / count;
        let want = 2.0 * d * t;
        assert!(
            (var / want - 1.0).abs() < 0.10,
            "t = {t}: Var = {var}, 2Dt = {want}"
        );
    }
}

#[test]
fn isolated_agents_without_coupling_or_noise_move_in_straight_lines() {
    let (x, y, th): (Vec<f64>, Vec<f64>, Vec<f64>) = (0..9)
        .map(|i| (10.0 * (i % 3) as f64, 10.0 * (i / 3) as f64, 0.7 * i as f64))
        .fold(
            (vec![], vec![], vec![]),
            |(mut a, mut b, mut c), (p, q, r)| {
                a.push(p);
                b.push(q);
                c.push(r);
                (a, b, c)
            },
        );
    let p = Params {
        n_agents: 9,
        coupling: 0.0,
        radius: 1.0,
        t_end: 20.0,
        ..Params::paper_defaults()
    };
    let init = State::from_columns(x.clone(), y.clone(), th.clone()).unwrap();
    let options = RunOptions {
        initial_state: Some(init),
        record_every: Some(500),
        ..RunOptions::new(Kernel::detect())
    };
    for (step, s) in recorded(&p, Seeds::common(0, 0), options) {
        let t = step as f64 * p.dt;
        for i in 0..9 {
            // 2000 Euler additions at |x| ≤ 22 accumulate ~1e-12 of rounding; 1e-10 bounds it.
            assert!((s.x()[i] - (x[i] + p.speed * t * th[i].cos())).abs() < 1e-10);
            assert!((s.y()[i] - (y[i] + p.speed * t * th[i].sin())).abs() < 1e-10);
            assert_eq!(s.theta()[i], th[i]);
        }
    }
}

#[test]
fn deterministic_runs_repeat_bit_for_bit() {
    let p = params(60, 2.0);
    let a = run(
        &p,
        &Seeds::common(9, 3),
        RunOptions::new(Kernel::detect()),
        &mut |_| {},
    )
    .unwrap();
    let b = run(
        &p,
        &Seeds::common(9, 3),
        RunOptions::new(Kernel::detect()),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(a, b);
    assert_eq!(
        a.theta_err.unwrap().to_bits(),
        b.theta_err.unwrap().to_bits()
    );
}

#[test]
fn the_initial_condition_depends_only_on_seed_and_realization() {
    let base = params(80, 2.0);
    let ic = State::random(&base, &Seeds::common(4, 7));
    for other in [
        Params {
            coupling: 3.0,
            ..base.clone()
        },
        Params {
            radius: 0.3,
            ..base.clone()
        },
        Params {
            speed: 1.0,
            noise: 0.2,
            dt: 0.05,
            t_end: 5.0,
            ..base.clone()
        },
    ] {
        assert_eq!(State::random(&other, &Seeds::common(4, 7)), ic);
    }
    assert_ne!(State::random(&base, &Seeds::common(4, 8)), ic);
    assert_ne!(State::random(&base, &Seeds::common(5, 7)), ic);
    // A smaller N is a prefix of a larger one.
    let small = State::random(
        &Params {
            n_agents: 30,
            ..base.clone()
        },
        &Seeds::common(4, 7),
    );
    assert_eq!(small.x(), &ic.x()[..30]);
    assert!(ic.theta().iter().all(|t| (0.0..TAU).contains(t)));
}

#[test]
fn observables_are_invariant_under_translation() {
    let p = Params {
        t_end: 2.0,
        ..params(40, 2.5)
    };
    let ic = State::random(&p, &Seeds::common(2, 0));
    let moved = State::from_columns(
        ic.x().iter().map(|v| v + 1000.0).collect(),
        ic.y().iter().map(|v| v - 500.0).collect(),
        ic.theta().to_vec(),
    )
    .unwrap();
    let at = |s: State| {
        run(
            &p,
            &Seeds::common(2, 0),
            RunOptions {
                initial_state: Some(s),
                ..RunOptions::new(Kernel::detect())
            },
            &mut |_| {},
        )
        .unwrap()
    };
    let (a, b) = (at(ic), at(moved));
    assert_eq!(a.clusters, b.clusters);
    assert_eq!(a.clusters_g0, b.clusters_g0);
    assert!((a.lambda2_g0 - b.lambda2_g0).abs() < 1e-9);
    assert!((a.theta_err.unwrap() - b.theta_err.unwrap()).abs() < 1e-9);
    assert!((a.spread - b.spread).abs() < 1e-6);
}

#[test]
fn aggregation_settles_into_a_disc_of_radius_sqrt_b_over_a() {
    // N = 500, A = B = 1, t = 30, seed 0: measured radius 0.971 (the finite-N disc sits a
    // little inside its N → ∞ limit √(B/A) = 1); we accept 5 %.
    let p = Params {
        model: ModelKind::Aggregation,
        n_agents: 500,
        t_end: 30.0,
        radius: 0.2,
        ..Params::paper_defaults()
    };
    let obs = run(
        &p,
        &Seeds::common(0, 0),
        RunOptions::new(Kernel::detect()),
        &mut |_| {},
    )
    .unwrap();
    let radius = obs.radius.unwrap();
    eprintln!("aggregation N = 500: disc radius {radius}");
    assert!((radius - 1.0).abs() < 0.05, "disc radius {radius}");
    assert!(obs.theta_err.is_none() && obs.mean_nn_distance.unwrap() > 0.0);
}

/// A state of `clusters` tight groups (radius `spread`) scattered over [0, side)², plus a few
/// isolated agents far from everyone.
fn clustered(n: usize, clusters: usize, spread: f64, side: f64, seed: u64) -> State {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let centres: Vec<(f64, f64)> = (0..clusters)
        .map(|_| (side * rng.random::<f64>(), side * rng.random::<f64>()))
        .collect();
    let (mut x, mut y, mut t) = (vec![], vec![], vec![]);
    for i in 0..n {
        let (cx, cy) = if i % 10 == 9 {
            (-50.0 - 10.0 * i as f64, 3.0 * i as f64)
        } else {
            centres[i % clusters]
        };
        x.push(cx + spread * (rng.random::<f64>() - 0.5));
        y.push(cy + spread * (rng.random::<f64>() - 0.5));
        t.push(TAU * rng.random::<f64>());
    }
    State::from_columns(x, y, t).unwrap()
}

fn worst_relative(a: &State, b: (&[f64], &[f64], &[f64])) -> f64 {
    (0..a.len())
        .flat_map(|i| {
            [
                (a.x()[i] - b.0[i]).abs() / b.0[i].abs().max(1.0),
                (a.y()[i] - b.1[i]).abs() / b.1[i].abs().max(1.0),
                (a.theta()[i] - b.2[i]).abs() / b.2[i].abs().max(1.0),
            ]
        })
        .fold(0.0, f64::max)
}

#[test]
fn cell_list_matches_the_plain_reference_after_1000_steps() {
    let uniform = |n, r| State::random(&params(n, r), &Seeds::common(3, 1));
    // Uniform agents (r = 0.6 leaves some without neighbours), dense clusters with isolated
    // stragglers, and one cluster bigger than a cell.
    let cases = [
        ("uniform", 150, 0.6, uniform(150, 0.6)),
        ("uniform", 150, 1.5, uniform(150, 1.5)),
        ("uniform", 90, 3.0, uniform(90, 3.0)),
        ("clusters", 120, 1.0, clustered(120, 4, 1.2, 30.0, 9)),
        ("one big cluster", 100, 0.8, clustered(100, 1, 3.0, 5.0, 4)),
    ];
    for (name, n, radius, init) in cases {
        let p = params(n, radius);
        let cells = follows_the_reference(name, &init, &p, Neighbours::Cells);
        assert!(
            cells.iter().all(|&c| c == 1000),
            "{name}: the cell list was not used at every step"
        );
    }
}

#[test]
fn cell_list_and_skipping_agree_with_all_pairs_at_ten_thousand_agents() {
    // Density 1 per unit area (L = 100), r = 1.5: about 7 neighbours each, so the cell list
    // visits a few hundredths of the pairs and the default skips most tiles.
    let p = Params {
        box_side: 100.0,
        ..params(10_000, 1.5)
    };
    let init = State::random(&p, &Seeds::common(8, 0));
    let kernel = Kernel::detect();
    let mut finals = vec![];
    for neighbours in [Neighbours::AllPairs, Neighbours::Cells, Neighbours::Auto] {
        let (s, cells) = stepped(&init, &p, kernel, neighbours, 5);
        assert_eq!(cells > 0, neighbours == Neighbours::Cells);
        finals.push(s);
    }
    let all = &finals[0];
    let worst = worst_relative(&finals[1], (all.x(), all.y(), all.theta()));
    assert!(
        worst < 1e-12,
        "cell list: worst relative difference {worst:e}"
    );
    assert_eq!(
        &finals[2], all,
        "the default (skipping) gives the bits of all-pairs"
    );
}

/// Agents on a lattice of spacing r = 1 (pairs exactly r apart), in a tight cluster bigger
/// than a block, isolated far out, in near-coincident pairs, and spread out.
fn mixed(n: usize, seed: u64) -> State {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    let (mut x, mut y, mut t) = (vec![], vec![], vec![]);
    for i in 0..n {
        let u: f64 = rng.random();
        let (a, b) = match i % 5 {
            0 => ((i / 5 % 6) as f64, (i / 30) as f64),
            1 => (20.0 + 0.8 * u, 0.8 * rng.random::<f64>()),
            2 => (-100.0 - 37.0 * i as f64, 11.0 * i as f64),
            3 => (10.0 + (i / 10) as f64 * 1.3, 10.0 + 1e-3 * u),
            _ => (30.0 * u, 30.0 * rng.random::<f64>()),
        };
        x.push(a);
        y.push(b);
        t.push(TAU * rng.random::<f64>());
    }
    State::from_columns(x, y, t).unwrap()
}

#[test]
fn skipping_gives_the_bits_of_all_pairs_after_1000_steps() {
    let uniform = |n, r| State::random(&params(n, r), &Seeds::common(3, 1));
    let cases = [
        ("spread out", 150, 0.6, uniform(150, 0.6)),
        ("spread out", 400, 1.0, uniform(400, 1.0)),
        ("clusters", 120, 1.0, clustered(120, 4, 1.2, 30.0, 9)),
        ("clusters", 600, 1.0, clustered(600, 6, 2.0, 60.0, 2)),
        ("one big cluster", 100, 0.8, clustered(100, 1, 3.0, 5.0, 4)),
        ("mixed", 200, 1.0, mixed(200, 1)),
        ("mixed", 700, 1.0, mixed(700, 2)),
    ];
    // With noise (the stream is the same for both), and 1,000 steps through re-sorts and
    // candidate-list rebuilds.
    for (name, n, radius, init) in cases {
        let p = Params {
            noise: 0.02,
            ..params(n, radius)
        };
        for kernel in kernels() {
            let run = |neighbours| {
                let mut s = init.clone();
                let mut scratch = Scratch::with_neighbours(n, neighbours);
                let mut noise = Seeds::common(0, 0).stream(STREAM_NOISE);
                let (mut summed, mut all) = (0, 0);
                for _ in 0..1000 {
                    step(&p, kernel, &mut s, &mut scratch, &mut noise);
                    let (a, b) = scratch.tiles();
                    summed += a;
                    all += b;
                }
                (s, summed, all)
            };
            let (every, summed_all, total) = run(Neighbours::AllPairs);
            let (skipping, summed, _) = run(Neighbours::Auto);
            assert_eq!(summed_all, total, "all-pairs sums every tile");
            assert!(summed < total, "{name}: no tile was skipped");
            assert_eq!(
                skipping, every,
                "{name}, n = {n}, {kernel:?}: the bits differ"
            );
        }
    }
}

#[test]
fn skipping_matches_the_plain_reference_after_1000_steps() {
    // Without noise, the plain double loop of `reference_step` is followed to rounding.
    for (name, n, radius, init) in [
        (
            "spread out",
            150,
            0.6,
            State::random(&params(150, 0.6), &Seeds::common(3, 1)),
        ),
        ("clusters", 120, 1.0, clustered(120, 4, 1.2, 30.0, 9)),
        ("mixed", 100, 1.0, mixed(100, 3)),
    ] {
        follows_the_reference(name, &init, &params(n, radius), Neighbours::Auto);
    }
}

#[test]
fn every_kernel_gives_the_same_bits_through_the_cell_list() {
    let p = Params {
        noise: 0.05,
        ..params(200, 1.2)
    };
    let finals = final_state_per_kernel(&p, Neighbours::Cells);
    for f in &finals[1..] {
        assert_eq!(f, &finals[0]);
    }
}

#[test]
fn each_noise_scheme_adds_the_increment_its_formula_gives() {
    // Two agents 1000 apart (r = 0.5): no neighbours, so each step's heading change is the
    // noise increment alone. Its variance, per scheme, written out here from docs/MODEL.md §1.3
    // rather than taken from the engine: 2·D·dt, (D·dt)², 2·D·dt². 2 agents × 20,000 steps =
    // 40,000 increments: the relative standard error of a variance is √(2/40000) = 0.7 %, so
    // 4 % is over five standard errors; the mean is held to five standard errors of zero.
    use flocksweep_model::NoiseScheme;
    let (d, dt) = (0.3, 0.01);
    let want = [
        (NoiseScheme::EulerMaruyama, 2.0 * d * dt),
        (NoiseScheme::DriftD, (d * dt) * (d * dt)),
        (NoiseScheme::DriftSqrt2D, 2.0 * d * dt * dt),
    ];
    for (scheme, variance) in want {
        let p = Params {
            n_agents: 2,
            radius: 0.5,
            noise: d,
            dt,
            noise_scheme: scheme,
            ..params(2, 0.5)
        };
        let init = State::from_columns(vec![0.0, 1000.0], vec![0.0, 0.0], vec![0.3, 2.0]).unwrap();
        let mut s = init.clone();
        let mut scratch = Scratch::with_neighbours(2, Neighbours::Auto);
        let mut noise = Seeds::common(7, 0).stream(STREAM_NOISE);
        let (mut sum, mut sum2, mut m) = (0.0, 0.0, 0.0);
        for _ in 0..20_000 {
            let before = s.theta().to_vec();
            step(&p, Kernel::detect(), &mut s, &mut scratch, &mut noise);
            for (a, b) in s.theta().iter().zip(&before) {
                let inc = a - b;
                sum += inc;
                sum2 += inc * inc;
                m += 1.0;
            }
        }
        let mean = sum / m;
        let var = sum2 / m - mean * mean;
        assert!(
            (var / variance - 1.0).abs() < 0.04,
            "{}: Var = {var:e}, formula {variance:e}",
            scheme.name()
        );
        assert!(
            mean.abs() < 5.0 * (variance / m).sqrt(),
            "{}: mean {mean:e}",
            scheme.name()
        );
        // And the effective diffusion the docs quote: D_eff = s²/(2 dt).
        let d_eff = scheme.effective_diffusion(d, dt);
        assert!(
            (d_eff / (variance / (2.0 * dt)) - 1.0).abs() < 1e-12,
            "{}",
            scheme.name()
        );
    }
}
