//! Evenly distributed valid configurations for the Table II timing study.

use super::{CtrError, CtrRobot};
use std::f64::consts::PI;

/// Margin (m) kept from every validity bound of β, so that no two breakpoints coincide and
/// finite-difference perturbations stay valid.
const MARGIN: f64 = 2e-3;

/// The radical inverse of `i` in base `b` (van der Corput).
fn radical_inverse(mut i: usize, b: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

const PRIMES: [usize; 16] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53];

/// `count` valid configurations evenly spread over the joint space, deterministic: points
/// k = 1, 2, … of the Halton sequence in 2n dimensions (bases 2, 3, 5, …) under a
/// Cranley–Patterson rotation (coordinate d shifted by the fractional part of `0.1234567 + d φ`,
/// φ the golden ratio, so that no coordinate is a "nice" fraction) are mapped to
/// `α_i = −π + 2π h_i` (α ∈ [−π, π)) and, outermost tube first, `β_i = lo_i + h_{n+i} (hi_i − lo_i)`
/// on the interval the validity rules leave given the outer tubes' β:
/// `β_n ∈ [−Ls_n, 0]`, `β_i ∈ [max(−Ls_i, β_{i+1} + L_{i+1} − L_i), β_{i+1}]`, each shrunk by a
/// 2 mm margin. A point whose breakpoints (0, every `β_i + Ls_i`, every `β_i + L_i`) come closer
/// than 1 mm to each other, or whose segment lengths lie within 1 µm of a multiple of 1 mm (where a
/// fixed-step integrator's step count jumps, so finite differences would straddle a
/// discontinuity of the discrete solution), is skipped. (Table II of the Jacobian paper uses 100
/// such points.)
///
/// # Example
/// ```
/// use cosserat::ctr::{table2_configurations, CtrRobot};
/// let robot = CtrRobot::table1();
/// let qs = table2_configurations(&robot, 100)?;
/// assert_eq!(qs.len(), 100);
/// for q in &qs { robot.validate_configuration(q)?; }
/// # Ok::<(), cosserat::ctr::CtrError>(())
/// ```
pub fn table2_configurations(robot: &CtrRobot, count: usize) -> Result<Vec<Vec<f64>>, CtrError> {
    let n = robot.tube_count();
    let tubes = robot.tubes();
    let mut out = Vec::with_capacity(count);
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut k = 0;
    while out.len() < count {
        k += 1;
        if k > 100 * count + 1000 {
            return Err(CtrError::InvalidTube {
                tube: 1,
                field: "straight_length",
                value: tubes[0].straight_length,
                requirement: "such that well-separated breakpoints can be sampled",
            });
        }
        let h = |d: usize| {
            let raw = if d < PRIMES.len() {
                radical_inverse(k, PRIMES[d])
            } else {
                // Beyond 8 tubes: a Weyl sequence on the remaining axes.
                (k as f64 * (d as f64 + 2.0).sqrt()).fract()
            };
            (raw + 0.1234567 + d as f64 * phi).fract()
        };
        let mut q = vec![0.0; 2 * n];
        for i in 0..n {
            q[i] = -PI + 2.0 * PI * h(i);
        }
        for i in (0..n).rev() {
            let (mut lo, mut hi) = (-tubes[i].straight_length, 0.0f64);
            if i + 1 < n {
                hi = q[n + i + 1];
                lo = lo.max(q[n + i + 1] + tubes[i + 1].length() - tubes[i].length());
            }
            let (lo, hi) = (lo + MARGIN, hi - MARGIN);
            if lo > hi {
                return Err(CtrError::InvalidTube {
                    tube: i + 1,
                    field: "straight_length",
                    value: tubes[i].straight_length,
                    requirement: "long enough to leave a valid insertion range of 4 mm",
                });
            }
            q[n + i] = lo + h(n + i) * (hi - lo);
        }
        robot.validate_configuration(&q)?;
        if well_separated(robot, &q) {
            out.push(q);
        }
    }
    Ok(out)
}

/// Breakpoints at least 1 mm apart and segment lengths not within 1 µm of a multiple of 1 mm.
fn well_separated(robot: &CtrRobot, q: &[f64]) -> bool {
    let n = robot.tube_count();
    let mut b = vec![0.0];
    for (i, t) in robot.tubes().iter().enumerate() {
        let c = q[n + i] + t.straight_length;
        if c > 0.0 {
            b.push(c);
        }
        b.push(q[n + i] + t.length());
    }
    b.sort_by(f64::total_cmp);
    b.windows(2).all(|w| {
        let len = w[1] - w[0];
        let mm = len / 1e-3;
        len >= 1e-3 && (mm - mm.round()).abs() * 1e-3 > 1e-6
    })
}

/// The SplitMix64 generator (Steele, Lea & Flood 2014): a deterministic stream of uniform
/// numbers in [0, 1) for reproducible random samples (no statistical claims beyond that).
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next number in [0, 1) (53 random bits).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `count` random valid configurations: `α_i` uniform in (−π, π], then, outermost tube first,
/// `β_i` uniform on the interval the validity rules leave given the outer tubes' β (the rules of
/// [`CtrRobot::validate_configuration`], no margin). Deterministic for a given `rng` state.
pub fn random_configurations(
    robot: &CtrRobot,
    count: usize,
    rng: &mut SplitMix64,
) -> Vec<Vec<f64>> {
    let n = robot.tube_count();
    let tubes = robot.tubes();
    (0..count)
        .map(|_| {
            let mut q = vec![0.0; 2 * n];
            for a in q.iter_mut().take(n) {
                *a = PI - 2.0 * PI * rng.next_f64();
            }
            for i in (0..n).rev() {
                let (mut lo, mut hi) = (-tubes[i].straight_length, 0.0f64);
                if i + 1 < n {
                    hi = q[n + i + 1];
                    lo = lo.max(q[n + i + 1] + tubes[i + 1].length() - tubes[i].length());
                }
                q[n + i] = lo + rng.next_f64() * (hi - lo).max(0.0);
            }
            q
        })
        .collect()
}
