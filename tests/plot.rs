//! `ctbt plot`: the SVG parses as XML and carries the layers a reader and a
//! script look for; bad flags exit 2 with a message.

mod common;
use common::*;
use predicates::prelude::*;

fn portrait(extra: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.svg");
    ctbt()
        .args(["plot"])
        .arg(spec("pendulum-repaired.json"))
        .args(["--x", "theta", "--y", "omega", "--resolution", "120"])
        .args(extra)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(0);
    std::fs::read_to_string(&out).unwrap()
}

fn has_class<'a>(doc: &'a roxmltree::Document, class: &str) -> Vec<roxmltree::Node<'a, 'a>> {
    doc.descendants()
        .filter(|n| n.attribute("class") == Some(class))
        .collect()
}

#[test]
fn pendulum_portrait_has_regions_legend_surfaces_and_trajectory() {
    let svg = portrait(&["--from", "theta=3,omega=0.5"]);
    let doc = roxmltree::Document::parse(&svg).expect("the SVG is well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");

    // One filled group per active leaf, each with at least one rectangle.
    let regions = has_class(&doc, "region");
    let leaves: Vec<&str> = regions
        .iter()
        .map(|g| g.attribute("data-leaf").unwrap())
        .collect();
    assert_eq!(leaves, ["swing_up", "balance"]);
    for g in &regions {
        assert!(g.attribute("fill").is_some());
        assert!(g.children().any(|c| c.has_tag_name("rect")));
    }

    // The legend names each leaf.
    let legend: Vec<&str> = has_class(&doc, "legend-leaf")
        .iter()
        .filter_map(|t| t.text())
        .collect();
    assert_eq!(legend, ["swing_up", "balance"]);

    // Switching surfaces are curves, not a raster.
    let surfaces = has_class(&doc, "surface");
    assert!(!surfaces.is_empty());
    let polylines = surfaces
        .iter()
        .flat_map(|g| g.children().filter(|c| c.has_tag_name("polyline")))
        .count();
    assert!(polylines >= 1);
    assert!(surfaces
        .iter()
        .any(|g| g.attribute("data-atom").unwrap().contains("cos(theta)")));

    // S_0 outlined, the field drawn, the axes named.
    assert!(!has_class(&doc, "success").is_empty());
    let arrows = has_class(&doc, "field")[0]
        .children()
        .filter(|c| c.has_tag_name("line"))
        .count();
    assert!(arrows > 100, "{arrows} arrows");
    let labels: Vec<&str> = has_class(&doc, "axis-label")
        .iter()
        .filter_map(|t| t.text())
        .collect();
    assert_eq!(labels, ["theta", "omega"]);

    // The trajectory: a polyline with many points, split where theta wraps.
    let traj = has_class(&doc, "trajectory");
    assert_eq!(traj.len(), 1);
    let lines: Vec<_> = traj[0]
        .children()
        .filter(|c| c.has_tag_name("polyline"))
        .collect();
    assert!(!lines.is_empty());
    let points: usize = lines
        .iter()
        .map(|l| l.attribute("points").unwrap().split(' ').count())
        .sum();
    assert!(points > 50, "{points} trajectory points");
}

#[test]
fn without_start_states_there_is_no_trajectory_and_samples_add_them() {
    let svg = portrait(&["--arrows", "0"]);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert!(has_class(&doc, "trajectory").is_empty());
    assert!(has_class(&doc, "field").is_empty());

    let svg = portrait(&["--samples", "3", "--seed", "7", "--arrows", "0"]);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    assert_eq!(has_class(&doc, "trajectory").len(), 3);
    // Reproducible from the seed.
    assert_eq!(
        svg,
        portrait(&["--samples", "3", "--seed", "7", "--arrows", "0"])
    );
}

#[test]
fn a_start_outside_the_constraint_is_drawn_with_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p.svg");
    ctbt()
        .args(["plot"])
        .arg(spec("pendulum-repaired.json"))
        .args(["--x", "theta", "--y", "omega", "--from", "theta=3,omega=0"])
        .arg("-o")
        .arg(&out)
        .assert()
        .code(0)
        .stderr(predicate::str::contains(
            "outside the domain box ∩ constraint",
        ));
    assert!(out.exists());
}

fn plot_fails(spec_name: &str, args: &[&str], out: &str) -> assert_cmd::assert::Assert {
    let dir = tempfile::tempdir().unwrap();
    ctbt()
        .args(["plot"])
        .arg(spec(spec_name))
        .args(args)
        .arg("-o")
        .arg(dir.path().join(out))
        .assert()
        .code(2)
}

#[test]
fn the_thermostat_has_one_state_and_is_refused() {
    plot_fails("thermostat.json", &["--x", "x", "--y", "x"], "t.svg").stderr(
        predicate::str::contains("needs two state variables")
            .and(predicate::str::contains("has 1 (x)")),
    );
}

#[test]
fn a_misspelt_axis_gets_a_suggestion() {
    plot_fails(
        "pendulum-repaired.json",
        &["--x", "thta", "--y", "omega"],
        "p.svg",
    )
    .stderr(
        predicate::str::contains("`thta` is not a state variable")
            .and(predicate::str::contains("did you mean `theta`?")),
    );
    plot_fails(
        "pendulum-repaired.json",
        &["--x", "theta", "--y", "omega", "--from", "omga=1"],
        "p.svg",
    )
    .stderr(predicate::str::contains("did you mean `omega`?"));
}

#[test]
fn only_svg_output_is_written() {
    plot_fails(
        "pendulum-repaired.json",
        &["--x", "theta", "--y", "omega"],
        "p.png",
    )
    .stderr(predicate::str::contains("SVG only"));
    plot_fails(
        "pendulum-repaired.json",
        &["--x", "theta", "--y", "theta"],
        "p.svg",
    )
    .stderr(predicate::str::contains("two different state variables"));
}

#[test]
fn the_library_entry_point_returns_the_svg() {
    let model = ctbt::spec::load(std::path::Path::new(&spec("pendulum-repaired.json"))).unwrap();
    let mut design = ctbt::Design::new(model);
    let settings = ctbt::plot::PlotSettings {
        x: "omega".into(),
        y: "theta".into(),
        resolution: 40,
        arrows: 5,
        ..Default::default()
    };
    let svg = ctbt::plot::phase_portrait(&mut design, &settings).unwrap();
    roxmltree::Document::parse(&svg).unwrap();
}
