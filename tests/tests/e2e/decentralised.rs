//! The decentralised swarm in-process (no coordinator: every agent scores its own Δ_i from the reports it
//! hears). With every agent hearing every other it is the central swarm, bit for bit — J(k), every Δ_i(k) and
//! every pose — on the main job's seed and three more fixed here; hearing only the UAVs whose detections can
//! match its own, each agent's Δ_i replays from the reports it heard; hearing the chains of such neighbours too,
//! each Δ_i is the coordinator's; a short radio range hears fewer.

use convcao_agent::peers::Neighbourhood;
use convcao_coordinator::runlog::StepRecord;
use convcao_in_process::{Policy, SharedDetector, fly};
use convcao_run_file::SwarmFile;

const STEPS: u64 = 40;

fn file(seed: u64, neighbours: Neighbourhood, comm_range_m: Option<f64>) -> SwarmFile {
    let mut f = SwarmFile::default();
    (f.run.uavs, f.run.steps, f.run.area, f.run.seed) = (4, STEPS, 1, seed);
    f.coordination.neighbours = neighbours;
    f.coordination.comm_range_m = comm_range_m;
    f
}

fn deltas(records: &[StepRecord]) -> Vec<Option<u64>> {
    records.iter().flat_map(|r| r.uavs.iter().map(|u| u.delta.map(f64::to_bits))).collect()
}

#[test]
fn hearing_everyone_is_the_central_swarm_bit_for_bit_and_neighbours_replay() {
    let _turn = convcao_tests::take_turn();
    let detector = SharedDetector::load(&SwarmFile::default()).expect("the detector");
    for seed in [0, 21, 22, 23] {
        let central = fly(&file(seed, Neighbourhood::Everyone, None), Policy::ConvCao, &detector).unwrap();
        let everyone =
            fly(&file(seed, Neighbourhood::Everyone, None), Policy::ConvCaoDecentralised, &detector).unwrap();
        let j = |r: &[StepRecord]| r.iter().map(|s| s.j.to_bits()).collect::<Vec<_>>();
        assert_eq!(j(&central), j(&everyone), "seed {seed}: J(k)");
        assert_eq!(deltas(&central), deltas(&everyone), "seed {seed}: Δ_i(k)");
        let poses = |r: &[StepRecord]| r.iter().flat_map(|s| s.uavs.iter().map(|u| u.pose)).collect::<Vec<_>>();
        assert_eq!(poses(&central), poses(&everyone), "seed {seed}: x_i(k)");
        let lens: Vec<usize> =
            everyone.iter().flat_map(|r| &r.uavs).map(|u| u.heard.as_ref().map_or(0, Vec::len)).collect();
        assert!(lens.iter().all(|&l| l == 4), "{lens:?}");
        assert!(central.iter().flat_map(|r| &r.uavs).all(|u| u.heard.is_none() && u.central_delta.is_none()));
    }
    let matching = file(0, Neighbourhood::Matching, None);
    let records = fly(&matching, Policy::ConvCaoDecentralised, &detector).unwrap();
    let replayed = convcao_coordinator::replay::replay(&records, &matching.coordinator).unwrap();
    assert!(replayed.matched(), "each Δ_i from the reports its UAV heard: {:?}", replayed.mismatches);
    let heard =
        |r: &[StepRecord]| r.iter().flat_map(|s| &s.uavs).map(|u| u.heard.as_ref().unwrap().len()).sum::<usize>();
    let near = fly(&file(0, Neighbourhood::Matching, Some(20.0)), Policy::ConvCaoDecentralised, &detector).unwrap();
    assert!(
        heard(&records) <= 4 * 4 * STEPS as usize && heard(&near) < heard(&records),
        "{} {}",
        heard(&near),
        heard(&records)
    );
    assert!(records.iter().all(|r| r.uavs.len() == 4), "every UAV scored every step");
    // Hearing the chains of matching neighbours as well, each Δ_i is the one the coordinator gives.
    let connected = fly(&file(0, Neighbourhood::Connected, None), Policy::ConvCaoDecentralised, &detector).unwrap();
    let own_and_central: Vec<_> = connected
        .iter()
        .flat_map(|r| &r.uavs)
        .map(|u| (u.delta.map(f64::to_bits), u.central_delta.map(f64::to_bits)))
        .collect();
    assert!(own_and_central.iter().all(|(own, central)| own == central), "{own_and_central:?}");
    assert!(heard(&connected) >= heard(&records));
}
