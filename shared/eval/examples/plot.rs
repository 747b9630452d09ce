//! Evaluate a solution against a dataset and write the table, the JSON report and the plots:
//! `cargo run --release -p strapnav-eval --example plot -- DATASET SOLUTION OUTDIR`.

use std::path::PathBuf;
use std::time::Instant;
use strapnav_eval::{EvalInput, evaluate, plots};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [dataset, solution, out] = args.as_slice() else {
        return Err("usage: plot DATASET SOLUTION OUTDIR".into());
    };
    let out = PathBuf::from(out);
    std::fs::create_dir_all(&out)?;
    let input = EvalInput::load(dataset.as_ref(), solution.as_ref())?;
    let (report, series) = evaluate(&input)?;
    let table = report.table();
    print!("{table}");
    std::fs::write(out.join("table.txt"), &table)?;
    std::fs::write(out.join("report.json"), report.to_json())?;
    let started = Instant::now();
    let files = plots::write_plots(&input, &series, &out)?;
    eprintln!("{} plots in {:.2} s", files.len(), started.elapsed().as_secs_f64());
    for f in files {
        println!("plot: {}", f.display());
    }
    Ok(())
}
