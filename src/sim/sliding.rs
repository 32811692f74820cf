//! What happens at a switching surface g = 0 (Filippov's convention, as
//! Piiroinen & Kuznetsov 2008 implement it).
//!
//! With X₋ the field on the side g < 0 and X₊ on g > 0 (each the smooth
//! extension of that side's leaf and mode), and a± = ∇g·X± the speeds
//! towards increasing g:
//! - a₋ > 0 and a₊ < 0: both push into the surface: attractive sliding on
//!   X_s = αX₋ + (1−α)X₊ with α = a₊/(a₊ − a₋), which makes ∇g·X_s = 0;
//!   the state is projected back onto g = 0 after each step (the sliding
//!   field is tangent only to first order), and the slide ends when a₋ or a₊
//!   reaches 0 (α = 1 or 0): the state then leaves on that side.
//! - a₋ < 0 and a₊ > 0: repulsive: recorded, and the run follows the tree's
//!   own choice at the surface point (the closed/open convention of the
//!   predicates decides which side it belongs to).
//! - otherwise the flow crosses towards the side both speeds point to.
//!
//! The sides are found by evaluating the tree and the controllers slightly
//! off the surface, so the classification needs no knowledge of which atom
//! belongs to which leaf.

// Index loops over several parallel vectors read more clearly than zips.
#![allow(clippy::needless_range_loop)]

use super::field::{Discrete, Registers, System};

/// A surface g = 0: a region/constraint atom, or a switching surface of a
/// leaf's field (its g as specialised to mode `d`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SurfaceRef {
    Atom(usize),
    Switch { d: Discrete, s: usize },
}

impl SurfaceRef {
    pub fn value(self, sys: &System, r: &mut Registers, y: &[f64]) -> f64 {
        match self {
            SurfaceRef::Atom(a) => sys.surface_value(r, a, y),
            SurfaceRef::Switch { d, s } => sys.switch_value(r, d, s, y),
        }
    }

    pub fn grad(self, sys: &System, r: &mut Registers, y: &[f64], out: &mut [f64]) {
        match self {
            SurfaceRef::Atom(a) => sys.surface_grad(r, a, y, out),
            SurfaceRef::Switch { d, s } => sys.switch_grad(r, d, s, y, out),
        }
    }

    /// The same surface, whatever the mode (switch surfaces are named by
    /// leaf and index; crossing one changes the mode bits).
    pub fn same_surface(self, other: SurfaceRef) -> bool {
        match (self, other) {
            (SurfaceRef::Atom(a), SurfaceRef::Atom(b)) => a == b,
            (SurfaceRef::Switch { d, s }, SurfaceRef::Switch { d: e, s: t }) => {
                d.leaf == e.leaf && s == t
            }
            _ => false,
        }
    }
}

/// An attractive sliding segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slide {
    pub surface: SurfaceRef,
    pub minus: Discrete,
    pub plus: Discrete,
    /// The leaf the tree selects on the surface (reported as active while
    /// sliding, so a slide is not a storm of transitions).
    pub shown: usize,
    /// 0 when both fields are smooth extensions; else the distance off the
    /// surface at which the raw fields are sampled.
    pub offset: f64,
}

/// Scratch vectors for the sliding field and the classification.
#[derive(Clone, Debug)]
pub struct Scratch {
    pub xm: Vec<f64>,
    pub xp: Vec<f64>,
    pub grad: Vec<f64>,
    pub probe: Vec<f64>,
    pub star: Vec<f64>,
}

impl Scratch {
    pub fn new(n: usize) -> Scratch {
        let v = || vec![0.0; n];
        Scratch {
            xm: v(),
            xp: v(),
            grad: v(),
            probe: v(),
            star: v(),
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn norm2(a: &[f64]) -> f64 {
    dot(a, a)
}

/// X₋, X₊ into `sc.xm`, `sc.xp`, ∇g into `sc.grad`; returns (a₋, a₊).
pub fn normal_speeds(
    sys: &System,
    r: &mut Registers,
    sl: &Slide,
    y: &[f64],
    sc: &mut Scratch,
) -> (f64, f64) {
    sl.surface.grad(sys, r, y, &mut sc.grad);
    if sl.offset == 0.0 {
        sys.field(r, sl.minus, y, &mut sc.xm);
        sys.field(r, sl.plus, y, &mut sc.xp);
    } else {
        let scale = sl.offset / norm2(&sc.grad).sqrt().max(f64::MIN_POSITIVE);
        for sign in [-1.0, 1.0] {
            for i in 0..y.len() {
                sc.probe[i] = y[i] + sign * scale * sc.grad[i];
            }
            let (d, out) = if sign < 0.0 {
                (sl.minus, &mut sc.xm)
            } else {
                (sl.plus, &mut sc.xp)
            };
            sys.field(r, d, &sc.probe, out);
        }
    }
    (dot(&sc.grad, &sc.xm), dot(&sc.grad, &sc.xp))
}

/// The Filippov sliding field X_s at `y`.
pub fn sliding_field(
    sys: &System,
    r: &mut Registers,
    sl: &Slide,
    y: &[f64],
    sc: &mut Scratch,
    out: &mut [f64],
) {
    let (am, ap) = normal_speeds(sys, r, sl, y, sc);
    let den = ap - am;
    // Past an exit (α outside [0, 1]) the exit event is about to fire;
    // clamping keeps the field bounded for the steps that locate it.
    let alpha = if den < 0.0 {
        (ap / den).clamp(0.0, 1.0)
    } else {
        0.5
    };
    for i in 0..out.len() {
        out[i] = alpha * sc.xm[i] + (1.0 - alpha) * sc.xp[i];
    }
}

/// Newton steps along ∇g onto g = 0 (against the drift of a slide).
/// Returns false if the gradient vanishes (not a manifold there).
pub fn project(
    sys: &System,
    r: &mut Registers,
    surface: SurfaceRef,
    y: &mut [f64],
    grad: &mut [f64],
    backup: &mut [f64],
) -> bool {
    let mut g = surface.value(sys, r, y);
    for _ in 0..4 {
        if g == 0.0 || !g.is_finite() {
            break;
        }
        surface.grad(sys, r, y, grad);
        let nn = norm2(grad);
        if !(nn > 0.0 && nn.is_finite()) {
            return false;
        }
        backup.copy_from_slice(y);
        for i in 0..y.len() {
            y[i] -= g / nn * grad[i];
        }
        let g_new = surface.value(sys, r, y);
        // NaN compares false: treated as no progress, and the old point kept.
        let progress = g_new.abs() < g.abs();
        if !progress {
            // No progress (rounding floor reached): keep the better point.
            let no_worse = g_new.abs() <= g.abs();
            if !no_worse {
                y.copy_from_slice(backup);
            }
            break;
        }
        g = g_new;
    }
    true
}

/// What to do at a surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision {
    Slide(Slide),
    /// Continue on `d`, on the side `sign` of the surface.
    Go {
        d: Discrete,
        sign: i8,
    },
}

/// A classification: the decision, the point on the surface (`sc.star`),
/// and the starting point for a `Go` on its side (`sc.probe`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Classified {
    pub decision: Decision,
    pub repulsive: bool,
    /// The two sides' discrete states when they differ.
    pub sides: Option<(Discrete, Discrete)>,
}

/// Classifies the surface at `y` (a located event point, within tolerance
/// of the surface). Leaves the surface point in `sc.star` and the point to
/// continue from in `sc.probe`.
// Long (85 lines): one decision read top to bottom (project, the two sides, Filippov's cases of their normal speeds), each step already a function.
pub fn classify(
    sys: &System,
    r: &mut Registers,
    surface: SurfaceRef,
    y: &[f64],
    sc: &mut Scratch,
) -> Classified {
    sc.star.copy_from_slice(y);
    sc.probe.copy_from_slice(y);
    let g_here = surface.value(sys, r, y);
    let fallback = |sys: &System, r: &mut Registers, sc: &mut Scratch| {
        sc.probe.copy_from_slice(y);
        let (d, _) = sys.discrete_at(r, y);
        Classified {
            decision: Decision::Go {
                d,
                sign: sign_of(g_here),
            },
            repulsive: false,
            sides: None,
        }
    };
    let mut star = std::mem::take(&mut sc.star);
    let manifold = project(sys, r, surface, &mut star, &mut sc.grad, &mut sc.xm);
    sc.star = star;
    if !manifold {
        return fallback(sys, r, sc);
    }
    let Some(delta) = side_offset(sys, r, surface, sc) else {
        return fallback(sys, r, sc);
    };
    let (dm, dp) = sides(sys, r, sc, delta);
    if dm == dp {
        // Nothing changes across this surface here: carry on from `y`.
        sc.probe.copy_from_slice(y);
        return Classified {
            decision: Decision::Go {
                d: dp,
                sign: sign_of(g_here),
            },
            repulsive: false,
            sides: None,
        };
    }
    let exact = sys.is_specialised(dm.leaf) && sys.is_specialised(dp.leaf);
    let offset = if exact { 0.0 } else { delta };
    let mut slide = Slide {
        surface,
        minus: dm,
        plus: dp,
        shown: dp.leaf,
        offset,
    };
    let star = sc.star.clone();
    let (am, ap) = normal_speeds(sys, r, &slide, &star, sc);
    let at_star = sys.tree_state(r, &star);
    let decision = if am > 0.0 && ap < 0.0 {
        slide.shown = at_star.active;
        Decision::Slide(slide)
    } else if am >= 0.0 && ap >= 0.0 && (am > 0.0 || ap > 0.0) {
        Decision::Go { d: dp, sign: 1 }
    } else if am <= 0.0 && ap <= 0.0 && (am < 0.0 || ap < 0.0) {
        Decision::Go { d: dm, sign: -1 }
    } else {
        // Repulsive (or tangent on both sides): the tree's own choice.
        let mode = sys.mode_at(r, at_star.active, &star);
        let d = Discrete {
            leaf: at_star.active,
            mode,
        };
        let sign = if d == dm { -1 } else { 1 };
        Decision::Go {
            d: if sign < 0 { dm } else { dp },
            sign,
        }
    };
    if let Decision::Go { sign, .. } = decision {
        place_on_side(sys, r, surface, y, sign, delta, sc);
    }
    Classified {
        decision,
        repulsive: am < 0.0 && ap > 0.0,
        sides: Some((dm, dp)),
    }
}

fn sign_of(g: f64) -> i8 {
    if g > 0.0 {
        1
    } else if g < 0.0 {
        -1
    } else {
        0
    }
}

/// A distance δ such that star ± δ·n̂ lie strictly on the two sides; leaves
/// n̂ in `sc.grad`.
fn side_offset(
    sys: &System,
    r: &mut Registers,
    surface: SurfaceRef,
    sc: &mut Scratch,
) -> Option<f64> {
    let star = sc.star.clone();
    surface.grad(sys, r, &star, &mut sc.grad);
    let len = norm2(&sc.grad).sqrt();
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    for g in sc.grad.iter_mut() {
        *g /= len;
    }
    let scale = 1.0 + star.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut delta = 1e-9 * scale;
    for _ in 0..5 {
        let minus = offset_value(sys, r, surface, sc, -delta);
        let plus = offset_value(sys, r, surface, sc, delta);
        if minus < 0.0 && plus > 0.0 {
            return Some(delta);
        }
        delta *= 10.0;
    }
    None
}

fn offset_value(
    sys: &System,
    r: &mut Registers,
    surface: SurfaceRef,
    sc: &mut Scratch,
    delta: f64,
) -> f64 {
    for i in 0..sc.star.len() {
        sc.probe[i] = sc.star[i] + delta * sc.grad[i];
    }
    let probe = std::mem::take(&mut sc.probe);
    let v = surface.value(sys, r, &probe);
    sc.probe = probe;
    v
}

/// The discrete states at star − δn̂ and star + δn̂.
fn sides(sys: &System, r: &mut Registers, sc: &mut Scratch, delta: f64) -> (Discrete, Discrete) {
    let mut out = [Discrete { leaf: 0, mode: 0 }; 2];
    for (k, sign) in [-1.0, 1.0].into_iter().enumerate() {
        for i in 0..sc.star.len() {
            sc.probe[i] = sc.star[i] + sign * delta * sc.grad[i];
        }
        out[k] = sys.discrete_at(r, &sc.probe).0;
    }
    (out[0], out[1])
}

/// `sc.probe` := `y` if it is strictly on side `sign`, else the surface
/// point pushed to that side by the smallest step (from a few ulps up to
/// `max_delta`) that gets it there, so the next segment starts where its
/// event function has the sign it is told, displaced as little as possible.
pub fn place_on_side(
    sys: &System,
    r: &mut Registers,
    surface: SurfaceRef,
    y: &[f64],
    sign: i8,
    max_delta: f64,
    sc: &mut Scratch,
) {
    let g = surface.value(sys, r, y);
    sc.probe.copy_from_slice(y);
    if sign_of(g) == sign {
        return;
    }
    let star = sc.star.clone();
    surface.grad(sys, r, &star, &mut sc.grad);
    let len = norm2(&sc.grad).sqrt().max(f64::MIN_POSITIVE);
    let scale = 1.0 + star.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut delta = 4.0 * f64::EPSILON * scale;
    while delta <= max_delta {
        for i in 0..y.len() {
            sc.probe[i] = star[i] + f64::from(sign) * delta * sc.grad[i] / len;
        }
        let probe = std::mem::take(&mut sc.probe);
        let ok = sign_of(surface.value(sys, r, &probe)) == sign;
        sc.probe = probe;
        if ok {
            return;
        }
        delta *= 8.0;
    }
}
