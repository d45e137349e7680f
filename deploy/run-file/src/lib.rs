//! The run's whole TOML file ([`SwarmFile`]), as the launcher, the in-process runner and the viewer read it:
//! every process's sections, and nothing else (a misspelt section is refused here, where the processes, which
//! read only their own sections, would not see it). Each process's view of the file is validated with that
//! process's own checks, so a file accepted here is one every process accepts. [`Overrides`] are what the
//! command line may set over it.

use convcao_agent::AgentFile;
use convcao_agent::detect::DetectorConfig;
use convcao_agent::detect::localise::LocaliseConfig;
use convcao_agent::peers::CoordinationSection;
use convcao_agent::{CaoParams, ConstraintConfig};
use convcao_coordinator::CoordinatorFile;
use convcao_coordinator::runlog::RunLogSection;
use convcao_process::RunFile;
use convcao_process::config::{self, Common, ConfigError, RunSection, TimeoutSection, ZenohSection, field_error};
use convcao_score::ContributionConfig;
use convcao_sim_server::camera::CameraSpec;
use convcao_sim_server::config::SimFile;
use convcao_sim_server::lockstep::WorldSection;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SwarmFile {
    pub run: RunSection,
    pub zenoh: ZenohSection,
    pub timeouts: TimeoutSection,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area: Option<convcao_proto::OperationalArea>,
    pub camera: CameraSpec,
    pub sim: WorldSection,
    pub coordinator: ContributionConfig,
    pub runlog: RunLogSection,
    pub algorithm: CaoParams,
    pub constraints: ConstraintConfig,
    pub detector: DetectorConfig,
    pub localise: LocaliseConfig,
    /// Who scores the step: the coordinator, or every agent its own share (`[coordination] mode`).
    pub coordination: CoordinationSection,
}

impl SwarmFile {
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        config::load(path)
    }

    /// The file at `path`, or the defaults without one.
    pub fn load_or_default(path: Option<&Path>) -> Result<Self, ConfigError> {
        path.map_or_else(|| Ok(Self::default()), Self::load)
    }

    /// The detector's model path is relative to the directory the swarm was started from; the processes,
    /// started elsewhere, get it absolute.
    pub fn resolve_model_path(&mut self) -> std::io::Result<()> {
        if self.detector.model.is_relative() {
            self.detector.model = std::env::current_dir()?.join(&self.detector.model);
        }
        Ok(())
    }

    pub fn common(&self) -> Common {
        Common { run: self.run.clone(), zenoh: self.zenoh.clone(), timeouts: self.timeouts, area: self.area.clone() }
    }

    /// Writes the operational area's geometry into `[area]` (when the file has none) so that every process, on
    /// every host, flies the area this build means by `run.area`, whatever its own build would compute.
    pub fn pin_area(&mut self) {
        if self.area.is_none() {
            self.area = convcao_proto::paper_area(self.run.area);
        }
    }

    /// Every section's own checks, by the process that owns it; the error names the field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.sim_view().validate()?;
        self.coordinator_view().validate()?;
        self.agent_view().validate()?;
        self.detector.resolve_spec().map_err(|e| field_error("detector.model", e.to_string()))?;
        Ok(())
    }

    /// What the sim-server reads of the file.
    pub fn sim_view(&self) -> SimFile {
        SimFile { common: self.common(), camera: self.camera, sim: self.sim }
    }

    /// What the coordinator reads of the file.
    pub fn coordinator_view(&self) -> CoordinatorFile {
        CoordinatorFile { common: self.common(), coordinator: self.coordinator, runlog: self.runlog }
    }

    /// What every agent reads of the file.
    pub fn agent_view(&self) -> AgentFile {
        AgentFile {
            common: self.common(),
            algorithm: self.algorithm,
            constraints: self.constraints,
            detector: self.detector.clone(),
            localise: self.localise,
            coordination: self.coordination,
            coordinator: self.coordinator,
        }
    }

    /// The file as TOML, as the processes of the run will read it.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the run's file serialises")
    }
}

/// What the command line may set over the run's file.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Overrides {
    pub uavs: Option<u32>,
    pub area: Option<u8>,
    pub steps: Option<u64>,
    pub seed: Option<u64>,
    pub router: Option<String>,
}

impl Overrides {
    pub fn apply(&self, file: &mut SwarmFile) {
        let run = &mut file.run;
        run.uavs = self.uavs.unwrap_or(run.uavs);
        run.area = self.area.unwrap_or(run.area);
        run.steps = self.steps.unwrap_or(run.steps);
        run.seed = self.seed.unwrap_or(run.seed);
        if let Some(router) = &self.router {
            file.zenoh.router = router.clone();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_line_overrides_only_what_it_names() {
        let mut f = SwarmFile::default();
        let o =
            Overrides { uavs: Some(7), seed: Some(3), router: Some("tls/10.0.0.5:7447".into()), ..Default::default() };
        o.apply(&mut f);
        assert_eq!((f.run.uavs, f.run.seed, f.run.area, f.run.steps), (7, 3, 1, 200));
        assert_eq!(f.zenoh.router, "tls/10.0.0.5:7447");
        let mut g = SwarmFile::default();
        Overrides::default().apply(&mut g);
        assert_eq!(g, SwarmFile::default());
    }

    #[test]
    fn a_written_file_reads_back_the_same() {
        let mut f = SwarmFile::default();
        f.run.uavs = 7;
        f.algorithm.candidates = 12;
        let back: SwarmFile = config::parse(&f.to_toml()).unwrap();
        assert_eq!(back, f);
    }

    /// One line selects the paper's method in every process, and the text of the preset cannot drift from
    /// `CaoParams::paper` and `ContributionConfig::paper`.
    #[test]
    fn the_paper_preset_is_the_papers_method_and_the_files_own_values_still_win() {
        let f: SwarmFile = config::parse("[algorithm]\npreset = \"paper\"\n").unwrap();
        assert_eq!(f.algorithm, convcao_agent::CaoParams::paper());
        assert_eq!(f.coordinator, ContributionConfig::paper());
        let agent: convcao_agent::AgentFile = config::parse("[algorithm]\npreset = \"paper\"\n").unwrap();
        assert_eq!(agent.algorithm, convcao_agent::CaoParams::paper());
        let coordinator: CoordinatorFile = config::parse("[algorithm]\npreset = \"paper\"\n").unwrap();
        assert_eq!(coordinator.coordinator, ContributionConfig::paper());
        let text = "[algorithm]\npreset = \"paper\"\nwindow = 45\n[algorithm.relocation]\npatience_steps = 5\n";
        let f: SwarmFile = config::parse(text).unwrap();
        assert_eq!((f.algorithm.window, f.algorithm.step_m), (45, 3.5));
        assert_eq!((f.algorithm.relocation.enabled, f.algorithm.relocation.patience_steps), (false, 5));
        let f: SwarmFile = config::parse("[algorithm]\npreset = \"default\"\n").unwrap();
        assert_eq!(f, SwarmFile::default());
        assert_ne!(SwarmFile::default().algorithm, convcao_agent::CaoParams::paper());
    }

    #[test]
    fn the_area_is_written_into_the_file_and_a_files_own_area_is_flown_and_checked() {
        let mut f = SwarmFile::default();
        f.run.area = 2;
        f.pin_area();
        let back: SwarmFile = config::parse(&f.to_toml()).unwrap();
        assert_eq!(back.area, convcao_proto::paper_area(2));
        assert_eq!(back.agent_view().common.operational_area(), convcao_proto::paper_area(2));
        let text = "[area]\nshape = \"circle\"\ncenter = [10.0, -5.0]\nradius = 40.0\n";
        let f: SwarmFile = config::parse(text).unwrap();
        f.validate().unwrap();
        let circle = convcao_proto::OperationalArea::Circle { center: [10.0, -5.0], radius: 40.0 };
        assert_eq!(f.agent_view().common.operational_area(), Some(circle.clone()));
        let agent: AgentFile = config::parse(text).unwrap();
        assert_eq!(agent.common.operational_area(), Some(circle));
        let f: SwarmFile = config::parse("[area]\nshape = \"circle\"\ncenter = [0.0, 0.0]\nradius = -1.0\n").unwrap();
        assert!(f.validate().unwrap_err().to_string().starts_with("area: "), "{:?}", f.validate());
        let e = config::parse::<SwarmFile>("[area]\nshape = \"square\"\n").unwrap_err();
        assert!(e.contains("square"), "{e}");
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
        // Every process's section is checked here too, not only the shared ones.
        for (text, field) in [
            ("[coordinator.score]\nmatch_radius_m = -1.0\n", "coordinator.score.match_radius_m"),
            (
                "[coordinator.delta]\nmode = \"norm_divided\"\nyaw_weight_m_per_rad = 20.0\nepsilon = 0.0\n",
                "coordinator.delta.epsilon",
            ),
            ("[constraints]\narea_margin_m = -2.0\n", "constraints.area_margin_m"),
            ("[localise]\nmax_range_m = 0.0\n", "localise.max_range_m"),
            ("[sim]\nwarmup_steps = 999999\n", "sim.warmup_steps"),
        ] {
            let f: SwarmFile = config::parse(text).unwrap();
            let e = f.validate().unwrap_err().to_string();
            assert!(e.starts_with(field), "{text:?} gave {e:?}");
        }
    }
}
