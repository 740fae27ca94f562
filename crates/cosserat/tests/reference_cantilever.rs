//! The elliptic-integral elastica against the collocation paper's Fig. 4(a) forces, against an
//! independent RK4 shooting solution of the 3-D rod equations, and against itself (inverse map,
//! mirror symmetry, small-load beam theory).

use approx::assert_relative_eq;
use cosserat::reference::cantilever::{ElasticaCantilever, force_angle};
use cosserat::reference::elliptic::{complete_first_kind, incomplete_first_kind};
use cosserat::{CrossSection, Material, ModelError, Rod};
use nalgebra::{Matrix3, Vector3};

const LENGTH: f64 = 0.2;

/// The collocation paper's rod: E = 70 GPa, solid, diameter 2 mm (`CONVENTIONS.md`).
fn paper_rod() -> Rod {
    Rod::builder(
        LENGTH,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .build()
    .unwrap()
}

fn paper_beam() -> ElasticaCantilever {
    ElasticaCantilever::from_rod(&paper_rod()).unwrap()
}

fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// State of the 3-D Kirchhoff rod: position, rotation, body curvature.
#[derive(Clone, Copy)]
struct State {
    p: Vector3<f64>,
    r: Matrix3<f64>,
    u: Vector3<f64>,
}

/// `p' = R e₃`, `R' = R û`, `u' = −K⁻¹(û K u + ê₃ Rᵀ n)` with a constant world-frame `n`.
fn rate(x: &State, k: &Vector3<f64>, n: &Vector3<f64>) -> State {
    let rhs = x.u.cross(&k.component_mul(&x.u)) + Vector3::z().cross(&(x.r.transpose() * n));
    State {
        p: x.r * Vector3::z(),
        r: x.r * hat(&x.u),
        u: -rhs.component_div(k),
    }
}

fn axpy(x: &State, h: f64, d: &State) -> State {
    State {
        p: x.p + d.p * h,
        r: x.r + d.r * h,
        u: x.u + d.u * h,
    }
}

/// Classical RK4 from the clamped base with `u(0) = (ux0, 0, 0)`; returns the tip state.
fn integrate(ux0: f64, k: &Vector3<f64>, n: &Vector3<f64>, steps: usize) -> State {
    *integrate_nodes(ux0, k, n, steps).last().unwrap()
}

/// As [`integrate`], returning the state at all `steps + 1` nodes.
fn integrate_nodes(ux0: f64, k: &Vector3<f64>, n: &Vector3<f64>, steps: usize) -> Vec<State> {
    let h = LENGTH / steps as f64;
    let mut x = State {
        p: Vector3::zeros(),
        r: Matrix3::identity(),
        u: Vector3::new(ux0, 0.0, 0.0),
    };
    let mut out = vec![x];
    for _ in 0..steps {
        let k1 = rate(&x, k, n);
        let k2 = rate(&axpy(&x, 0.5 * h, &k1), k, n);
        let k3 = rate(&axpy(&x, 0.5 * h, &k2), k, n);
        let k4 = rate(&axpy(&x, h, &k3), k, n);
        x = State {
            p: x.p + (k1.p + k2.p * 2.0 + k3.p * 2.0 + k4.p) * (h / 6.0),
            r: x.r + (k1.r + k2.r * 2.0 + k3.r * 2.0 + k4.r) * (h / 6.0),
            u: x.u + (k1.u + k2.u * 2.0 + k3.u * 2.0 + k4.u) * (h / 6.0),
        };
        out.push(x);
    }
    out
}

/// Shooting on `u_x(0)` for the free-tip condition `u_x(L) = 0`: scans `u_x(0)` from 0 toward
/// the sign that bends the rod toward the force (a base moment of at most `|f_y| L`), then
/// refines the first bracket by the Illinois method. Knows nothing of elliptic integrals.
fn shoot(k: &Vector3<f64>, n: &Vector3<f64>, steps: usize) -> (f64, State) {
    let residual = |x: f64| integrate(x, k, n, steps).u.x;
    // A +y force needs θ' > 0, i.e. u_x = −θ' < 0; the base moment is at most ‖n‖ L.
    let limit = -n.y.signum() * n.norm() * LENGTH / k.x * 1.05;
    let scan = 20;
    let (mut a, mut fa) = (0.0, residual(0.0));
    let mut bracket = None;
    for j in 1..=scan {
        let b = limit * j as f64 / scan as f64;
        let fb = residual(b);
        if fa == 0.0 || fa.signum() != fb.signum() {
            bracket = Some((a, fa, b, fb));
            break;
        }
        (a, fa) = (b, fb);
    }
    let (mut a, mut fa, mut b, mut fb) = bracket.expect("no sign change of u_x(L)");
    let mut side = 0;
    for _ in 0..200 {
        let c = (a * fb - b * fa) / (fb - fa);
        let fc = residual(c);
        if fc == 0.0 || (b - a).abs() < 1e-15 * limit.abs() {
            a = c;
            b = c;
            break;
        }
        if fc.signum() == fb.signum() {
            (b, fb) = (c, fc);
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            (a, fa) = (c, fc);
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
        if (b - a).abs() < 1e-14 * limit.abs() {
            break;
        }
    }
    let x = 0.5 * (a + b);
    (x, integrate(x, k, n, steps))
}

#[test]
fn fig4a_forces_reproduce_the_paper() -> Result<(), ModelError> {
    // Orekhov & Simaan, Sec. "Validation" / Fig. 4(a): tip angles 20°, 50°, 80° with
    // f_z / f_y = 0.1 give f = [0, 1.04, 0.104], [0, 3.63, 0.362], [0, 18.9, 1.89] N.
    let beam = paper_beam();
    let phi = force_angle(1.0, 0.1)?;
    let printed = [(20.0, 1.04, 0.104), (50.0, 3.63, 0.362), (80.0, 18.9, 1.89)];
    for (deg, fy, fz) in printed {
        let sol = beam.with_tip_angle(f64::to_radians(deg), phi)?;
        let f = sol.force();
        let p = sol.tip_position();
        eprintln!(
            "tip angle {deg}°: f = [0, {:.6}, {:.6}] N, tip (y, z) = ({:.6}, {:.6}) mm, m = {:.6}",
            f.y,
            f.z,
            p.y * 1e3,
            p.z * 1e3,
            sol.parameter()
        );
        assert_eq!(f.x, 0.0);
        // Three significant digits, as printed.
        let round3 = |x: f64| {
            let scale = 10f64.powi(2 - x.abs().log10().floor() as i32);
            (x * scale).round() / scale
        };
        assert_relative_eq!(round3(f.y), fy, max_relative = 1e-12);
        if deg == 50.0 {
            // The paper prints f_z = 0.362 beside f_y = 3.63, which its own ratio 0.1 contradicts
            // (0.1 × [3.625, 3.635) ⊂ [0.3625, 0.3635) rounds to 0.363, except at 3.625 exactly).
            // Ours, f_z = 0.36253, is within one unit of the last printed digit.
            assert!((f.z - fz).abs() < 1e-3, "f_z = {}", f.z);
        } else {
            assert_relative_eq!(round3(f.z), fz, max_relative = 1e-12);
        }
        assert_relative_eq!(f.z / f.y, 0.1, max_relative = 1e-13);
        // The tip turns toward +y by a negative rotation about +x.
        assert!(p.y > 0.0);
        let r = sol.tip_rotation();
        let tangent = r * Vector3::z();
        assert_relative_eq!(
            tangent,
            Vector3::new(0.0, f64::to_radians(deg).sin(), f64::to_radians(deg).cos()),
            epsilon = 1e-15
        );
        assert_relative_eq!(
            r.scaled_axis(),
            Vector3::x() * -f64::to_radians(deg),
            epsilon = 1e-15
        );
    }
    Ok(())
}

#[test]
fn closed_form_agrees_with_rk4_shooting() -> Result<(), ModelError> {
    let rod = paper_rod();
    let k = rod.stiffness();
    let beam = paper_beam();
    let ratio = force_angle(1.0, 0.1)?;
    let cases = [
        (20f64.to_radians(), ratio),
        (50f64.to_radians(), ratio),
        (80f64.to_radians(), ratio),
        // pure transverse force
        (60f64.to_radians(), 90f64.to_radians()),
        // a force with a compressive component (force angle beyond 90°)
        (70f64.to_radians(), 130f64.to_radians()),
        // mirror image: a −y force
        (-40f64.to_radians(), -100f64.to_radians()),
    ];
    let mut worst: f64 = 0.0;
    let mut shape_worst: f64 = 0.0;
    for (theta0, phi) in cases {
        let sol = beam.with_tip_angle(theta0, phi)?;
        let n = sol.force();
        let steps = 1000;
        let (ux0, tip) = shoot(&k, &n, steps);
        let err = (tip.p - sol.tip_position()).norm() / LENGTH;
        worst = worst.max(err);
        eprintln!(
            "θ₀ = {:.1}°, φ = {:.2}°, P = {:.6} N: |Δp_tip| / L = {err:.2e}, u_x(0) shot {ux0:.12} vs closed {:.12}",
            theta0.to_degrees(),
            phi.to_degrees(),
            sol.force_magnitude(),
            sol.base_curvature().x,
        );
        assert!(err < 1e-9, "tip position differs by {err:e} L");
        assert_relative_eq!(ux0, sol.base_curvature().x, max_relative = 1e-9);
        // Tip rotation: the integrated R(L) against Rx(−θ₀).
        let r_err = (tip.r - sol.tip_rotation().matrix()).norm();
        assert!(r_err < 1e-9, "tip rotation differs by {r_err:e}");
        // The whole shape: the closed-form frames at every 50th node.
        for (j, node) in integrate_nodes(ux0, &k, &n, steps)
            .iter()
            .enumerate()
            .step_by(50)
        {
            let t = sol.world_from_body(LENGTH * j as f64 / steps as f64)?;
            let dp = (t.translation.vector - node.p).norm() / LENGTH;
            let dr = (t.rotation.matrix() - node.r).norm();
            shape_worst = shape_worst.max(dp);
            assert!(
                dp < 1e-9 && dr < 1e-9,
                "node {j}: Δp = {dp:e} L, ΔR = {dr:e}"
            );
        }
        // Refining the integration does not move the shot solution (it is converged).
        let (_, fine) = shoot(&k, &n, 2 * steps);
        assert!((fine.p - tip.p).norm() / LENGTH < 1e-11);
    }
    eprintln!("worst tip-position disagreement: {worst:.2e} L; along the rod: {shape_worst:.2e} L");
    Ok(())
}

#[test]
fn inverse_map_round_trips() -> Result<(), ModelError> {
    let beam = paper_beam();
    for phi_deg in [
        -170.0, -90.0, -10.0, 5.0, 45.0, 84.0, 90.0, 120.0, 150.0, 175.0,
    ] {
        let phi = f64::to_radians(phi_deg);
        for frac in [1e-6, 0.01, 0.2, 0.5, 0.8, 0.95] {
            let theta0 = phi * frac;
            let forward = beam.with_tip_angle(theta0, phi)?;
            let back = beam.with_tip_force(&forward.force())?;
            assert_relative_eq!(
                back.tip_angle(),
                theta0,
                epsilon = 1e-12,
                max_relative = 1e-10
            );
            assert_relative_eq!(
                back.tip_position(),
                forward.tip_position(),
                epsilon = 1e-12 * LENGTH
            );
            assert_relative_eq!(back.force(), forward.force(), max_relative = 1e-14);
        }
    }
    Ok(())
}

#[test]
fn force_grows_monotonically_with_tip_angle() -> Result<(), ModelError> {
    let beam = paper_beam();
    for phi_deg in [10.0, 60.0, 90.0, 120.0, 170.0] {
        let phi = f64::to_radians(phi_deg);
        let mut last = 0.0;
        for j in 1..200 {
            let p = beam
                .with_tip_angle(phi * j as f64 / 200.0, phi)?
                .force_magnitude();
            assert!(p > last, "force not increasing at φ = {phi_deg}°, step {j}");
            last = p;
        }
    }
    Ok(())
}

#[test]
fn addition_theorem_form_equals_the_direct_difference() -> Result<(), ModelError> {
    // √(P/EI) L = K(m) − F(γ₁ | m) with sin γ₁ = cos(φ/2)/cos((φ − θ₀)/2): the form before the
    // cancellation-free rewrite.
    let beam = ElasticaCantilever::new(1.0, 1.0)?;
    for (theta0, phi) in [(0.3, 1.0), (1.0, 1.5), (2.0, 2.5), (0.5, 3.0)] {
        let m = f64::cos(0.5 * (phi - theta0)).powi(2);
        let g1 = (f64::cos(0.5 * phi) / m.sqrt()).asin();
        let direct = complete_first_kind(m)? - incomplete_first_kind(g1, m)?;
        let sol = beam.with_tip_angle(theta0, phi)?;
        assert_relative_eq!(sol.force_magnitude().sqrt(), direct, max_relative = 1e-13);
        assert_relative_eq!(sol.load_index(), direct * direct, max_relative = 1e-13);
    }
    Ok(())
}

#[test]
fn small_loads_follow_linear_beam_theory() -> Result<(), ModelError> {
    // A transverse force P: δ = P L³ / (3 EI), θ₀ = P L² / (2 EI), to first order in P.
    let beam = paper_beam();
    let ei = beam.bending_stiffness();
    let p = 1e-5;
    let sol = beam.with_tip_force(&Vector3::new(0.0, p, 0.0))?;
    assert_relative_eq!(
        sol.tip_position().y,
        p * LENGTH.powi(3) / (3.0 * ei),
        max_relative = 1e-6
    );
    assert_relative_eq!(
        sol.tip_angle(),
        p * LENGTH * LENGTH / (2.0 * ei),
        max_relative = 1e-6
    );
    assert_relative_eq!(sol.tip_position().z, LENGTH, max_relative = 1e-8);
    assert_relative_eq!(sol.base_moment().x, -p * LENGTH, max_relative = 1e-6);
    Ok(())
}

#[test]
fn mirror_symmetry() -> Result<(), ModelError> {
    let beam = paper_beam();
    let plus = beam.with_tip_force(&Vector3::new(0.0, 2.0, -0.5))?;
    let minus = beam.with_tip_force(&Vector3::new(0.0, -2.0, -0.5))?;
    assert_relative_eq!(minus.tip_angle(), -plus.tip_angle(), epsilon = 1e-15);
    let (a, b) = (plus.tip_position(), minus.tip_position());
    assert_relative_eq!(b, Vector3::new(0.0, -a.y, a.z), epsilon = 1e-15);
    Ok(())
}

#[test]
fn straight_cases() -> Result<(), ModelError> {
    let beam = paper_beam();
    let none = beam.with_tip_force(&Vector3::zeros())?;
    assert_eq!(none.tip_position(), Vector3::new(0.0, 0.0, LENGTH));
    assert_eq!(none.force_magnitude(), 0.0);
    let tension = beam.with_tip_force(&Vector3::new(0.0, 0.0, 5.0))?;
    assert_eq!(tension.tip_angle(), 0.0);
    assert_eq!(tension.force(), Vector3::new(0.0, 0.0, 5.0));
    assert_eq!(tension.tip_wrench().force, tension.force());
    assert_eq!(tension.tip_wrench().moment, Vector3::zeros());
    let unloaded = beam.with_tip_angle(0.0, 1.0)?;
    assert_eq!(unloaded.force_magnitude(), 0.0);
    Ok(())
}

#[test]
fn invalid_inputs_are_errors() {
    let beam = paper_beam();
    assert!(ElasticaCantilever::new(0.0, 1.0).is_err());
    assert!(ElasticaCantilever::new(1.0, f64::NAN).is_err());
    // tip angle past the force direction, of the wrong sign, or not finite
    assert!(beam.with_tip_angle(1.0, 0.9).is_err());
    assert!(beam.with_tip_angle(0.9, 0.9).is_err());
    assert!(beam.with_tip_angle(-0.2, 0.9).is_err());
    assert!(beam.with_tip_angle(f64::NAN, 0.9).is_err());
    assert!(beam.with_tip_angle(0.1, std::f64::consts::PI).is_err());
    assert!(beam.with_tip_angle(0.1, f64::INFINITY).is_err());
    // out of plane, compressive along −z, not finite
    assert!(beam.with_tip_force(&Vector3::new(0.1, 1.0, 0.0)).is_err());
    assert!(beam.with_tip_force(&Vector3::new(0.0, 0.0, -1.0)).is_err());
    assert!(
        beam.with_tip_force(&Vector3::new(0.0, f64::NAN, 0.0))
            .is_err()
    );
    assert!(force_angle(0.0, 0.0).is_err());
    // a rod the closed form does not describe
    let bent = Rod::builder(
        LENGTH,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .precurvature(Vector3::new(1.0, 0.0, 0.0))
    .build()
    .unwrap();
    assert!(ElasticaCantilever::from_rod(&bent).is_err());
    // an enormous load: tip angle within rounding of the force angle
    let huge = beam.with_tip_force(&Vector3::new(0.0, 1e9, 0.0));
    assert!(huge.is_err() || huge.unwrap().tip_angle() < std::f64::consts::FRAC_PI_2);
}

#[test]
fn shape_is_consistent_with_the_tip() -> Result<(), ModelError> {
    let beam = paper_beam();
    for (theta0, phi) in [(0.3, 1.47), (1.2, 1.5), (-0.9, -2.6), (1e-4, 1.0)] {
        let sol = beam.with_tip_angle(theta0, phi)?;
        let base = sol.world_from_body(0.0)?;
        assert_relative_eq!(
            base.to_homogeneous(),
            nalgebra::Matrix4::identity(),
            epsilon = 1e-14
        );
        // Just short of the tip the generic formula meets the cancellation-free tip formula.
        let near = sol.world_from_body(LENGTH * (1.0 - 1e-9))?;
        let tip = sol.world_from_tip();
        assert!((near.translation.vector - tip.translation.vector).norm() < 1e-8 * LENGTH);
        assert!((near.rotation.matrix() - tip.rotation.matrix()).norm() < 1e-8);
        // Unit-speed centreline: |Δp| ≈ Δs on a fine sample, and the tangent is R e₃.
        let h = 1e-6;
        for j in 1..10 {
            let s = LENGTH * j as f64 / 10.0;
            let (a, b) = (sol.world_from_body(s - h)?, sol.world_from_body(s + h)?);
            let dp = (b.translation.vector - a.translation.vector) / (2.0 * h);
            let t = sol.world_from_body(s)?;
            assert_relative_eq!(dp, t.rotation * Vector3::z(), epsilon = 1e-6);
        }
    }
    assert!(
        beam.with_tip_angle(0.3, 1.0)?
            .world_from_body(LENGTH * 1.01)
            .is_err()
    );
    Ok(())
}

#[test]
fn large_loads_follow_the_boundary_layer() -> Result<(), ModelError> {
    // For P L² / EI → ∞ the rod aligns with the force outside a base layer of width 1/√λ,
    // λ = P/EI. Integrating the layer (θ' = 2√λ sin((φ − θ)/2), the first integral with θ₀ → φ)
    // gives the tip at L − 2 (1 − cos(φ/2)) / √λ along d = (sin φ, cos φ) and −2 sin(φ/2) / √λ
    // along e = (cos φ, −sin φ), up to terms exponentially small in √(λ L²).
    let beam = ElasticaCantilever::new(1.0, 1.0)?;
    for phi in [0.4_f64, 1.2, 2.0, 3.0] {
        for load in [1e3_f64, 1e4, 5e4] {
            let force = Vector3::new(0.0, phi.sin(), phi.cos()) * load;
            let sol = beam.with_tip_force(&force)?;
            let sl = load.sqrt();
            let along = 1.0 - 2.0 * (1.0 - (0.5 * phi).cos()) / sl;
            let across = -2.0 * (0.5 * phi).sin() / sl;
            let expected = Vector3::new(
                0.0,
                along * phi.sin() + across * phi.cos(),
                along * phi.cos() - across * phi.sin(),
            );
            assert_relative_eq!(sol.tip_position(), expected, epsilon = 1e-13);
            // φ − θ₀ ~ 8 exp(−√λ) falls below the spacing of φ itself here.
            assert!(sol.tip_angle() <= phi && sol.tip_angle() > phi - 1e-9);
            assert!(sol.complementary_parameter() > 0.0);
        }
        // Beyond the resolvable range: an error, not a wrong answer.
        let absurd = Vector3::new(0.0, phi.sin(), phi.cos()) * 1e6;
        assert!(beam.with_tip_force(&absurd).is_err());
    }
    Ok(())
}
