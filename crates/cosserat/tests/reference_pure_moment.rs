//! The pure-moment closed form against an independent RK4 integration of the rod equations, the
//! circular-arc special case, and its own defining identities.

use approx::assert_relative_eq;
use cosserat::reference::PureMomentRod;
use cosserat::{CrossSection, Material, ModelError, Rod};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// RK4 of `p' = R e₃`, `R' = R û` with `u = K⁻¹ Rᵀ l` (the moment balance with `n = 0` and
/// constant world-frame `m = l`), from `(R₀, p₀)`; returns the pose at each of `steps` + 1 nodes.
fn integrate(
    length: f64,
    k: &Vector3<f64>,
    l: &Vector3<f64>,
    r0: Matrix3<f64>,
    p0: Vector3<f64>,
    steps: usize,
) -> Vec<(Matrix3<f64>, Vector3<f64>)> {
    let rate = |r: &Matrix3<f64>| {
        let u = (r.transpose() * l).component_div(k);
        (r * hat(&u), r * Vector3::z())
    };
    let h = length / steps as f64;
    let (mut r, mut p) = (r0, p0);
    let mut out = vec![(r, p)];
    for _ in 0..steps {
        let (r1, p1) = rate(&r);
        let (r2, p2) = rate(&(r + r1 * (0.5 * h)));
        let (r3, p3) = rate(&(r + r2 * (0.5 * h)));
        let (r4, p4) = rate(&(r + r3 * h));
        r += (r1 + r2 * 2.0 + r3 * 2.0 + r4) * (h / 6.0);
        p += (p1 + p2 * 2.0 + p3 * 2.0 + p4) * (h / 6.0);
        out.push((r, p));
    }
    out
}

/// The collocation paper's rod (E = 70 GPa, ν = 0.3, Ø 2 mm, L = 0.2 m).
fn paper_rod() -> Rod {
    Rod::builder(
        0.2,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .build()
    .unwrap()
}

#[test]
fn circular_arc_is_exact() -> Result<(), ModelError> {
    let (a, c, len) = (0.055, 0.042, 0.2);
    for (l, axis) in [
        (Vector3::new(0.3, 0.0, 0.0), Vector3::x()),
        (Vector3::new(0.0, -0.2, 0.0), -Vector3::y()),
        (
            Vector3::new(0.1, 0.25, 0.0),
            Vector3::new(0.1, 0.25, 0.0).normalize(),
        ),
    ] {
        let rod = PureMomentRod::new(len, Vector3::new(a, a, c), l)?;
        let rho = a / l.norm();
        assert_relative_eq!(
            rod.centreline_bending_curvature(),
            1.0 / rho,
            max_relative = 1e-15
        );
        assert_eq!(rod.extra_twist_rate(), 0.0);
        for j in 0..=10 {
            let s = len * j as f64 / 10.0;
            let t = rod.world_from_body(s)?;
            // The arc of radius ρ in the plane normal to the bending axis, turning toward
            // axis × e₃: p = ρ sin(s/ρ) e₃ + ρ (1 − cos(s/ρ)) (axis × e₃).
            let bend_dir = axis.cross(&Vector3::z());
            let p =
                Vector3::z() * (rho * (s / rho).sin()) + bend_dir * (rho * (1.0 - (s / rho).cos()));
            assert_relative_eq!(t.translation.vector, p, epsilon = 1e-15);
            let r = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), s / rho);
            assert_relative_eq!(t.rotation.matrix(), r.matrix(), epsilon = 1e-15);
            assert_relative_eq!(rod.curvature(s)?, l / a, epsilon = 1e-15);
        }
    }
    // A positive l_x bends the rod toward −y (right-handed rotation about +x turns e₃ to −y).
    let rod = PureMomentRod::new(len, Vector3::new(a, a, c), Vector3::new(0.3, 0.0, 0.0))?;
    assert!(rod.world_from_tip().translation.vector.y < 0.0);
    Ok(())
}

#[test]
fn closed_form_agrees_with_rk4() -> Result<(), ModelError> {
    let len = 0.2;
    let mut worst: f64 = 0.0;
    for (k, l) in [
        // the paper's rod with a general moment (c = a / 1.3)
        (paper_rod().stiffness(), Vector3::new(0.5, -0.5, 0.5)),
        (paper_rod().stiffness(), Vector3::new(0.0, 0.0, -0.5)),
        // c > a
        (Vector3::new(1.0, 1.0, 3.0), Vector3::new(-4.0, 2.0, 7.0)),
    ] {
        let rod = PureMomentRod::new(len, k, l)?;
        let steps = 2000;
        let nodes = integrate(len, &k, &l, Matrix3::identity(), Vector3::zeros(), steps);
        for (j, (r, p)) in nodes.iter().enumerate().step_by(100) {
            let s = len * j as f64 / steps as f64;
            let t = rod.world_from_body(s)?;
            let dp = (t.translation.vector - p).norm();
            let dr = (t.rotation.matrix() - r).norm();
            worst = worst.max(dp / len).max(dr);
            assert!(dp < 1e-10 * len, "position differs by {dp:e} m at s = {s}");
            assert!(dr < 1e-10, "rotation differs by {dr:e} at s = {s}");
        }
        assert_relative_eq!(
            rod.world_from_tip().to_homogeneous(),
            rod.world_from_body(len)?.to_homogeneous(),
            epsilon = 1e-15
        );
    }
    eprintln!("worst disagreement with RK4: {worst:.2e} (position / L, rotation Frobenius)");
    Ok(())
}

#[test]
fn curvature_satisfies_the_constitutive_law_and_kinematics() -> Result<(), ModelError> {
    let k = Vector3::new(0.06, 0.06, 0.04);
    let l = Vector3::new(0.2, 0.1, -0.3);
    let rod = PureMomentRod::new(0.3, k, l)?;
    // β = l_z (a − c) / (a c), u_z = l_z / c.
    assert_relative_eq!(
        rod.extra_twist_rate(),
        l.z * (k.x - k.z) / (k.x * k.z),
        max_relative = 1e-15
    );
    let h = 1e-5;
    for j in 1..10 {
        let s = 0.03 * j as f64;
        let t = rod.world_from_body(s)?;
        let u = rod.curvature(s)?;
        // u = K⁻¹ R(s)ᵀ l
        assert_relative_eq!(
            u,
            (t.rotation.inverse() * l).component_div(&k),
            epsilon = 1e-13
        );
        assert_relative_eq!(u.z, l.z / k.z, epsilon = 1e-13);
        // R' = R û and p' = R e₃ by central differences.
        let (tp, tm) = (rod.world_from_body(s + h)?, rod.world_from_body(s - h)?);
        let dr = (tp.rotation.matrix() - tm.rotation.matrix()) / (2.0 * h);
        let dp = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
        assert_relative_eq!(dr, t.rotation.matrix() * hat(&u), epsilon = 1e-8);
        assert_relative_eq!(dp, t.rotation * Vector3::z(), epsilon = 1e-8);
        assert_eq!(rod.internal_moment(), l);
        assert_eq!(rod.tip_wrench().moment, l);
        assert_eq!(rod.tip_wrench().force, Vector3::zeros());
    }
    Ok(())
}

#[test]
fn base_pose_of_a_rod_is_respected() -> Result<(), ModelError> {
    let base = IsometryMatrix3::from_parts(
        Translation3::new(0.1, -0.2, 0.3),
        Rotation3::from_scaled_axis(Vector3::new(0.4, -1.1, 0.7)),
    );
    let rod = paper_rod().with_base_pose(base);
    let l = Vector3::new(-0.3, 0.2, 0.4);
    let reference = PureMomentRod::from_rod(&rod, l)?;
    let k = rod.stiffness();
    let steps = 2000;
    let nodes = integrate(
        0.2,
        &k,
        &l,
        *base.rotation.matrix(),
        base.translation.vector,
        steps,
    );
    let (r, p) = nodes[steps];
    let t = reference.world_from_tip();
    assert!((t.translation.vector - p).norm() < 1e-10 * 0.2);
    assert!((t.rotation.matrix() - r).norm() < 1e-10);
    assert_relative_eq!(
        reference.world_from_body(0.0)?.to_homogeneous(),
        base.to_homogeneous(),
        epsilon = 1e-15
    );
    Ok(())
}

#[test]
fn equal_stiffnesses_give_a_single_exponential() -> Result<(), ModelError> {
    let l = Vector3::new(0.1, 0.2, 0.3);
    let rod = PureMomentRod::new(0.5, Vector3::new(2.0, 2.0, 2.0), l)?;
    assert_eq!(rod.extra_twist_rate(), 0.0);
    let t = rod.world_from_tip();
    let expected =
        cosserat_lie::se3::exp(&cosserat_lie::Twist::new(l / 2.0 * 0.5, Vector3::z() * 0.5));
    assert_relative_eq!(
        t.to_homogeneous(),
        expected.to_homogeneous(),
        epsilon = 1e-15
    );
    Ok(())
}

#[test]
fn zero_moment_leaves_the_rod_straight() -> Result<(), ModelError> {
    let rod = PureMomentRod::new(0.2, Vector3::new(1.0, 1.0, 0.7), Vector3::zeros())?;
    let t = rod.world_from_tip();
    assert_relative_eq!(
        t.translation.vector,
        Vector3::new(0.0, 0.0, 0.2),
        epsilon = 1e-16
    );
    assert_relative_eq!(t.rotation.matrix(), &Matrix3::identity(), epsilon = 1e-16);
    Ok(())
}

#[test]
fn invalid_inputs_are_errors() {
    let k = Vector3::new(1.0, 1.0, 0.8);
    let l = Vector3::new(0.1, 0.0, 0.0);
    assert!(PureMomentRod::new(0.0, k, l).is_err());
    assert!(PureMomentRod::new(f64::NAN, k, l).is_err());
    assert!(PureMomentRod::new(1.0, Vector3::new(1.0, 2.0, 0.8), l).is_err());
    assert!(PureMomentRod::new(1.0, Vector3::new(1.0, 1.0, 0.0), l).is_err());
    assert!(PureMomentRod::new(1.0, k, Vector3::new(f64::INFINITY, 0.0, 0.0)).is_err());
    let rod = PureMomentRod::new(1.0, k, l).unwrap();
    for s in [-0.1, 1.1, f64::NAN] {
        assert!(matches!(
            rod.world_from_body(s),
            Err(ModelError::ArcLengthOutOfRange { .. })
        ));
        assert!(rod.curvature(s).is_err());
    }
    let bent = Rod::builder(
        0.2,
        CrossSection::solid(1e-3).unwrap(),
        Material::from_poisson(70e9, 0.3).unwrap(),
    )
    .distributed_force(Vector3::new(0.0, -1.0, 0.0))
    .build()
    .unwrap();
    assert!(PureMomentRod::from_rod(&bent, l).is_err());
}
