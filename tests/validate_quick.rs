//! `hemobim validate --all --quick`: every enabled case of `validation/cases.toml` at its coarse level and
//! a short end time, and the stable-step map at level 1, through the library, with the report and its
//! plots written to a scratch folder.
//!
//! What is held to independent truth here is the stable-step map: the step `hemobim run` picks adaptively
//! (`hemobim::scene::run::stable_step` at the default safety 0.5) must not exceed the largest stable fixed
//! step found by bisection on the actual discrete operators, for every force law and integrator at level 1
//! (42 vertices; the full map adds level 2). The coarse cases check the machinery end to end (scene, run, observables, checks, report);
//! their physics verdicts come from the full runs of `hemobim validate --all`.

use std::path::PathBuf;

use hemobim::validate::{Check, Provenance, Selection, ValidateOptions, Verdict, validate};

#[test]
fn quick_validation_runs_every_case_and_the_stable_step_map() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("validation");
    let scratch = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("validate_quick");
    let _ = std::fs::remove_dir_all(&scratch);
    let options = ValidateOptions {
        root,
        selection: Selection::All,
        quick: true,
        reuse: false,
        runs: Some(scratch.clone()),
        report: None,
        command: "hemobim validate --all --quick".into(),
    };
    let v = validate(&options).expect("quick validation runs");

    let enabled: Vec<_> = v.registry.cases.iter().filter(|c| c.enabled).collect();
    assert!(!enabled.is_empty());
    for c in &enabled {
        let o = v
            .cases
            .iter()
            .find(|o| o.name == c.name)
            .expect("every case is in the outcome");
        assert_eq!(o.provenance, Provenance::RunNow, "{}", c.name);
        assert_eq!(o.verdict, Verdict::Reported, "{}: {}", c.name, o.note);
        // Jeffery's quarter turn needs the full run (4 shear times); a coarse run has no value.
        if !matches!(c.check, Check::JefferyQuarterTurn { .. }) {
            let value = o.value.expect("a value");
            assert!(value.is_finite(), "{}: {value}", c.name);
        }
        let series = o.series.as_ref().expect("the checked column");
        assert!(series.time.len() >= 2);
        let t_end = *series.time.last().expect("rows");
        assert!(
            (t_end - c.quick.t_end_s).abs() <= 1e-9 * c.quick.t_end_s,
            "{}: ran to {t_end}, not to {}",
            c.name,
            c.quick.t_end_s
        );
    }

    let map = v.map.as_ref().expect("the stable-step map ran");
    assert_eq!(map.entries.len(), 12, "4 laws x 3 integrators at level 1");
    for e in &map.entries {
        assert!(e.dt_stable > 0.0 && e.dt_stable < e.dt_unstable);
        assert!(
            e.dt_adaptive <= e.dt_stable,
            "{} {} level {}: adaptive {:e} > stable {:e}",
            e.law.name(),
            e.method.name(),
            e.level,
            e.dt_adaptive,
            e.dt_stable
        );
    }
    assert!(v.failures().is_empty(), "{:?}", v.failures());

    let report = std::fs::read_to_string(scratch.join("REPORT.md")).expect("the report");
    for c in &v.registry.cases {
        assert!(
            report.contains(&format!("`{}`", c.name)),
            "{} in the report",
            c.name
        );
    }
    let svg =
        std::fs::read_to_string(scratch.join("plots").join("drop_shear.svg")).expect("a plot");
    assert!(svg.starts_with("<svg") && svg.contains("<polyline"));
}

#[test]
fn the_run_takes_the_mode_analysis_step() {
    // The map's dt_adaptive comes from `hemobim::scene::run::stable_step` (the run's own rule) on objects
    // that carry one law each (module docs of hemobim::validate::stability_map); on the unperturbed sphere
    // it must be the mode-analysis formula of the map, c mu h/modulus (c mu h^3/kappa_B for bending), at
    // safety 0.5: equal up to the negligible shear law of the bending object (1e-12 relative) and round-off.
    use hemobim::mesh::icosphere;
    use hemobim::scene::stability::{DEFAULT_SAFETY, shortest_edge};
    use hemobim::validate::MapLaw;
    use hemobim::validate::stability_map::{MAP_METHODS, adaptive_step, run_adaptive_step};
    for level in [1, 2] {
        let sphere = icosphere(level, 1.0).unwrap();
        let h = shortest_edge(&sphere).unwrap();
        for law in MapLaw::ALL {
            for method in MAP_METHODS {
                let run = run_adaptive_step(law, method, level, &sphere.vertices, DEFAULT_SAFETY)
                    .unwrap();
                let map = adaptive_step(law, method, h, DEFAULT_SAFETY).unwrap();
                assert!(
                    (run / map - 1.0).abs() < 1e-9,
                    "{} {} level {level}: run {run:e}, map {map:e}",
                    law.name(),
                    method.name()
                );
            }
        }
    }
}

/// The flat-triangle flux `oint u.n dS` (exact for the P1 velocity that moves a material mesh, so the rate
/// of the mesh volume) of one solve for a bubble of radius 2 at the centre of a periodic cube of side 6
/// (phi_b = 0.155, the scene of `validation/cases/bubble_periodic_flux_l*.toml`), Fast backend at
/// tolerance 1e-4, viscosity 1: (a) flux Q = 1 and no tension, against the exact `Q (1 - V/V_box)`
/// (relative error returned); (b) tension 1 (the shell's discrete area-gradient force) and Q = 0, whose
/// exact flux is 0 (returned in units of `sigma R^2/mu`).
fn single_solve_flux(level: u32) -> (f64, f64) {
    use hemobim::bim::{
        BackgroundFlow, Domain, FastSolver, Geometry, Object, ObjectKind, Scene, SolverOptions,
    };
    use hemobim::mechanics::shell::{BubbleShell, TensionLaw};
    use hemobim::mesh::icosphere;
    use hemobim_fmm::PeriodicBox;
    let (r, side) = (2.0, 6.0);
    let mut mesh = icosphere(level, r).unwrap();
    for v in &mut mesh.vertices {
        for c in v.iter_mut() {
            *c += 0.5 * side;
        }
    }
    let flux = |q: f64, sigma: f64| {
        let force = BubbleShell::new(TensionLaw::Constant(sigma), 0.0)
            .unwrap()
            .evaluate(&mesh, 0.0)
            .unwrap()
            .force;
        let scene = Scene {
            objects: vec![Object {
                mesh: &mesh,
                kind: ObjectKind::Bubble { flux: q },
                traction_jump: force.traction_jump(&mesh.mixed_areas()).unwrap(),
            }],
            viscosity: 1.0,
            background: BackgroundFlow::None,
            domain: Domain::Periodic {
                bx: PeriodicBox::cube(side).unwrap(),
                mean_velocity: [0.0; 3],
            },
        };
        let o = SolverOptions {
            tolerance: 1e-4,
            ..Default::default()
        };
        let sol = FastSolver::new(&scene, &o)
            .unwrap()
            .solve(&scene, &o)
            .unwrap();
        let g = Geometry::new(&[&mesh]).unwrap();
        (g.flux(0, &sol.velocity[0]), g.volumes[0])
    };
    let (phi_q, volume) = flux(1.0, 0.0);
    let exact = 1.0 - volume / side.powi(3);
    let (phi_sigma, _) = flux(0.0, 1.0);
    (phi_q / exact - 1.0, phi_sigma / (r * r))
}

#[test]
#[ignore = "about 30 s in release on the loaded machine; run with `cargo test --release --test validate_quick -- --ignored`"]
fn bubble_surface_flux_of_one_solve_converges_as_h_squared() {
    // Measured (December 2026): flux error for Q of -3.43e-2, -8.31e-3, -2.03e-3 at levels 2, 3, 4 (ratios
    // 4.13, 4.09: order 2.0); tension-driven flux -2.69e-2, -3.65e-3, -5.14e-4 sigma R^2/mu (ratios 7.4, 7.1:
    // order 2.9). The continuum system carries Q (1 - phi_b) exactly (module docs of hemobim::bim::periodic);
    // on flat triangles the double-layer flux identity and the collocation hold to O(h^2), so the error must
    // fall by about 4 a level (asserted > 3; the GMRES/quadrature tolerance 1e-4 is 20 times below the
    // level-4 error) and be below issue 5's 0.5 % at level 4. A sphere under uniform tension drives no flow
    // in the continuum; on the polyhedron the discrete curvature error drives a shape flow whose flux must
    // fall faster than h^2 (asserted: ratio > 4 a level).
    let e: Vec<(f64, f64)> = (2..=4).map(single_solve_flux).collect();
    eprintln!("single-solve flux errors (Q, tension) at levels 2, 3, 4: {e:?}");
    for w in e.windows(2) {
        assert!(w[0].0 / w[1].0 > 3.0, "{e:?}");
        assert!(w[0].1 / w[1].1 > 4.0, "{e:?}");
    }
    assert!(e[2].0.abs() < 5e-3, "{e:?}");
}
