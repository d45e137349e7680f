//! The unique-object score J of one step.
//!
//! Detections of the same class from different UAVs closer than the matching radius (2.5 m by default) are
//! the same object. For every pair of UAVs the detections are matched one-to-one, nearest first; matches are
//! merged across UAVs into groups (see [`objects`] for how a group is valued). J is the sum of the group
//! values: for an object seen by several UAVs, its best confidence (the paper's eq. 4, J̄ = Σ_j max_i c_ij).
//!
//! The result depends only on the multiset of (UAV id, detection) pairs: inputs are put in a canonical order
//! first, and ties in distance are broken by that order, so the order of UAVs and detections never matters.

mod grid;
mod objects;
mod replace;

use convcao_proto::messages::Detection;
use convcao_proto::validate::MAX_COORDINATE_M;
use convcao_proto::{ClassId, Point3, UavId};
use grid::Grid;
use objects::{GroupValue, components, value_group};
use std::cmp::Ordering;
use std::collections::HashSet;
use std::hash::BuildHasherDefault;
use thiserror::Error;

/// Parameters of the score.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScoreConfig {
    /// Detections of one class from different UAVs closer than this are one object, metres.
    pub match_radius_m: f64,
}

impl Default for ScoreConfig {
    fn default() -> Self {
        Self {
            match_radius_m: 2.5,
        }
    }
}

impl ScoreConfig {
    pub fn validate(&self) -> Result<(), ScoreError> {
        if (0.01..=100.0).contains(&self.match_radius_m) {
            Ok(())
        } else {
            Err(ScoreError::BadRadius(self.match_radius_m))
        }
    }
}

/// Why a set of detections could not be scored.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScoreError {
    #[error("match_radius_m must be within [0.01, 100] m, got {0}")]
    BadRadius(f64),
    #[error("UAV {0} appears twice in one step")]
    DuplicateUav(UavId),
    #[error("UAV {uav}, detection {index}: {reason}")]
    BadDetection {
        uav: UavId,
        index: usize,
        reason: &'static str,
    },
}

/// One UAV's detections of one step.
#[derive(Debug, Clone, Copy)]
pub struct UavDetections<'a> {
    pub uav: UavId,
    pub detections: &'a [Detection],
}

/// What the score found.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoreReport {
    /// J: the sum over unique objects of their best confidence.
    pub j: f64,
    /// Number of unique objects counted in J.
    pub unique_objects: usize,
    /// Number of detections that went in.
    pub detections: usize,
    /// Number of cross-UAV matches.
    pub matches: usize,
    /// Groups too tangled for the exact search, valued by a greedy lower bound (normally 0).
    pub inexact_groups: usize,
    /// s_i: for each UAV (by id), the confidence of its detections that count as unique objects.
    pub own_scores: Vec<(UavId, f64)>,
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct Vertex {
    /// Index of the UAV in the scene's sorted UAV list.
    uav: u32,
    class: ClassId,
    confidence: f64,
    point: Point3,
}

/// A scored step: the detections in canonical order, their spatial index, matches and groups. It answers
/// J directly and the counterfactual "J with UAV i's detections replaced" incrementally (see `replace`).
pub struct Scene {
    radius: f64,
    uavs: Vec<UavId>,
    /// Vertices of UAV u are `vertices[ranges[u].0 .. ranges[u].1]`.
    ranges: Vec<(u32, u32)>,
    vertices: Vec<Vertex>,
    grid: Grid,
    /// Matched partners of each vertex, sorted.
    partners: Vec<Vec<u32>>,
    group_of: Vec<u32>,
    groups: Vec<(Vec<u32>, GroupValue)>,
    report: ScoreReport,
}

/// Scores one step. Equivalent to `Scene::new(uavs, config).map(|s| s.report().clone())`.
pub fn score(uavs: &[UavDetections<'_>], config: &ScoreConfig) -> Result<ScoreReport, ScoreError> {
    Scene::new(uavs, config).map(|s| s.report)
}

type FastSet = HashSet<u64, BuildHasherDefault<grid::CellHasher>>;

impl Scene {
    pub fn new(uavs: &[UavDetections<'_>], config: &ScoreConfig) -> Result<Self, ScoreError> {
        config.validate()?;
        let mut order: Vec<&UavDetections<'_>> = uavs.iter().collect();
        order.sort_by_key(|u| u.uav);
        if let Some(w) = order.windows(2).find(|w| w[0].uav == w[1].uav) {
            return Err(ScoreError::DuplicateUav(w[0].uav));
        }
        let mut vertices = Vec::with_capacity(uavs.iter().map(|u| u.detections.len()).sum());
        let mut ranges = Vec::with_capacity(order.len());
        for (ui, u) in order.iter().enumerate() {
            let start = vertices.len();
            vertices.extend(checked_vertices(ui as u32, u)?);
            vertices[start..].sort_by(canonical);
            ranges.push((start as u32, vertices.len() as u32));
        }
        let radius = config.match_radius_m;
        let grid = Grid::build(radius, vertices.iter().map(|v| &v.point));
        let mut scene = Scene {
            radius,
            uavs: order.iter().map(|u| u.uav).collect(),
            ranges,
            partners: vec![Vec::new(); vertices.len()],
            group_of: vec![0; vertices.len()],
            vertices,
            grid,
            groups: Vec::new(),
            report: ScoreReport {
                j: 0.0,
                unique_objects: 0,
                detections: 0,
                matches: 0,
                inexact_groups: 0,
                own_scores: Vec::new(),
            },
        };
        let matches = scene.match_pairs();
        scene.group(&matches);
        Ok(scene)
    }

    pub fn report(&self) -> &ScoreReport {
        &self.report
    }

    pub fn uavs(&self) -> &[UavId] {
        &self.uavs
    }

    /// Every candidate pair closer than the radius, then one-to-one per UAV pair, nearest first.
    fn match_pairs(&mut self) -> Vec<(u32, u32)> {
        const FORWARD: [(i32, i32); 4] = [(1, -1), (1, 0), (1, 1), (0, 1)];
        let r2 = self.radius * self.radius;
        let mut candidates: Vec<(f64, u32, u32)> = Vec::new();
        for ((cx, cy), here) in self.grid.occupied() {
            for (i, &a) in here.iter().enumerate() {
                for &b in &here[i + 1..] {
                    self.consider(a, b, r2, &mut candidates);
                }
                for (dx, dy) in FORWARD {
                    for &b in self.grid.cell((cx + dx, cy + dy)) {
                        self.consider(a, b, r2, &mut candidates);
                    }
                }
            }
        }
        candidates.sort_unstable_by(edge_order);
        let mut taken = FastSet::default();
        let mut accepted = Vec::new();
        for (_, a, b) in candidates {
            let (ua, ub) = (self.vertices[a as usize].uav, self.vertices[b as usize].uav);
            if !taken.contains(&slot(a, ub)) && !taken.contains(&slot(b, ua)) {
                taken.insert(slot(a, ub));
                taken.insert(slot(b, ua));
                accepted.push((a, b));
            }
        }
        accepted
    }

    fn consider(&self, a: u32, b: u32, r2: f64, out: &mut Vec<(f64, u32, u32)>) {
        let (va, vb) = (&self.vertices[a as usize], &self.vertices[b as usize]);
        if va.uav != vb.uav && va.class == vb.class {
            let d2 = va.point.distance_squared(&vb.point);
            if d2 < r2 {
                out.push((d2, a.min(b), a.max(b)));
            }
        }
    }

    fn group(&mut self, matches: &[(u32, u32)]) {
        for &(a, b) in matches {
            self.partners[a as usize].push(b);
            self.partners[b as usize].push(a);
        }
        self.partners.iter_mut().for_each(|p| p.sort_unstable());
        let mut own = vec![0.0; self.uavs.len()];
        let mut j = 0.0;
        let mut unique = 0;
        let mut inexact = 0;
        for (gi, members) in components(self.vertices.len(), matches)
            .into_iter()
            .enumerate()
        {
            let value = value_members(
                &members,
                |v| self.vertices[v as usize].confidence,
                |a, b| self.partners[a as usize].binary_search(&b).is_ok(),
            );
            for &c in &value.chosen {
                let v = &self.vertices[members[c as usize] as usize];
                own[v.uav as usize] += v.confidence;
            }
            j += value.value;
            unique += value.chosen.len();
            inexact += usize::from(!value.exact);
            for &m in &members {
                self.group_of[m as usize] = gi as u32;
            }
            self.groups.push((members, value));
        }
        self.report = ScoreReport {
            j,
            unique_objects: unique,
            detections: self.vertices.len(),
            matches: matches.len(),
            inexact_groups: inexact,
            own_scores: self.uavs.iter().copied().zip(own).collect(),
        };
    }
}

/// Values a group given by its member list, with confidences and adjacency looked up by vertex id.
fn value_members(
    members: &[u32],
    confidence: impl Fn(u32) -> f64,
    matched: impl Fn(u32, u32) -> bool,
) -> GroupValue {
    let weights: Vec<f64> = members.iter().map(|&m| confidence(m)).collect();
    value_group(&weights, |i, j| matched(members[i], members[j]))
}

/// Key of "vertex `v` is already matched to a detection of UAV `uav`".
fn slot(v: u32, uav: u32) -> u64 {
    ((v as u64) << 32) | uav as u64
}

/// Nearest first; ties broken by the canonical order of the endpoints.
fn edge_order(a: &(f64, u32, u32), b: &(f64, u32, u32)) -> Ordering {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2))
}

/// Canonical order of one UAV's detections: class, confidence, then position.
fn canonical(a: &Vertex, b: &Vertex) -> Ordering {
    a.class
        .cmp(&b.class)
        .then(a.confidence.total_cmp(&b.confidence))
        .then(a.point.x.total_cmp(&b.point.x))
        .then(a.point.y.total_cmp(&b.point.y))
        .then(a.point.z.total_cmp(&b.point.z))
}

/// The detections of one UAV as vertices, refusing values the score cannot use.
fn checked_vertices<'a>(
    uav_index: u32,
    u: &'a UavDetections<'a>,
) -> Result<impl Iterator<Item = Vertex> + 'a, ScoreError> {
    for (index, d) in u.detections.iter().enumerate() {
        let bad = |reason| ScoreError::BadDetection {
            uav: u.uav,
            index,
            reason,
        };
        if !(0.0..=1.0).contains(&d.confidence) {
            return Err(bad("confidence outside [0, 1]"));
        }
        let p = d.point;
        if ![p.x, p.y, p.z].iter().all(|c| c.abs() <= MAX_COORDINATE_M) {
            return Err(bad("point not finite or too far out"));
        }
    }
    Ok(u.detections.iter().map(move |d| Vertex {
        uav: uav_index,
        class: d.class,
        confidence: d.confidence as f64,
        point: d.point,
    }))
}

#[cfg(test)]
mod tests;
