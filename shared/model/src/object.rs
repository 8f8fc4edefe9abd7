//! Object descriptions: the three presets (sphere r 2.5 cm, cylinder r 1.4 cm × 9 cm, box
//! 6 × 4 × 21 cm) and object files (sphere, cylinder, box or capsule, SI units).
//!
//! Only simulators read these. The controller never sees an [`ObjectSpec`].

use serde::{Deserialize, Serialize};
use std::path::Path;

/// An object's shape, with its dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Shape {
    Sphere {
        radius_m: f64,
    },
    /// Axis along the object's z.
    Cylinder {
        radius_m: f64,
        height_m: f64,
    },
    /// Full extents along the object's x, y, z.
    Box {
        size_m: [f64; 3],
    },
    /// Axis along the object's z; `height_m` is the length of the cylindrical part.
    Capsule {
        radius_m: f64,
        height_m: f64,
    },
}

/// A rigid object to be manipulated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectSpec {
    /// Preset name or the file it came from.
    pub name: String,
    pub shape: Shape,
    pub mass_kg: f64,
    /// Coulomb friction coefficient.
    pub friction: f64,
}

/// Errors describing an object.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ObjectError {
    #[error("unknown object {0:?} (presets: sphere, cylinder, box; or a FILE.toml)")]
    UnknownPreset(String),
    #[error("object file {file}: {message}")]
    Invalid { file: String, message: String },
}

/// The keys of an object file, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    shape: String,
    radius_m: Option<f64>,
    height_m: Option<f64>,
    size_m: Option<Vec<f64>>,
    mass_kg: f64,
    friction: f64,
}

/// Default mass of the presets: light, as the paper assumes.
pub const PRESET_MASS_KG: f64 = 0.03;
/// Default friction of the presets.
pub const PRESET_FRICTION: f64 = 1.0;

impl ObjectSpec {
    /// `sphere`, `cylinder` or `box` (the paper's sizes), or a path ending in `.toml`.
    pub fn resolve(name_or_file: &str) -> Result<Self, ObjectError> {
        let preset = |shape| {
            Ok(Self { name: name_or_file.to_string(), shape, mass_kg: PRESET_MASS_KG, friction: PRESET_FRICTION })
        };
        match name_or_file {
            "sphere" => preset(Shape::Sphere { radius_m: 0.025 }),
            "cylinder" => preset(Shape::Cylinder { radius_m: 0.014, height_m: 0.09 }),
            "box" => preset(Shape::Box { size_m: [0.06, 0.04, 0.21] }),
            file if file.ends_with(".toml") => Self::from_toml_file(Path::new(file)),
            other => Err(ObjectError::UnknownPreset(other.to_string())),
        }
    }

    /// The object file that reads back as this object (under another name: the file's).
    pub fn to_toml(&self) -> String {
        let shape = toml::to_string(&self.shape).expect("a shape serialises");
        format!("{shape}mass_kg = {}\nfriction = {}\n", self.mass_kg, self.friction)
    }

    pub fn from_toml_file(path: &Path) -> Result<Self, ObjectError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ObjectError::Invalid { file: file.clone(), message: e.to_string() })?;
        Self::from_toml_str(&text, &file)
    }

    /// Parses and validates an object file; `file` names it in errors.
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ObjectError> {
        let invalid = |message: String| ObjectError::Invalid { file: file.to_string(), message };
        let raw: ObjectFile = toml::from_str(text).map_err(|e| {
            let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
            // Name the line (and so the key) the parser stopped at.
            match e.span() {
                Some(span) => {
                    let start = span.start.min(text.len());
                    let number = text[..start].matches('\n').count() + 1;
                    let line = text.lines().nth(number - 1).unwrap_or("").trim();
                    invalid(format!("line {number} ({line}): {message}"))
                }
                None => invalid(message),
            }
        })?;
        let need =
            |key: &str, value: Option<f64>| value.ok_or_else(|| invalid(format!("shape {:?} needs {key}", raw.shape)));
        let forbid = |key: &str, present: bool| {
            if present { Err(invalid(format!("shape {:?} takes no {key}", raw.shape))) } else { Ok(()) }
        };
        let shape = match raw.shape.as_str() {
            "sphere" => {
                forbid("height_m", raw.height_m.is_some())?;
                forbid("size_m", raw.size_m.is_some())?;
                Shape::Sphere { radius_m: need("radius_m", raw.radius_m)? }
            }
            "cylinder" | "capsule" => {
                forbid("size_m", raw.size_m.is_some())?;
                let (radius_m, height_m) = (need("radius_m", raw.radius_m)?, need("height_m", raw.height_m)?);
                if raw.shape == "cylinder" {
                    Shape::Cylinder { radius_m, height_m }
                } else {
                    Shape::Capsule { radius_m, height_m }
                }
            }
            "box" => {
                forbid("radius_m", raw.radius_m.is_some())?;
                forbid("height_m", raw.height_m.is_some())?;
                let size = raw.size_m.clone().ok_or_else(|| invalid("shape \"box\" needs size_m".into()))?;
                let size_m: [f64; 3] =
                    size.try_into().map_err(|_| invalid("size_m needs exactly three extents [x, y, z]".into()))?;
                Shape::Box { size_m }
            }
            other => return Err(invalid(format!("shape {other:?} is not one of sphere, cylinder, box, capsule"))),
        };
        let spec = Self { name: file.to_string(), shape, mass_kg: raw.mass_kg, friction: raw.friction };
        spec.validate().map_err(invalid)?;
        Ok(spec)
    }

    /// Ranges the hand can physically hold; errors name the key.
    pub fn validate(&self) -> Result<(), String> {
        let check = |key: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(format!("{key} = {v} is out of range {lo} … {hi}"))
            }
        };
        check("mass_kg", self.mass_kg, 1e-3, 1.0)?;
        check("friction", self.friction, 0.0, 5.0)?;
        match self.shape {
            Shape::Sphere { radius_m } => check("radius_m", radius_m, 0.005, 0.06),
            Shape::Cylinder { radius_m, height_m } | Shape::Capsule { radius_m, height_m } => {
                check("radius_m", radius_m, 0.005, 0.06)?;
                check("height_m", height_m, 0.005, 0.4)
            }
            Shape::Box { size_m } => {
                for (axis, v) in ["x", "y", "z"].iter().zip(size_m) {
                    check(&format!("size_m[{axis}]"), v, 0.005, 0.4)?;
                }
                Ok(())
            }
        }
    }

    /// Half the object's thickness along the grasp axis (world y): how far apart the
    /// simulator opens the pre-grasp. Scenario knowledge, never given to the controller.
    pub fn half_width_y_m(&self) -> f64 {
        match self.shape {
            Shape::Sphere { radius_m } | Shape::Cylinder { radius_m, .. } | Shape::Capsule { radius_m, .. } => radius_m,
            Shape::Box { size_m } => size_m[1] / 2.0,
        }
    }
}

impl ObjectSpec {
    /// Half the object's length along its z axis (world z, the fingers' spread).
    pub fn half_length_z_m(&self) -> f64 {
        match self.shape {
            Shape::Sphere { radius_m } => radius_m,
            Shape::Cylinder { height_m, .. } => height_m / 2.0,
            // The straight part: fingertips on the caps would slide off their rounding.
            Shape::Capsule { height_m, .. } => height_m / 2.0,
            Shape::Box { size_m } => size_m[2] / 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    //! Presets resolve; object files are checked key by key with one-line errors.
    use super::*;

    #[test]
    fn presets_have_the_papers_sizes() {
        assert_eq!(ObjectSpec::resolve("sphere").unwrap().shape, Shape::Sphere { radius_m: 0.025 });
        assert_eq!(ObjectSpec::resolve("box").unwrap().half_width_y_m(), 0.02);
        assert!(matches!(ObjectSpec::resolve("teapot"), Err(ObjectError::UnknownPreset(_))));
    }

    #[test]
    fn the_design_example_file_parses() {
        let text = "shape = \"capsule\"\nradius_m = 0.012\nheight_m = 0.07\nmass_kg = 0.03\nfriction = 0.8\n";
        let spec = ObjectSpec::from_toml_str(text, "capsule.toml").unwrap();
        assert_eq!(spec.shape, Shape::Capsule { radius_m: 0.012, height_m: 0.07 });
    }

    fn error_of(text: &str) -> String {
        let e = ObjectSpec::from_toml_str(text, "obj.toml").unwrap_err().to_string();
        assert!(e.contains("obj.toml") && !e.contains('\n'), "{e}");
        e
    }

    #[test]
    fn bad_object_files_name_the_problem() {
        assert!(error_of("shape = \"cylinder\"\nradius_m = 0.01\nmass_kg = 0.03\nfriction = 1\n").contains("height_m"));
        assert!(error_of("shape = \"cone\"\nradius_m = 0.01\nmass_kg = 0.03\nfriction = 1\n").contains("cone"));
        assert!(error_of("shape = \"sphere\"\nradius_m = -0.01\nmass_kg = 0.03\nfriction = 1\n").contains("radius_m"));
        assert!(error_of("shape = \"box\"\nsize_m = [0.1, 0.1]\nmass_kg = 0.03\nfriction = 1\n").contains("three"));
        assert!(error_of("shape = \"sphere\"\nradius_m = 0.02\nmass_kg = 0.03\n").contains("friction"));
        assert!(
            error_of("shape = \"sphere\"\nradius_m = 0.02\ncolour = 1\nmass_kg = 0.03\nfriction = 1\n")
                .contains("colour")
        );
        assert!(
            error_of("shape = \"sphere\"\nradius_m = 0.02\nheight_m = 0.1\nmass_kg = 0.03\nfriction = 1\n")
                .contains("height_m")
        );
    }

    #[test]
    fn every_field_has_its_range_checked() {
        // (field line to swap in, the key the error must name), one per rule.
        let base = "shape = \"cylinder\"\nradius_m = 0.014\nheight_m = 0.09\nmass_kg = 0.03\nfriction = 0.8\n";
        let cases = [
            ("radius_m = 0.014", "radius_m = 0.001", "radius_m"),
            ("radius_m = 0.014", "radius_m = 0.5", "radius_m"),
            ("height_m = 0.09", "height_m = 0.0", "height_m"),
            ("height_m = 0.09", "height_m = 2.0", "height_m"),
            ("mass_kg = 0.03", "mass_kg = 0.0", "mass_kg"),
            ("mass_kg = 0.03", "mass_kg = 5.0", "mass_kg"),
            ("mass_kg = 0.03", "mass_kg = nan", "mass_kg"),
            ("friction = 0.8", "friction = -0.1", "friction"),
            ("friction = 0.8", "friction = inf", "friction"),
            ("friction = 0.8", "friction = \"high\"", "friction"),
        ];
        for (from, to, key) in cases {
            let text = base.replace(from, to);
            assert!(error_of(&text).contains(key), "{to}: {}", error_of(&text));
        }
        let boxed = "shape = \"box\"\nsize_m = [0.06, 0.04, 0.21]\nmass_kg = 0.03\nfriction = 0.8\n";
        for (axis, size) in [("x", "[0.001, 0.04, 0.21]"), ("y", "[0.06, 0.9, 0.21]"), ("z", "[0.06, 0.04, -1.0]")] {
            let text = boxed.replace("[0.06, 0.04, 0.21]", size);
            assert!(error_of(&text).contains(&format!("size_m[{axis}]")), "{size}");
        }
    }
}
