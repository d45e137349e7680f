//! The coordinator's view of the run's TOML file: the shared sections and `[coordinator]`, checked at start-up
//! with the field named (a radius or an ε out of range would otherwise fail every step, or make Δ NaN).

use crate::runlog::RunLogSection;
use convcao_process::RunFile;
use convcao_process::config::{Common, ConfigError, field_error};
use convcao_score::ContributionConfig;
use serde::Deserialize;

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct CoordinatorFile {
    #[serde(flatten)]
    pub common: Common,
    pub coordinator: ContributionConfig,
    pub runlog: RunLogSection,
}

/// The `[coordinator]` section's checks, with the field named.
pub fn validate_contribution(c: &ContributionConfig) -> Result<(), ConfigError> {
    c.check().map_err(|(field, reason)| field_error(&format!("coordinator.{field}"), reason))
}

impl RunFile for CoordinatorFile {
    fn common_mut(&mut self) -> &mut Common {
        &mut self.common
    }

    fn validate(&self) -> Result<(), ConfigError> {
        self.common.validate()?;
        validate_contribution(&self.coordinator)?;
        self.runlog.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_process::config::parse;

    #[test]
    fn bad_values_are_refused_with_the_field_named() {
        CoordinatorFile::default().validate().unwrap();
        for (text, field) in [
            ("[coordinator.score]\nmatch_radius_m = -1.0\n", "coordinator.score.match_radius_m"),
            (
                "[coordinator.delta]\nmode = \"norm_divided\"\nyaw_weight_m_per_rad = 20.0\nepsilon = 0.0\n",
                "coordinator.delta.epsilon",
            ),
            (
                "[coordinator.delta]\nmode = \"norm_divided\"\nyaw_weight_m_per_rad = nan\nepsilon = 0.05\n",
                "coordinator.delta.yaw_weight_m_per_rad",
            ),
        ] {
            let file: CoordinatorFile = parse(text).unwrap();
            let e = file.validate().unwrap_err().to_string();
            assert!(e.starts_with(field), "{text:?} gave {e:?}");
        }
        let undivided: CoordinatorFile = parse("[coordinator.delta]\nmode = \"undivided\"\n").unwrap();
        undivided.validate().unwrap();
    }
}
