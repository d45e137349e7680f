//! The counterfactual of Algorithm 1 without a full re-scoring: J with one UAV's detections replaced.
//!
//! Replacing UAV i's detections leaves every match between two other UAVs as it was (matching is per pair of
//! UAVs), so only the groups that hold one of i's current detections, or a detection that one of i's
//! replacement detections lies close to, can change. Those groups are rebuilt from their members — minus i's
//! current detections, plus the replacement ones matched anew — and everything else is reused. The rebuilt
//! part keeps the canonical order and tie-breaking of a full scoring, so the answer is the one a full
//! re-scoring gives; and with an unchanged replacement it is exactly zero.

use super::objects::{Csr, Groups};
use super::{
    Candidate, Scene, ScoreError, UavDetections, Vertex, canonical, checked_vertices, one_to_one, value_members,
};
use convcao_proto::UavId;
use convcao_proto::messages::Detection;
use std::collections::BTreeSet;

/// Stand-in UAV index of the replacement detections.
const REPLACEMENT: u32 = super::MAX_UAV_INDEX + 1;

impl Scene {
    /// J − J_cf, where J_cf is J with `uav`'s detections replaced by `replacement` (for Algorithm 1, its
    /// detections of the previous step). A UAV absent from the scene simply gains `replacement`.
    pub fn replacement_loss(&self, uav: UavId, replacement: &[Detection]) -> Result<f64, ScoreError> {
        let (position, current) = match self.uavs.binary_search(&uav) {
            Ok(i) => (i, self.ranges[i]),
            Err(i) => {
                let at = self.ranges.get(i).map_or(self.vertices.len() as u32, |r| r.0);
                (i, (at, at))
            }
        };
        let is_current = |v: u32| (current.0..current.1).contains(&v);
        let own = (current.0 < current.1).then_some(position as u32);
        let incoming = UavDetections { uav, detections: replacement };
        let mut fresh: Vec<Vertex> = checked_vertices(REPLACEMENT, &incoming)?.collect();
        fresh.sort_unstable_by(canonical);

        // Groups that can change, and the candidate matches of the replacement detections.
        let n_fresh = fresh.len() as u32;
        let mut affected: BTreeSet<u32> = (current.0..current.1).map(|v| self.group_of[v as usize]).collect();
        let r2 = self.radius * self.radius;
        let mut candidates: Vec<(f64, u32, u32)> = Vec::new(); // (d², fresh index, scene vertex)
        for (t, q) in fresh.iter().enumerate() {
            for b in self.grid.around(&q.point) {
                let vb = &self.vertices[b as usize];
                if Some(vb.uav) != own && vb.class == q.class {
                    let d2 = q.point.distance_squared(&vb.point);
                    if d2 < r2 {
                        candidates.push((d2, t as u32, b));
                        affected.insert(self.group_of[b as usize]);
                    }
                }
            }
        }

        // Local vertices in canonical order: kept scene vertices, with the replacement where i's were.
        let kept: Vec<u32> = {
            let mut k: Vec<u32> = affected.iter().flat_map(|&g| self.groups.get(g as usize).iter().copied()).collect();
            k.retain(|&v| !is_current(v));
            k.sort_unstable();
            k
        };
        let split = kept.partition_point(|&v| v < current.0);
        let local_of = |v: u32| -> u32 {
            let at = kept.binary_search(&v).expect("partner of a kept vertex is kept") as u32;
            if (at as usize) < split { at } else { at + n_fresh }
        };
        let fresh_local = |t: u32| split as u32 + t;
        let local_vertex = |l: u32| -> &Vertex {
            let l = l as usize;
            if l < split {
                &self.vertices[kept[l] as usize]
            } else if l < split + fresh.len() {
                &fresh[l - split]
            } else {
                &self.vertices[kept[l - fresh.len()] as usize]
            }
        };

        let mut edges: Vec<(u32, u32)> = Vec::new();
        for &a in &kept {
            for &b in self.partners.neighbours(a) {
                if a < b && !is_current(b) {
                    edges.push((local_of(a), local_of(b)));
                }
            }
        }
        let fresh_candidates: Vec<Candidate> = candidates
            .into_iter()
            .map(|(d2, t, b)| {
                let (x, y) = (fresh_local(t), local_of(b));
                let (ux, uy) = (REPLACEMENT, local_vertex(y).uav);
                // The pair key only groups candidates by pair; orientation must follow the local order.
                if x < y { Candidate::new(ux, uy, d2, x, y) } else { Candidate::new(uy, ux, d2, y, x) }
            })
            .collect();
        let n_local = kept.len() + fresh.len();
        edges.extend(one_to_one(fresh_candidates, n_local, None));

        let adjacency = Csr::from_edges(n_local, &edges);
        let groups = Groups::new(n_local, &edges);
        let before: f64 = affected.iter().map(|&g| self.values[g as usize].value).sum();
        let after: f64 = (0..groups.len())
            .map(|g| {
                value_members(groups.get(g), |l| local_vertex(l).confidence, |a, b| adjacency.adjacent(a, b), |_| ())
                    .value
            })
            .sum();
        Ok(before - after)
    }
}
