use super::*;

/// `R′ = R û` with constant u and `x′ = (R e₃, −x₃)`: a helix and an exponential decay.
struct Helix;
impl LieSystem for Helix {
    fn rhs(&mut self, _s: f64, r: &Matrix3<f64>, x: &[f64], w: &mut Vector3<f64>, dx: &mut [f64]) {
        *w = Vector3::new(3.0, -1.0, 2.0);
        let t = r.column(2);
        dx[0] = t[0];
        dx[1] = t[1];
        dx[2] = t[2];
        dx[3] = -x[3];
    }
}

/// A rate that varies along s and with the state: `ω = (cos s, x₃, 1)`, `x′ = (R e₃, −x₃ s)`.
struct Twisting;
impl LieSystem for Twisting {
    fn rhs(&mut self, s: f64, r: &Matrix3<f64>, x: &[f64], w: &mut Vector3<f64>, dx: &mut [f64]) {
        *w = Vector3::new(s.cos(), x[3], 1.0);
        let t = r.column(2);
        dx[0] = t[0];
        dx[1] = t[1];
        dx[2] = t[2];
        dx[3] = -x[3] * s;
    }
}

fn run<Y: LieSystem>(sys: &mut Y, method: Integrator, stops: &[f64]) -> (Matrix3<f64>, Vec<f64>) {
    let mut ws = IntegratorWorkspace::new(4);
    let mut r = Matrix3::identity();
    let mut x = vec![0.0, 0.0, 0.0, 1.0];
    let mut s = 0.0;
    for &t in stops {
        ws.advance(&method, sys, s, t, &mut r, &mut x).unwrap();
        s = t;
    }
    (r, x)
}

fn distance(a: &(Matrix3<f64>, Vec<f64>), b: &(Matrix3<f64>, Vec<f64>)) -> f64 {
    (a.0 - b.0).norm()
        + a.1
            .iter()
            .zip(&b.1)
            .map(|(p, q)| (p - q).abs())
            .sum::<f64>()
}

fn with_step(kind: &Integrator, h: f64) -> Integrator {
    match kind {
        Integrator::Rk45 { .. } => Integrator::Rk45 { step: h },
        Integrator::Rk23 { .. } => Integrator::Rk23 { step: h },
        Integrator::Rk4 { .. } => Integrator::Rk4 { step: h },
        _ => Integrator::AdamsBashforth4 { step: h },
    }
}

const FIXED: [(Integrator, f64); 4] = [
    (Integrator::Rk45 { step: 0.0 }, 5.0),
    (Integrator::Rk23 { step: 0.0 }, 3.0),
    (Integrator::Rk4 { step: 0.0 }, 4.0),
    (Integrator::AdamsBashforth4 { step: 0.0 }, 4.0),
];

#[test]
fn every_method_reaches_its_order_on_a_helix() {
    let u = Vector3::new(3.0, -1.0, 2.0);
    let exact = (
        so3::exp_matrix(&u),
        (so3::left_jacobian(&u) * Vector3::z())
            .iter()
            .copied()
            .chain([(-1.0f64).exp()])
            .collect::<Vec<_>>(),
    );
    for (kind, order) in FIXED {
        let err = |h: f64| distance(&run(&mut Helix, with_step(&kind, h), &[1.0]), &exact);
        let (e1, e2) = (err(0.02), err(0.01));
        let observed = (e1 / e2).log2();
        assert!(
            (observed - order).abs() < 0.5,
            "{}: errors {e1:e} {e2:e}, observed order {observed}",
            kind.name()
        );
    }
    let e = distance(
        &run(&mut Helix, Integrator::adaptive(1e-11, 1e-13), &[1.0]),
        &exact,
    );
    assert!(e < 1e-9, "adaptive error {e:e}");
}

#[test]
fn every_method_reaches_its_order_with_a_state_dependent_rate() {
    // No closed form: the reference is a tight adaptive solve. Intervals of unequal length
    // (the multistep method restarts in each).
    let stops = [0.3, 0.45, 1.0];
    let reference = run(&mut Twisting, Integrator::adaptive(1e-13, 1e-15), &stops);
    for (kind, order) in FIXED {
        let err = |h: f64| distance(&run(&mut Twisting, with_step(&kind, h), &stops), &reference);
        let (e1, e2) = (err(0.05), err(0.025));
        let observed = (e1 / e2).log2();
        assert!(
            (observed - order).abs() < 0.6,
            "{}: errors {e1:e} {e2:e}, observed order {observed}",
            kind.name()
        );
    }
    // The adaptive method meets its tolerance and the rotation stays orthogonal.
    for tol in [1e-6, 1e-9] {
        let got = run(&mut Twisting, Integrator::adaptive(tol, tol), &stops);
        let e = distance(&got, &reference);
        assert!(e < 100.0 * tol, "tolerance {tol:e}: error {e:e}");
        let orth = (got.0.transpose() * got.0 - Matrix3::identity()).norm();
        assert!(orth < 1e-14, "orthogonality {orth:e}");
    }
}

#[test]
fn the_adaptive_step_limit_and_non_finite_states_are_failures() {
    let mut ws = IntegratorWorkspace::new(4);
    let mut r = Matrix3::identity();
    let mut x = vec![0.0, 0.0, 0.0, 1.0];
    let tight = Integrator::AdaptiveDormandPrince {
        relative_tolerance: 1e-12,
        absolute_tolerance: 1e-12,
        max_steps: 3,
    };
    // Three steps reach part of the way: the failure says where it stopped and the limit.
    let e = ws
        .advance(&tight, &mut Helix, 0.0, 1.0, &mut r, &mut x)
        .unwrap_err();
    assert_eq!(
        e.reason,
        IntegrationFailureReason::StepLimit { max_steps: 3 }
    );
    assert!(e.s > 0.0 && e.s < 1.0, "{e}");
    assert!(e.to_string().contains("limit of 3 steps"), "{e}");
    struct Blows;
    impl LieSystem for Blows {
        fn rhs(
            &mut self,
            _: f64,
            _: &Matrix3<f64>,
            x: &[f64],
            w: &mut Vector3<f64>,
            dx: &mut [f64],
        ) {
            *w = Vector3::zeros();
            dx.fill(0.0);
            dx[0] = if x[3] > 0.3 { f64::NAN } else { 1.0 };
            dx[3] = 1.0;
        }
    }
    // Where: the adaptive pass stops at its last accepted point (below 0.3, where the rate
    // turns NaN); RK4 with h = 0.5 at the end of the step whose last stage saw it.
    for (method, lo, hi) in [
        (Integrator::adaptive(1e-8, 1e-8), 0.0, 0.3),
        (Integrator::Rk4 { step: 0.5 }, 0.5, 0.5),
        (Integrator::AdamsBashforth4 { step: 0.1 }, 0.3, 0.6),
    ] {
        let mut r = Matrix3::identity();
        let mut x = vec![0.0; 4];
        let e = ws
            .advance(&method, &mut Blows, 0.0, 1.0, &mut r, &mut x)
            .unwrap_err();
        assert_eq!(
            e.reason,
            IntegrationFailureReason::NonFinite,
            "{}",
            method.name()
        );
        assert!(e.s >= lo && e.s <= hi, "{}: {e}", method.name());
    }
    // A rate that blows up at s = 0.5 (x′ = 1/(0.5 − s), x stays finite): the adaptive step
    // shrinks to its floor just before 0.5.
    struct Pole;
    impl LieSystem for Pole {
        fn rhs(
            &mut self,
            s: f64,
            _: &Matrix3<f64>,
            _: &[f64],
            w: &mut Vector3<f64>,
            dx: &mut [f64],
        ) {
            *w = Vector3::zeros();
            dx.fill(0.0);
            dx[0] = 1.0 / (0.5 - s);
        }
    }
    let mut r = Matrix3::identity();
    let mut x = vec![0.0; 4];
    let e = ws
        .advance(
            &Integrator::adaptive(1e-10, 1e-10),
            &mut Pole,
            0.0,
            1.0,
            &mut r,
            &mut x,
        )
        .unwrap_err();
    match e.reason {
        IntegrationFailureReason::StepUnderflow { step, min_step } => {
            assert!(step < min_step && min_step == 1e-14, "{e}")
        }
        other => panic!("expected a step underflow, got {other:?} ({e})"),
    }
    assert!((e.s - 0.5).abs() < 1e-6, "{e}");
    assert!(e.to_string().contains("fell below its floor"), "{e}");
}

#[test]
fn invalid_options_are_errors() {
    assert!(Integrator::Rk45 { step: 0.0 }.validate().is_err());
    assert!(Integrator::Rk23 { step: f64::NAN }.validate().is_err());
    assert!(Integrator::adaptive(-1.0, 1e-9).validate().is_err());
    assert!(Integrator::default().validate().is_ok());
}

/// The helix's exact state at s: `R = exp(s û)`, `p = s J_l(s u) e₃`, `x₃ = e^{−s}`.
fn helix_exact(s: f64) -> (Matrix3<f64>, Vec<f64>) {
    let u = Vector3::new(3.0, -1.0, 2.0) * s;
    let p = so3::left_jacobian(&u) * Vector3::z() * s;
    (so3::exp_matrix(&u), vec![p[0], p[1], p[2], (-s).exp()])
}

/// `advance_sampled` from the helix's base over `[0, s1]`: the end state and the samples.
#[allow(clippy::type_complexity)]
fn run_sampled(
    method: Integrator,
    s1: f64,
    points: &[f64],
) -> ((Matrix3<f64>, Vec<f64>), Vec<(Matrix3<f64>, Vec<f64>)>) {
    let mut ws = IntegratorWorkspace::new(4);
    let mut r = Matrix3::identity();
    let mut x = vec![0.0, 0.0, 0.0, 1.0];
    ws.advance_sampled(&method, &mut Helix, 0.0, s1, &mut r, &mut x, points)
        .unwrap();
    let samples = (0..points.len())
        .map(|k| {
            let (r, x) = ws.sampled(k);
            (*r, x.to_vec())
        })
        .collect();
    ((r, x), samples)
}

/// Asking for samples never changes the steps: every method's end state is bit for bit the
/// one without samples; samples at the interval's ends are its end states exactly, those inside
/// are as accurate as the method (the adaptive one's continuous extension, the fixed ones'
/// partial steps), and the rotation stays on SO(3).
#[test]
fn samples_never_move_the_steps() {
    let points = [0.0, 0.013, 0.25, 0.25, 0.5, 0.77, 0.999, 1.0];
    // Fixed steps: a sample is a shorter step from a point the march reaches, no less accurate
    // than the end; adaptive: within the tolerance's bound (the continuous extension is one
    // order below the steps, so its error may exceed the end's).
    let methods = [
        (Integrator::Rk45 { step: 0.07 }, None),
        (Integrator::Rk23 { step: 0.02 }, None),
        (Integrator::Rk4 { step: 0.07 }, None),
        (Integrator::AdamsBashforth4 { step: 0.03 }, None),
        (Integrator::adaptive(1e-6, 1e-6), Some(1e-6)),
        (Integrator::adaptive(1e-10, 1e-10), Some(1e-10)),
    ];
    for (method, tol) in methods {
        let name = method.name();
        let (plain, _) = run_sampled(method, 1.0, &[]);
        let (end, samples) = run_sampled(method, 1.0, &points);
        assert_eq!(end, plain, "{name}");
        assert_eq!(samples[0], (Matrix3::identity(), vec![0.0, 0.0, 0.0, 1.0]));
        assert_eq!(samples[points.len() - 1], end, "{name}");
        assert_eq!(samples[2], samples[3], "{name}");
        let end_error = distance(&end, &helix_exact(1.0));
        for (k, &s) in points.iter().enumerate() {
            let e = distance(&samples[k], &helix_exact(s));
            let bound = tol.map_or(2.0 * end_error + 1e-14, |tol| 100.0 * tol);
            assert!(e <= bound, "{name}: s = {s}: {e:e} (end {end_error:e})");
            let orth = (samples[k].0.transpose() * samples[k].0 - Matrix3::identity()).norm();
            assert!(orth < 1e-14, "{name}: orthogonality {orth:e}");
        }
    }
}

/// The adaptive method's continuous extension is of order 4: over one step of size h from
/// the exact state its error at σ = ½ is O(h⁵) (observed order 5 when h halves), at the step's
/// end O(h⁶) (the 5th-order step itself).
#[test]
fn the_continuous_extension_has_local_order_five() {
    // A huge tolerance: each interval is one accepted step.
    let one_step = Integrator::adaptive(1e6, 1e6);
    let error = |h: f64| {
        let (end, samples) = run_sampled(one_step, h, &[0.5 * h]);
        (
            distance(&samples[0], &helix_exact(0.5 * h)),
            distance(&end, &helix_exact(h)),
        )
    };
    let (mid1, end1) = error(0.2);
    let (mid2, end2) = error(0.1);
    let (order_mid, order_end) = ((mid1 / mid2).log2(), (end1 / end2).log2());
    assert!(
        (order_mid - 5.0).abs() < 0.4,
        "mid-step errors {mid1:e} {mid2:e}: order {order_mid}"
    );
    assert!(
        (order_end - 6.0).abs() < 0.5,
        "end errors {end1:e} {end2:e}: order {order_end}"
    );
}

/// Over a pass, adaptive samples are as accurate as the tolerance asks (the bound of the
/// step ends, `100 tol`), on the state-dependent system too, and converge with it.
#[test]
fn adaptive_samples_meet_the_tolerance() {
    let points: Vec<f64> = (1..20).map(|k| 0.05 * k as f64 - 0.0123).collect();
    let sampled = |sys: &mut dyn LieSystem, method: Integrator| {
        let mut ws = IntegratorWorkspace::new(4);
        let mut r = Matrix3::identity();
        let mut x = vec![0.0, 0.0, 0.0, 1.0];
        ws.advance_sampled(&method, sys, 0.0, 1.0, &mut r, &mut x, &points)
            .unwrap();
        (0..points.len())
            .map(|k| {
                let (r, x) = ws.sampled(k);
                (*r, x.to_vec())
            })
            .collect::<Vec<_>>()
    };
    let reference = sampled(&mut Twisting, Integrator::adaptive(1e-13, 1e-15));
    let mut last = f64::INFINITY;
    for tol in [1e-5, 1e-7, 1e-9] {
        let got = sampled(&mut Twisting, Integrator::adaptive(tol, tol));
        let e = got
            .iter()
            .zip(&reference)
            .map(|(a, b)| distance(a, b))
            .fold(0.0, f64::max);
        assert!(e < 100.0 * tol, "tolerance {tol:e}: sample error {e:e}");
        assert!(e < 0.1 * last, "tolerance {tol:e}: {e:e} after {last:e}");
        last = e;
        let helix = sampled(&mut Helix, Integrator::adaptive(tol, tol));
        for (k, &s) in points.iter().enumerate() {
            let e = distance(&helix[k], &helix_exact(s));
            assert!(e < 100.0 * tol, "helix, tolerance {tol:e}, s = {s}: {e:e}");
        }
    }
}

/// A sample between steps is checked too: a rate that is NaN only in a window the steps
/// jump over but a sample's partial step reaches fails there, not silently.
#[test]
fn a_non_finite_sample_is_a_failure_at_its_arc_length() {
    struct Window;
    impl LieSystem for Window {
        fn rhs(
            &mut self,
            _: f64,
            _: &Matrix3<f64>,
            x: &[f64],
            w: &mut Vector3<f64>,
            dx: &mut [f64],
        ) {
            *w = Vector3::zeros();
            dx.fill(0.0);
            dx[0] = if x[3] > 0.34 && x[3] < 0.36 {
                f64::NAN
            } else {
                1.0
            };
            dx[3] = 1.0;
        }
    }
    let mut ws = IntegratorWorkspace::new(4);
    let method = Integrator::Rk4 { step: 0.5 };
    let (mut r, mut x) = (Matrix3::identity(), vec![0.0; 4]);
    ws.advance_sampled(&method, &mut Window, 0.0, 1.0, &mut r, &mut x, &[0.2])
        .unwrap();
    let (mut r, mut x) = (Matrix3::identity(), vec![0.0; 4]);
    let e = ws
        .advance_sampled(&method, &mut Window, 0.0, 1.0, &mut r, &mut x, &[0.2, 0.35])
        .unwrap_err();
    assert_eq!(e.reason, IntegrationFailureReason::NonFinite);
    assert_eq!(e.s, 0.35);
}
