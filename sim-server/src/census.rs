//! The objects of interest of a city, counted per operational area: how many there are, of which class, and
//! how many never move. The numbers that say whether a city poses the paper's problem (its J values imply
//! fifty or more unique objects within reach of four UAVs over area #1).

use crate::camera::CameraSpec;
use crate::world::World;
use convcao_proto::ClassId;
use serde::Serialize;

/// One area of one city after `warmup` steps of traffic.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct AreaCensus {
    pub cars: usize,
    pub trucks: usize,
    pub people: usize,
    /// Objects that never move: parked vehicles and people standing still.
    pub still: usize,
}

impl AreaCensus {
    pub fn total(&self) -> usize {
        self.cars + self.trucks + self.people
    }
}

/// Areas #1, #2, #3 of the city of `seed`, after `warmup` steps.
pub fn census(seed: u64, warmup: u32) -> [AreaCensus; 3] {
    let mut world = World::new(seed, CameraSpec::default());
    for _ in 0..warmup {
        world.traffic.advance(crate::world::STEP_S);
    }
    let objects = world.traffic.objects();
    let still = world.traffic.static_count();
    let mut out: [AreaCensus; 3] = Default::default();
    for (i, o) in objects.iter().enumerate() {
        let p = crate::objects::centre_of(&o.solids);
        for (area, c) in world.city.areas.iter().zip(out.iter_mut()) {
            if !area.contains_with_margin(p.x, p.y, 0.0) {
                continue;
            }
            match o.class {
                ClassId::CAR => c.cars += 1,
                ClassId::TRUCK => c.trucks += 1,
                _ => c.people += 1,
            }
            c.still += usize::from(i < still);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_one_holds_objects_that_stay() {
        let [one, two, three] = census(0, 10);
        assert!(one.total() >= 60 && one.still * 3 >= one.total(), "{one:?}");
        assert!(two.total() > one.total() && three.total() > 0, "{two:?} {three:?}");
    }
}
