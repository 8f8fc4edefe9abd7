//! Gravity's direction relative to the hand (`--gravity`): part of the scenario, which both
//! simulators set up; the controller is never told it.
//!
//! The world is centred on the grasp: z is the object's axis (the fingers' row), y the grasp
//! axis from the thumb to the fingers (so the contact normals run along y), x = y × z. The
//! grasp axis is tilted 60° from the palm's normal, so "palm down" puts half of g along the
//! contact normals and the rest across the object's axis; `thumb-down` and `thumb-up` put all
//! of it along the normals.

use crate::hand::palm_in_world;
use nalgebra::Vector3;
use std::fmt;
use std::str::FromStr;

/// Standard gravity.
pub const G_M_S2: f64 = 9.81;
/// The largest acceleration a `--gravity` vector may have (3 g).
pub const MAX_GRAVITY_M_S2: f64 = 3.0 * G_M_S2;

/// Where gravity points.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Gravity {
    /// Along the object's axis (world −z): tangential to every contact; the paper's set-up.
    #[default]
    Axis,
    /// The palm faces down (gravity along its outward normal): the object hangs below it.
    PalmDown,
    /// The palm faces up: the object rests towards it.
    PalmUp,
    /// Along the contact normals (world −y), the thumb below: it carries the weight.
    ThumbDown,
    /// Along the contact normals (world +y), the fingers below: they carry the weight.
    ThumbUp,
    /// Across the object's axis and tangential to every contact (world +x).
    Sideways,
    /// Any acceleration, world frame, m/s².
    Vector([f64; 3]),
}

/// The named directions, as spelled on the command line.
pub const GRAVITY_NAMES: [(&str, Gravity); 6] = [
    ("axis", Gravity::Axis),
    ("palm-down", Gravity::PalmDown),
    ("palm-up", Gravity::PalmUp),
    ("thumb-down", Gravity::ThumbDown),
    ("thumb-up", Gravity::ThumbUp),
    ("sideways", Gravity::Sideways),
];

impl Gravity {
    /// The acceleration in the world frame, m/s².
    pub fn world_m_s2(self) -> [f64; 3] {
        // The palm's outward normal (towards the object: the grasp centre lies at palm −y).
        let palm_normal = palm_in_world().rotation * -Vector3::y();
        let g = match self {
            Gravity::Axis => -Vector3::z(),
            Gravity::PalmDown => palm_normal,
            Gravity::PalmUp => -palm_normal,
            Gravity::ThumbDown => -Vector3::y(),
            Gravity::ThumbUp => Vector3::y(),
            Gravity::Sideways => Vector3::x(),
            Gravity::Vector(v) => return v,
        };
        (g * G_M_S2).into()
    }
}

impl fmt::Display for Gravity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Gravity::Vector([x, y, z]) => write!(f, "{x},{y},{z}"),
            named => {
                let name = GRAVITY_NAMES.iter().find(|(_, g)| g == named).map_or("?", |(n, _)| n);
                f.write_str(name)
            }
        }
    }
}

impl FromStr for Gravity {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        if let Some((_, g)) = GRAVITY_NAMES.iter().find(|(n, _)| *n == text) {
            return Ok(*g);
        }
        let names: Vec<&str> = GRAVITY_NAMES.iter().map(|(n, _)| *n).collect();
        let bad = || format!("{text:?} is not one of {} or a vector X,Y,Z in m/s²", names.join(", "));
        let parts: Vec<f64> =
            text.split(',').map(|p| p.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| bad())?;
        let v: [f64; 3] = parts.try_into().map_err(|_| bad())?;
        let norm = Vector3::from(v).norm();
        if !(norm.is_finite() && norm <= MAX_GRAVITY_M_S2) {
            return Err(format!("{text:?}: a gravity vector must be finite and at most {MAX_GRAVITY_M_S2} m/s² long"));
        }
        Ok(Gravity::Vector(v))
    }
}

/// Stored as spelled on the command line (a name, or `X,Y,Z`: Rust prints each number so that it
/// parses back to the same bits).
impl serde::Serialize for Gravity {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Gravity {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = <std::borrow::Cow<'de, str>>::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_vectors_read_back_as_written() {
        for (name, g) in GRAVITY_NAMES {
            assert_eq!(g.to_string(), name);
            assert_eq!(name.parse::<Gravity>(), Ok(g));
        }
        let v: Gravity = "0,-9.81,0.5".parse().expect("a vector");
        assert_eq!(v, Gravity::Vector([0.0, -9.81, 0.5]));
        assert_eq!(v.to_string().parse::<Gravity>(), Ok(v));
        assert!("down".parse::<Gravity>().unwrap_err().contains("palm-down"));
        assert!("0,0,-100".parse::<Gravity>().unwrap_err().contains("at most"));
        assert!("0,0".parse::<Gravity>().is_err() && "0,nan,0".parse::<Gravity>().is_err());
    }

    #[test]
    fn each_named_direction_has_g_and_the_documented_relation_to_the_contacts() {
        let along_normals = |g: Gravity| g.world_m_s2()[1] / G_M_S2;
        for (_, g) in GRAVITY_NAMES {
            assert!((Vector3::from(g.world_m_s2()).norm() - G_M_S2).abs() < 1e-12);
        }
        assert_eq!(Gravity::Axis.world_m_s2(), [0.0, 0.0, -G_M_S2]);
        assert_eq!(along_normals(Gravity::ThumbDown), -1.0);
        assert_eq!(along_normals(Gravity::Sideways), 0.0);
        // The grasp axis is 60° from the palm normal: half of g along the contact normals,
        // none along the object's axis.
        assert!((along_normals(Gravity::PalmDown).abs() - 0.5).abs() < 1e-12);
        assert!(Gravity::PalmDown.world_m_s2()[2].abs() < 1e-12);
        assert_eq!(Gravity::PalmUp.world_m_s2().map(|a| -a), Gravity::PalmDown.world_m_s2());
    }
}
