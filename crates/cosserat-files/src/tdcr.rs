//! Tendon-driven robot files (TOML): the backbone (`[backbone]`, the rod's `section`,
//! `material` and optional loads and base of a scenario's `[rod]`), its segments
//! (`[[segment]]`) and its tendons (`[[tendon]]`). Unknown keys are errors. The format is
//! documented in the README.

use crate::FileError;
use crate::scenario::{BaseSpec, GravitySpec, MaterialSpec, SectionSpec};
use cosserat::tdcr::{RodKind, Routing, Segment, Tendon, TendonEnd, TendonRobot};
use cosserat::{CrossSection, Material};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Vector3};
use serde::Deserialize;
use std::path::Path;

type Result<T> = std::result::Result<T, FileError>;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TdcrFile {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    #[expect(
        dead_code,
        reason = "a documentation-only key, accepted so files can carry it"
    )]
    description: Option<String>,
    backbone: BackboneSpec,
    segment: Vec<SegmentSpec>,
    #[serde(default)]
    tendon: Vec<TendonSpec>,
}

/// `[backbone]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BackboneSpec {
    section: SectionSpec,
    material: MaterialSpec,
    /// `"cosserat"` (shear and extension, default) or `"kirchhoff"` (v ≡ e₃).
    #[serde(default)]
    model: Option<String>,
    #[serde(default)]
    precurvature: Option<[f64; 3]>,
    #[serde(default)]
    distributed_force: Option<[f64; 3]>,
    #[serde(default)]
    gravity: Option<GravitySpec>,
    #[serde(default)]
    base: Option<BaseSpec>,
}

/// `[[segment]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentSpec {
    length: f64,
    /// Equally spaced disks, the last at the segment's end.
    #[serde(default)]
    disks: Option<usize>,
    /// Or the disks' arc lengths from the segment's start (m).
    #[serde(default)]
    disk_positions: Option<Vec<f64>>,
}

/// `[[tendon]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TendonSpec {
    /// Distance from the backbone at the base (m).
    offset: f64,
    /// Angle from the body x axis towards y at the base: `angle` (rad) or `angle_deg`.
    #[serde(default)]
    angle: Option<f64>,
    #[serde(default)]
    angle_deg: Option<f64>,
    /// Where it ends: at the end of segment `end_segment` (1-based) or at arc length `end` (m).
    #[serde(default)]
    end_segment: Option<usize>,
    #[serde(default)]
    end: Option<f64>,
    /// The first piece's routing (from s = 0), see [`RoutingSpec`].
    #[serde(default)]
    routing: Option<String>,
    #[serde(default)]
    twist_rate: Option<f64>,
    #[serde(default)]
    end_offset: Option<f64>,
    #[serde(default)]
    offset_rate: Option<f64>,
    /// Further pieces, each from its `from` arc length on.
    #[serde(default)]
    piece: Vec<PieceSpec>,
}

/// A routing: `routing = "straight"` (default), `"helical"` with `twist_rate` (rad/m),
/// `"converging"` with `end_offset` (m, at the piece's end), or `"general"` with both rates.
#[derive(Clone, Debug)]
struct RoutingSpec {
    routing: Option<String>,
    twist_rate: Option<f64>,
    end_offset: Option<f64>,
    offset_rate: Option<f64>,
}

/// `[[tendon.piece]]`: a routing from arc length `from` (m) on.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PieceSpec {
    from: f64,
    #[serde(default)]
    routing: Option<String>,
    #[serde(default)]
    twist_rate: Option<f64>,
    #[serde(default)]
    end_offset: Option<f64>,
    #[serde(default)]
    offset_rate: Option<f64>,
}

impl RoutingSpec {
    fn to_routing(&self, tendon: usize) -> Result<Routing> {
        let bad = |m: String| FileError::Conflict(format!("tendon {tendon}: {m}"));
        let kind = self.routing.as_deref().unwrap_or("straight");
        let unused = |names: &[(&str, bool)]| -> Result<()> {
            for (name, given) in names {
                if *given {
                    return Err(bad(format!("{name} does not apply to routing \"{kind}\"")));
                }
            }
            Ok(())
        };
        let (tw, eo, or) = (
            self.twist_rate.is_some(),
            self.end_offset.is_some(),
            self.offset_rate.is_some(),
        );
        match kind {
            "straight" => {
                unused(&[("twist_rate", tw), ("end_offset", eo), ("offset_rate", or)])?;
                Ok(Routing::Straight)
            }
            "helical" => {
                unused(&[("end_offset", eo), ("offset_rate", or)])?;
                match self.twist_rate {
                    Some(twist_rate) => Ok(Routing::Helical { twist_rate }),
                    None => Err(bad("routing \"helical\" needs twist_rate (rad/m)".into())),
                }
            }
            "converging" | "diverging" => {
                unused(&[("twist_rate", tw), ("offset_rate", or)])?;
                match self.end_offset {
                    Some(end_offset) => Ok(Routing::Linear { end_offset }),
                    None => Err(bad(format!("routing \"{kind}\" needs end_offset (m)"))),
                }
            }
            "general" => match (self.twist_rate, self.offset_rate) {
                (Some(twist_rate), Some(offset_rate)) => {
                    unused(&[("end_offset", eo)])?;
                    Ok(Routing::General {
                        twist_rate,
                        offset_rate,
                    })
                }
                _ => Err(bad(
                    "routing \"general\" needs twist_rate and offset_rate".into()
                )),
            },
            other => Err(bad(format!(
                "routing must be \"straight\", \"helical\", \"converging\", \"diverging\" or \
                 \"general\", got {other:?}"
            ))),
        }
    }
}

/// A validated tendon-driven robot with its name and rod theory.
#[derive(Clone, Debug)]
pub struct TdcrScenario {
    /// Name (the file's `name`, else its stem).
    pub name: String,
    /// The validated robot.
    pub robot: TendonRobot,
    /// The backbone's rod theory (`[backbone] model`).
    pub kind: RodKind,
}

impl TdcrScenario {
    /// Reads and validates a robot file.
    pub fn load(path: &Path) -> Result<Self> {
        crate::load("robot", path, Self::parse)
    }

    /// Parses and validates robot text.
    pub fn parse(text: &str, default_name: &str) -> Result<Self> {
        let file: TdcrFile = crate::from_toml(text)?;
        let b = &file.backbone;
        let section = match b.section {
            SectionSpec::Solid { radius } => CrossSection::solid(radius)?,
            SectionSpec::Tube {
                inner_radius,
                outer_radius,
            } => CrossSection::tube(inner_radius, outer_radius)?,
        };
        let m = &b.material;
        let material = match (m.shear_modulus, m.poisson_ratio) {
            (Some(g), None) => Material::new(m.youngs_modulus, g)?,
            (None, Some(nu)) => Material::from_poisson(m.youngs_modulus, nu)?,
            (Some(_), Some(_)) => {
                return Err(FileError::Conflict(
                    "[backbone.material] gives both shear_modulus and poisson_ratio; give one"
                        .into(),
                ));
            }
            (None, None) => {
                return Err(FileError::Conflict(
                    "[backbone.material] needs shear_modulus or poisson_ratio".into(),
                ));
            }
        };
        let kind = match b.model.as_deref() {
            None | Some("cosserat") => RodKind::Cosserat,
            Some("kirchhoff") => RodKind::Kirchhoff,
            Some(other) => {
                return Err(FileError::Conflict(format!(
                    "[backbone] model must be \"cosserat\" or \"kirchhoff\", got {other:?}"
                )));
            }
        };
        let mut builder = TendonRobot::builder(section, material);
        if let Some(u) = b.precurvature {
            builder = builder.precurvature(Vector3::from(u));
        }
        if let Some(f) = b.distributed_force {
            builder = builder.distributed_force(Vector3::from(f));
        }
        if let Some(g) = &b.gravity {
            builder = builder.gravity(g.density, Vector3::from(g.acceleration));
        }
        if let Some(base) = &b.base {
            let rv = Vector3::from(base.rotation_vector);
            if rv.iter().any(|x| !x.is_finite()) {
                return Err(FileError::Conflict(format!(
                    "[backbone.base] rotation_vector must be finite, got {rv:?}"
                )));
            }
            builder = builder.base_pose(IsometryMatrix3::from_parts(
                Translation3::from(Vector3::from(base.position)),
                Rotation3::new(rv),
            ));
        }
        for (k, s) in file.segment.iter().enumerate() {
            let seg = Segment::new(s.length);
            builder = builder.segment(match (s.disks, &s.disk_positions) {
                (Some(n), None) => seg.with_disks(n),
                (None, Some(p)) => seg.with_disk_positions(p.clone()),
                (None, None) => seg,
                (Some(_), Some(_)) => {
                    return Err(FileError::Conflict(format!(
                        "segment {}: give disks or disk_positions, not both",
                        k + 1
                    )));
                }
            });
        }
        for (i, t) in file.tendon.iter().enumerate() {
            let number = i + 1;
            let angle = match (t.angle, t.angle_deg) {
                (Some(a), None) => a,
                (None, Some(d)) => d.to_radians(),
                (None, None) => 0.0,
                (Some(_), Some(_)) => {
                    return Err(FileError::Conflict(format!(
                        "tendon {number}: give angle (rad) or angle_deg, not both"
                    )));
                }
            };
            let end = match (t.end_segment, t.end) {
                (Some(k), None) if k >= 1 => TendonEnd::SegmentEnd(k - 1),
                (Some(k), None) => {
                    return Err(FileError::Conflict(format!(
                        "tendon {number}: end_segment counts from 1, got {k}"
                    )));
                }
                (None, Some(s)) => TendonEnd::ArcLength(s),
                _ => {
                    return Err(FileError::Conflict(format!(
                        "tendon {number}: give exactly one of end_segment and end (m)"
                    )));
                }
            };
            let first = RoutingSpec {
                routing: t.routing.clone(),
                twist_rate: t.twist_rate,
                end_offset: t.end_offset,
                offset_rate: t.offset_rate,
            };
            let mut tendon = Tendon::new(t.offset, angle, first.to_routing(number)?, end);
            for p in &t.piece {
                let routing = RoutingSpec {
                    routing: p.routing.clone(),
                    twist_rate: p.twist_rate,
                    end_offset: p.end_offset,
                    offset_rate: p.offset_rate,
                };
                tendon = tendon.then(p.from, routing.to_routing(number)?);
            }
            builder = builder.tendon(tendon);
        }
        Ok(Self {
            name: file.name.unwrap_or_else(|| default_name.to_string()),
            robot: builder.build()?,
            kind,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BENCHMARK: &str = include_str!("../../../scenarios/tdcr-two-segment.toml");

    #[test]
    fn the_bundled_file_is_the_benchmark_robot() {
        let s = TdcrScenario::parse(BENCHMARK, "x").unwrap();
        assert_eq!(s.name, "tdcr-two-segment");
        let b = TendonRobot::benchmark();
        assert_eq!(s.robot.tendon_count(), b.tendon_count());
        assert_eq!(s.robot.disks(), b.disks());
        assert_eq!(s.robot.segment_ends(), b.segment_ends());
        for i in 0..6 {
            assert_eq!(s.robot.tendon_end(i), b.tendon_end(i));
            for sv in [0.0, 0.1, 0.3] {
                let (a, c) = (s.robot.tendon_offset(i, sv), b.tendon_offset(i, sv));
                assert_eq!(a.is_some(), c.is_some());
                if let (Some(a), Some(c)) = (a, c) {
                    assert!((a.r - c.r).norm() < 1e-15, "tendon {i} at {sv}");
                }
            }
        }
        assert_eq!(s.kind, RodKind::Cosserat);
    }

    #[test]
    fn invalid_files_name_what_is_wrong() {
        let cases = [
            (
                BENCHMARK.replace("offset = 0.01", "offset = -0.01"),
                "offset",
            ),
            (
                BENCHMARK.replace("routing = \"straight\"", "routing = \"spiral\""),
                "routing",
            ),
            (
                BENCHMARK.replacen("end_segment = 1", "end_segment = 0", 1),
                "end_segment counts from 1",
            ),
            (
                BENCHMARK.replace("model = \"cosserat\"", "model = \"beam\""),
                "model",
            ),
            (
                BENCHMARK.replacen("length = 0.2", "lenght = 0.2", 1),
                "lenght",
            ),
            (
                BENCHMARK.replacen("offset = 0.01", "ofset = 0.01", 1),
                "ofset",
            ),
            (
                BENCHMARK.replacen("routing = \"straight\"", "routing = \"helical\"", 1),
                "twist_rate",
            ),
        ];
        for (text, word) in cases {
            let e = TdcrScenario::parse(&text, "x").unwrap_err();
            let chain = format!(
                "{e} {}",
                std::error::Error::source(&e).map_or(String::new(), |s| s.to_string())
            );
            assert!(chain.contains(word), "{word}: {chain}");
        }
    }
}
