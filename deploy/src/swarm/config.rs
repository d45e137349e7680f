//! The run's whole TOML file, as the launcher checks it: every process's sections, and nothing else (a
//! misspelt section is refused here, where the processes, which read only their own sections, would not see it).

use convcao_agent::detect::DetectorConfig;
use convcao_agent::detect::localise::LocaliseConfig;
use convcao_agent::{CaoParams, ConstraintConfig};
use convcao_coordinator::ContributionConfig;
use convcao_proto::config::{self, Common, ConfigError, RunSection, TimeoutSection, ZenohSection, field_error};
use convcao_sim::camera::CameraSpec;
use convcao_sim::server::WorldSection;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SwarmFile {
    pub run: RunSection,
    pub zenoh: ZenohSection,
    pub timeouts: TimeoutSection,
    pub camera: CameraSpec,
    pub sim: WorldSection,
    pub coordinator: ContributionConfig,
    pub algorithm: CaoParams,
    pub constraints: ConstraintConfig,
    pub detector: DetectorConfig,
    pub localise: LocaliseConfig,
}

impl SwarmFile {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        config::load(path)
    }

    pub fn common(&self) -> Common {
        Common { run: self.run.clone(), zenoh: self.zenoh.clone(), timeouts: self.timeouts }
    }

    /// Every section's own checks; the error names the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.common().validate()?;
        self.camera.validate().map_err(|e| field_error(&format!("camera.{}", e.field), e.reason))?;
        self.algorithm.validate().map_err(|e| field_error(&format!("algorithm.{}", e.field), e.reason))?;
        self.detector.validate().map_err(|e| field_error("detector", e.to_string()))?;
        self.detector.resolve_spec().map_err(|e| field_error("detector.model", e.to_string()))?;
        Ok(())
    }

    /// The file as TOML, as the processes of the run will read it.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the run's file serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_file_reads_back_the_same() {
        let mut f = SwarmFile::default();
        f.run.uavs = 7;
        f.algorithm.candidates = 12;
        let back: SwarmFile = config::parse(&f.to_toml()).unwrap();
        assert_eq!(back, f);
    }

    #[test]
    fn misspelt_sections_and_fields_are_named() {
        let e = config::parse::<SwarmFile>("[algoritm]\nwindow = 3\n").unwrap_err();
        assert!(e.contains("algoritm"), "{e}");
        let e = config::parse::<SwarmFile>("[detector]\nthread = 3\n").unwrap_err();
        assert!(e.contains("thread"), "{e}");
        let f: SwarmFile = config::parse("[camera]\nwidth = 4\n").unwrap();
        assert!(f.validate().unwrap_err().to_string().starts_with("camera.width"), "{:?}", f.validate());
        let f: SwarmFile = config::parse("[algorithm]\nwindow = 0\n").unwrap();
        assert!(f.validate().unwrap_err().to_string().starts_with("algorithm."));
    }
}
