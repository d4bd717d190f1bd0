//! Convergence study of the paper's cases in panels and time step (docs/paper-results.md, "Convergence in panels and time step"):
//! prints a Markdown table of the cycle means. Run with
//! `cargo run --release --example convergence`.

use flapwing::case::Case;
use flapwing::core::solver::Simulation;

fn main() -> anyhow::Result<()> {
    let grids: [(usize, usize, usize); 6] =
        [(6, 10, 40), (12, 20, 40), (6, 10, 80), (6, 10, 160), (12, 20, 80), (4, 8, 40)];
    println!("| case | M x N | steps/period | C_L | C_T | C_P | eta | seconds |");
    println!("|---|---|---|---|---|---|---|---|");
    for name in ["paper-k0.1.toml", "paper-k0.75.toml"] {
        let path = format!("{}/assets/cases/{name}", env!("CARGO_MANIFEST_DIR"));
        for (m, n, spp) in grids {
            let sets = vec![
                format!("mesh.chordwise={m}"),
                format!("mesh.spanwise={n}"),
                format!("time.steps_per_period={spp}"),
            ];
            let case = Case::load(path.as_ref(), &sets)?;
            let started = std::time::Instant::now();
            let means = Simulation::new(case.resolve()?).run()?;
            println!(
                "| {name} | {m} x {n} | {spp} | {:.4} | {:.4} | {:.4} | {:.4} | {:.2} |",
                means.cl,
                means.ct,
                means.cp,
                means.efficiency,
                started.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}
