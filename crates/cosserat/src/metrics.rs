//! Error metrics of the collocation paper and its benchmark load set (`CONVENTIONS.md`).

use crate::Wrench;
use nalgebra::{IsometryMatrix3, Rotation3, Vector3};

/// Tip position error as a percentage of the rod length: `e_p = ‖p − p_ref‖ / L × 100`.
pub fn position_error_percent(p: &Vector3<f64>, p_ref: &Vector3<f64>, length: f64) -> f64 {
    (p - p_ref).norm() / length * 100.0
}

/// Rotation error in degrees: the angle of `R_ref Rᵀ`, i.e. `acos((tr(R_ref Rᵀ) − 1) / 2)`.
///
/// Evaluated through the rotation's quaternion ([`cosserat_lie::so3::log`]) instead of the
/// `acos` form, which loses half the digits near zero (`acos(1 − ε) ≈ √(2ε)`: a floor of about
/// 1e-6° in double precision).
///
/// ```
/// use cosserat::metrics::rotation_error_degrees;
/// use nalgebra::{Rotation3, Vector3};
/// let a = Rotation3::new(Vector3::new(0.3, -0.2, 0.1));
/// let b = a * Rotation3::new(Vector3::new(0.0, 0.0, 1e-9));
/// let exact = 1e-9_f64.to_degrees();
/// assert!((rotation_error_degrees(&a, &b) - exact).abs() < 1e-6 * exact);
/// // The acos form cannot resolve it: its result is 0 or off by orders of magnitude.
/// let acos = (((a.matrix() * b.matrix().transpose()).trace() - 1.0) / 2.0).min(1.0).acos();
/// assert!((acos.to_degrees() - exact).abs() > 0.1 * exact);
/// ```
pub fn rotation_error_degrees(r: &Rotation3<f64>, r_ref: &Rotation3<f64>) -> f64 {
    cosserat_lie::so3::log(&(r_ref * r.inverse()))
        .norm()
        .to_degrees()
}

/// Both errors of a tip pose against a reference pose: `(e_p in %, e_r in degrees)`.
pub fn pose_errors(
    pose: &IsometryMatrix3<f64>,
    reference: &IsometryMatrix3<f64>,
    length: f64,
) -> (f64, f64) {
    (
        position_error_percent(
            &pose.translation.vector,
            &reference.translation.vector,
            length,
        ),
        rotation_error_degrees(&pose.rotation, &reference.rotation),
    )
}

/// Force components (N) of the collocation paper's benchmark set.
pub const PAPER_FORCE_LEVELS: [f64; 3] = [-1.0, 0.0, 1.0];
/// Moment components (N·m) of the collocation paper's benchmark set.
pub const PAPER_MOMENT_LEVELS: [f64; 3] = [-0.5, 0.0, 0.5];
/// Equal ramp steps from the straight rod to each wrench of the set.
pub const PAPER_RAMP_STEPS: usize = 3;

/// The collocation paper's 3⁶ = 729 tip wrenches: every combination of force components in
/// {−1, 0, 1} N and moment components in {−0.5, 0, 0.5} N·m, world frame. Each is reached from
/// the straight rod in [`PAPER_RAMP_STEPS`] equal steps (2,187 solves in all).
pub fn paper_load_set() -> Vec<Wrench> {
    let mut set = Vec::with_capacity(729);
    for code in 0..729usize {
        let mut c = code;
        let mut digit = || {
            let d = c % 3;
            c /= 3;
            d
        };
        let f = Vector3::new(
            PAPER_FORCE_LEVELS[digit()],
            PAPER_FORCE_LEVELS[digit()],
            PAPER_FORCE_LEVELS[digit()],
        );
        let l = Vector3::new(
            PAPER_MOMENT_LEVELS[digit()],
            PAPER_MOMENT_LEVELS[digit()],
            PAPER_MOMENT_LEVELS[digit()],
        );
        set.push(Wrench::new(f, l));
    }
    set
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_set_has_every_combination_once() {
        let set = paper_load_set();
        assert_eq!(set.len(), 729);
        let mut keys: Vec<[i64; 6]> = set
            .iter()
            .map(|w| {
                let v = w.to_force_first();
                std::array::from_fn(|i| (v[i] * 10.0).round() as i64)
            })
            .collect();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), 729);
        assert!(
            set.iter()
                .all(|w| w.force.iter().all(|f| [-1.0, 0.0, 1.0].contains(f)))
        );
        assert!(
            set.iter()
                .all(|w| w.moment.iter().all(|m| [-0.5, 0.0, 0.5].contains(m)))
        );
    }

    #[test]
    fn errors_of_known_offsets() {
        let a = IsometryMatrix3::identity();
        let mut b = a;
        b.translation.vector = Vector3::new(0.0, 3e-3, 4e-3);
        b.rotation = Rotation3::new(Vector3::new(0.0, 0.0, 0.5_f64.to_radians()));
        let (ep, er) = pose_errors(&b, &a, 0.2);
        assert!((ep - 2.5).abs() < 1e-12);
        assert!((er - 0.5).abs() < 1e-12);
    }
}
