//! Phase portraits (`ctbt plot`): an SVG picture of a design over two state
//! variables, the others held fixed, like Fig. 1 and Fig. 5 of the paper —
//! or, for a one-state design, the state over time with the operating
//! regions as bands (Fig. 1's thermostat).
//!
//! Layers, bottom to top: the operating regions filled by active leaf (one
//! `<g class="region" data-leaf=NAME>` per leaf that is active somewhere in
//! the picture, cells merged per row run), states outside the constraint
//! greyed (`class="outside"`), the switching surfaces of the regions (the
//! zero sets of the region atoms, by marching squares: `class="surface"`),
//! the controller discontinuities `check` analyses (where a leaf's
//! closed-loop field switches branch — `min`, `sat`, `if`, … — drawn only
//! where that leaf is active: `class="discontinuity" data-leaf=NAME`), the
//! outline of S_0 (root success, `class="success"`), the closed-loop field
//! of the active leaf as arrows (`class="field"`), trajectories from
//! [`crate::sim`] coloured by the active leaf along them
//! (`class="trajectory"`, one polyline per leaf stretch with `data-leaf`;
//! sliding spans `class="sliding"`), axes with ticks, a title naming the
//! values the other states are held at, and a legend with one entry per
//! layer actually drawn (`class="legend-key" data-key=LAYER CLASS`).
//!
//! The SVG is written directly rather than through `plotters`: the picture
//! needs rectangles, polylines and text only, and writing them ourselves
//! keeps full control of the markup (the classes and `data-` attributes
//! tests and users select on) and never loads a font — text is left to the
//! viewer (`font-family="sans-serif"`), so nothing can panic on a machine
//! without system fonts.

pub(crate) mod contour;
mod layers;
pub(crate) mod png;
mod portrait;
pub(crate) mod svg;
mod timeline;

use crate::design::Design;
use crate::sim::montecarlo::SplitMix64;
use crate::sim::System;

pub use png::svg_to_png;

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSettings {
    /// The horizontal and vertical state variables. A one-state design is
    /// drawn over time: `x` is then that state or empty, `y` empty or the
    /// same state.
    pub x: String,
    pub y: String,
    /// Values of the other state variables (default: the middle of their box).
    pub at: Vec<(String, f64)>,
    /// Trajectory start points; variables not named take the plane's values
    /// (`at`, or the middle of their box).
    pub from: Vec<Vec<(String, f64)>>,
    /// Further trajectories from uniform samples of the plotted box ∩
    /// constraint. (A one-state picture with neither `from` nor `samples`
    /// starts from five evenly spaced states, so it shows some motion.)
    pub samples: usize,
    pub seed: u64,
    /// Simulated time per trajectory.
    pub horizon: f64,
    /// Grid cells per axis for the regions and surfaces.
    pub resolution: usize,
    /// Arrows per axis of the vector field (0: none).
    pub arrows: usize,
}

impl Default for PlotSettings {
    fn default() -> Self {
        PlotSettings {
            x: String::new(),
            y: String::new(),
            at: Vec::new(),
            from: Vec::new(),
            samples: 0,
            seed: 0,
            horizon: crate::sim::Settings::default().horizon, // one default everywhere (30)
            resolution: 200,
            arrows: 20,
        }
    }
}

/// Which part of the settings named a state (the CLI maps it to its flag).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// `PlotSettings::x`.
    Horizontal,
    /// `PlotSettings::y`.
    Vertical,
    /// `PlotSettings::at`.
    Fixed,
    /// `PlotSettings::from`.
    Start,
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Role::Horizontal => "the horizontal axis",
            Role::Vertical => "the vertical axis",
            Role::Fixed => "a fixed state value",
            Role::Start => "a start state",
        })
    }
}

/// Why no portrait could be drawn (the CLI exits 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    #[error("a phase portrait of `{spec}` needs two different state variables as axes; the states are {names}")]
    NeedsTwoAxes { spec: String, names: String },
    #[error("{role}: `{name}` is not a state variable\n   = help: {help}")]
    UnknownState {
        role: Role,
        name: String,
        help: String,
    },
    #[error("`{0}` is an axis of the plot; fix only the other states")]
    FixedAxis(String),
    #[error("{role}: the value of `{name}` is not a finite number")]
    NotFinite { role: Role, name: String },
    #[error("state `{0}` has no domain box; a portrait needs one for each axis and for every state not held at a given value (add it under \"domain\")")]
    NoDomain(String),
    #[error("{0}")]
    Invalid(String),
}

/// The slice of the state space a picture shows: the axes and the values
/// every other state is held at.
pub(crate) struct Slice {
    pub names: Vec<String>,
    pub x: usize,
    /// None: a one-state design, drawn over time.
    pub y: Option<usize>,
    pub x_box: (f64, f64),
    pub y_box: (f64, f64),
    /// A full state: the held values, NaN on the axes.
    pub base: Vec<f64>,
    pub starts: Vec<Vec<f64>>,
    pub periodic: Vec<bool>,
}

impl Slice {
    /// The state at axis values (x, y); `y` is ignored for a one-state slice.
    pub fn state_at(&self, x: f64, y: f64) -> Vec<f64> {
        let mut s = self.base.clone();
        s[self.x] = x;
        if let Some(iy) = self.y {
            s[iy] = y;
        }
        s
    }

    /// "at v = 1, w = 2": the held states, for the title (empty if none).
    pub fn held_values(&self) -> String {
        let held: Vec<String> = (0..self.names.len())
            .filter(|&k| k != self.x && Some(k) != self.y)
            .map(|k| format!("{} = {}", self.names[k], svg::short(self.base[k])))
            .collect();
        if held.is_empty() {
            String::new()
        } else {
            format!("at {}", held.join(", "))
        }
    }
}

/// Plot area and margins, in pixels.
pub(crate) const LEFT: f64 = 70.0;
pub(crate) const TOP: f64 = 40.0;
pub(crate) const SIZE: f64 = 600.0;
pub(crate) const BOTTOM: f64 = 60.0;
pub(crate) const LEGEND: f64 = 260.0;

/// The SVG text of the phase portrait of `design`.
pub fn phase_portrait(design: &Design, settings: &PlotSettings) -> Result<String, PlotError> {
    phase_portrait_with_notes(design, settings).map(|(svg, _)| svg)
}

/// As [`phase_portrait`], with notes for the user (e.g. a trajectory that
/// starts outside the domain box ∩ constraint and so ends at once).
pub fn phase_portrait_with_notes(
    design: &Design,
    settings: &PlotSettings,
) -> Result<(String, Vec<String>), PlotError> {
    check_settings(settings)?;
    let mut slice = slice(design, settings)?;
    let sys = System::new(design);
    let one_state = slice.y.is_none();
    if one_state && settings.from.is_empty() && settings.samples == 0 {
        slice.starts = evenly_spaced_starts(&slice, 5);
    }
    slice.starts.extend(sampled_starts(&sys, &slice, settings));
    let mut notes = Vec::new();
    let svg = if one_state {
        timeline::draw(design, &sys, &slice, settings, &mut notes)
    } else {
        portrait::draw(design, &sys, &slice, settings, &mut notes)
    };
    Ok((svg, notes))
}

fn check_settings(settings: &PlotSettings) -> Result<(), PlotError> {
    if settings.resolution < 2 || settings.resolution > 2000 {
        return Err(PlotError::Invalid(format!(
            "resolution {} must be between 2 and 2000",
            settings.resolution
        )));
    }
    if settings.arrows > 200 {
        return Err(PlotError::Invalid(format!(
            "arrows {} must be at most 200",
            settings.arrows
        )));
    }
    if !(settings.horizon.is_finite() && settings.horizon > 0.0 && settings.horizon <= 1e6) {
        return Err(PlotError::Invalid(format!(
            "horizon {} is not a time in (0, 1e6]",
            settings.horizon
        )));
    }
    Ok(())
}

/// The index of state `name`, or an error with a suggestion.
fn find_state(names: &[String], role: Role, name: &str) -> Result<usize, PlotError> {
    names
        .iter()
        .position(|n| n == name)
        .ok_or_else(|| PlotError::UnknownState {
            role,
            name: name.into(),
            help: crate::expr::suggest(name, names)
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("the states are {}", names.join(", "))),
        })
}

/// The axes: both named for a design of two or more states; the only state
/// (named or not) for a one-state design.
fn axes(
    design: &Design,
    names: &[String],
    settings: &PlotSettings,
) -> Result<(usize, Option<usize>), PlotError> {
    let named = |role, name: &str| -> Result<Option<usize>, PlotError> {
        match name {
            "" => Ok(None),
            _ => find_state(names, role, name).map(Some),
        }
    };
    let x = named(Role::Horizontal, &settings.x)?;
    let y = named(Role::Vertical, &settings.y)?;
    if names.len() == 1 {
        return Ok((0, None));
    }
    match (x, y) {
        (Some(x), Some(y)) if x != y => Ok((x, Some(y))),
        _ => Err(PlotError::NeedsTwoAxes {
            spec: design.model.name.clone(),
            names: names.join(", "),
        }),
    }
}

/// Validates the settings against the design into the slice to draw.
fn slice(design: &Design, settings: &PlotSettings) -> Result<Slice, PlotError> {
    let names: Vec<String> = design
        .model
        .state_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let (ix, iy) = axes(design, &names, settings)?;
    let domain = &design.model.domain;
    let bounds = |i: usize| -> Result<(f64, f64), PlotError> {
        let (lo, hi) = domain[i].ok_or_else(|| PlotError::NoDomain(names[i].clone()))?;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(PlotError::Invalid(format!(
                "the domain box [{lo}, {hi}] of `{}` is empty",
                names[i]
            )));
        }
        Ok((lo, hi))
    };
    let x_box = bounds(ix)?;
    let y_box = match iy {
        Some(iy) => bounds(iy)?,
        None => (0.0, 1.0),
    };
    let mut base = vec![f64::NAN; names.len()];
    for (name, v) in &settings.at {
        let k = find_state(&names, Role::Fixed, name)?;
        if k == ix || Some(k) == iy {
            return Err(PlotError::FixedAxis(name.clone()));
        }
        check_finite(Role::Fixed, name, *v)?;
        base[k] = *v;
    }
    for (k, b) in base.iter_mut().enumerate() {
        if b.is_nan() && k != ix && Some(k) != iy {
            let (lo, hi) = bounds(k)?;
            *b = 0.5 * (lo + hi);
        }
    }
    let mut slice = Slice {
        names,
        x: ix,
        y: iy,
        x_box,
        y_box,
        base,
        starts: Vec::new(),
        periodic: design.model.periodic.clone(),
    };
    slice.starts = given_starts(&slice, &settings.from)?;
    Ok(slice)
}

/// The `from` states: unnamed states take the slice's values (the middle of
/// the box on the axes).
fn given_starts(slice: &Slice, from: &[Vec<(String, f64)>]) -> Result<Vec<Vec<f64>>, PlotError> {
    let mut starts = Vec::new();
    for start in from {
        let mut x0 = slice.state_at(
            0.5 * (slice.x_box.0 + slice.x_box.1),
            0.5 * (slice.y_box.0 + slice.y_box.1),
        );
        for (name, v) in start {
            let k = find_state(&slice.names, Role::Start, name)?;
            check_finite(Role::Start, name, *v)?;
            x0[k] = *v;
        }
        starts.push(x0);
    }
    Ok(starts)
}

/// `count` states evenly spaced inside the horizontal box (cell centres).
fn evenly_spaced_starts(slice: &Slice, count: usize) -> Vec<Vec<f64>> {
    let (lo, hi) = slice.x_box;
    (0..count)
        .map(|k| slice.state_at(lo + (k as f64 + 0.5) / count as f64 * (hi - lo), 0.0))
        .collect()
}

/// Uniform samples of the plotted box ∩ constraint, reproducible per seed
/// and run (a run that finds no state in 10 000 tries is left out).
fn sampled_starts(sys: &System, slice: &Slice, settings: &PlotSettings) -> Vec<Vec<f64>> {
    let mut regs = sys.registers();
    let (bx, by) = (slice.x_box, slice.y_box);
    (0..settings.samples)
        .filter_map(|r| {
            let mut rng = SplitMix64::for_run(settings.seed, r as u64);
            (0..10_000).find_map(|_| {
                let s = slice.state_at(
                    bx.0 + rng.next_f64() * (bx.1 - bx.0),
                    by.0 + rng.next_f64() * (by.1 - by.0),
                );
                sys.tree_state(&mut regs, &s).in_constraint.then_some(s)
            })
        })
        .collect()
}

fn check_finite(role: Role, name: &str, v: f64) -> Result<(), PlotError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(PlotError::NotFinite {
            role,
            name: name.into(),
        })
    }
}

/// Splits a sequence where `jump(previous, next)` holds.
pub(crate) fn split<T>(pts: &[T], jump: impl Fn(&T, &T) -> bool) -> Vec<Vec<&T>> {
    let mut pieces: Vec<Vec<&T>> = Vec::new();
    for (k, p) in pts.iter().enumerate() {
        if k == 0 || jump(&pts[k - 1], p) {
            pieces.push(Vec::new());
        }
        pieces.last_mut().expect("a piece was started").push(p);
    }
    pieces
}
