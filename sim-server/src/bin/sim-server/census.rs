//! `sim-server census`: the objects of interest per operational area, over a few cities.

use convcao_sim_server::census::{AreaCensus, census};

#[derive(clap::Args, Debug)]
pub struct CensusArgs {
    /// World seeds (cities), comma-separated
    #[arg(long, value_delimiter = ',', default_value = "0,1,2,3,4")]
    seeds: Vec<u64>,
    /// Steps of traffic before counting
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(0..=10_000))]
    warmup_steps: u32,
    /// Print JSON instead of a table
    #[arg(long)]
    json: bool,
}

pub fn run(args: &CensusArgs) -> anyhow::Result<()> {
    let rows: Vec<(u64, [AreaCensus; 3])> = args.seeds.iter().map(|&s| (s, census(s, args.warmup_steps))).collect();
    if args.json {
        let json: Vec<_> = rows.iter().map(|(seed, areas)| serde_json::json!({"seed": seed, "areas": areas})).collect();
        println!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(());
    }
    println!(
        "{:>6} {:>5} {:>6} {:>5} {:>7} {:>6} {:>6} {:>8}",
        "seed", "area", "total", "cars", "trucks", "people", "still", "still %"
    );
    for (seed, areas) in &rows {
        for (i, c) in areas.iter().enumerate() {
            let share = 100.0 * c.still as f64 / c.total().max(1) as f64;
            println!(
                "{seed:>6} {:>5} {:>6} {:>5} {:>7} {:>6} {:>6} {share:>7.0}%",
                i + 1,
                c.total(),
                c.cars,
                c.trucks,
                c.people,
                c.still
            );
        }
    }
    Ok(())
}
