//! The pipeline's one configuration: every tunable of every stage, in one TOML-shaped tree with
//! documented defaults (each stage documents its own on its `Default`). A scenario's override
//! sections and the command line's `--config FILE` / `--set KEY=VALUE` all act on this tree,
//! and unknown keys are errors that name the key.
//!
//! ```toml
//! [text]        # lipcore::text::TextConfig
//! [timing]      # lipcore::timing::TimingConfig
//! [generation]  # lipcore::generate::GenerationConfig
//! [simulation]  # sim::SimConfig
//! [library]     # lipcore::library::build::BuildConfig (`lipbench visemes build`)
//! ```

use std::path::Path;

use anyhow::{Context as _, bail};
use lipcore::generate::GenerationConfig;
use lipcore::library::build::BuildConfig;
use lipcore::text::TextConfig;
use lipcore::timing::TimingConfig;
use serde::{Deserialize, Serialize};
use sim::config::SimConfig;

/// Every stage's configuration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Text front end.
    pub text: TextConfig,
    /// Syllable timing.
    pub timing: TimingConfig,
    /// Trajectory generation (methods A–D).
    pub generation: GenerationConfig,
    /// The digital twin's integration and report settings (the robot itself is the model file).
    pub simulation: SimConfig,
    /// Building a viseme library from raw captures (`lipbench visemes build`).
    pub library: BuildConfig,
}

impl PipelineConfig {
    /// Reads a configuration from TOML text; missing keys keep their defaults. `source_name`
    /// is quoted in errors.
    pub fn from_toml(source_name: &str, text: &str) -> anyhow::Result<PipelineConfig> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| anyhow::anyhow!("{source_name}: {e}"))?;
        refuse_non_finite(source_name, "", &table)?;
        // Parsed again as the configuration itself, so errors keep their line and column.
        toml::from_str(text).map_err(|e| anyhow::anyhow!("{source_name}: {e}"))
    }

    /// Applies `overrides` (a TOML table shaped like this configuration) on top of `self`.
    /// `source_name` is quoted in errors.
    pub fn overlay(&self, source_name: &str, overrides: &toml::Table) -> anyhow::Result<Self> {
        refuse_non_finite(source_name, "", overrides)?;
        let mut tree = toml::Table::try_from(self).context("cannot serialise the configuration")?;
        merge(&mut tree, overrides);
        PipelineConfig::deserialize(toml::Value::Table(tree))
            .map_err(|e| anyhow::anyhow!("{source_name}: {e}"))
    }

    /// Applies one `KEY=VALUE` assignment, with `KEY` a dotted path (`generation.ema.alpha`)
    /// and `VALUE` a TOML value (a bare word that is not TOML is taken as a string, so
    /// `generation.method=C` works).
    pub fn set(&self, assignment: &str) -> anyhow::Result<Self> {
        let Some((key, value)) = assignment.split_once('=') else {
            bail!("--set `{assignment}`: expected KEY=VALUE, for example generation.ema.alpha=0.5");
        };
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() || key.split('.').any(str::is_empty) {
            bail!("--set `{assignment}`: `{key}` is not a dotted key");
        }
        if value.parse::<f64>().is_ok_and(|v| !v.is_finite()) {
            bail!("--set {key}: `{value}` is not a finite number; every setting is finite");
        }
        let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        let mut table = toml::Table::new();
        let mut parts: Vec<&str> = key.split('.').collect();
        let Some(last) = parts.pop() else {
            bail!("--set `{assignment}`: empty key");
        };
        let mut cursor = &mut table;
        for part in parts {
            cursor = cursor
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .context("unreachable: a fresh table")?;
        }
        cursor.insert(last.to_string(), parsed);
        self.overlay(&format!("--set {key}"), &table)
    }

    /// Reads `--config FILE` (if any), then applies each `--set` in order.
    pub fn from_args(config: Option<&Path>, sets: &[String]) -> anyhow::Result<PipelineConfig> {
        let mut out = match config {
            Some(path) => {
                let text = crate::io::read_text(path)?;
                PipelineConfig::from_toml(&path.display().to_string(), &text)?
            }
            None => PipelineConfig::default(),
        };
        for assignment in sets {
            out = out.set(assignment)?;
        }
        Ok(out)
    }
}

/// Refuses NaN and infinities anywhere in `table` (TOML spells them `nan` and `inf`): no
/// setting means anything with them, and downstream range checks would not all catch them.
fn refuse_non_finite(source_name: &str, prefix: &str, table: &toml::Table) -> anyhow::Result<()> {
    for (key, value) in table {
        let path = format!("{prefix}{key}");
        match value {
            toml::Value::Float(v) if !v.is_finite() => {
                bail!("{source_name}: `{path}` = {v}: not a finite number; every setting is finite")
            }
            toml::Value::Table(t) => refuse_non_finite(source_name, &format!("{path}."), t)?,
            toml::Value::Array(items) => {
                for item in items {
                    if let toml::Value::Float(v) = item
                        && !v.is_finite()
                    {
                        bail!("{source_name}: `{path}` holds {v}: not a finite number");
                    }
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Merges `overrides` into `base`, table by table; other values replace.
fn merge(base: &mut toml::Table, overrides: &toml::Table) {
    for (key, value) in overrides {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lipcore::generate::Method;

    #[test]
    fn set_overrides_one_field_and_keeps_the_rest() {
        let config = PipelineConfig::default()
            .set("generation.method=C")
            .unwrap()
            .set("timing.speaking_rate_syl_per_s = 5")
            .unwrap();
        assert_eq!(config.generation.method, Method::C);
        assert_eq!(config.timing.speaking_rate_syl_per_s, 5.0);
        assert_eq!(config.text, TextConfig::default());
        assert_eq!(
            config.generation.frame_rate_hz,
            GenerationConfig::default().frame_rate_hz
        );
    }

    #[test]
    fn unknown_keys_and_bad_values_are_errors_naming_the_key() {
        let err = PipelineConfig::default()
            .set("generation.nonsense=1")
            .unwrap_err()
            .to_string();
        assert!(err.contains("nonsense"), "{err}");
        let err = PipelineConfig::default()
            .set("generation.method=Q")
            .unwrap_err()
            .to_string();
        assert!(err.contains("`Q`"), "{err}");
        assert!(PipelineConfig::default().set("novalue").is_err());
        assert!(PipelineConfig::default().set("a..b=1").is_err());
        let err = PipelineConfig::from_toml("x.toml", "[timing]\nspeed = 3\n")
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("x.toml") && err.contains("speed"), "{err}");
    }

    #[test]
    fn the_default_configuration_round_trips_through_toml() {
        let text = toml::to_string(&PipelineConfig::default()).unwrap();
        assert_eq!(
            PipelineConfig::from_toml("defaults", &text).unwrap(),
            PipelineConfig::default()
        );
    }
}
