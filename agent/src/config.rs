//! The agent's view of the run's TOML file: the shared sections and its own (`[algorithm]`, `[constraints]`,
//! `[detector]`, `[localise]`, `[coordination]`, and `[coordinator]`, whose Algorithm 1 the agent runs itself
//! in the decentralised mode), each checked at start-up with the field named.

use crate::detect::DetectorConfig;
use crate::detect::localise::LocaliseConfig;
use crate::peers::CoordinationSection;
use crate::{CaoParams, ConstraintConfig};
use convcao_process::RunFile;
use convcao_process::config::{Common, ConfigError, field_error};
use convcao_score::ContributionConfig;
use serde::Deserialize;

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct AgentFile {
    #[serde(flatten)]
    pub common: Common,
    pub algorithm: CaoParams,
    pub constraints: ConstraintConfig,
    pub detector: DetectorConfig,
    pub localise: LocaliseConfig,
    pub coordination: CoordinationSection,
    pub coordinator: ContributionConfig,
}

impl RunFile for AgentFile {
    fn common_mut(&mut self) -> &mut Common {
        &mut self.common
    }

    /// Every section the agent reads. The model file itself is checked when the detector loads it.
    fn validate(&self) -> Result<(), ConfigError> {
        self.common.validate()?;
        self.algorithm.validate().map_err(|e| field_error(&format!("algorithm.{}", e.field), e.reason))?;
        self.constraints.validate()?;
        self.detector.validate().map_err(|e| match e {
            crate::detect::model::ConfigError::Field { field, reason } => {
                field_error(&format!("detector.{field}"), reason)
            }
            other => field_error("detector.model", other.to_string()),
        })?;
        self.localise.validate()?;
        self.coordination.validate()?;
        self.coordinator.check().map_err(|(field, reason)| field_error(&format!("coordinator.{field}"), reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_process::config::parse;

    #[test]
    fn every_section_is_checked_with_its_field_named() {
        AgentFile::default().validate().unwrap();
        for (text, field) in [
            ("[constraints]\nmin_separation_m = -1.0\n", "constraints.min_separation_m"),
            ("[constraints]\nobstacle_clearance_m = nan\n", "constraints.obstacle_clearance_m"),
            ("[localise]\ninner = 0.0\n", "localise.inner"),
            ("[localise]\nmin_pixels = 0\n", "localise.min_pixels"),
            ("[algorithm]\nwindow = 0\n", "algorithm.window"),
            ("[detector]\nthreads = 0\n", "detector.threads: 0"),
            ("[run]\narea = 9\n", "run.area"),
            ("[coordination]\ncomm_range_m = 0.0\n", "coordination.comm_range_m"),
            ("[coordinator.score]\nmatch_radius_m = 0.0\n", "coordinator.score.match_radius_m"),
        ] {
            let file: AgentFile = parse(text).unwrap();
            let e = file.validate().unwrap_err().to_string();
            assert!(e.starts_with(field), "{text:?} gave {e:?}");
        }
    }
}
