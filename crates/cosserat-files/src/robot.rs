//! Concentric-tube robot files (TOML): a list of `[[tube]]` tables, innermost first. Unknown
//! keys are errors. The format is documented in the README.

use crate::FileError;
use cosserat::ctr::{CtrRobot, Tube};
use serde::Deserialize;
use std::path::Path;

type Result<T> = std::result::Result<T, FileError>;

/// A parsed robot file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    #[expect(
        dead_code,
        reason = "a documentation-only key, accepted so files can carry it"
    )]
    description: Option<String>,
    tube: Vec<TubeSpec>,
}

/// `[[tube]]`
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TubeSpec {
    inner_diameter: f64,
    outer_diameter: f64,
    straight_length: f64,
    curved_length: f64,
    curvature: f64,
    youngs_modulus: f64,
    shear_modulus: f64,
}

/// A validated robot with its name.
#[derive(Clone, Debug)]
pub struct RobotScenario {
    /// Name (the file's `name`, else its stem).
    pub name: String,
    /// The validated robot.
    pub robot: CtrRobot,
}

impl RobotScenario {
    /// Reads and validates a robot file.
    pub fn load(path: &Path) -> Result<Self> {
        crate::load("robot", path, Self::parse)
    }

    /// Parses and validates robot text.
    pub fn parse(text: &str, default_name: &str) -> Result<Self> {
        let file: RobotFile = crate::from_toml(text)?;
        let tubes = file
            .tube
            .iter()
            .map(|t| Tube {
                inner_diameter: t.inner_diameter,
                outer_diameter: t.outer_diameter,
                straight_length: t.straight_length,
                curved_length: t.curved_length,
                curvature: t.curvature,
                youngs_modulus: t.youngs_modulus,
                shear_modulus: t.shear_modulus,
            })
            .collect();
        Ok(Self {
            name: file.name.unwrap_or_else(|| default_name.to_string()),
            robot: CtrRobot::new(tubes)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE1: &str = include_str!("../../../scenarios/ctr-table1.toml");

    #[test]
    fn the_table1_file_is_the_table1_robot() {
        let r = RobotScenario::parse(TABLE1, "x").unwrap();
        assert_eq!(r.name, "ctr-table1");
        assert_eq!(r.robot, CtrRobot::table1());
    }

    #[test]
    fn bad_files_name_the_problem() {
        let e = RobotScenario::parse(&TABLE1.replace("curvature = 20.0", "curvatur = 20.0"), "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("curvatur"), "{e}");
        let e = RobotScenario::parse(
            &TABLE1.replace("outer_diameter = 1.00e-3", "outer_diameter = 0.4e-3"),
            "x",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("diameter"), "{e}");
        assert!(RobotScenario::parse("name = \"empty\"\ntube = []\n", "x").is_err());
    }
}
