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
