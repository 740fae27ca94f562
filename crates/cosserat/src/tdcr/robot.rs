//! The validated tendon-driven robot: backbone, segments with disks, tendons with their routing.
//!
//! # Routing
//! Tendon i runs at the body-frame offset `r_i(s) = (ρ(s) cos φ(s), ρ(s) sin φ(s), 0)`
//! (`CONVENTIONS.md`), with `ρ` and `φ` continuous and linear on each *piece* of its routing:
//! on a piece starting at `s_k` with values `ρ_k`, `φ_k`, offset rate `ρ′` and twist rate `ω`,
//!
//! ```text
//! ρ(s) = ρ_k + ρ′ (s − s_k),   φ(s) = φ_k + ω (s − s_k)
//! r  = ρ (c, s̄, 0)                                  (c, s̄) = (cos φ, sin φ)
//! r′ = ρ′ (c, s̄, 0) + ρ ω (−s̄, c, 0)
//! r″ = 2 ρ′ ω (−s̄, c, 0) − ρ ω² (c, s̄, 0)
//! ```
//!
//! exactly. Straight routing is `ρ′ = ω = 0`, helical `ω ≠ 0`, converging / diverging `ρ′ ≠ 0`.
//! Between pieces `r` is continuous and `r′` may jump (a tendon that starts a helix at some s):
//! the model's transition there keeps the total force and moment continuous (see the
//! [`super::model`] docs).

use super::TdcrError;
use crate::{CrossSection, Material, Rod};
use nalgebra::{IsometryMatrix3, Vector3};

/// Where a tendon ends (is attached to the backbone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TendonEnd {
    /// At the distal end of segment k (0-based from the base).
    SegmentEnd(usize),
    /// At arc length s (m), `0 < s ≤ L`.
    ArcLength(f64),
}

/// How a tendon's offset changes along one piece of its routing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Routing {
    /// Constant offset and angle.
    Straight,
    /// Constant offset, angle growing at `twist_rate` (rad/m).
    Helical {
        /// `ω = φ′` (rad/m).
        twist_rate: f64,
    },
    /// Constant angle, offset varying linearly to `end_offset` (m) at the piece's end
    /// (converging when smaller than the offset at its start, diverging when larger).
    Linear {
        /// `ρ` at the end of the piece (m), ≥ 0.
        end_offset: f64,
    },
    /// Both rates given: `ρ′` (m/m) and `ω` (rad/m).
    General {
        /// `ω = φ′` (rad/m).
        twist_rate: f64,
        /// `ρ′` (dimensionless).
        offset_rate: f64,
    },
}

/// A tendon as described by the user (validated by [`TendonRobotBuilder::build`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Tendon {
    offset: f64,
    angle: f64,
    end: TendonEnd,
    /// (start arc length, routing) of each piece; the first starts at 0.
    pieces: Vec<(f64, Routing)>,
}

impl Tendon {
    /// A tendon at distance `offset` (m) from the backbone and angle `angle` (rad, from body x
    /// towards y) at the base, routed by `routing` until `end`.
    pub fn new(offset: f64, angle: f64, routing: Routing, end: TendonEnd) -> Self {
        Self {
            offset,
            angle,
            end,
            pieces: vec![(0.0, routing)],
        }
    }

    /// Straight routing: constant offset and angle.
    pub fn straight(offset: f64, angle: f64, end: TendonEnd) -> Self {
        Self::new(offset, angle, Routing::Straight, end)
    }

    /// Helical routing: `φ(s) = angle + twist_rate · s`.
    pub fn helical(offset: f64, angle: f64, twist_rate: f64, end: TendonEnd) -> Self {
        Self::new(offset, angle, Routing::Helical { twist_rate }, end)
    }

    /// Converging / diverging routing: the offset varies linearly from `offset` at the base to
    /// `end_offset` at the tendon's end, at a constant angle.
    pub fn converging(offset: f64, end_offset: f64, angle: f64, end: TendonEnd) -> Self {
        Self::new(offset, angle, Routing::Linear { end_offset }, end)
    }

    /// Adds a routing piece starting at arc length `from` (m); the offset and angle continue
    /// from the previous piece, their rates may jump.
    pub fn then(mut self, from: f64, routing: Routing) -> Self {
        self.pieces.push((from, routing));
        self
    }
}

/// One backbone segment (for the disks and the tendon ends; the backbone is uniform).
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    length: f64,
    disks: Vec<f64>,
}

impl Segment {
    /// A segment of `length` (m) without disks.
    pub fn new(length: f64) -> Self {
        Self {
            length,
            disks: Vec::new(),
        }
    }

    /// `count` disks equally spaced, the last at the segment's end: at `k · length / count`,
    /// `k = 1 … count`.
    pub fn with_disks(mut self, count: usize) -> Self {
        self.disks = (1..=count)
            .map(|k| k as f64 * self.length / count as f64)
            .collect();
        self
    }

    /// Disks at the given arc lengths (m) from the segment's start, each in `[0, length]`.
    pub fn with_disk_positions(mut self, positions: Vec<f64>) -> Self {
        self.disks = positions;
        self
    }
}

/// One resolved routing piece: values at its start and constant rates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Piece {
    pub(crate) start: f64,
    pub(crate) end: f64,
    rho: f64,
    phi: f64,
    rho_rate: f64,
    twist: f64,
    cos: f64,
    sin: f64,
}

/// A tendon's body-frame offset and its first two arc-length derivatives at one s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TendonOffset {
    /// `r(s)` (m).
    pub r: Vector3<f64>,
    /// `r′(s)`.
    pub dr: Vector3<f64>,
    /// `r″(s)` (1/m).
    pub ddr: Vector3<f64>,
}

impl Piece {
    /// `r, r′, r″` at s (on this piece).
    #[inline]
    pub(crate) fn offset(&self, s: f64) -> TendonOffset {
        let ds = s - self.start;
        let rho = self.rho + self.rho_rate * ds;
        if self.twist == 0.0 {
            let e = Vector3::new(self.cos, self.sin, 0.0);
            TendonOffset {
                r: e * rho,
                dr: e * self.rho_rate,
                ddr: Vector3::zeros(),
            }
        } else {
            let (sn, c) = (self.phi + self.twist * ds).sin_cos();
            let e = Vector3::new(c, sn, 0.0);
            let t = Vector3::new(-sn, c, 0.0);
            let w = self.twist;
            TendonOffset {
                r: e * rho,
                dr: e * self.rho_rate + t * (rho * w),
                ddr: t * (2.0 * self.rho_rate * w) - e * (rho * w * w),
            }
        }
    }
}

/// A validated tendon: its end and routing pieces.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TendonPath {
    pub(crate) end: f64,
    pub(crate) pieces: Vec<Piece>,
}

impl TendonPath {
    /// The piece that applies on `(s_a, s_b)` just after `s` (the last one at the end).
    pub(crate) fn piece_after(&self, s: f64) -> usize {
        let slack = 1e-12;
        self.pieces
            .iter()
            .position(|p| s < p.end - slack)
            .unwrap_or(self.pieces.len() - 1)
    }
}

/// A tendon-driven continuum robot (Rucker & Webster 2011): one uniform backbone rod, its
/// segments with disks, and tendons. Immutable once built ([`TendonRobot::builder`]).
///
/// # Example
/// ```
/// use cosserat::tdcr::{Segment, Tendon, TendonEnd, TendonRobot};
/// use cosserat::{CrossSection, Material};
///
/// let robot = TendonRobot::builder(CrossSection::solid(0.7e-3)?, Material::from_poisson(54e9, 0.3)?)
///     .segment(Segment::new(0.2).with_disks(10))
///     .tendon(Tendon::straight(0.01, 0.0, TendonEnd::SegmentEnd(0)))
///     .build()?;
/// assert_eq!((robot.tendon_count(), robot.length()), (1, 0.2));
/// assert_eq!(robot.disks().len(), 10);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct TendonRobot {
    rod: Rod,
    segment_ends: Vec<f64>,
    disks: Vec<f64>,
    tendons: Vec<TendonPath>,
}

/// Builder of a [`TendonRobot`]; [`Self::build`] validates every parameter.
#[derive(Clone, Debug)]
pub struct TendonRobotBuilder {
    section: CrossSection,
    material: Material,
    segments: Vec<Segment>,
    tendons: Vec<Tendon>,
    precurvature: Vector3<f64>,
    distributed_force: Vector3<f64>,
    gravity: Option<(f64, Vector3<f64>)>,
    world_from_base: IsometryMatrix3<f64>,
}

impl TendonRobotBuilder {
    /// Appends a segment (from the base).
    pub fn segment(mut self, segment: Segment) -> Self {
        self.segments.push(segment);
        self
    }

    /// Appends a tendon; tendons are numbered (and actuated) in the order added.
    pub fn tendon(mut self, tendon: Tendon) -> Self {
        self.tendons.push(tendon);
        self
    }

    /// Constant body-frame precurvature `u*` of the backbone (1/m).
    pub fn precurvature(mut self, u_star: Vector3<f64>) -> Self {
        self.precurvature = u_star;
        self
    }

    /// A uniform distributed force per unit length, world frame (N/m); adds to gravity.
    pub fn distributed_force(mut self, force_per_length: Vector3<f64>) -> Self {
        self.distributed_force = force_per_length;
        self
    }

    /// Gravity on the backbone: density (kg/m³) and acceleration (m/s², world frame).
    pub fn gravity(mut self, density: f64, acceleration: Vector3<f64>) -> Self {
        self.gravity = Some((density, acceleration));
        self
    }

    /// The pose of the base (s = 0) in the world frame.
    pub fn base_pose(mut self, world_from_base: IsometryMatrix3<f64>) -> Self {
        self.world_from_base = world_from_base;
        self
    }

    /// Validates and builds the robot.
    pub fn build(self) -> Result<TendonRobot, TdcrError> {
        if self.segments.is_empty() {
            return Err(TdcrError::NoSegments);
        }
        let mut segment_ends = Vec::with_capacity(self.segments.len());
        let mut disks = Vec::new();
        let mut start = 0.0;
        for (k, seg) in self.segments.iter().enumerate() {
            let bad = |field, value, requirement| TdcrError::InvalidSegment {
                segment: k + 1,
                field,
                value,
                requirement,
            };
            if !(seg.length.is_finite() && seg.length > 0.0) {
                return Err(bad("length", seg.length, "finite and > 0"));
            }
            for &d in &seg.disks {
                if !(d.is_finite() && (0.0..=seg.length).contains(&d)) {
                    return Err(bad("disk position", d, "in [0, segment length]"));
                }
                disks.push(start + d);
            }
            start += seg.length;
            segment_ends.push(start);
        }
        disks.sort_by(f64::total_cmp);
        let length = start;
        let mut rod = Rod::builder(length, self.section, self.material)
            .precurvature(self.precurvature)
            .distributed_force(self.distributed_force)
            .base_pose(self.world_from_base);
        if let Some((density, g)) = self.gravity {
            rod = rod.gravity(density, g);
        }
        let rod = rod.build()?;
        let tendons = self
            .tendons
            .iter()
            .enumerate()
            .map(|(i, t)| resolve(i, t, &segment_ends, length))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(TendonRobot {
            rod,
            segment_ends,
            disks,
            tendons,
        })
    }
}

/// Validates tendon `i` and resolves its pieces.
fn resolve(
    i: usize,
    t: &Tendon,
    segment_ends: &[f64],
    length: f64,
) -> Result<TendonPath, TdcrError> {
    let bad = |field, value, requirement| TdcrError::InvalidTendon {
        tendon: i + 1,
        field,
        value,
        requirement,
    };
    let end = match t.end {
        TendonEnd::SegmentEnd(k) => *segment_ends.get(k).ok_or(bad(
            "end segment index",
            k as f64,
            "a segment index (0-based)",
        ))?,
        TendonEnd::ArcLength(s) => {
            if !(s.is_finite() && s > 0.0 && s <= length * (1.0 + 1e-12)) {
                return Err(bad("end arc length", s, "in (0, L]"));
            }
            s.min(length)
        }
    };
    if !(t.offset.is_finite() && t.offset >= 0.0) {
        return Err(bad("offset", t.offset, "finite and ≥ 0"));
    }
    if !t.angle.is_finite() {
        return Err(bad("angle", t.angle, "finite"));
    }
    let mut pieces: Vec<Piece> = Vec::with_capacity(t.pieces.len());
    let (mut rho, mut phi) = (t.offset, t.angle);
    for (k, &(from, routing)) in t.pieces.iter().enumerate() {
        let prev_start = pieces.last().map_or(0.0, |p| p.start);
        if k > 0 && !(from.is_finite() && from > prev_start && from < end) {
            return Err(bad(
                "routing piece start",
                from,
                "increasing and inside (0, end)",
            ));
        }
        let start = if k == 0 { 0.0 } else { from };
        let piece_end = t.pieces.get(k + 1).map_or(end, |p| p.0);
        if let Some(prev) = pieces.last_mut() {
            rho = prev.rho + prev.rho_rate * (start - prev.start);
            phi = prev.phi + prev.twist * (start - prev.start);
            prev.end = start;
        }
        let (twist, rho_rate) = match routing {
            Routing::Straight => (0.0, 0.0),
            Routing::Helical { twist_rate } => (twist_rate, 0.0),
            Routing::Linear { end_offset } => {
                if !(end_offset.is_finite() && end_offset >= 0.0) {
                    return Err(bad("end offset", end_offset, "finite and ≥ 0"));
                }
                let len = piece_end - start;
                if len.is_nan() || len <= 0.0 {
                    return Err(bad("routing piece length", len, "> 0"));
                }
                (0.0, (end_offset - rho) / len)
            }
            Routing::General {
                twist_rate,
                offset_rate,
            } => (twist_rate, offset_rate),
        };
        if !twist.is_finite() {
            return Err(bad("twist rate", twist, "finite"));
        }
        if !rho_rate.is_finite() {
            return Err(bad("offset rate", rho_rate, "finite"));
        }
        let rho_end = rho + rho_rate * (piece_end - start);
        if rho_end < -1e-12 {
            return Err(bad(
                "offset at the routing piece's end",
                rho_end,
                "≥ 0 (the offset is a distance)",
            ));
        }
        pieces.push(Piece {
            start,
            end: piece_end,
            rho,
            phi,
            rho_rate,
            twist,
            cos: phi.cos(),
            sin: phi.sin(),
        });
    }
    Ok(TendonPath { end, pieces })
}

impl TendonRobot {
    /// Starts a builder with the backbone's cross-section and material (`Material::new(E, G)`,
    /// or `Material::from_poisson(E, ν)` for `G = E / (2 (1 + ν))`).
    pub fn builder(section: CrossSection, material: Material) -> TendonRobotBuilder {
        TendonRobotBuilder {
            section,
            material,
            segments: Vec::new(),
            tendons: Vec::new(),
            precurvature: Vector3::zeros(),
            distributed_force: Vector3::zeros(),
            gravity: None,
            world_from_base: IsometryMatrix3::identity(),
        }
    }

    /// The benchmark robot of Rao, Peyron, Lilge & Burgner-Kahrs (Frontiers in Robotics and AI,
    /// 2021): two segments of 0.2 m, solid backbone of radius 0.7 mm, E = 54 GPa, ν = 0.3,
    /// 10 disks per segment, three straight tendons per segment at 10 mm from the backbone at
    /// 90°, −30° and 210°; tendons 1–3 end at 0.2 m, 4–6 at 0.4 m; no gravity, base at the
    /// origin along +z.
    ///
    /// ```
    /// let robot = cosserat::tdcr::TendonRobot::benchmark();
    /// assert_eq!((robot.tendon_count(), robot.disks().len()), (6, 20));
    /// ```
    pub fn benchmark() -> Self {
        // Constant, valid parameters: these constructors cannot fail.
        let section = CrossSection::solid(0.7e-3).expect("valid radius");
        let material = Material::from_poisson(54e9, 0.3).expect("valid material");
        let mut b = Self::builder(section, material)
            .segment(Segment::new(0.2).with_disks(10))
            .segment(Segment::new(0.2).with_disks(10));
        for seg in 0..2 {
            for deg in [90.0f64, -30.0, 210.0] {
                b = b.tendon(Tendon::straight(
                    0.01,
                    deg.to_radians(),
                    TendonEnd::SegmentEnd(seg),
                ));
            }
        }
        b.build().expect("valid benchmark robot")
    }

    /// The backbone as a rod (length, section, material, precurvature, distributed load, base
    /// pose): with no tension the robot is this rod.
    pub fn backbone(&self) -> &Rod {
        &self.rod
    }

    /// Total length L (m).
    pub fn length(&self) -> f64 {
        self.rod.length()
    }

    /// Arc lengths of the segments' distal ends (m).
    pub fn segment_ends(&self) -> &[f64] {
        &self.segment_ends
    }

    /// Arc lengths of all disks (m, sorted).
    pub fn disks(&self) -> &[f64] {
        &self.disks
    }

    /// Number of tendons m.
    pub fn tendon_count(&self) -> usize {
        self.tendons.len()
    }

    /// Arc length where tendon i (0-based) ends (m).
    pub fn tendon_end(&self, i: usize) -> Option<f64> {
        self.tendons.get(i).map(|t| t.end)
    }

    /// Tendon i's offset `r, r′, r″` at s (the routing piece just after s; `None` if there
    /// is no tendon i or s is outside `[0, σ_i]`).
    pub fn tendon_offset(&self, i: usize, s: f64) -> Option<TendonOffset> {
        let t = self.tendons.get(i)?;
        if !(s.is_finite() && s >= 0.0 && s <= t.end) {
            return None;
        }
        Some(t.pieces[t.piece_after(s)].offset(s))
    }

    pub(crate) fn tendon_paths(&self) -> &[TendonPath] {
        &self.tendons
    }

    /// Checks an actuation vector: one finite tension ≥ 0 (N) per tendon.
    pub fn check_tensions(&self, tensions: &[f64]) -> Result<(), TdcrError> {
        if tensions.len() != self.tendons.len() {
            return Err(TdcrError::ActuationLength {
                expected: self.tendons.len(),
                got: tensions.len(),
            });
        }
        match tensions
            .iter()
            .enumerate()
            .find(|(_, t)| !(t.is_finite() && **t >= 0.0))
        {
            Some((i, &value)) => Err(TdcrError::InvalidTension {
                tendon: i + 1,
                value,
            }),
            None => Ok(()),
        }
    }
}
