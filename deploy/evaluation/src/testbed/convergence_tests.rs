//! The convergence test bed on seeds 0–19: Algorithms 1 + 2 must reach a large fraction of the reference
//! optimum, the shipped default (relocation of UAVs that add nothing) nearly all of it on every seed, and the
//! baselines must not.

use super::{Method, TestbedConfig, World, compare, run, standard_methods};
use convcao_agent::CaoParams;
use convcao_score::{ContributionConfig, DeltaMode};

#[test]
fn algorithm_two_reaches_most_of_the_optimum_and_baselines_do_not() {
    let seeds: Vec<u64> = (0..20).collect();
    let methods: Vec<_> = standard_methods(300).into_iter().filter(|(n, _)| *n != "authors").collect();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let c = compare(TestbedConfig::default(), &seeds, &methods, threads);
    eprintln!("{}", c.table());
    let mean = |name: &str| c.mean(c.methods.iter().position(|p| p == name).unwrap());
    let best = mean("paper").max(mean("undivided"));
    assert!(best >= 0.70, "best paper-faithful variant reached {best:.3} of the optimum, want ≥ 0.70");
    let default = c.methods.iter().position(|p| p == "default").unwrap();
    assert!(c.mean(default) >= 0.95, "the default reached {:.3} of the optimum, want ≥ 0.95", c.mean(default));
    assert!(c.min(default) >= 0.9, "the default's worst seed reached {:.3}: a hot spot went unseen", c.min(default));
    assert!(c.mean(default) > mean("marginal") + 0.1, "relocation is what lifts it from {:.3}", mean("marginal"));
    for baseline in ["stay", "random"] {
        assert!(mean(baseline) <= 0.35, "{baseline} reached {:.3} of the optimum, want ≤ 0.35", mean(baseline));
    }
    // The curve climbs: the last 50 steps are well above the first 5.
    let paper = &c.curves[c.methods.iter().position(|p| p == "paper").unwrap()];
    let head = paper[..5].iter().sum::<f64>() / 5.0;
    assert!(mean("paper") > 2.0 * head, "J(k) from {head:.3} to {:.3}", mean("paper"));
}

#[test]
fn same_seed_same_run_and_thread_count_does_not_matter() {
    let world = World::generate(TestbedConfig { steps: 60, ..Default::default() }, 3);
    let paper = ContributionConfig { delta: DeltaMode::PAPER, ..ContributionConfig::paper() };
    for method in [
        Method::ConvCao { params: CaoParams::paper(), contribution: paper },
        Method::ConvCao { params: CaoParams::default(), contribution: ContributionConfig::default() },
    ] {
        let (a, b) = (run(&world, method), run(&world, method));
        assert_eq!(a, b);
        let other = World::generate(TestbedConfig { steps: 60, ..Default::default() }, 4);
        assert_ne!(run(&other, method).j, a.j);
    }
    let config = TestbedConfig { steps: 40, ..Default::default() };
    let methods = &standard_methods(40)[2..3];
    assert_eq!(compare(config, &[5, 6, 7], methods, 1), compare(config, &[5, 6, 7], methods, 3));
}
