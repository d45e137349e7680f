//! `swarm experiment` as a user runs it: the quick suite produces every figure, the report and the figures'
//! numbers; a single condition writes its per-run logs and its final J per seed; a second invocation resumes
//! (runs nothing again), an earlier run of a baseline is reused only once it reproduces, a condition is compared
//! seed by seed with an earlier experiment's runs, and a bad argument is refused.

use convcao_tests::binary;
use std::path::{Path, PathBuf};
use std::process::Command;

fn swarm(args: &[&str]) -> (bool, String) {
    let out = Command::new(binary("swarm")).args(args).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout))
}

/// An experiment's output directory, not yet there (`swarm experiment` makes it).
fn scratch(name: &str) -> PathBuf {
    convcao_tests::scratch(&format!("experiment-{name}")).join("out")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

#[test]
fn the_quick_suite_draws_every_figure_and_writes_the_report() {
    let _turn = convcao_tests::take_turn();
    let out = scratch("quick");
    let (ok, log) = swarm(&["experiment", "--suite", "quick", "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(ok, "{log}");
    for file in [
        "fig3-areas.png",
        "fig4-convergence.png",
        "fig5-baselines.png",
        "fig6-density.png",
        "fig7-sizes.png",
        "fig8-violin.png",
    ] {
        let bytes = std::fs::read(out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 24, "{file} is not a PNG");
        let (w, h) = (
            u32::from_be_bytes(bytes[16..20].try_into().unwrap()),
            u32::from_be_bytes(bytes[20..24].try_into().unwrap()),
        );
        assert!(w >= 400 && h >= 300, "{file} is {w}×{h}");
    }
    let summary = json(&out.join("summary.json"));
    for area in ["1", "2", "3"] {
        for key in ["convcao_final_j", "ratio_vs_stay", "ratio_vs_random_walk", "climb_ratio", "steps_to_90pct"] {
            assert!(!summary[area][key].is_null(), "summary.json[{area}][{key}] is missing: {}", summary[area]);
        }
        assert!(summary[area]["convcao_final_j"].as_f64().unwrap() > 0.0);
    }
    assert!(summary["1"]["ratio_vs_semi_exhaustive"].as_f64().is_some(), "the semi-exhaustive baseline ran on area #1");
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(report.contains("ConvCAO / stay") && report.contains("fig5-baselines.png"), "{report}");
    // The report reads its own runs: one sentence per area with that area's figures, no prose of other flights.
    let cao_1 = summary["1"]["convcao_final_j"].as_f64().unwrap();
    assert!(report.contains(&format!("- Area #1: ConvCAO ends at a final J of {cao_1:.2}")), "{report}");
    assert!(!report.contains("development seeds"), "prose of other flights in the report");
    let runs = std::fs::read_to_string(out.join("final.csv")).unwrap().lines().count() - 1;
    assert_eq!(runs, 29, "every run of the quick suite is in final.csv");
}

#[test]
fn a_single_condition_writes_its_runs_and_resumes() {
    let _turn = convcao_tests::take_turn();
    let out = scratch("single");
    let dir = out.to_str().unwrap();
    let args =
        ["experiment", "--policy", "random-walk", "--area", "2", "--uavs", "2", "--steps", "6", "--seeds", "3,5"];
    let (ok, log) = swarm(&[&args[..], &["--out", dir, "--quiet"]].concat());
    assert!(ok, "{log}");
    let summary = json(&out.join("summary.json"));
    assert!(summary["final_j"]["3"].as_f64().is_some() && summary["final_j"]["5"].as_f64().is_some(), "{summary}");
    let log = out.join("runs/random-walk-a2-n2/seed-3/run.jsonl");
    assert_eq!(std::fs::read_to_string(&log).unwrap().lines().count(), 6);
    let written = std::fs::metadata(&log).unwrap().modified().unwrap();
    let (ok, _) = swarm(&[&args[..], &["--out", dir, "--quiet"]].concat());
    assert!(ok);
    assert_eq!(std::fs::metadata(&log).unwrap().modified().unwrap(), written, "a finished run was run again");
    // Resuming from another run file is refused, naming the run and the difference; nothing is overwritten.
    let other = out.join("other.toml");
    std::fs::write(&other, "[algorithm]\nridge_selection = \"fixed\"\n").unwrap();
    let (ok, err) = swarm(&[&args[..], &["--out", dir, "--quiet", "--config", other.to_str().unwrap()]].concat());
    assert!(!ok && err.contains("another run file") && err.contains("ridge_selection"), "{err}");
    assert_eq!(std::fs::metadata(&log).unwrap().modified().unwrap(), written, "a finished run was overwritten");
    // Each run's directory is a run directory: its log replays.
    let (ok, log) = swarm(&["replay", out.join("runs/random-walk-a2-n2/seed-5").to_str().unwrap()]);
    assert!(ok && log.contains("matched"), "{log}");
    let (ok, err) = swarm(&["experiment", "--policy", "stay", "--seeds", "9..3", "--out", dir]);
    assert!(!ok && err.contains("--seeds"), "{err}");
}

#[test]
fn a_baseline_is_reused_only_when_its_first_seed_reproduces() {
    let _turn = convcao_tests::take_turn();
    let first = scratch("reuse-from");
    let args = ["experiment", "--policy", "stay", "--area", "1", "--uavs", "2", "--steps", "5", "--seeds", "0,1,2"];
    let (ok, log) = swarm(&[&args[..], &["--out", first.to_str().unwrap(), "--quiet"]].concat());
    assert!(ok, "{log}");
    let stored = first.join("j.csv");
    assert_eq!(std::fs::read_to_string(&stored).unwrap().lines().count(), 4, "a header and one line per run");

    let again = scratch("reuse-to");
    let reuse = ["--reuse", stored.to_str().unwrap(), "--quiet"];
    let (ok, log) = swarm(&[&args[..], &["--out", again.to_str().unwrap()], &reuse[..]].concat());
    assert!(ok && log.contains("1 run now") && log.contains("3 taken from the file, checked against 1"), "{log}");
    assert!(again.join("runs/stay-a1-n2/seed-0").is_dir() && !again.join("runs/stay-a1-n2/seed-1").exists());
    let final_csv = |dir: &Path| std::fs::read_to_string(dir.join("final.csv")).unwrap();
    assert_eq!(final_csv(&again), final_csv(&first), "the reused runs' figures are the stored ones");
    // Resuming that directory without --reuse would fly the reused runs after all: refused, saying how to go on.
    let (ok, err) = swarm(&[&args[..], &["--out", again.to_str().unwrap(), "--quiet"]].concat());
    assert!(!ok && err.contains("stay-a1-n2") && err.contains(&format!("--reuse {}", stored.display())), "{err}");
    assert!(!again.join("runs/stay-a1-n2/seed-1").exists(), "a reused run was flown");
    let (ok, log) = swarm(&[&args[..], &["--out", again.to_str().unwrap()], &reuse[..]].concat());
    assert!(ok && log.contains("0 run now, 1 found finished, 3 taken from the file"), "{log}");

    // More seeds than the file holds: the stored ones are taken, the others flown.
    let more = scratch("reuse-more");
    let five = ["experiment", "--policy", "stay", "--area", "1", "--uavs", "2", "--steps", "5", "--seeds", "0..5"];
    let (ok, log) = swarm(&[&five[..], &["--out", more.to_str().unwrap()], &reuse[..]].concat());
    assert!(ok && log.contains("5 runs (3 run now") && log.contains("3 taken from the file"), "{log}");
    assert!(more.join("runs/stay-a1-n2/seed-4").is_dir() && !more.join("runs/stay-a1-n2/seed-2").exists());
    let (stored_lines, topped) = (final_csv(&first), final_csv(&more));
    assert!(topped.starts_with(&stored_lines) && topped.lines().count() == 6, "{topped}");

    // One J value changed in the last digit: the check run no longer matches and nothing is reused.
    let text = std::fs::read_to_string(&stored).unwrap();
    let line = text.lines().nth(1).unwrap();
    let (head, j) = line.rsplit_once(',').unwrap();
    let mut values: Vec<f64> = j.split(';').map(|v| v.parse().unwrap()).collect();
    values[3] = f64::from_bits(values[3].to_bits() + 1);
    let changed: Vec<String> = values.iter().map(|v| format!("{v:?}")).collect();
    let tampered = first.join("tampered.csv");
    std::fs::write(&tampered, text.replace(line, &format!("{head},{}", changed.join(";")))).unwrap();
    let elsewhere = scratch("reuse-stale");
    let (ok, err) = swarm(
        &[&args[..], &["--out", elsewhere.to_str().unwrap(), "--quiet", "--reuse", tampered.to_str().unwrap()]]
            .concat(),
    );
    assert!(!ok && err.contains("stale") && err.contains("stay-a1-n2 seed 0: J(3)"), "{err}");
    // ConvCAO itself is never taken from the file: it is what a change is tried on.
    let (ok, err) = swarm(&[
        "experiment",
        "--policy",
        "convcao",
        "--uavs",
        "2",
        "--steps",
        "5",
        "--seeds",
        "0",
        "--out",
        elsewhere.to_str().unwrap(),
        "--reuse",
        stored.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("none of these conditions' baselines"), "{err}");
}

#[test]
fn a_condition_is_compared_seed_by_seed_with_an_earlier_experiment() {
    let _turn = convcao_tests::take_turn();
    let (stay, convcao) = (scratch("against-stay"), scratch("against-convcao"));
    let world = ["--area", "1", "--uavs", "2", "--steps", "5", "--seeds", "0,1,2", "--quiet"];
    let (ok, log) =
        swarm(&[&["experiment", "--policy", "stay"][..], &world, &["--out", stay.to_str().unwrap()]].concat());
    assert!(ok, "{log}");
    let fly = |against: &Path| {
        swarm(
            &[
                &["experiment", "--policy", "convcao"][..],
                &world,
                &["--out", convcao.to_str().unwrap(), "--against", against.to_str().unwrap()],
            ]
            .concat(),
        )
    };
    // A directory stands for its j.csv; without a ConvCAO condition there, the one other policy on the world.
    let (ok, log) = fly(&stay);
    assert!(ok && log.contains("convcao-a1-n2 against stay-a1-n2") && log.contains("over 3 paired seeds"), "{log}");
    let pairing = &json(&convcao.join("against.json"))["pairings"][0];
    let png = std::fs::read(convcao.join("against.png")).expect("against.png beside against.json");
    assert!(png.starts_with(b"\x89PNG") && log.contains("seed by seed:"), "{log}");
    assert_eq!(pairing["seeds"].as_array().map(Vec::len), Some(3), "{pairing}");
    let own = json(&convcao.join("summary.json"));
    let mean_of = |summary: &serde_json::Value| {
        summary["conditions"].as_object().unwrap().values().next().unwrap()["mean_final_j"].as_f64().unwrap()
    };
    assert_eq!(pairing["pairs"], 3);
    assert!((pairing["mean_final_j"].as_f64().unwrap() - mean_of(&own)).abs() < 1e-9, "{pairing}");
    assert!(
        (pairing["against_mean_final_j"].as_f64().unwrap() - mean_of(&json(&stay.join("summary.json")))).abs() < 1e-9
    );
    // Against itself: every seed ties, the final J read back from j.csv is the run's own.
    let (ok, log) = fly(&convcao.join("j.csv"));
    assert!(ok && log.contains("higher on 0, lower on 0, median ratio 1.000, sign test p = 1.000"), "{log}");
    assert!(log.contains("convcao-a1-n2 against its runs there: final J"), "one id named once: {log}");
    // Nothing to pair with (runs of another length): refused, after the results are written.
    let short = scratch("against-short");
    let (ok, _) = swarm(&[
        "experiment",
        "--policy",
        "stay",
        "--uavs",
        "2",
        "--steps",
        "4",
        "--seeds",
        "0",
        "--quiet",
        "--out",
        short.to_str().unwrap(),
    ]);
    assert!(ok);
    let (ok, err) = fly(&short);
    assert!(!ok && err.contains("none of these conditions has runs there"), "{err}");
    // A path that is not there is refused before anything is flown.
    let nowhere = scratch("against-nowhere");
    let fresh = scratch("against-fresh");
    let (ok, err) = swarm(
        &[
            &["experiment", "--policy", "convcao"][..],
            &world,
            &["--out", fresh.to_str().unwrap(), "--against", nowhere.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(!ok && err.contains("cannot read"), "{err}");
    assert!(!fresh.exists(), "runs were flown before the comparison's file was read");
}
