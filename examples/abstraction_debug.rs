//! Prints the finite abstraction of a spec (cells, moves, prepares edges).
//! `cargo run --example abstraction_debug -- specs/kitchen.json`

use ctbt::dynamics::abstraction::{Abstraction, Target};
use ctbt::dynamics::graph::Prepares;
use ctbt::dynamics::solve::SolverSettings;
use std::time::Duration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: abstraction_debug SPEC")?;
    let mut design = ctbt::Design::new(ctbt::load(std::path::Path::new(&path))?);
    let abs = Abstraction::build(
        &mut design,
        SolverSettings {
            timeout: Duration::from_secs(10),
            jobs: 2,
        },
    );
    let pool = &design.model.pool;
    for (k, a) in abs.table.atoms.iter().enumerate() {
        println!("atom {k}: {} ({:?})", pool.display(a.term), a.kind);
    }
    for (c, cell) in abs.cells.iter().enumerate() {
        println!(
            "cell {c}: {:?} leaf {} root {:?} at {:?}",
            cell.truth, design.model.leaves[cell.leaf].name, cell.root, cell.example
        );
    }
    for m in &abs.moves {
        let to = match m.target {
            Target::Cell(d) => format!("cell {d}"),
            other => format!("{other:?}"),
        };
        println!("move {} -> {to}: {:?}", m.from, m.answer);
    }
    let p = Prepares::new(&abs, &(0..design.model.leaves.len()).collect::<Vec<_>>());
    for e in &p.edges {
        println!(
            "edge {} -> {} witnessed {}",
            design.model.leaves[e.from].name,
            design.model.leaves[e.to].name,
            e.witness.is_some()
        );
    }
    println!(
        "incomplete: {:?}; {} queries, {} ms",
        abs.incomplete, abs.queries, abs.millis
    );
    Ok(())
}
