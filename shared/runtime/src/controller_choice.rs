//! `--controller`: who answers a run's sensed states. inhand's controller process, a user's
//! Python class run as the controller process by the bridge's Python, or a program that joins
//! the run itself (the Gymnasium environment): the protocol is the same for all three.

use std::fmt;
use std::str::FromStr;

/// What `--controller` values of a Python class begin with.
pub const PYTHON_PREFIX: &str = "python:";

/// Who takes the controller's place in a run.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum ControllerChoice {
    /// `inhand`: the `inhand-controller` process (the paper's planners and inhand's own).
    #[default]
    Inhand,
    /// `python:MODULE:CLASS`: a class of a module on the Python path, or of a `.py` file.
    Python { module: String, class: String },
    /// `external`: the launcher starts no controller; a program joins the run under its id.
    External,
}

/// A `--controller` value that names no controller.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "--controller {0:?}: must be inhand, external or python:MODULE:CLASS (MODULE a module on the path or a .py file, CLASS a class in it)"
)]
pub struct ControllerChoiceError(pub String);

impl ControllerChoice {
    /// The controller's process, as messages name it.
    pub fn process_name(&self) -> String {
        match self {
            ControllerChoice::Inhand => "inhand-controller".into(),
            ControllerChoice::Python { module, class } => format!("python controller {module}:{class}"),
            ControllerChoice::External => "the external controller".into(),
        }
    }

    /// Whether the controller is a Python process (whose events are iceoryx2's sockets).
    pub fn is_python(&self) -> bool {
        !matches!(self, ControllerChoice::Inhand)
    }
}

impl FromStr for ControllerChoice {
    type Err = ControllerChoiceError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || ControllerChoiceError(text.to_string());
        match text {
            "inhand" => return Ok(ControllerChoice::Inhand),
            "external" => return Ok(ControllerChoice::External),
            _ => {}
        }
        let spec = text.strip_prefix(PYTHON_PREFIX).ok_or_else(bad)?;
        // The class follows the last colon: a file's path may hold colons of its own.
        let (module, class) = spec.rsplit_once(':').ok_or_else(bad)?;
        let identifier = |s: &str| {
            s.chars().next().is_some_and(|c| c.is_alphabetic() || c == '_')
                && s.chars().all(|c| c.is_alphanumeric() || c == '_')
        };
        if module.is_empty() || !identifier(class) {
            return Err(bad());
        }
        Ok(ControllerChoice::Python { module: module.into(), class: class.into() })
    }
}

impl fmt::Display for ControllerChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControllerChoice::Inhand => f.write_str("inhand"),
            ControllerChoice::Python { module, class } => write!(f, "{PYTHON_PREFIX}{module}:{class}"),
            ControllerChoice::External => f.write_str("external"),
        }
    }
}

impl TryFrom<String> for ControllerChoice {
    type Error = ControllerChoiceError;

    fn try_from(text: String) -> Result<Self, Self::Error> {
        text.parse()
    }
}

impl From<ControllerChoice> for String {
    fn from(choice: ControllerChoice) -> Self {
        choice.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spelling_reads_back_and_a_bad_one_is_named() {
        for text in ["inhand", "external", "python:hold:Hold", "python:examples/hold.py:Hold", "python:a.b:C_1"] {
            let choice: ControllerChoice = text.parse().expect(text);
            assert_eq!(choice.to_string(), text);
        }
        let choice: ControllerChoice = "python:dir/x.py:Hold".parse().unwrap();
        assert_eq!(choice, ControllerChoice::Python { module: "dir/x.py".into(), class: "Hold".into() });
        for bad in
            ["", "rust", "python:", "python:hold", "python::Hold", "python:hold:", "python:hold:1x", "python:m:a-b"]
        {
            let error = bad.parse::<ControllerChoice>().expect_err(bad);
            assert!(error.to_string().starts_with(&format!("--controller {bad:?}")), "{error}");
        }
    }
}
