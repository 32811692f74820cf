//! Prints the local abstraction of a spec (surfaces, parts, moves, prepares edges).
//! `cargo run --example abstraction_debug -- specs/kitchen.json`

use ctbt::Prepares;
use ctbt::SolverSettings;
use ctbt::{Abstraction, Target};
use std::time::Duration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: abstraction_debug SPEC")?;
    let design = ctbt::Design::new(ctbt::load(std::path::Path::new(&path))?);
    let abs = Abstraction::build(
        &design,
        SolverSettings {
            timeout: Duration::from_secs(10),
            jobs: 2,
        },
    );
    let pool = &design.model.pool;
    for (k, s) in abs.surfaces.surfaces.iter().enumerate() {
        println!(
            "surface {k}: {} = 0 (from `{}`)",
            pool.display(s.g),
            pool.display(s.term)
        );
    }
    for (p, part) in abs.parts.iter().enumerate() {
        println!(
            "part {p}: leaf {} root {:?} surfaces {:?} box {:?}\n    {}",
            design.model.leaves[part.leaf].name,
            part.root,
            part.surfaces,
            abs.boxes[p],
            pool.display(part.formula)
        );
    }
    for m in &abs.moves {
        let to = match m.target {
            Target::Part(d) => format!("part {d}"),
            other => format!("{other:?}"),
        };
        println!(
            "move {} -> {to} across `{}`: {:?}",
            m.from,
            pool.display(m.crossed.term),
            m.answer
        );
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
