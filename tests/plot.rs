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

/// `ctbt plot SPEC ARGS -o NAME` (exit 0) and the file it wrote.
fn plot_file(spec_name: &str, args: &[&str], name: &str) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join(name);
    ctbt()
        .args(["plot"])
        .arg(spec(spec_name))
        .args(args)
        .arg("-o")
        .arg(&out)
        .assert()
        .code(0);
    std::fs::read(&out).unwrap()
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
fn the_thermostat_is_drawn_over_time_with_its_regions_as_bands() {
    let svg = String::from_utf8(plot_file(
        "thermostat.json",
        &["--resolution", "80"],
        "t.svg",
    ))
    .unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let leaves: Vec<&str> = has_class(&doc, "region")
        .iter()
        .map(|g| g.attribute("data-leaf").unwrap())
        .collect();
    assert_eq!(leaves, ["heat", "cool"]);
    // Bands span the whole time axis (x = LEFT, width = SIZE).
    for g in has_class(&doc, "region") {
        for r in g.children().filter(|c| c.has_tag_name("rect")) {
            assert_eq!(r.attribute("width"), Some("600"));
        }
    }
    let labels: Vec<&str> = has_class(&doc, "axis-label")
        .iter()
        .filter_map(|t| t.text())
        .collect();
    assert_eq!(labels, ["time", "x"]);
    let title = has_class(&doc, "title")[0].text().unwrap();
    assert_eq!(title, "thermostat: x over time");
    // Five default starts; they meet x = T and slide there.
    assert_eq!(has_class(&doc, "trajectory").len(), 5);
    assert!(!has_class(&doc, "sliding").is_empty());
    // The region boundary x = T is a horizontal line at T = 20 (y = 340).
    let surface = &has_class(&doc, "surface")[0];
    let line = surface
        .children()
        .find(|c| c.has_tag_name("polyline"))
        .unwrap();
    assert_eq!(line.attribute("points"), Some("70,340 670,340"));
    assert_legend_matches_layers(&doc);
}

/// The legend has one key per layer drawn, and only those.
fn assert_legend_matches_layers(doc: &roxmltree::Document) {
    let mut keys: Vec<&str> = has_class(doc, "legend-key")
        .iter()
        .map(|k| k.attribute("data-key").unwrap())
        .collect();
    keys.sort_unstable();
    let mut drawn: Vec<&str> = [
        "outside",
        "surface",
        "discontinuity",
        "success",
        "field",
        "trajectory",
        "sliding",
    ]
    .into_iter()
    .filter(|class| !has_class(doc, class).is_empty())
    .collect();
    drawn.sort_unstable();
    assert_eq!(keys, drawn);
    // Leaf swatches: regions shown or leaves a trajectory passes through.
    let mut legend: Vec<&str> = has_class(doc, "legend-leaf")
        .iter()
        .filter_map(|t| t.text())
        .collect();
    let mut shown: Vec<&str> = has_class(doc, "region")
        .iter()
        .map(|g| g.attribute("data-leaf").unwrap())
        .chain(
            has_class(doc, "trajectory")
                .iter()
                .flat_map(|g| g.children().filter_map(|c| c.attribute("data-leaf"))),
        )
        .collect();
    legend.sort_unstable();
    shown.sort_unstable();
    shown.dedup();
    assert_eq!(legend, shown);
}

#[test]
fn controller_discontinuities_are_drawn_where_their_leaf_is_active() {
    let svg = portrait(&["--arrows", "0"]);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let jumps = has_class(&doc, "discontinuity");
    assert!(!jumps.is_empty(), "swing_up's controller switches branch");
    for g in &jumps {
        assert_eq!(g.attribute("data-leaf"), Some("swing_up"));
        assert!(g.attribute("data-term").unwrap().ends_with("= 0"));
    }
    // No trajectory, no field: the legend says neither.
    let keys: Vec<&str> = has_class(&doc, "legend-key")
        .iter()
        .map(|k| k.attribute("data-key").unwrap())
        .collect();
    assert!(keys.contains(&"discontinuity"));
    assert!(
        !keys.contains(&"trajectory") && !keys.contains(&"field") && !keys.contains(&"sliding")
    );
    assert_legend_matches_layers(&doc);
}

#[test]
fn trajectories_are_coloured_by_the_active_leaf() {
    let svg = portrait(&["--from", "theta=0.3,omega=0.2", "--arrows", "0"]);
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let traj = &has_class(&doc, "trajectory")[0];
    let stretches: Vec<(&str, &str)> = traj
        .children()
        .filter(|c| c.has_tag_name("polyline"))
        .map(|c| {
            (
                c.attribute("data-leaf").unwrap(),
                c.attribute("stroke").unwrap(),
            )
        })
        .collect();
    // From inside swing_up's region near the top into balance's.
    let leaves: Vec<&str> = stretches.iter().map(|s| s.0).collect();
    assert_eq!(leaves.first(), Some(&"swing_up"), "{leaves:?}");
    assert!(leaves.contains(&"balance"), "{leaves:?}");
    let colour = |leaf: &str| stretches.iter().find(|s| s.0 == leaf).map(|s| s.1).unwrap();
    assert_ne!(colour("swing_up"), colour("balance"));
    // The legend's swatch for a leaf carries its trajectory colour.
    for leaf in ["swing_up", "balance"] {
        let text = has_class(&doc, "legend-leaf")
            .into_iter()
            .find(|t| t.text() == Some(leaf))
            .unwrap();
        let swatch = text.prev_sibling_element().unwrap();
        assert_eq!(swatch.attribute("stroke"), Some(colour(leaf)));
    }
    assert_legend_matches_layers(&doc);
}

#[test]
fn the_title_names_the_values_of_the_other_states() {
    let args = [
        "--x",
        "pos",
        "--y",
        "a",
        "--at",
        "h=0.5",
        "--resolution",
        "40",
        "--arrows",
        "0",
    ];
    let svg = String::from_utf8(plot_file("kitchen.json", &args, "k.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let title = has_class(&doc, "title")[0].text().unwrap();
    assert_eq!(title, "kitchen-lamps: pos × a at b = 0.5, h = 0.5, t_a = 1");
}

#[test]
fn a_png_is_a_decodable_picture_of_the_svg() {
    let bytes = plot_file("thermostat.json", &["--resolution", "20"], "t.png");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let png = resvg::tiny_skia::Pixmap::decode_png(&bytes).expect("the PNG decodes");
    // Twice the SVG's 930 × 700.
    assert_eq!((png.width(), png.height()), (1860, 1400));
    // Not blank: the bands are coloured.
    assert!(png.pixels().iter().any(|p| p.red() != p.blue()));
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
fn only_svg_and_png_output_is_written() {
    plot_fails(
        "pendulum-repaired.json",
        &["--x", "theta", "--y", "omega"],
        "p.jpg",
    )
    .stderr(predicate::str::contains("ending in .svg or .png"));
    plot_fails(
        "pendulum-repaired.json",
        &["--x", "theta", "--y", "theta"],
        "p.svg",
    )
    .stderr(predicate::str::contains("two different state variables"));
    plot_fails("pendulum-repaired.json", &["--x", "theta"], "p.svg")
        .stderr(predicate::str::contains("give --x and --y"));
}

#[test]
fn library_errors_name_no_cli_flags() {
    let model = ctbt::spec::load(std::path::Path::new(&spec("pendulum-repaired.json"))).unwrap();
    let design = ctbt::Design::new(model);
    let settings = ctbt::plot::PlotSettings {
        x: "thta".into(),
        y: "omega".into(),
        ..Default::default()
    };
    let e = ctbt::plot::phase_portrait(&design, &settings).unwrap_err();
    assert_eq!(
        e,
        ctbt::plot::PlotError::UnknownState {
            role: ctbt::plot::Role::Horizontal,
            name: "thta".into(),
            help: "did you mean `theta`?".into()
        }
    );
    let text = e.to_string();
    assert!(text.starts_with("the horizontal axis: `thta`"), "{text}");
    assert!(!text.contains("--"), "{text}");
}

#[test]
fn the_library_entry_point_returns_the_svg() {
    let model = ctbt::spec::load(std::path::Path::new(&spec("pendulum-repaired.json"))).unwrap();
    let design = ctbt::Design::new(model);
    let settings = ctbt::plot::PlotSettings {
        x: "omega".into(),
        y: "theta".into(),
        resolution: 40,
        arrows: 5,
        ..Default::default()
    };
    let svg = ctbt::plot::phase_portrait(&design, &settings).unwrap();
    roxmltree::Document::parse(&svg).unwrap();
}
