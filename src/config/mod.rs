//! Parameters of a crackle run, with their units and defaults, and the one place where they
//! are resolved and validated.
//!
//! Settings resolve as **command line > config file > preset > defaults**: a preset is a full
//! [`Config`]; a TOML config file is laid over it key by key (unknown keys are rejected); the
//! command line's `--seed` and `--threads` are laid over that. [`Config::validate`] then checks
//! every value once, so the physics modules can trust what they are handed.
//!
//! Lengths of the sample are given in units of the smallest radius `R_min` (as in the paper);
//! `sample.r_min_m` turns them into metres, and everything crackle writes is SI.

use serde::{Deserialize, Serialize};

pub use crate::bonds::beam::{BendingAngle, BreakingScope};
pub use crate::contacts::{BrokenContact, TangentialLaw};
use crate::error::ConfigError;

pub mod params;
mod sections;

pub use sections::{
    BondsConfig, BurstConfig, CompressionConfig, MaterialConfig, SampleConfig, SedimentationConfig,
};

/// The named starting points for a configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// A cylinder of the paper's aspect ratio and grain sizes, half its diameter and height
    /// (≈ 2 500 particles): the default, so that a full run stays short.
    Small,
    /// The paper's cylinder: `D0 = 438.57 R_min`, `H0 = 1008.71 R_min` (≈ 20 000 particles).
    Paper,
    /// The paper's grains in a cylinder scaled up ×3.684 (≈ 10⁶ particles), for the
    /// sedimentation benchmark.
    Million,
}

impl Preset {
    /// The full configuration this preset stands for.
    pub fn config(self) -> Config {
        let mut c = Config::default();
        match self {
            Preset::Small => {}
            Preset::Paper => {
                c.sample.diameter_rmin = PAPER_DIAMETER_RMIN;
                c.sample.height_rmin = PAPER_HEIGHT_RMIN;
            }
            Preset::Million => {
                // (10⁶ / 20 000)^(1/3) = 3.684: same aspect ratio, fifty times the volume.
                c.sample.diameter_rmin = PAPER_DIAMETER_RMIN * 3.684;
                c.sample.height_rmin = PAPER_HEIGHT_RMIN * 3.684;
            }
        }
        c.preset = self;
        c
    }

    /// The preset's name as written on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Small => "small",
            Preset::Paper => "paper",
            Preset::Million => "million",
        }
    }
}

/// The largest seed: 2⁶³ − 1, the largest integer TOML can hold, so that every run's
/// `config.toml` reads back.
pub const MAX_SEED: u64 = i64::MAX as u64;

/// Cylinder diameter of the paper's samples, in units of `R_min`.
pub const PAPER_DIAMETER_RMIN: f64 = 438.57;
/// Cylinder height of the paper's samples, in units of `R_min`.
pub const PAPER_HEIGHT_RMIN: f64 = 1008.71;
/// Cylinder diameter of the `small` preset (the default): half the paper's, the same aspect
/// ratio and grain sizes, an eighth of the volume (≈ 2 500 grains).
pub const SMALL_DIAMETER_RMIN: f64 = PAPER_DIAMETER_RMIN / 2.0;
/// Cylinder height of the `small` preset.
pub const SMALL_HEIGHT_RMIN: f64 = PAPER_HEIGHT_RMIN / 2.0;

/// Every parameter of a run. Field docs give meaning, unit and default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// The preset this configuration started from (informative; set by resolution).
    pub preset: Preset,
    /// Seed of every random stream of the run. Default 1.
    pub seed: u64,
    /// Worker threads; 0 means one per core. Default 0. Results do not depend on it.
    pub threads: usize,
    /// Grain sizes and container.
    pub sample: SampleConfig,
    /// Numerics of the sequential sedimentation that builds the sample.
    pub sedimentation: SedimentationConfig,
    /// Material constants of grains and cement (used from the bonding stage on).
    pub material: MaterialConfig,
    /// Which Delaunay edges become beams, and when a beam breaks.
    pub bonds: BondsConfig,
    /// The strain-controlled compression experiment.
    pub compression: CompressionConfig,
    /// Grouping of beam breaks into bursts.
    pub bursts: BurstConfig,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            preset: Preset::Small,
            seed: 1,
            threads: 0,
            sample: SampleConfig::default(),
            sedimentation: SedimentationConfig::default(),
            material: MaterialConfig::default(),
            bonds: BondsConfig::default(),
            compression: CompressionConfig::default(),
            bursts: BurstConfig::default(),
        }
    }
}

/// What the command line may lay over the preset and the config file.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--preset`: when absent, the config file's `preset` key, else `small`.
    pub preset: Option<Preset>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--threads`.
    pub threads: Option<usize>,
}

impl Config {
    /// Resolves a configuration: command line > config file (TOML text, if any) > preset >
    /// defaults, then validates it. `source` names the file in error messages.
    pub fn resolve(file: Option<(&str, &str)>, cli: &Overrides) -> Result<Config, ConfigError> {
        let table: toml::Table = match file {
            Some((source, text)) => {
                text.parse()
                    .map_err(|e: toml::de::Error| ConfigError::Parse {
                        file: source.to_string(),
                        message: parse_message(&e, text),
                    })?
            }
            None => toml::Table::new(),
        };
        let file_preset = match table.get("preset") {
            Some(v) => Some(v.clone().try_into::<Preset>().map_err(|_| {
                ConfigError::Invalid {
                    param: "preset".into(),
                    value: v.to_string(),
                    allowed: params::param("preset")
                        .expect("preset is a parameter")
                        .allowed_text(),
                }
            })?),
            None => None,
        };
        let preset = cli.preset.or(file_preset).unwrap_or(Preset::Small);
        let source = file.map(|f| f.0).unwrap_or("defaults");
        let (mut config, given) = preset.config().laid_over(source, table)?;
        if let Some(seed) = cli.seed {
            config.seed = seed;
        }
        if let Some(threads) = cli.threads {
            config.threads = threads;
        }
        // A value out of range that the file gave: say which file.
        config
            .validate()
            .map_err(|e| in_file(e, file.map(|_| (source, &given))))?;
        Ok(config)
    }

    /// This configuration with the keys of `table` laid over it, not yet validated, and the
    /// keys given (for naming the file of a value out of range): unknown keys and wrong types
    /// rejected, naming `source`; the preset stays this one's.
    fn laid_over(
        &self,
        source: &str,
        table: toml::Table,
    ) -> Result<(Config, toml::Table), ConfigError> {
        let mut merged = match toml::Value::try_from(self) {
            Ok(toml::Value::Table(t)) => t,
            _ => unreachable!("a Config serialises to a TOML table"),
        };
        check_keys(source, "", &merged, &table)?;
        let given = table.clone();
        merge(&mut merged, table);
        let mut config: Config =
            toml::Value::Table(merged)
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Parse {
                    file: source.to_string(),
                    message: one_line(e.message()),
                })?;
        config.preset = self.preset;
        Ok((config, given))
    }

    /// This configuration with the keys of `table` laid over it (unknown keys and wrong types
    /// rejected, naming `source`), validated. The preset stays this one's: a `preset` key in
    /// `table` must name it.
    pub fn with_table(&self, source: &str, table: toml::Table) -> Result<Config, ConfigError> {
        if let Some(v) = table.get("preset")
            && v.as_str() != Some(self.preset.name())
        {
            return Err(ConfigError::Invalid {
                param: "preset".into(),
                value: v.to_string(),
                allowed: format!(
                    "\"{}\" (the preset of the settings laid over)",
                    self.preset.name()
                ),
            });
        }
        let (config, given) = self.laid_over(source, table)?;
        config
            .validate()
            .map_err(|e| in_file(e, Some((source, &given))))?;
        Ok(config)
    }

    /// This configuration (e.g. a run's own `config.toml`) with a TOML file's text and the
    /// command line's seed and threads laid over it, validated.
    pub fn overlay(
        &self,
        file: Option<(&str, &str)>,
        cli: &Overrides,
    ) -> Result<Config, ConfigError> {
        let mut config = match file {
            Some((source, text)) => {
                let table: toml::Table =
                    text.parse()
                        .map_err(|e: toml::de::Error| ConfigError::Parse {
                            file: source.to_string(),
                            message: parse_message(&e, text),
                        })?;
                self.with_table(source, table)?
            }
            None => self.clone(),
        };
        if let Some(seed) = cli.seed {
            config.seed = seed;
        }
        if let Some(threads) = cli.threads {
            config.threads = threads;
        }
        config.validate()?;
        Ok(config)
    }

    /// This configuration with one parameter, named by its dotted key (`bonds.breaking`), set
    /// to `value`: TOML text (`0.5`, `true`, `"elongated"`), or a bare word taken as a string
    /// (`elongated`).
    pub fn with_value(&self, key: &str, value: &str) -> Result<Config, ConfigError> {
        let parsed: toml::Value = match format!("v = {value}").parse::<toml::Table>() {
            Ok(mut t) => t.remove("v").expect("the key just written"),
            Err(_) => toml::Value::String(value.to_string()),
        };
        let mut table = toml::Table::new();
        let parts: Vec<&str> = key.split('.').collect();
        let mut slot = &mut table;
        for part in &parts[..parts.len() - 1] {
            slot = slot
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .expect("a table just inserted");
        }
        slot.insert(parts[parts.len() - 1].to_string(), parsed);
        self.with_table(&format!("--set {key}={value}"), table)
    }

    /// Checks every value against its allowed values ([`params::PARAMS`]); the error names
    /// the parameter.
    pub fn validate(&self) -> Result<(), ConfigError> {
        // First: a larger seed has no TOML form, and the table reads the TOML form.
        if self.seed > MAX_SEED {
            return Err(ConfigError::Invalid {
                param: "seed".into(),
                value: self.seed.to_string(),
                allowed: params::param("seed")
                    .expect("seed is a parameter")
                    .allowed_text(),
            });
        }
        let table = toml::Table::try_from(self).expect("a Config serialises to TOML");
        params::check(&table)?;
        // Scales that keep a run finite: at most 10⁹ steps to max_strain (strain bins of at
        // least 1e-6 keep their number below 10⁶ within max_strain ≤ 0.5).
        let c = &self.compression;
        if c.max_strain / c.strain_per_step > MAX_STEPS {
            return Err(ConfigError::Invalid {
                param: "compression.strain_per_step".into(),
                value: shown(c.strain_per_step),
                allowed: format!(
                    "≥ compression.max_strain / 1e9 = {:e} (at most 10⁹ steps to max_strain)",
                    c.max_strain / MAX_STEPS
                ),
            });
        }
        let b = &self.bonds;
        if b.compression_strengthening > 0.0 && b.breaking != BreakingScope::BendingAlways {
            return Err(ConfigError::Invalid {
                param: "bonds.compression_strengthening".into(),
                value: shown(b.compression_strengthening),
                allowed: "0 unless bonds.breaking = \"bending_always\" (it raises the bending \
                          threshold of compressed beams, which only that scope lets break by \
                          bending alone)"
                    .into(),
            });
        }
        if c.top_layer_slides && c.frictionless_platens {
            return Err(ConfigError::Invalid {
                param: "compression.frictionless_platens".into(),
                value: "true".into(),
                allowed: "false while compression.top_layer_slides is true (the top layer \
                          slides either as one rigid body or grain by grain)"
                    .into(),
            });
        }
        if c.platen_friction > 0.0 && !c.frictionless_platens {
            return Err(ConfigError::Invalid {
                param: "compression.platen_friction".into(),
                value: shown(c.platen_friction),
                allowed: "0 unless compression.frictionless_platens is true (the friction of \
                          the platens on which the layer grains slide)"
                    .into(),
            });
        }
        if c.platen_grains_turn && (!c.frictionless_platens || c.platen_friction > 0.0) {
            return Err(ConfigError::Invalid {
                param: "compression.platen_grains_turn".into(),
                value: "true".into(),
                allowed: "false unless compression.frictionless_platens is true and \
                          compression.platen_friction is 0 (only a frictionless platen leaves \
                          its grains free to turn)"
                    .into(),
            });
        }
        if c.top_layer_tilts && c.frictionless_platens {
            return Err(ConfigError::Invalid {
                param: "compression.top_layer_tilts".into(),
                value: "true".into(),
                allowed: "false while compression.frictionless_platens is true (the top layer \
                          turns as one rigid body, or its grains slide one by one)"
                    .into(),
            });
        }
        Ok(())
    }

    /// Every parameter as a table, one line each: the dotted key, this configuration's value,
    /// the unit and the allowed values (`crackle config --params`).
    pub fn parameter_table(&self) -> String {
        let table = toml::Table::try_from(self).expect("a Config serialises to TOML");
        let rows: Vec<[String; 4]> = params::PARAMS
            .iter()
            .map(|p| {
                let value = params::lookup(&table, p.key)
                    .map(|v| match v {
                        toml::Value::String(s) => s.clone(),
                        v => v.to_string(),
                    })
                    .unwrap_or_default();
                [
                    p.key.to_string(),
                    value,
                    p.unit.to_string(),
                    p.allowed_text(),
                ]
            })
            .collect();
        let width = |i: usize| rows.iter().map(|r| r[i].chars().count()).max().unwrap_or(0);
        let (w0, w1, w2) = (width(0), width(1), width(2));
        let mut out = format!("{:w0$}  {:w1$}  {:w2$}  allowed\n", "key", "value", "unit");
        for [k, v, u, a] in rows {
            out += &format!("{k:w0$}  {v:w1$}  {u:w2$}  {a}\n");
        }
        out
    }

    /// The configuration as TOML text (what `--config` accepts).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("a Config serialises to TOML")
    }
}

/// The most steps a run may take to `compression.max_strain`.
const MAX_STEPS: f64 = 1e9;

/// Rejects keys of `file` that the configuration does not have, and values whose type differs
/// from the parameter's, naming the full key (`sample.sigma_r`).
fn check_keys(
    source: &str,
    prefix: &str,
    reference: &toml::Table,
    file: &toml::Table,
) -> Result<(), ConfigError> {
    for (key, value) in file {
        let path = format!("{prefix}{key}");
        let Some(expected) = reference.get(key) else {
            let known: Vec<&str> = reference.keys().map(|k| k.as_str()).collect();
            return Err(ConfigError::UnknownKey {
                file: source.to_string(),
                key: path,
                known: known.join(", "),
            });
        };
        match (expected, value) {
            (toml::Value::Table(r), toml::Value::Table(f)) => {
                check_keys(source, &format!("{path}."), r, f)?
            }
            (toml::Value::Float(_), toml::Value::Integer(_)) => {}
            // Every integer parameter is a count, a seed or a number of steps.
            (toml::Value::Integer(_), toml::Value::Integer(v)) if *v < 0 => {
                return Err(ConfigError::WrongType {
                    file: source.to_string(),
                    key: path,
                    expected: "an integer ≥ 0".into(),
                    found: v.to_string(),
                });
            }
            (e, v) if e.type_str() == v.type_str() => {}
            (e, v) => {
                let t = e.type_str();
                let article = if t.starts_with(['a', 'e', 'i', 'o', 'u']) {
                    "an"
                } else {
                    "a"
                };
                return Err(ConfigError::WrongType {
                    file: source.to_string(),
                    key: path,
                    expected: format!("{article} {t}"),
                    found: v.to_string(),
                });
            }
        }
    }
    Ok(())
}

/// Lays `over` onto `base`, key by key, descending into tables.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(key, v);
            }
        }
    }
}

/// A value as an error message shows it: plain when short, in exponent form when huge or tiny
/// (never a 300-digit echo of `1e300`).
fn shown(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A TOML parse error of `text` as one line naming the line and what is there (the parser's
/// message alone, e.g. "duplicate key", names neither).
fn parse_message(e: &toml::de::Error, text: &str) -> String {
    let Some(span) = e.span().filter(|s| s.start <= text.len()) else {
        return one_line(e.message());
    };
    let line = text[..span.start].matches('\n').count() + 1;
    let what: String = text
        .get(span.clone())
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .chars()
        .take(60)
        .collect();
    if what.is_empty() {
        format!("line {line}: {}", one_line(e.message()))
    } else {
        format!("line {line}: {} (`{what}`)", one_line(e.message()))
    }
}

/// `e`, naming the file `source` when the parameter out of range was set in it (`given`).
fn in_file(e: ConfigError, file: Option<(&str, &toml::Table)>) -> ConfigError {
    match (e, file) {
        (
            ConfigError::Invalid {
                param,
                value,
                allowed,
            },
            Some((source, given)),
        ) if sets(given, &param) => ConfigError::InvalidIn {
            file: source.to_string(),
            param,
            value,
            allowed,
        },
        (e, _) => e,
    }
}

/// Whether the dotted `key` (`material.friction`) is set in `table`.
fn sets(table: &toml::Table, key: &str) -> bool {
    match key.split_once('.') {
        Some((head, rest)) => table
            .get(head)
            .and_then(|v| v.as_table())
            .is_some_and(|t| sets(t, rest)),
        None => table.contains_key(key),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cli_beats_file_beats_preset() {
        let file = "preset = \"paper\"\nseed = 7\n[sample]\nsigma_r = 0.75\n";
        let cli = Overrides {
            preset: None,
            seed: Some(9),
            threads: None,
        };
        let c = Config::resolve(Some(("f.toml", file)), &cli).unwrap();
        assert_eq!(c.preset, Preset::Paper);
        assert_eq!(c.seed, 9);
        assert_eq!(c.sample.sigma_r, 0.75);
        assert_eq!(c.sample.diameter_rmin, PAPER_DIAMETER_RMIN);
        let cli = Overrides {
            preset: Some(Preset::Small),
            ..Default::default()
        };
        let c = Config::resolve(Some(("f.toml", file)), &cli).unwrap();
        assert_eq!(c.sample.diameter_rmin, PAPER_DIAMETER_RMIN / 2.0);
        assert_eq!(c.seed, 7);
    }

    #[test]
    fn every_preset_round_trips_through_toml() {
        for p in [Preset::Small, Preset::Paper, Preset::Million] {
            let c = p.config();
            c.validate().unwrap();
            let back = Config::resolve(Some(("x", &c.to_toml())), &Overrides::default()).unwrap();
            assert_eq!(back, c);
        }
    }
}
