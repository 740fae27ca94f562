//! Scenario files (TOML): a rod and its tip load. The format is documented in the README; unknown
//! keys are errors so a typo never silently falls back to a default.

use crate::FileError;
use cosserat::{CrossSection, Material, Rod, Wrench};
use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Vector3};
use serde::Deserialize;
use std::path::Path;

type Result<T> = std::result::Result<T, FileError>;

/// A parsed scenario file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Optional human-readable name.
    #[serde(default)]
    pub name: Option<String>,
    /// Optional description (for people reading the file; not used by the solvers).
    #[serde(default)]
    pub description: Option<String>,
    /// The rod.
    pub rod: RodSpec,
    /// The tip load (world frame); none means unloaded.
    #[serde(default)]
    pub tip_load: Option<WrenchSpec>,
}

/// `[rod]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RodSpec {
    /// Length L (m).
    pub length: f64,
    /// `[rod.section]`
    pub section: SectionSpec,
    /// `[rod.material]`
    pub material: MaterialSpec,
    /// Constant body-frame precurvature u* (1/m).
    #[serde(default)]
    pub precurvature: Option<[f64; 3]>,
    /// Uniform world-frame distributed force (N/m).
    #[serde(default)]
    pub distributed_force: Option<[f64; 3]>,
    /// `[rod.gravity]`
    #[serde(default)]
    pub gravity: Option<GravitySpec>,
    /// `[rod.base]`
    #[serde(default)]
    pub base: Option<BaseSpec>,
}

/// `[rod.section]`: `shape = "solid"` with `radius`, or `shape = "tube"` with both radii (m).
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase", deny_unknown_fields)]
pub enum SectionSpec {
    /// Solid circle.
    Solid {
        /// Radius (m).
        radius: f64,
    },
    /// Circular tube.
    Tube {
        /// Inner radius (m).
        inner_radius: f64,
        /// Outer radius (m).
        outer_radius: f64,
    },
}

/// `[rod.material]`: Young's modulus and exactly one of shear modulus or Poisson ratio.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// E (Pa).
    pub youngs_modulus: f64,
    /// G (Pa).
    #[serde(default)]
    pub shear_modulus: Option<f64>,
    /// ν (G = E / (2 (1 + ν))).
    #[serde(default)]
    pub poisson_ratio: Option<f64>,
}

/// `[rod.gravity]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravitySpec {
    /// Density (kg/m³).
    pub density: f64,
    /// Gravitational acceleration, world frame (m/s²).
    #[serde(default = "standard_gravity")]
    pub acceleration: [f64; 3],
}

fn standard_gravity() -> [f64; 3] {
    [0.0, 0.0, -9.81]
}

/// `[rod.base]`: the pose of the rod's base in the world frame.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseSpec {
    /// Position (m).
    #[serde(default)]
    pub position: [f64; 3],
    /// Rotation as a rotation vector (axis × angle, rad).
    #[serde(default)]
    pub rotation_vector: [f64; 3],
}

/// A tip wrench, world frame: force (N) and moment (N·m).
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WrenchSpec {
    /// Force (N).
    #[serde(default)]
    pub force: [f64; 3],
    /// Moment (N·m).
    #[serde(default)]
    pub moment: [f64; 3],
}

impl WrenchSpec {
    /// The library wrench.
    pub fn to_wrench(self) -> Wrench {
        Wrench::new(Vector3::from(self.force), Vector3::from(self.moment))
    }
}

/// A validated scenario: the rod model and its tip load.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Name for tables (the file's `name`, else its stem).
    pub name: String,
    /// The validated rod.
    pub rod: Rod,
    /// Tip load.
    pub tip_load: Wrench,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self> {
        crate::load("scenario", path, Self::parse)
    }

    /// Parses and validates scenario text; `default_name` names it when the file does not.
    pub fn parse(text: &str, default_name: &str) -> Result<Self> {
        crate::from_toml::<ScenarioFile>(text)?.into_scenario(default_name)
    }
}

impl ScenarioFile {
    fn into_scenario(self, default_name: &str) -> Result<Scenario> {
        let r = &self.rod;
        let section = match r.section {
            SectionSpec::Solid { radius } => CrossSection::solid(radius)?,
            SectionSpec::Tube {
                inner_radius,
                outer_radius,
            } => CrossSection::tube(inner_radius, outer_radius)?,
        };
        let m = &r.material;
        let material = match (m.shear_modulus, m.poisson_ratio) {
            (Some(g), None) => Material::new(m.youngs_modulus, g)?,
            (None, Some(nu)) => Material::from_poisson(m.youngs_modulus, nu)?,
            (Some(_), Some(_)) => {
                return Err(FileError::Conflict(
                    "[rod.material] gives both shear_modulus and poisson_ratio; give one".into(),
                ));
            }
            (None, None) => {
                return Err(FileError::Conflict(
                    "[rod.material] needs shear_modulus or poisson_ratio".into(),
                ));
            }
        };
        let mut builder = Rod::builder(r.length, section, material);
        if let Some(u) = r.precurvature {
            builder = builder.precurvature(Vector3::from(u));
        }
        if let Some(f) = r.distributed_force {
            builder = builder.distributed_force(Vector3::from(f));
        }
        if let Some(g) = &r.gravity {
            builder = builder.gravity(g.density, Vector3::from(g.acceleration));
        }
        if let Some(b) = &r.base {
            let rv = Vector3::from(b.rotation_vector);
            if rv.iter().any(|x| !x.is_finite()) {
                return Err(FileError::Conflict(format!(
                    "[rod.base] rotation_vector must be finite, got {rv:?}"
                )));
            }
            let pose = IsometryMatrix3::from_parts(
                Translation3::from(Vector3::from(b.position)),
                Rotation3::new(rv),
            );
            builder = builder.base_pose(pose);
        }
        let rod = builder.build()?;
        let tip_load = self.tip_load.unwrap_or_default().to_wrench();
        tip_load.validate()?;
        Ok(Scenario {
            name: self.name.unwrap_or_else(|| default_name.to_string()),
            rod,
            tip_load,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NITINOL: &str = r#"
        [rod]
        length = 0.2
        section = { shape = "solid", radius = 1e-3 }
        material = { youngs_modulus = 70e9, poisson_ratio = 0.3 }
        [tip_load]
        force = [0.0, 1.0, 0.0]
    "#;

    #[test]
    fn parses_the_papers_rod() {
        let s = Scenario::parse(NITINOL, "x").unwrap();
        assert_eq!(s.name, "x");
        assert_eq!(s.rod.length(), 0.2);
        assert_eq!(s.tip_load.force, Vector3::new(0.0, 1.0, 0.0));
        let ei = 70e9 * std::f64::consts::PI * 1e-12 / 4.0;
        assert!((s.rod.stiffness().x - ei).abs() < 1e-12 * ei);
    }

    #[test]
    fn unknown_key_is_an_error_with_its_line() {
        let text = NITINOL.replace("length = 0.2", "length = 0.2\n        lenght = 0.3");
        let e = Scenario::parse(&text, "x").unwrap_err().to_string();
        assert!(e.contains("lenght") && e.contains("line 4"), "{e}");
    }

    #[test]
    fn invalid_values_name_the_field() {
        let text = NITINOL.replace("radius = 1e-3", "radius = -1e-3");
        let e = Scenario::parse(&text, "x").unwrap_err().to_string();
        assert!(e.contains("radius") && e.contains("-0.001"), "{e}");
        let text = NITINOL.replace(
            "poisson_ratio = 0.3",
            "poisson_ratio = 0.3, shear_modulus = 1e9",
        );
        assert!(Scenario::parse(&text, "x").is_err());
        let text = NITINOL.replace(
            r#"section = { shape = "solid", radius = 1e-3 }"#,
            r#"section = { shape = "tube", inner_radius = 2e-3, outer_radius = 1e-3 }"#,
        );
        let e = Scenario::parse(&text, "x").unwrap_err().to_string();
        assert!(e.contains("inner_radius"), "{e}");
    }
}
