//! The configuration choice of the commands that run many episodes (`--preset`, `--config`,
//! `--reference`, `--sensor`, `--gravity`): checked once before any episode starts, and handed to each episode as its
//! own command-line options.

use inhand_launcher::bad_input::BadInput;
use inhand_launcher::launcher::LaunchError;
use inhand_model::config::{ConfigError, InhandConfig, Preset, Reference, SensorPreset};
use inhand_model::gravity::Gravity;
use inhand_runtime::EpisodeArgs;
use std::path::{Path, PathBuf};
use std::str::FromStr;

#[derive(Debug, Clone, Default, PartialEq, clap::Args)]
pub struct Settings {
    /// The configuration the file's keys override: `inhand` (this project's controller) or
    /// `paper` (what the paper specifies, with step references).
    #[arg(long, value_enum, default_value = "inhand")]
    pub preset: Preset,
    /// Controller gains and episode timing over the preset's (see `inhand config`).
    #[arg(long = "config")]
    pub file: Option<PathBuf>,
    /// Shape of the translate-y and rotate-y references (default: the command's or the
    /// configuration's).
    #[arg(long, value_enum)]
    pub reference: Option<Reference>,
    /// The tactile sensor the noise injector models (see `inhand run --sensor`).
    #[arg(long, value_enum)]
    pub sensor: Option<SensorPreset>,
    /// Where gravity points, relative to the hand (see `inhand run --gravity`).
    #[arg(long, default_value = "axis", value_parser = clap::builder::ValueParser::new(Gravity::from_str))]
    pub gravity: Gravity,
}

/// Writes a config file: `base`'s keys (if any), then each `(table, key, value)` over them,
/// under a comment line `note`.
pub fn write_config(
    base: Option<&Path>,
    keys: &[(&str, &str, toml::Value)],
    file: &Path,
    note: &str,
) -> Result<(), LaunchError> {
    let fail = |path: &Path, e: String| LaunchError::BadInput(BadInput::input(format!("{}", path.display()), e));
    let mut table = match base {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| fail(path, e.to_string()))?;
            text.parse::<toml::Table>().map_err(|e| fail(path, e.message().to_string()))?
        }
        None => toml::Table::new(),
    };
    for (section, key, value) in keys {
        let entry = table.entry(*section).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(keys) = entry else {
            return Err(LaunchError::rule(format!("[{section}] in the base config is not a table")));
        };
        keys.insert(key.to_string(), value.clone());
    }
    if let Some(dir) = file.parent() {
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e.to_string()))?;
    }
    std::fs::write(file, format!("# {note}\n{table}")).map_err(|e| fail(file, e.to_string()))
}

impl Settings {
    /// The configuration every episode will run with, or the file's error.
    pub fn resolve(&self) -> Result<InhandConfig, ConfigError> {
        InhandConfig::load_with(self.preset, self.sensor, self.file.as_deref(), self.reference)
    }

    /// These settings with `reference` where they name none (the sweeps' default: the step).
    pub fn or_reference(&self, reference: Reference) -> Self {
        Self { reference: Some(self.reference.unwrap_or(reference)), ..self.clone() }
    }

    /// One episode of these settings.
    pub fn episode(&self, object: &str, motion: &str, noise: (f64, f64), seed: u64) -> EpisodeArgs {
        EpisodeArgs {
            object: object.into(),
            motion: motion.into(),
            pos_noise: noise.0,
            force_noise: noise.1,
            seed,
            config: self.file.clone(),
            preset: self.preset,
            reference: self.reference,
            sensor: self.sensor,
            gravity: self.gravity,
        }
    }
}
