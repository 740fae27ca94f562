//! Library-level property tests (issue 10, item 5): random and mutated inputs thrown at the
//! public constructors and solvers — rods (RodBuilder, CrossSection, Material), wrenches, arc
//! lengths, unknowns, solver options, CTR tubes, robots and configurations (NaN, ±∞, huge,
//! subnormal, wrong lengths), servo options and paths — give an `Err` or a result, never a
//! panic and never a hang: every case runs on its own thread and must answer within
//! [`CASE_LIMIT`].
//!
//! Properties checked beyond "no panic": a built rod or tube has finite positive stiffness (the
//! suite found radii of ~1e-308 m accepted with a stiffness that underflowed to 0); an accepted
//! arc length lies on the rod; a converged solve has a finite tip frame; `theta_index` is `Some`
//! exactly for the tubes that have a θ; `insertion_bounds` and `tip_arc_length` answer exactly
//! for configurations of the right length; a valid configuration lies within its insertion
//! bounds; invalid servo options are rejected before any solve.
//!
//! The CLI-level suites (scenario files, batch lines, arguments) live in `cosserat-cli`.

use cosserat::ctr::servo::{ServoOptions, VPath, servo_v};
use cosserat::ctr::{CtrModel, CtrOptions, CtrRobot, CtrSolver, SplitMix64, Tube};
use cosserat::jacobian::{Integrator, JacobianMethod};
use cosserat::solver::collocation::{CollocationOptions, CollocationSolver, MagnusOrder};
use cosserat::solver::shooting::{IntegratorKind, ShootingOptions, ShootingSolver};
use cosserat::{CrossSection, Material, Rod, RodSolver, Wrench};
use nalgebra::{IsometryMatrix3, Vector3};
use proptest::prelude::*;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

/// The most one case may take (the slowest cases, cold CTR solves with a retried
/// continuation, take well under a second on one core).
const CASE_LIMIT: Duration = Duration::from_secs(30);

/// Runs `f` on its own thread: its value, or a test failure if it panicked or did not answer
/// within [`CASE_LIMIT`] (the thread of a hang is left behind; the test fails).
fn bounded<T: Send + 'static>(
    what: &str,
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, TestCaseError> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(CASE_LIMIT) {
        Ok(v) => Ok(v),
        Err(RecvTimeoutError::Timeout) => Err(TestCaseError::fail(format!(
            "{what}: no answer within {CASE_LIMIT:?} (a hang)"
        ))),
        Err(RecvTimeoutError::Disconnected) => {
            Err(TestCaseError::fail(format!("{what}: panicked")))
        }
    }
}

/// Values no validation should let through silently.
fn special() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(1e300),
        Just(-1e300),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
        Just(f64::MAX),
    ]
}

/// A nominal value, mildly or wildly mutated: kept, scaled by 0.5…2, sign-flipped, replaced by
/// a special value or by any bit pattern.
fn mutated(x: f64) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        5 => Just(x),
        3 => (0.5..2.0f64).prop_map(move |k| k * x),
        1 => Just(-x),
        1 => special(),
        1 => any::<f64>(),
    ]
}

/// Any value on a scale: mostly within ±`scale`, sometimes special or arbitrary.
fn wild(scale: f64) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        8 => (-1.0..1.0f64).prop_map(move |k| k * scale),
        1 => special(),
        1 => any::<f64>(),
    ]
}

fn vec3(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = Vector3<f64>> {
    (s.clone(), s.clone(), s).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

/// The Table I tubes, each field mutated.
fn tube(nominal: Tube) -> impl Strategy<Value = Tube> {
    (
        mutated(nominal.inner_diameter),
        mutated(nominal.outer_diameter),
        mutated(nominal.straight_length),
        mutated(nominal.curved_length),
        mutated(nominal.curvature),
        mutated(nominal.youngs_modulus),
        mutated(nominal.shear_modulus),
    )
        .prop_map(|(di, d_o, ls, lc, k, e, g)| Tube {
            inner_diameter: di,
            outer_diameter: d_o,
            straight_length: ls,
            curved_length: lc,
            curvature: k,
            youngs_modulus: e,
            shear_modulus: g,
        })
}

/// 0 to 4 tubes drawn from Table I's (mutated), in a random order of choice.
fn tubes() -> impl Strategy<Value = Vec<Tube>> {
    let t = CtrRobot::table1().tubes().to_vec();
    prop::collection::vec((0..3usize).prop_flat_map(move |i| tube(t[i])), 0..=4)
}

/// A configuration of length `len`, entries either in the robot's range or wild.
fn configuration(len: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(
        prop_oneof![
            6 => -0.6..0.1f64,
            2 => -4.0..4.0f64,
            1 => special(),
        ],
        len,
    )
}

fn fixed_integrator() -> impl Strategy<Value = Integrator> {
    prop_oneof![
        4 => Just(Integrator::Rk45 { step: 1e-2 }),
        2 => Just(Integrator::AdamsBashforth4 { step: 1e-2 }),
        1 => Just(Integrator::adaptive(1e-6, 1e-6)),
        1 => special().prop_map(|step| Integrator::Rk4 { step }),
        1 => Just(Integrator::Rk23 { step: 1e-9 }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Rods from mutated paper-rod parameters: built or rejected; a built rod is physical and
    /// accepts exactly the arc lengths on it.
    #[test]
    fn rod_construction_never_panics(
        length in mutated(0.2),
        radius in mutated(1e-3),
        inner in mutated(0.4e-3),
        tube_section in any::<bool>(),
        e in mutated(70e9),
        g_or_nu in mutated(0.3),
        poisson in any::<bool>(),
        u_star in vec3(wild(50.0)),
        force in vec3(wild(10.0)),
        density in mutated(6450.0),
        gravity in vec3(wild(10.0)),
        base in vec3(wild(1.0)),
        s in wild(0.5),
    ) {
        let built = bounded("rod construction", move || {
            let section = if tube_section {
                CrossSection::tube(inner, radius)
            } else {
                CrossSection::solid(radius)
            }
            .ok()?;
            let material = if poisson {
                Material::from_poisson(e, g_or_nu)
            } else {
                Material::new(e, g_or_nu * 1e11)
            }
            .ok()?;
            let pose = IsometryMatrix3::new(base, base * 0.5);
            let rod = Rod::builder(length, section, material)
                .precurvature(u_star)
                .distributed_force(force)
                .gravity(density, gravity)
                .base_pose(pose)
                .build()
                .ok()?;
            Some((rod.stiffness(), rod.length(), rod.check_arc_length(s)))
        })?;
        if let Some((k, l, checked)) = built {
            prop_assert!(k.iter().all(|v| v.is_finite() && *v > 0.0), "stiffness {k:?}");
            prop_assert!(l.is_finite() && l > 0.0);
            if let Ok(sc) = checked {
                prop_assert!((0.0..=l).contains(&sc), "arc length {sc} outside [0, {l}]");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    /// Both rod solvers with mutated options under wild wrenches, then samples at wild arc
    /// lengths and wild unknowns: results or errors.
    #[test]
    fn rod_solves_never_panic(
        solver in 0..5usize,
        steps in prop_oneof![Just(0usize), 1..400usize, Just(2_000_000usize)],
        tolerance in prop_oneof![4 => Just(1e-8), 1 => special(), 1 => 1e-16..1.0f64],
        nodes in prop_oneof![4 => 4..12usize, 1 => 0..100usize],
        fscale in prop_oneof![8 => Just(1.0), 1 => Just(30.0), 1 => special()],
        force in vec3(-3.0..3.0f64),
        moment in vec3(-0.6..0.6f64),
        s in wild(0.3),
        unknowns in prop::collection::vec(wild(50.0), 0..40),
    ) {
        let outcome = bounded("rod solve", move || {
            let rod = cosserat::fixtures::paper_rod();
            let mut solver: Box<dyn RodSolver> = match solver {
                0 => Box::new(ShootingSolver::new(&rod, ShootingOptions::with_integrator(
                    IntegratorKind::DormandPrince45 { tolerance })).ok()?),
                1 => Box::new(ShootingSolver::new(&rod, ShootingOptions::with_integrator(
                    IntegratorKind::Rk4 { steps })).ok()?),
                2 => Box::new(ShootingSolver::new(&rod, ShootingOptions::with_integrator(
                    IntegratorKind::AdamsBashforth4 { steps })).ok()?),
                o => Box::new(CollocationSolver::new(&rod, CollocationOptions {
                    nodes,
                    magnus_order: if o == 3 { MagnusOrder::Four } else { MagnusOrder::Six },
                    ..CollocationOptions::default()
                }).ok()?),
            };
            let w = Wrench::new(force * fscale, moment * fscale);
            let solved = solver.solve(&w);
            let tip = solver.world_from_tip();
            let sample = solver.sample(s);
            let samples = solver.samples(&[s, 0.1, 0.0]);
            let set = solver.set_unknowns(&unknowns);
            let again = solver.solve(&w);
            Some((solved.map(|st| st.termination.converged()), tip, sample.is_ok(), samples.is_ok(), set, again.is_ok()))
        })?;
        if let Some((Ok(converged), tip, ..)) = outcome {
            prop_assert!(converged);
            prop_assert!(tip.translation.vector.iter().all(|v| v.is_finite()), "{tip:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 800, failure_persistence: None, ..ProptestConfig::default() })]

    /// Robots of 0–4 mutated tubes and configurations of any length and content: the
    /// constructors and the configuration queries answer, and agree with each other.
    #[test]
    fn ctr_construction_and_queries_never_panic(
        tubes in tubes(),
        len_delta in prop_oneof![6 => Just(0i64), 1 => -3..3i64],
        seed in any::<u64>(),
        mutation in configuration(8),
        which in prop::collection::vec(any::<bool>(), 8),
        index in 0..6usize,
    ) {
        let n_tubes = tubes.len();
        let answer = bounded("CTR construction", move || {
            let robot = CtrRobot::new(tubes).ok()?;
            let n = robot.tube_count();
            let stiff = robot.tubes().iter().all(|t| {
                let (b, k) = (t.bending_stiffness(), t.torsional_stiffness());
                b.is_finite() && b > 0.0 && k.is_finite() && k > 0.0
            });
            let len = (2 * n as i64 + len_delta).max(0) as usize;
            // A valid configuration, some entries replaced.
            let mut q = cosserat::ctr::random_configurations(&robot, 1, &mut SplitMix64::new(seed))
                .pop()
                .unwrap_or_default();
            q.resize(len, 0.0);
            for (k, v) in q.iter_mut().enumerate() {
                if which[k % which.len()] && k % 3 == 0 {
                    *v = mutation[k % mutation.len()];
                }
            }
            let valid = robot.validate_configuration(&q).is_ok();
            let tip = robot.tip_arc_length(&q);
            let bounds = robot.insertion_bounds(&q, index);
            let model = CtrModel::new(robot.clone());
            let theta = (0..n + 2).map(|j| model.theta_index(j)).collect::<Vec<_>>();
            Some((n, len, q, valid, tip, bounds, theta, stiff))
        })?;
        if let Some((n, len, q, valid, tip, bounds, theta, stiff)) = answer {
            prop_assert!(n == n_tubes);
            prop_assert!(stiff, "a built robot has a tube of zero or infinite stiffness");
            prop_assert_eq!(tip.is_ok(), len == 2 * n);
            prop_assert_eq!(bounds.is_ok(), len == 2 * n && index < n);
            for (j, t) in theta.iter().enumerate() {
                prop_assert_eq!(t.is_some(), j >= 1 && j < n, "theta_index({})", j);
            }
            if valid {
                if let Ok((lo, hi)) = bounds {
                    let b = q[n + index];
                    prop_assert!(lo - 1e-12 <= b && b <= hi + 1e-12, "{lo} ≤ {b} ≤ {hi}");
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 120, failure_persistence: None, ..ProptestConfig::default() })]

    /// CTR solves, computes and shapes for mutated (mostly valid) robots and configurations,
    /// wild wrenches, arc lengths and integrators — including a one-tube robot whose tip sits
    /// at s ≈ 0 (the ShapePass guard of issue 10).
    #[test]
    fn ctr_solves_never_panic(
        robot_kind in 0..4usize,
        seed in any::<u64>(),
        entry in 0..6usize,
        value in prop_oneof![6 => Just(None), 1 => special().prop_map(Some), 1 => (-1.0..1.0f64).prop_map(Some)],
        force in vec3(wild(0.3)),
        moment in vec3(prop_oneof![4 => Just(0.0), 1 => -0.02..0.02f64]),
        integrator in fixed_integrator(),
        arc in prop::collection::vec(wild(0.5), 0..4),
    ) {
        let solved = bounded("CTR solve", move || {
            let t1 = CtrRobot::table1().tubes()[0];
            let robot = match robot_kind {
                0 => CtrRobot::table1(),
                1 => CtrRobot::new(vec![t1]).expect("one Table I tube"),
                2 => CtrRobot::new(CtrRobot::table1().tubes()[..2].to_vec()).expect("two tubes"),
                // One tube whose tip sits at s ≈ 0: all curved, of length 1e-15 … 1e-9 m.
                _ => CtrRobot::new(vec![Tube {
                    straight_length: 0.0,
                    curved_length: [1e-15, 1e-12, 1e-9][(seed % 3) as usize],
                    ..t1
                }])
                .expect("a valid, very short tube"),
            };
            let mut q = cosserat::ctr::random_configurations(&robot, 1, &mut SplitMix64::new(seed))
                .pop()
                .unwrap_or_default();
            if let Some(v) = value {
                let k = entry % q.len();
                q[k] = v;
            }
            let valid = robot.validate_configuration(&q).is_ok();
            let model = CtrModel::new(robot);
            let options = CtrOptions { integrator, ..CtrOptions::default() };
            let mut solver = CtrSolver::new(&model, options).ok()?;
            let w = Wrench::new(force, moment);
            let tip = solver.solve(&q, &w).ok().map(|s| s.world_from_tip);
            if tip.is_some() {
                let _ = solver.shape(&q, &w, &arc);
                let _ = solver.compute(JacobianMethod::DerivativePropagation, &q, &w);
            }
            let _ = solver.solve_from_straight(&q, &w);
            Some((valid, tip))
        })?;
        if let Some((valid, Some(tip))) = solved {
            prop_assert!(valid, "a solve accepted an invalid configuration");
            prop_assert!(tip.translation.vector.iter().all(|v| v.is_finite()), "{tip:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    /// Servo options: accepted only when every field is in range.
    #[test]
    fn servo_options_are_validated(
        step_length in mutated(1e-3),
        damping in mutated(1e-3),
        tolerance in mutated(1e-4),
        max_iterations in prop_oneof![Just(0usize), 1..20usize, Just(usize::MAX)],
        joint_margin in mutated(1e-3),
        insertion_scale in mutated(0.1),
        shape_points in prop_oneof![0..5usize, Just(40usize), Just(usize::MAX)],
    ) {
        let o = ServoOptions {
            step_length, damping, tolerance, max_iterations, joint_margin, insertion_scale, shape_points,
        };
        let expected = step_length.is_finite() && step_length > 0.0
            && damping.is_finite() && damping >= 0.0
            && tolerance.is_finite() && tolerance > 0.0
            && (1..=1000).contains(&max_iterations)
            && joint_margin.is_finite() && joint_margin >= 0.0
            && insertion_scale.is_finite() && insertion_scale > 0.0
            && (2..=100_000).contains(&shape_points);
        let got = bounded("ServoOptions::validate", move || o.validate().is_ok())?;
        prop_assert_eq!(got, expected);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 30, failure_persistence: None, ..ProptestConfig::default() })]

    /// Servo runs on huge, degenerate or non-finite V paths and mutated options: an error or
    /// a short run, never ~10⁶ computes or a saturated loop.
    #[test]
    fn servo_runs_are_bounded(
        size in prop_oneof![Just(0.0), Just(1e3), Just(1e9), special()],
        step_length in prop_oneof![Just(1e-3), Just(0.0), Just(1e-12), special()],
        max_iterations in prop_oneof![Just(8usize), Just(0usize), Just(usize::MAX)],
    ) {
        bounded("servo_v", move || {
            let model = CtrModel::new(CtrRobot::table1());
            let options = CtrOptions { integrator: Integrator::Rk45 { step: 1e-2 }, ..CtrOptions::default() };
            let Ok(mut solver) = CtrSolver::new(&model, options) else { return };
            let q0 = cosserat::ctr::servo::home_configuration();
            let Ok(s) = solver.solve(&q0, &Wrench::zero()) else { return };
            let tip = s.world_from_tip.translation.vector;
            let path = VPath::new(tip, size, size, Vector3::x(), Vector3::z());
            let o = ServoOptions { step_length, max_iterations, ..ServoOptions::default() };
            let _ = servo_v(&mut solver, &q0, &Wrench::zero(), &path, &o);
        })?;
    }
}
