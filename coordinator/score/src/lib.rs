//! The scoring of the ConvCAO swarm, as plain functions over plain data (no Zenoh, no I/O), shared by the
//! coordinator, the replay of a run log, the in-process runner and the viewer:
//!
//! - this module: the unique-object score J of one step (the paper's eq. 4, J̄ = Σ_j max_i c_ij);
//! - [`counterfactual`]: Algorithm 1, every UAV's contribution Δ_i(k), computed incrementally, and
//!   [`score_step`], one step as the run log keeps it;
//! - [`local`]: Algorithm 1 for one UAV from its own and its neighbours' reports (the decentralised swarm);
//! - [`claims`]: whether a member's report is one its camera can have made (both modes check every report).
//!
//! Detections of the same class from different UAVs closer than the matching radius (2.5 m by default) are
//! the same object. For every pair of UAVs the detections are matched one-to-one, nearest first; matches are
//! merged across UAVs into groups (see [`objects`] for how a group is valued). J is the sum of the group
//! values: for an object seen by several UAVs, its best confidence (the paper's eq. 4, J̄ = Σ_j max_i c_ij).
//!
//! The result depends only on the multiset of (UAV id, detection) pairs: inputs are put in a canonical order
//! first, and ties in distance are broken by that order, so the order of UAVs and detections never matters.

pub mod claims;
pub mod counterfactual;
mod grid;
pub mod local;
mod objects;
mod replace;

pub use counterfactual::{
    ContributionConfig, Counterfactual, DeltaMode, ScoredStep, StepScore, UavContribution, UavScore, UavStep,
    contributions, score_step,
};

use convcao_proto::messages::Detection;
use convcao_proto::validate::MAX_COORDINATE_M;
use convcao_proto::{ClassId, Point3, UavId};
use grid::Grid;
use objects::{Csr, GroupValue, Groups, value_group};
use std::cmp::Ordering;
use thiserror::Error;

/// Parameters of the score.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScoreConfig {
    /// Detections of one class from different UAVs closer than this are one object, metres.
    pub match_radius_m: f64,
}

impl Default for ScoreConfig {
    fn default() -> Self {
        Self { match_radius_m: 2.5 }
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
    #[error("{0} UAVs in one step, more than the {MAX_UAV_INDEX} the score can index")]
    TooManyUavs(usize),
    #[error("UAV {0} appears twice in one step")]
    DuplicateUav(UavId),
    #[error("UAV {uav}, detection {index}: {reason}")]
    BadDetection { uav: UavId, index: usize, reason: &'static str },
    #[error("UAV {0}'s own report is not among the reports it scores")]
    NotHeard(UavId),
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
    /// (class, confidence) packed for a fast first comparison in the canonical order.
    key: u64,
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
    /// Matched partners of each vertex.
    partners: Csr,
    group_of: Vec<u32>,
    groups: Groups,
    values: Vec<GroupValue>,
    /// The vertices that count as unique objects, one per object.
    counted: Vec<u32>,
    report: ScoreReport,
}

/// One unique object of a step: the detection that counts for it in J, and every UAV that saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct SeenObject {
    pub class: ClassId,
    pub confidence: f64,
    pub point: Point3,
    /// The counted detection's UAV and the UAVs whose detections were matched to it, sorted.
    pub seen_by: Vec<UavId>,
}

/// Scores one step. Equivalent to `Scene::new(uavs, config).map(|s| s.report().clone())`.
pub fn score(uavs: &[UavDetections<'_>], config: &ScoreConfig) -> Result<ScoreReport, ScoreError> {
    Scene::new(uavs, config).map(|s| s.report)
}

impl Scene {
    pub fn new(uavs: &[UavDetections<'_>], config: &ScoreConfig) -> Result<Self, ScoreError> {
        config.validate()?;
        let mut order: Vec<&UavDetections<'_>> = uavs.iter().collect();
        order.sort_by_key(|u| u.uav);
        if let Some(w) = order.windows(2).find(|w| w[0].uav == w[1].uav) {
            return Err(ScoreError::DuplicateUav(w[0].uav));
        }
        if order.len() > MAX_UAV_INDEX as usize {
            return Err(ScoreError::TooManyUavs(order.len()));
        }
        let mut vertices = Vec::with_capacity(uavs.iter().map(|u| u.detections.len()).sum());
        let mut ranges = Vec::with_capacity(order.len());
        for (ui, u) in order.iter().enumerate() {
            let start = vertices.len();
            vertices.extend(checked_vertices(ui as u32, u)?);
            // Equal under `canonical` means identical, so an unstable sort is as canonical as a stable one.
            vertices[start..].sort_unstable_by(canonical);
            ranges.push((start as u32, vertices.len() as u32));
        }
        let radius = config.match_radius_m;
        let grid = Grid::build(radius, vertices.iter().map(|v| &v.point));
        let matches = match_pairs(&vertices, &grid, radius, order.len());
        let partners = Csr::from_edges(vertices.len(), &matches);
        let groups = Groups::new(vertices.len(), &matches);
        let mut group_of = vec![0; vertices.len()];
        let mut own = vec![0.0; order.len()];
        let (mut j, mut unique, mut inexact) = (0.0, 0, 0);
        let mut counted = Vec::new();
        let mut values = Vec::with_capacity(groups.len());
        for g in 0..groups.len() {
            let members = groups.get(g);
            let value = value_members(
                members,
                |v| vertices[v as usize].confidence,
                |a, b| partners.adjacent(a, b),
                |v| {
                    own[vertices[v as usize].uav as usize] += vertices[v as usize].confidence;
                    unique += 1;
                    counted.push(v);
                },
            );
            j += value.value;
            inexact += usize::from(!value.exact);
            members.iter().for_each(|&m| group_of[m as usize] = g as u32);
            values.push(value);
        }
        let uavs: Vec<UavId> = order.iter().map(|u| u.uav).collect();
        let report = ScoreReport {
            j,
            unique_objects: unique,
            detections: vertices.len(),
            matches: matches.len(),
            inexact_groups: inexact,
            own_scores: uavs.iter().copied().zip(own).collect(),
        };
        Ok(Scene { radius, uavs, ranges, vertices, grid, partners, group_of, groups, values, counted, report })
    }

    pub fn report(&self) -> &ScoreReport {
        &self.report
    }

    /// The unique objects counted in J (their confidences sum to J), in canonical order.
    pub fn objects(&self) -> Vec<SeenObject> {
        self.counted
            .iter()
            .map(|&v| {
                let vertex = &self.vertices[v as usize];
                let mut seen_by: Vec<UavId> = std::iter::once(v)
                    .chain(self.partners.neighbours(v).iter().copied())
                    .map(|p| self.uavs[self.vertices[p as usize].uav as usize])
                    .collect();
                seen_by.sort();
                seen_by.dedup();
                SeenObject { class: vertex.class, confidence: vertex.confidence, point: vertex.point, seen_by }
            })
            .collect()
    }

    pub fn uavs(&self) -> &[UavId] {
        &self.uavs
    }
}

/// A possible match between vertices `lo` < `hi` (canonical order) of UAVs `uav_lo` ≠ `uav_hi`, packed into
/// one integer whose order is the matching order: by UAV pair, then nearest first (d² as f32: non-negative
/// floats order like their bits; sub-µm² differences do not matter here), then canonical order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct Candidate(u128);

/// UAV indices are packed in 16 bits; the last value is reserved for the counterfactual's replacement set.
pub(crate) const MAX_UAV_INDEX: u32 = 0xFFFE;

impl Candidate {
    pub(crate) fn new(uav_lo: u32, uav_hi: u32, d2: f64, lo: u32, hi: u32) -> Self {
        let pair = (((uav_lo & 0xFFFF) as u128) << 16) | (uav_hi & 0xFFFF) as u128;
        Self((pair << 96) | ((d2 as f32).to_bits() as u128) << 64 | (lo as u128) << 32 | hi as u128)
    }

    fn pair(self) -> u32 {
        (self.0 >> 96) as u32
    }

    fn ends(self) -> (u32, u32) {
        ((self.0 >> 32) as u32, self.0 as u32)
    }
}

/// Every pair of same-class detections of different UAVs closer than `radius`, matched one-to-one per UAV
/// pair, nearest first.
fn match_pairs(vertices: &[Vertex], grid: &Grid, radius: f64, uavs: usize) -> Vec<(u32, u32)> {
    let r2 = radius * radius;
    // The points again, in grid order and packed, so the neighbourhood scan reads memory in sequence.
    let order = grid.members();
    let packed: Vec<([f64; 3], u64)> = order
        .iter()
        .map(|&v| {
            let v = &vertices[v as usize];
            ([v.point.x, v.point.y, v.point.z], ((v.class.0 as u64) << 32) | v.uav as u64)
        })
        .collect();
    let mut candidates: Vec<Candidate> = Vec::with_capacity(vertices.len() * 2);
    let mut consider = |i: usize, j: usize| {
        let ((pa, ta), (pb, tb)) = (&packed[i], &packed[j]);
        // Same class (high half), different UAV (low half).
        if ta >> 32 == tb >> 32 && ta != tb {
            let d2 = (pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2) + (pa[2] - pb[2]).powi(2);
            if d2 < r2 {
                let (a, b) = (order[i], order[j]);
                let ((lo, ul), (hi, uh)) =
                    if a < b { ((a, *ta as u32), (b, *tb as u32)) } else { ((b, *tb as u32), (a, *ta as u32)) };
                candidates.push(Candidate::new(ul, uh, d2, lo, hi));
            }
        }
    };
    grid.for_each_neighbourhood(|here, there| {
        if here == there {
            for i in here.clone() {
                for j in i + 1..here.end {
                    consider(i, j);
                }
            }
        } else {
            for i in here {
                for j in there.clone() {
                    consider(i, j);
                }
            }
        }
    });
    one_to_one(candidates, vertices.len(), Some(uavs))
}

/// Greedy one-to-one matching within each UAV pair, nearest first, ties broken by canonical order.
/// Vertex ids must be below `n`. With `uavs` = the number of UAV indices (all below it), candidates are
/// bucketed by pair with a counting sort and only each pair's few candidates are sorted; otherwise (or when the
/// pair table would be large) one global sort orders them. Both give the same order.
pub(crate) fn one_to_one(mut candidates: Vec<Candidate>, n: usize, uavs: Option<usize>) -> Vec<(u32, u32)> {
    match uavs {
        Some(u) if u * u <= 8 * candidates.len() + 65_536 => {
            let slot = |c: &Candidate| {
                let p = c.pair();
                (p >> 16) as usize * u + (p & 0xFFFF) as usize
            };
            let mut starts = vec![0u32; u * u + 1];
            for c in &candidates {
                starts[slot(c) + 1] += 1;
            }
            for i in 0..u * u {
                starts[i + 1] += starts[i];
            }
            let mut fill = starts.clone();
            let mut placed = vec![Candidate(0); candidates.len()];
            for c in &candidates {
                let s = slot(c);
                placed[fill[s] as usize] = *c;
                fill[s] += 1;
            }
            for w in starts.windows(2).filter(|w| w[1] - w[0] > 1) {
                placed[w[0] as usize..w[1] as usize].sort_unstable();
            }
            candidates = placed;
        }
        _ => candidates.sort_unstable(),
    }
    // used[v] == run: v is already matched within the current pair.
    let mut used = vec![u32::MAX; n];
    let mut run = 0u32;
    let mut accepted = Vec::with_capacity(candidates.len());
    for (i, &c) in candidates.iter().enumerate() {
        if i > 0 && candidates[i - 1].pair() != c.pair() {
            run += 1;
        }
        let (lo, hi) = c.ends();
        if used[lo as usize] != run && used[hi as usize] != run {
            used[lo as usize] = run;
            used[hi as usize] = run;
            accepted.push((lo, hi));
        }
    }
    accepted
}

/// Values a group given by its member list, with confidences and adjacency looked up by vertex id; `chosen`
/// gets the vertices counted as unique objects.
fn value_members(
    members: &[u32],
    confidence: impl Fn(u32) -> f64,
    matched: impl Fn(u32, u32) -> bool,
    mut chosen: impl FnMut(u32),
) -> GroupValue {
    match *members {
        [only] => {
            chosen(only);
            return GroupValue { value: confidence(only), exact: true };
        }
        // Two detections in one group are matched to each other: one object (first of equal maxima).
        [a, b] => {
            let (wa, wb) = (confidence(a), confidence(b));
            let (pick, value) = if wb > wa { (b, wb) } else { (a, wa) };
            chosen(pick);
            return GroupValue { value, exact: true };
        }
        _ => {}
    }
    let weights: Vec<f64> = members.iter().map(|&m| confidence(m)).collect();
    value_group(&weights, |i, j| matched(members[i], members[j]), |i| chosen(members[i]))
}

/// Canonical order of one UAV's detections: class, confidence, then position.
fn canonical(a: &Vertex, b: &Vertex) -> Ordering {
    a.key
        .cmp(&b.key)
        .then_with(|| a.point.x.total_cmp(&b.point.x))
        .then(a.point.y.total_cmp(&b.point.y))
        .then(a.point.z.total_cmp(&b.point.z))
}

/// The detections of one UAV as vertices, refusing values the score cannot use.
fn checked_vertices<'a>(
    uav_index: u32,
    u: &'a UavDetections<'a>,
) -> Result<impl Iterator<Item = Vertex> + 'a, ScoreError> {
    for (index, d) in u.detections.iter().enumerate() {
        let bad = |reason| ScoreError::BadDetection { uav: u.uav, index, reason };
        if !(0.0..=1.0).contains(&d.confidence) {
            return Err(bad("confidence outside [0, 1]"));
        }
        let p = d.point;
        if ![p.x, p.y, p.z].iter().all(|c| c.abs() <= MAX_COORDINATE_M) {
            return Err(bad("point not finite or too far out"));
        }
    }
    Ok(u.detections.iter().map(move |d| Vertex {
        // Confidences are in [0, 1], so their bits order like their values.
        key: ((d.class.0 as u64) << 32) | d.confidence.to_bits() as u64,
        uav: uav_index,
        class: d.class,
        confidence: d.confidence as f64,
        point: d.point,
    }))
}

#[cfg(test)]
mod tests;
