//! The configuration choice of the commands that run many episodes (`--preset`, `--config`,
//! `--reference`, `--sensor`, `--gravity`): checked once before any episode starts, and handed to each episode as its
//! own command-line options. `Settings` is the runtime's (an episode's own), so both
//! spell each option once.

use inhand_launcher::bad_input::BadInput;
use inhand_launcher::launcher::LaunchError;
pub use inhand_runtime::Settings;
use std::path::Path;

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
