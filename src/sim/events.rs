//! Event functions and their location on the dense output of each step.
//!
//! Every region/constraint surface, every switching surface of the
//! segment's field(s), every box bound, and (while sliding) the two exit
//! speeds is an event function. After each accepted step its value is
//! sampled at `samples` points of the dense output; a sign change brackets a
//! crossing, and a sampled local minimum of |g| that does not change sign is
//! searched (golden section) for a hidden pair of crossings, so a surface
//! that is entered and left within one step is not missed. The earliest
//! bracketed crossing is located by the Illinois method to the time
//! tolerance, on the far side of the surface.

use super::field::{Discrete, Registers, System};
use super::rk::{Dopri5, Step};
use super::sliding::{normal_speeds, sliding_field, Scratch, Slide, SurfaceRef};

/// A side of a sliding surface.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Minus,
    Plus,
}

/// What an event function measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    /// Region/constraint surface `a` of [`System`].
    Surface(usize),
    /// Switching surface `s` of discrete state `d`; `slot` indexes the
    /// switch-value buffer.
    Switch { d: Discrete, s: usize, slot: usize },
    /// y_i = lo_i (the function is y_i − lo_i, positive inside).
    Lower(usize),
    /// y_i = hi_i (the function is y_i − hi_i, negative inside).
    Upper(usize),
    /// While sliding: a₋ (Minus) or a₊ (Plus) reaches 0.
    Exit(Side),
}

impl EventKind {
    pub fn surface(self) -> Option<SurfaceRef> {
        match self {
            EventKind::Surface(a) => Some(SurfaceRef::Atom(a)),
            EventKind::Switch { d, s, .. } => Some(SurfaceRef::Switch { d, s }),
            _ => None,
        }
    }
}

/// The field being integrated between two events.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    Smooth(Discrete),
    Sliding(Slide),
}

impl Segment {
    /// ẏ of this segment at `y`.
    pub fn rhs(
        &self,
        sys: &System,
        r: &mut Registers,
        sc: &mut Scratch,
        y: &[f64],
        dy: &mut [f64],
    ) {
        match self {
            Segment::Smooth(d) => sys.field(r, *d, y, dy),
            Segment::Sliding(sl) => sliding_field(sys, r, sl, y, sc, dy),
        }
    }
}

/// The event functions of the current segment and their sampled values.
pub struct Events {
    kinds: Vec<EventKind>,
    /// +1 / −1: the side the segment is on; 0: not yet known (the state
    /// started on the surface), adopted from the first non-zero sample.
    sign: Vec<i8>,
    /// Row k = values at θ = k / samples of the current step.
    values: Vec<f64>,
    samples: usize,
    surf: Vec<f64>,
    sw: Vec<f64>,
    groups: Vec<(Discrete, usize, usize)>,
    need_surfaces: bool,
    y: Vec<f64>,
    /// Where the box-bound events fire: the bound itself for periodic
    /// variables (they wrap there); for the others a hair outside, so a
    /// state that approaches a closed face (b → 1 under ḃ = 1 − b) is not
    /// thrown out by a rounding overshoot.
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The state at the last located event.
    pub hit: Vec<f64>,
    /// Time tolerance of event location (relative to max(1, |t|)).
    pub tol: f64,
}

impl Events {
    pub fn new(sys: &System, samples: usize, tol: f64) -> Events {
        Events {
            kinds: Vec::new(),
            sign: Vec::new(),
            values: Vec::new(),
            samples: samples.max(1),
            surf: vec![0.0; sys.surfaces.len()],
            sw: Vec::new(),
            groups: Vec::new(),
            need_surfaces: false,
            y: vec![0.0; sys.dim()],
            hit: vec![0.0; sys.dim()],
            lower: bound_events(sys, false),
            upper: bound_events(sys, true),
            tol,
        }
    }

    /// The event functions of `seg`, their values at its start `y`, and
    /// their signs; `forced` gives the sign of the surface just handled.
    pub fn start(
        &mut self,
        sys: &System,
        r: &mut Registers,
        sc: &mut Scratch,
        seg: &Segment,
        y: &[f64],
        forced: Option<(SurfaceRef, i8)>,
    ) {
        self.prepare(sys, seg);
        let nf = self.kinds.len();
        self.values.clear();
        // Rows 0..=samples, then one for the rate probe.
        self.values.resize(nf * (self.samples + 2), 0.0);
        self.eval_row(sys, r, sc, seg, y, 0);
        self.sign.clear();
        for j in 0..nf {
            let s = match self.kinds[j] {
                EventKind::Lower(_) | EventKind::Exit(Side::Minus) => 1,
                EventKind::Upper(_) | EventKind::Exit(Side::Plus) => -1,
                k => match (forced, k.surface()) {
                    (Some((f, s)), Some(here)) if f.same_surface(here) => s,
                    _ => sign_of(self.values[j]),
                },
            };
            self.sign.push(s);
        }
    }

    /// Re-reads the values at the step start after the state was moved
    /// (projection); signs stay.
    pub fn refresh(
        &mut self,
        sys: &System,
        r: &mut Registers,
        sc: &mut Scratch,
        seg: &Segment,
        y: &[f64],
    ) {
        self.eval_row(sys, r, sc, seg, y, 0);
    }

    fn prepare(&mut self, sys: &System, seg: &Segment) {
        self.kinds.clear();
        self.groups.clear();
        let (skip, ds): (Option<SurfaceRef>, Vec<Discrete>) = match seg {
            Segment::Smooth(d) => (None, vec![*d]),
            Segment::Sliding(sl) if sl.minus == sl.plus => (Some(sl.surface), vec![sl.minus]),
            Segment::Sliding(sl) => (Some(sl.surface), vec![sl.minus, sl.plus]),
        };
        let keep = |k: EventKind| match (skip, k.surface()) {
            (Some(a), Some(b)) => !a.same_surface(b),
            _ => true,
        };
        for a in 0..sys.surfaces.len() {
            if keep(EventKind::Surface(a)) {
                self.kinds.push(EventKind::Surface(a));
            }
        }
        self.need_surfaces = !self.kinds.is_empty();
        let mut slot = 0;
        for d in ds {
            let count = sys.switch_count(d.leaf);
            self.groups.push((d, slot, count));
            for s in 0..count {
                let k = EventKind::Switch {
                    d,
                    s,
                    slot: slot + s,
                };
                if keep(k) {
                    self.kinds.push(k);
                }
            }
            slot += count;
        }
        self.sw.resize(slot, 0.0);
        for (i, b) in sys.domain.iter().enumerate() {
            if b.is_some() {
                self.kinds.push(EventKind::Lower(i));
                self.kinds.push(EventKind::Upper(i));
            }
        }
        if matches!(seg, Segment::Sliding(_)) {
            self.kinds.push(EventKind::Exit(Side::Minus));
            self.kinds.push(EventKind::Exit(Side::Plus));
        }
    }

    fn eval_row(
        &mut self,
        sys: &System,
        r: &mut Registers,
        sc: &mut Scratch,
        seg: &Segment,
        y: &[f64],
        row: usize,
    ) {
        if self.need_surfaces {
            sys.surface_values(r, y, &mut self.surf);
        }
        for &(d, start, count) in &self.groups {
            sys.switch_values(r, d, y, &mut self.sw[start..start + count]);
        }
        let speeds = match seg {
            Segment::Sliding(sl) => normal_speeds(sys, r, sl, y, sc),
            Segment::Smooth(_) => (0.0, 0.0),
        };
        let nf = self.kinds.len();
        for j in 0..nf {
            self.values[row * nf + j] = match self.kinds[j] {
                EventKind::Surface(a) => self.surf[a],
                EventKind::Switch { slot, .. } => self.sw[slot],
                EventKind::Lower(i) => y[i] - self.lower[i],
                EventKind::Upper(i) => y[i] - self.upper[i],
                EventKind::Exit(Side::Minus) => speeds.0,
                EventKind::Exit(Side::Plus) => speeds.1,
            };
        }
    }

    /// The value of function `j` alone at θ of the last step.
    fn value_at(&mut self, p: &mut Probe, j: usize, theta: f64) -> f64 {
        let Probe {
            sys,
            r,
            sc,
            seg,
            rk,
        } = p;
        let (sys, seg) = (*sys, *seg);
        rk.dense(theta, &mut self.y);
        let y = &self.y;
        match self.kinds[j] {
            EventKind::Surface(a) => sys.surface_value(r, a, y),
            EventKind::Switch { d, s, .. } => sys.switch_value(r, d, s, y),
            EventKind::Lower(i) => y[i] - self.lower[i],
            EventKind::Upper(i) => y[i] - self.upper[i],
            EventKind::Exit(side) => match seg {
                Segment::Sliding(sl) => {
                    let (am, ap) = normal_speeds(sys, r, sl, y, sc);
                    if side == Side::Minus {
                        am
                    } else {
                        ap
                    }
                }
                Segment::Smooth(_) => 0.0,
            },
        }
    }

    /// Samples the step just taken; returns the earliest event in it (its
    /// state in [`Events::hit`]), or None and makes the step end the next
    /// step's start.
    pub fn scan(
        &mut self,
        sys: &System,
        r: &mut Registers,
        sc: &mut Scratch,
        seg: &Segment,
        rk: &Dopri5,
        step: Step,
    ) -> Option<(EventKind, f64)> {
        let nf = self.kinds.len();
        let m = self.samples;
        for k in 1..=m {
            let mut y = std::mem::take(&mut self.y);
            if k == m {
                y.copy_from_slice(rk.y());
            } else {
                rk.dense(k as f64 / m as f64, &mut y);
            }
            self.eval_row(sys, r, sc, seg, &y, k);
            self.y = y;
        }
        let h = step.t1 - step.t0;
        let tol_theta = self.tol * step.t1.abs().max(1.0) / h.max(f64::MIN_POSITIVE);
        let mut best: Option<(f64, usize)> = None;
        let mut probe = Probe {
            sys,
            r,
            sc,
            seg,
            rk,
        };
        for j in 0..nf {
            let Some(bracket) = self.bracket(&mut probe, j, best.map(|b| b.0)) else {
                continue;
            };
            let theta = self.locate(&mut probe, j, bracket, tol_theta);
            if best.is_none_or(|(t, _)| theta < t) {
                best = Some((theta, j));
            }
        }
        match best {
            Some((theta, j)) => {
                if theta >= 1.0 {
                    self.hit.copy_from_slice(rk.y());
                } else {
                    rk.dense(theta, &mut self.hit);
                }
                let t = if theta >= 1.0 {
                    step.t1
                } else {
                    step.t0 + theta * h
                };
                Some((self.kinds[j], t))
            }
            None => {
                let (head, tail) = self.values.split_at_mut(m * nf);
                head[..nf].copy_from_slice(&tail[..nf]);
                None
            }
        }
    }

    /// A cap on the next step from the event functions' time scales: a
    /// function heading towards 0 at rate ġ from value g would reach it in
    /// |g / ġ|; stepping at most [`RATE_FACTOR`] times that far keeps a
    /// crossing pair (in and out again) from hiding inside one long step
    /// between samples. ġ is a difference quotient along f(y) at the step
    /// end (one extra evaluation of the event functions, no gradients).
    pub fn step_cap(
        &mut self,
        sys: &System,
        r: &mut Registers,
        sc: &mut Scratch,
        seg: &Segment,
        rk: &Dopri5,
    ) -> f64 {
        let Some(f) = rk.derivative() else {
            return f64::INFINITY;
        };
        let y = rk.y();
        let speed = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if !(speed > 0.0 && speed.is_finite()) {
            return f64::INFINITY;
        }
        let scale = 1.0 + y.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let eps = 1e-7 * scale / speed;
        let mut probe = std::mem::take(&mut self.y);
        for i in 0..probe.len() {
            probe[i] = y[i] + eps * f[i];
        }
        let (nf, m) = (self.kinds.len(), self.samples);
        self.eval_row(sys, r, sc, seg, &probe, m + 1);
        self.y = probe;
        let mut cap = f64::INFINITY;
        for j in 0..nf {
            let (v, p) = (self.values[m * nf + j], self.values[(m + 1) * nf + j]);
            let rate = (p - v) / eps;
            let s = f64::from(self.sign[j]);
            if s * rate < 0.0 && v != 0.0 {
                cap = cap.min(RATE_FACTOR * v.abs() / rate.abs());
            }
        }
        cap.max(64.0 * f64::EPSILON * rk.t().abs().max(1.0))
    }

    /// The first bracket [a, b] of function `j` in this step with
    /// s·g(a) > 0 ≥ s·g(b), by sign change at a sample or by a hidden pair
    /// of crossings near a sampled local minimum. Brackets starting after
    /// `before` are not looked for (an earlier event ends the step).
    fn bracket(&mut self, p: &mut Probe, j: usize, before: Option<f64>) -> Option<Bracket> {
        let nf = self.kinds.len();
        let m = self.samples;
        let v = |k: usize| self.values[k * nf + j];
        let theta = |k: usize| k as f64 / m as f64;
        let mut first = 0;
        if self.sign[j] == 0 {
            first = (1..=m).find(|&k| v(k) != 0.0)?;
            self.sign[j] = sign_of(v(first));
        }
        let s = f64::from(self.sign[j]);
        let limit = before.unwrap_or(f64::INFINITY);
        for k in first + 1..=m {
            if theta(k - 1) >= limit {
                return None;
            }
            if s * v(k) <= 0.0 {
                return Some(Bracket {
                    a: theta(k - 1),
                    fa: s * v(k - 1),
                    b: theta(k),
                    fb: s * v(k),
                });
            }
        }
        // No sign change: look into dips of s·g towards 0 between samples.
        for k in first + 1..m {
            if theta(k - 1) >= limit {
                return None;
            }
            let at = |k: usize| s * self.values[k * nf + j];
            let (l, c, rr) = (at(k - 1), at(k), at(k + 1));
            if c < l && c <= rr && !clearly_positive(l, c, rr) {
                if let Some((x, fx)) = self.dip(p, j, s, theta(k - 1), theta(k + 1)) {
                    return Some(Bracket {
                        a: theta(k - 1),
                        fa: l,
                        b: x,
                        fb: fx,
                    });
                }
            }
        }
        None
    }

    /// Golden-section search of s·g on [lo, hi] for a point where it is ≤ 0.
    fn dip(
        &mut self,
        p: &mut Probe,
        j: usize,
        s: f64,
        mut lo: f64,
        mut hi: f64,
    ) -> Option<(f64, f64)> {
        const GR: f64 = 0.618_033_988_749_894_9;
        let mut f = |x: f64, me: &mut Events| s * me.value_at(p, j, x);
        let mut x1 = hi - GR * (hi - lo);
        let mut x2 = lo + GR * (hi - lo);
        let mut f1 = f(x1, self);
        let mut f2 = f(x2, self);
        // 14 iterations narrow the dip to 0.1 % of two sample spacings.
        for _ in 0..14 {
            if f1 <= 0.0 {
                return Some((x1, f1));
            }
            if f2 <= 0.0 {
                return Some((x2, f2));
            }
            if f1 < f2 {
                hi = x2;
                x2 = x1;
                f2 = f1;
                x1 = hi - GR * (hi - lo);
                f1 = f(x1, self);
            } else {
                lo = x1;
                x1 = x2;
                f1 = f2;
                x2 = lo + GR * (hi - lo);
                f2 = f(x2, self);
            }
        }
        None
    }

    /// Illinois (modified regula falsi) on s·g over [a, b]; returns a θ on
    /// the far side (s·g ≤ 0) within `tol` of the crossing.
    fn locate(&mut self, p: &mut Probe, j: usize, bracket: Bracket, tol: f64) -> f64 {
        let Bracket {
            mut a,
            mut fa,
            mut b,
            mut fb,
        } = bracket;
        let s = f64::from(self.sign[j]);
        let mut side = 0;
        for it in 0..200 {
            if b - a <= tol || fb == 0.0 || fa <= 0.0 {
                break;
            }
            let mut c = a + (b - a) * fa / (fa - fb);
            // Every fourth iteration, or when the secant leaves the
            // bracket, bisect: guarantees the bracket shrinks.
            if !(c > a && c < b) || it % 4 == 3 {
                c = 0.5 * (a + b);
            }
            let fc = s * self.value_at(p, j, c);
            if fc <= 0.0 {
                b = c;
                fb = fc;
                if side == -1 {
                    fa *= 0.5;
                }
                side = -1;
            } else {
                a = c;
                fa = fc;
                if side == 1 {
                    fb *= 0.5;
                }
                side = 1;
            }
        }
        if fa <= 0.0 {
            a
        } else {
            b
        }
    }
}

/// What evaluating one event function inside the step just taken needs:
/// the system with its registers and sliding scratch, the segment, and
/// the step's dense output.
struct Probe<'a> {
    sys: &'a System,
    r: &'a mut Registers,
    sc: &'a mut Scratch,
    seg: &'a Segment,
    rk: &'a Dopri5,
}

/// A crossing of an event function s·g bracketed in θ of the step:
/// s·g(a) = fa > 0 ≥ fb = s·g(b).
#[derive(Clone, Copy)]
struct Bracket {
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
}

/// Whether the parabola through three equally spaced samples of a dip
/// (l > c ≤ r) keeps its minimum above half the middle sample: then the
/// dip does not reach 0 unless the function departs from its quadratic
/// model by more than c/2 between samples, and the search is skipped.
/// (Smooth functions sampled finely enough do not; the rate cap and
/// `max_step` keep the sampling fine.)
fn clearly_positive(l: f64, c: f64, r: f64) -> bool {
    let curvature = l - 2.0 * c + r;
    // NaN or not convex: no claim.
    if curvature.is_nan() || curvature <= 0.0 {
        return false;
    }
    let slope = 0.5 * (r - l);
    let min = c - slope * slope / (2.0 * curvature);
    min > 0.5 * c
}

/// See [`Events::step_cap`].
pub const RATE_FACTOR: f64 = 3.0;

/// Relative margin outside a non-periodic face before the run leaves.
pub const FACE_MARGIN: f64 = 1e-9;

fn bound_events(sys: &System, upper: bool) -> Vec<f64> {
    sys.domain
        .iter()
        .zip(&sys.periodic)
        .map(|(b, &periodic)| match b {
            None if upper => f64::INFINITY,
            None => f64::NEG_INFINITY,
            Some((lo, hi)) => {
                let margin = if periodic {
                    0.0
                } else {
                    FACE_MARGIN * (hi - lo).abs().max(1.0)
                };
                if upper {
                    hi + margin
                } else {
                    lo - margin
                }
            }
        })
        .collect()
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
