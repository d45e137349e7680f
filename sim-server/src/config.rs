//! The sim-server's view of the run's TOML file: the shared sections, `[camera]` and `[sim]`, checked at
//! start-up with the field named.

use crate::camera::CameraSpec;
use crate::lockstep::WorldSection;
use convcao_process::RunFile;
use convcao_process::config::{Common, ConfigError, field_error};
use serde::Deserialize;

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct SimFile {
    #[serde(flatten)]
    pub common: Common,
    pub camera: CameraSpec,
    pub sim: WorldSection,
}

impl RunFile for SimFile {
    fn common_mut(&mut self) -> &mut Common {
        &mut self.common
    }

    fn validate(&self) -> Result<(), ConfigError> {
        self.common.validate()?;
        self.camera.validate().map_err(|e| field_error(&format!("camera.{}", e.field), e.reason))?;
        self.sim.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use convcao_process::config::parse;

    #[test]
    fn bad_values_are_refused_with_the_field_named() {
        SimFile::default().validate().unwrap();
        for (text, field) in
            [("[sim]\nwarmup_steps = 1000000\n", "sim.warmup_steps"), ("[camera]\nwidth = 4\n", "camera.width")]
        {
            let file: SimFile = parse(text).unwrap();
            let e = file.validate().unwrap_err().to_string();
            assert!(e.starts_with(field), "{text:?} gave {e:?}");
        }
    }
}
