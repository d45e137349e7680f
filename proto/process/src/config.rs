//! The sections of the run's TOML file that every process reads: `[run]`, `[zenoh]` and `[timeouts]`. Each
//! process adds its own sections (the agent `[algorithm]`, `[constraints]`, `[detector]`; the sim-server
//! `[camera]`) and ignores the others'; the launcher checks the whole file. Unknown fields inside a section
//! are refused, and every error names the file and the field.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunSection {
    /// Names the run's key space `convcao/<name>/…`.
    pub name: String,
    /// Seeds the world and every agent's random choices.
    pub seed: u64,
    pub steps: u64,
    pub uavs: u32,
    /// Operational area 1, 2 or 3 (the paper's Fig. 3).
    pub area: u8,
    /// Identifies this run in every record of its log, so that no other run continues it. Empty: `swarm run`
    /// makes one (name, time, process); a coordinator started alone takes the id of the log it continues.
    pub id: String,
}

impl Default for RunSection {
    fn default() -> Self {
        Self { name: "swarm".into(), seed: 0, steps: 200, uavs: 4, area: 1, id: String::new() }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohSection {
    /// The router every process of this host connects to (the launcher runs it, or `swarm router`).
    pub router: String,
    /// The routers of the other hosts, which this host's router connects to (`swarm router` and the launcher's
    /// router only): a mesh of one router per host, each enforcing the access-control list for its own
    /// clients, so that no one router carries every link. Empty: the one router of the run.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub mesh: Vec<String>,
    /// Link lease, milliseconds: a killed process is noticed within about this long.
    pub lease_ms: u64,
    /// A Zenoh configuration file for anything else; `router` and `lease_ms` override it.
    pub config: Option<PathBuf>,
    /// The swarm's certificates (`swarm certs`): `ca.pem` and each identity's `<name>.pem` and `<name>.key`.
    /// Required to open a session to a `tls/` router, refused with any other: a run is either secured on every
    /// link or explicitly not (`swarm run --insecure`).
    pub certs: Option<PathBuf>,
    /// MiB of the shared-memory pool that carries large messages (the frames) to processes on the same host;
    /// 0 sends everything over the links. See [`crate::net::NetConfig::shared_memory_mb`].
    pub shared_memory_mb: u32,
}

impl Default for ZenohSection {
    fn default() -> Self {
        Self {
            router: "tls/127.0.0.1:7447".into(),
            mesh: Vec::new(),
            lease_ms: 1000,
            config: None,
            certs: None,
            shared_memory_mb: crate::net::SHARED_MEMORY_MB,
        }
    }
}

impl ZenohSection {
    /// The run's links are mutual TLS.
    pub fn secured(&self) -> bool {
        self.router.starts_with("tls/")
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TimeoutSection {
    /// The sim-server and the coordinator wait this long for the whole swarm before step 0.
    pub start_ms: u64,
    /// The coordinator waits this long for the live members' detections of a step.
    pub detections_ms: u64,
    /// An agent waits this long for its Δ before it holds its position for the step.
    pub delta_ms: u64,
    /// The sim-server waits this long for the live UAVs' commands before it advances anyway.
    pub commands_ms: u64,
    /// A UAV whose command was missing this many steps in a row leaves the lockstep (nobody waits for it) until
    /// it commands in time again: an agent that is alive but silent costs `commands_ms` a few times, not forever.
    pub silent_steps: u32,
    /// With no live agent the sim-server waits this long for one (saying so in its log), then fails the run:
    /// steps nobody flew are never counted as flown.
    pub empty_ms: u64,
    /// An agent or coordinator without a link to its router this long gives up and exits with an error, rather
    /// than retrying forever (and joining whatever answers on that address later).
    pub router_lost_ms: u64,
}

impl Default for TimeoutSection {
    fn default() -> Self {
        Self {
            start_ms: 60_000,
            detections_ms: 1500,
            delta_ms: 2500,
            commands_ms: 4000,
            silent_steps: 3,
            empty_ms: 20_000,
            router_lost_ms: 300_000,
        }
    }
}

/// The shared sections; a process's own file type embeds these.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Common {
    pub run: RunSection,
    pub zenoh: ZenohSection,
    pub timeouts: TimeoutSection,
    /// `[area]`: the operational area's geometry (`shape = "circle"` with `center` and `radius`, or
    /// `shape = "polygon"` with `vertices`). Absent, every process takes area `run.area` of the built-in
    /// city; `swarm run` writes it out, so that a host built from another version flies the same area.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area: Option<convcao_proto::OperationalArea>,
}

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("{path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{path}: {reason}")]
    Parse { path: PathBuf, reason: String },
    #[error("{field}: {reason}")]
    Field { field: String, reason: String },
}

/// Refuses with the field's name.
pub fn field_error(field: &str, reason: impl Into<String>) -> ConfigError {
    ConfigError::Field { field: field.into(), reason: reason.into() }
}

/// Refuses a number that is not finite or lies outside `[lo, hi]`, naming the field.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(field_error(field, format!("{value} is outside {lo}..={hi}")))
    }
}

/// Reads a TOML file into `T` (a process's view of the file).
pub fn load<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigError::Read { path: path.to_path_buf(), reason: e.to_string() })?;
    parse(&text).map_err(|reason| ConfigError::Parse { path: path.to_path_buf(), reason })
}

/// Parses TOML text; the error carries toml's message, which names the key and the line. A file that sets
/// `[algorithm] preset` is read with that preset's values under its own (see [`PRESETS`]).
pub fn parse<T: DeserializeOwned>(text: &str) -> Result<T, String> {
    let error = |e: toml::de::Error| e.to_string().trim_end().to_string();
    let mut table: toml::Table = toml::from_str(text).map_err(error)?;
    let preset = table.get_mut("algorithm").and_then(|a| a.as_table_mut()).and_then(|a| a.remove("preset"));
    let Some(preset) = preset else { return toml::from_str(text).map_err(error) };
    let name = preset.as_str().ok_or_else(|| format!("algorithm.preset: {preset} is not a preset name"))?;
    let (_, base) = PRESETS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        let known: Vec<&str> = PRESETS.iter().map(|(n, _)| *n).collect();
        format!("algorithm.preset: {name:?} is not one of {}", known.join(", "))
    })?;
    let mut merged: toml::Table = toml::from_str(base).expect("the presets are valid TOML");
    merge(&mut merged, table);
    merged.try_into().map_err(error)
}

/// The named presets of `[algorithm] preset`: TOML read under the file's own values, which override them key
/// by key. `"paper"` is the paper's method, Algorithm 1 and 2 both (`CaoParams::paper` and
/// `ContributionConfig::paper`; a test of the launcher's file checks that the two agree with this text).
pub const PRESETS: &[(&str, &str)] = &[
    ("default", ""),
    (
        "paper",
        r#"
[algorithm]
window = 30
step_m = 3.5
ridge_selection = "fixed"
relocation = { enabled = false }

[coordinator]
delta = { mode = "norm_divided", yaw_weight_m_per_rad = 20.0, epsilon = 0.05 }
counterfactual = "previous_detections"
"#,
    ),
];

/// Lays `over` onto `base`: tables merge key by key, anything else replaces. A table that names its variant
/// (`kind` or `mode`, the tagged choices such as `alpha` or `delta`) replaces the preset's whole.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o))
                if !o.contains_key("kind") && !o.contains_key("mode") =>
            {
                merge(b, o)
            }
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

impl Common {
    /// The operational area: `[area]` when the file gives one, else area `run.area` of the built-in city.
    pub fn operational_area(&self) -> Option<convcao_proto::OperationalArea> {
        self.area.clone().or_else(|| convcao_proto::paper_area(self.run.area))
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some(area) = &self.area {
            area.validate().map_err(|e| field_error("area", e.to_string()))?;
        }
        let r = &self.run;
        if r.name.is_empty()
            || r.name.len() > 64
            || !r.name.chars().all(|c| c.is_ascii_alphanumeric() || "_-".contains(c))
        {
            return Err(field_error("run.name", format!("{:?} must be 1-64 characters of A-Z a-z 0-9 _ -", r.name)));
        }
        if r.id.len() > 128 || !r.id.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c)) {
            return Err(field_error("run.id", format!("{:?} must be up to 128 characters of A-Z a-z 0-9 _ - .", r.id)));
        }
        if !(1..=3).contains(&r.area) {
            return Err(field_error("run.area", format!("{} is not an operational area (1, 2 or 3)", r.area)));
        }
        if !(1..=256).contains(&r.uavs) {
            return Err(field_error("run.uavs", format!("{} is outside 1..=256", r.uavs)));
        }
        if !(1..=1_000_000).contains(&r.steps) {
            return Err(field_error("run.steps", format!("{} is outside 1..=1000000", r.steps)));
        }
        if self.zenoh.shared_memory_mb > crate::net::MAX_SHARED_MEMORY_MB {
            let max = crate::net::MAX_SHARED_MEMORY_MB;
            return Err(field_error(
                "zenoh.shared_memory_mb",
                format!("{} is above {max}", self.zenoh.shared_memory_mb),
            ));
        }
        if !(100..=60_000).contains(&self.zenoh.lease_ms) {
            return Err(field_error("zenoh.lease_ms", format!("{} is outside 100..=60000", self.zenoh.lease_ms)));
        }
        // A mesh is as secured as the run: every router link is of the router's scheme.
        let scheme = |e: &str| e.split('/').next().unwrap_or("").to_owned();
        if self.zenoh.mesh.len() > 64 {
            return Err(field_error("zenoh.mesh", format!("{} routers, above 64", self.zenoh.mesh.len())));
        }
        if let Some(other) = self.zenoh.mesh.iter().find(|e| scheme(e) != scheme(&self.zenoh.router) || e.len() > 256) {
            let reason = format!(
                "{other:?} is not a {}/ endpoint like the router {}",
                scheme(&self.zenoh.router),
                self.zenoh.router
            );
            return Err(field_error("zenoh.mesh", reason));
        }
        // A tls/ router without certificates is refused where a session is opened (an in-process experiment
        // has none); certificates with a plain router would be silently unused.
        if !self.zenoh.secured() && self.zenoh.certs.is_some() {
            return Err(field_error(
                "zenoh.router",
                format!("{:?} is not tls/ but certificates are given: the links would not use them", self.zenoh.router),
            ));
        }
        if !self.zenoh.router.contains('/') {
            return Err(field_error(
                "zenoh.router",
                format!("{:?} is not an endpoint like tcp/10.0.0.1:7447", self.zenoh.router),
            ));
        }
        let t = &self.timeouts;
        for (field, v) in [
            ("timeouts.start_ms", t.start_ms),
            ("timeouts.detections_ms", t.detections_ms),
            ("timeouts.delta_ms", t.delta_ms),
            ("timeouts.commands_ms", t.commands_ms),
        ] {
            if !(10..=600_000).contains(&v) {
                return Err(field_error(field, format!("{v} is outside 10..=600000")));
            }
        }
        if !(1..=10_000).contains(&t.silent_steps) {
            return Err(field_error("timeouts.silent_steps", format!("{} is outside 1..=10000", t.silent_steps)));
        }
        if !(100..=3_600_000).contains(&t.empty_ms) {
            return Err(field_error("timeouts.empty_ms", format!("{} is outside 100..=3600000", t.empty_ms)));
        }
        if !(1_000..=86_400_000).contains(&t.router_lost_ms) {
            return Err(field_error(
                "timeouts.router_lost_ms",
                format!("{} is outside 1000..=86400000", t.router_lost_ms),
            ));
        }
        if !(t.detections_ms < t.delta_ms && t.delta_ms < t.commands_ms) {
            return Err(field_error(
                "timeouts",
                format!(
                    "need detections_ms < delta_ms < commands_ms (each waits on the one before), got {} / {} / {}",
                    t.detections_ms, t.delta_ms, t.commands_ms
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_missing_sections_and_fields() {
        let c: Common = parse("[run]\nuavs = 8\n").unwrap();
        assert_eq!(c.run.uavs, 8);
        assert_eq!(c.run.area, 1);
        assert_eq!(c.zenoh, ZenohSection::default());
        c.validate().unwrap();
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse::<Common>("[run]\nuavz = 8\n").unwrap_err();
        assert!(e.contains("uavz"), "{e}");
        let e = parse::<Common>("[run]\nsteps = \"many\"\n").unwrap_err();
        assert!(e.contains("steps"), "{e}");
        let e = parse::<Common>("[algorithm]\npreset = \"papr\"\n").unwrap_err();
        assert!(e.starts_with("algorithm.preset") && e.contains("paper"), "{e}");
        let e = parse::<Common>("[algorithm]\npreset = 3\n").unwrap_err();
        assert!(e.starts_with("algorithm.preset"), "{e}");
        let c: Common = parse("[run]\narea = 4\n").unwrap();
        assert!(c.validate().unwrap_err().to_string().starts_with("run.area"));
        // A mesh router of another scheme than the run's own router would be a link without TLS.
        let c: Common = parse("[zenoh]\nmesh = [\"tcp/10.0.0.2:7447\"]\n").unwrap();
        let e = c.validate().unwrap_err().to_string();
        assert!(e.starts_with("zenoh.mesh") && e.contains("tls/"), "{e}");
        let c: Common = parse("[zenoh]\nmesh = [\"tls/10.0.0.2:7447\"]\n").unwrap();
        c.validate().unwrap();
        let c: Common = parse("[timeouts]\ndelta_ms = 100\n").unwrap();
        assert!(c.validate().unwrap_err().to_string().contains("detections_ms < delta_ms"));
        assert!(check_range("a.b", 0.5, 0.0, 1.0).is_ok());
        for bad in [-0.1, 1.1, f64::NAN, f64::INFINITY] {
            assert!(check_range("a.b", bad, 0.0, 1.0).unwrap_err().to_string().starts_with("a.b: "), "{bad}");
        }
        let c: Common = parse("[run]\nname = \"a/b\"\n").unwrap();
        assert!(c.validate().unwrap_err().to_string().starts_with("run.name"));
    }
}
