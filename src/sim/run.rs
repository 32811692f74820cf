//! One run: integrate the segment's field step by step, stop at the first
//! event in each step, decide what the event means, continue.

use super::events::{EventKind, Events, Segment, Side};
use super::field::{Discrete, Registers, System};
use super::record::{Recorder, Run};
use super::rk::Dopri5;
use super::sliding::{classify, place_on_side, project, Decision, Scratch, SurfaceRef};
use super::Settings;
use crate::expr::decimal::shortest;

/// Whether the run goes on after an event.
enum Flow {
    Continue,
    End,
}

struct Driver<'a> {
    sys: &'a System,
    settings: &'a Settings,
    r: &'a mut Registers,
    sc: Scratch,
    ev: Events,
    rk: Dopri5,
    rec: Recorder,
    seg: Segment,
    t: f64,
    y: Vec<f64>,
    /// The start time of a smooth segment whose root status has not been
    /// read inside the segment yet (see [`Driver::read_status_after`]).
    status_pending: Option<f64>,
    /// A state inside the current step, for that reading.
    inside: Vec<f64>,
}

/// Simulates the closed loop from `x0` (model state order) to the horizon.
///
/// A state outside the domain box ∩ constraint ends the run at once with
/// `left_domain`; periodic variables are wrapped into their box first.
pub fn simulate_with(sys: &System, r: &mut Registers, x0: &[f64], settings: &Settings) -> Run {
    let mut y = x0.to_vec();
    sys.wrap(&mut y);
    let mut rk = Dopri5::new(sys.dim(), settings.tolerances);
    rk.h_max = settings
        .max_step
        .unwrap_or(settings.horizon / 100.0)
        .max(f64::MIN_POSITIVE);
    let (d, _) = sys.discrete_at(r, &y);
    let mut driver = Driver {
        sys,
        settings,
        r,
        sc: Scratch::new(sys.dim()),
        ev: Events::new(sys, settings.event_samples, settings.event_tolerance),
        rk,
        rec: Recorder::new(x0, settings.record_trajectory),
        seg: Segment::Smooth(d),
        t: 0.0,
        inside: vec![0.0; sys.dim()],
        y,
        status_pending: None,
    };
    driver.run();
    let Driver { rec, t, y, rk, .. } = driver;
    rec.finish(t, &y, &rk)
}

impl Driver<'_> {
    fn run(&mut self) {
        if !self.begin() {
            return;
        }
        while self.t < self.settings.horizon {
            if let Some(why) = self.over_limit() {
                self.rec.stop(why);
                return;
            }
            let (sys, seg) = (self.sys, self.seg);
            let (r, sc) = (&mut *self.r, &mut self.sc);
            let step = match self.rk.step(
                &mut |_, y, dy| seg.rhs(sys, r, sc, y, dy),
                self.settings.horizon,
            ) {
                Ok(s) => s,
                Err(super::rk::StepError::StepTooSmall { t }) => {
                    self.rec
                        .stop(format!("step size underflow at t = {}", shortest(t)));
                    return;
                }
            };
            let event = self
                .ev
                .scan(sys, self.r, &mut self.sc, &seg, &self.rk, step);
            if let Some(t0) = self.status_pending.take() {
                let t_next = event.map_or(step.t1, |(_, t)| t);
                self.read_status_after(t0, (t_next - step.t0) / (step.t1 - step.t0));
            }
            match event {
                Some((kind, t)) => {
                    self.t = t;
                    self.y.copy_from_slice(&self.ev.hit);
                    if let Flow::End = self.handle(kind) {
                        return;
                    }
                }
                None => {
                    self.rk.h_cap = self.ev.step_cap(sys, self.r, &mut self.sc, &seg, &self.rk);
                    self.accept_step(step.t1);
                }
            }
            if self.settings.stop_at_success && self.rec.reached() {
                return;
            }
        }
    }

    fn over_limit(&self) -> Option<String> {
        if self.rk.accepted >= self.settings.max_steps {
            return Some(format!(
                "step limit ({}) at t = {}",
                self.settings.max_steps,
                shortest(self.t)
            ));
        }
        if self.rec.events() >= self.settings.max_events {
            return Some(format!(
                "event limit ({}) at t = {}: chattering or Zeno behaviour?",
                self.settings.max_events,
                shortest(self.t)
            ));
        }
        None
    }

    /// The initial state: inside the domain? on a surface?
    fn begin(&mut self) -> bool {
        let ts = self.sys.tree_state(self.r, &self.y);
        if !self.sys.in_box(&self.y) || !ts.in_constraint {
            self.rec.update(0.0, ts.active, ts.root);
            self.rec.sample(0.0, &self.y);
            self.rec.left_domain();
            return false;
        }
        let Segment::Smooth(d) = self.seg else {
            return true;
        };
        match self.surface_at_start(d) {
            Some(surface) => {
                let y = self.y.clone();
                self.apply(surface, &y);
            }
            None => {
                self.rec.update(0.0, d.leaf, ts.root);
                self.rec.sample(0.0, &self.y);
                self.restart(None);
            }
        }
        true
    }

    /// A surface the initial state lies on (g = 0 to rounding), if any.
    fn surface_at_start(&mut self, d: Discrete) -> Option<SurfaceRef> {
        let y = self.y.clone();
        let scale = 1e-14 * (1.0 + y.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        let on = |g: f64| g.abs() <= scale;
        for a in 0..self.sys.surfaces.len() {
            if self.sys.surfaces[a].region && on(self.sys.surface_value(self.r, a, &y)) {
                return Some(SurfaceRef::Atom(a));
            }
        }
        (0..self.sys.switch_count(d.leaf))
            .map(|s| SurfaceRef::Switch { d, s })
            .find(|sr| on(sr.value(self.sys, self.r, &y)))
    }

    fn accept_step(&mut self, t1: f64) {
        self.t = t1;
        self.y.copy_from_slice(self.rk.y());
        if let Segment::Sliding(sl) = self.seg {
            let mut y = std::mem::take(&mut self.y);
            project(
                self.sys,
                self.r,
                sl.surface,
                &mut y,
                &mut self.sc.grad,
                &mut self.sc.xm,
            );
            self.y = y;
            self.rk.set_state(self.t, &self.y);
            self.ev
                .refresh(self.sys, self.r, &mut self.sc, &self.seg, &self.y);
            let ts = self.sys.tree_state(self.r, &self.y);
            self.rec.update(self.t, sl.shown, ts.root);
            self.rec.slide_to(self.t);
        }
        self.rec.sample(self.t, &self.y);
    }

    /// The root status on the open time span from a smooth segment's start
    /// `t0` to the first event of its first step (at θ_next of that step):
    /// no surface is crossed inside it, so the status is constant there and
    /// is read at the span's middle. The status *at* `t0` can differ: an
    /// event state lies on its surface (g = 0 exactly, or the segment starts
    /// there), and on the boundary of a strict set such as `y < 5` the
    /// status is the boundary's, not that of the side the flow enters.
    fn read_status_after(&mut self, t0: f64, theta_next: f64) {
        let theta = 0.5 * theta_next.clamp(0.0, 1.0);
        // NaN (a step of length 0) or an event at the start: no span.
        if theta.is_nan() || theta <= 0.0 {
            return;
        }
        self.rk.dense(theta, &mut self.inside);
        let root = self.sys.tree_state(self.r, &self.inside).root;
        self.rec.root(t0, root);
    }

    /// Starts the integrator and the event functions on the current segment.
    fn restart(&mut self, forced: Option<(SurfaceRef, i8)>) {
        if let Segment::Smooth(_) = self.seg {
            self.status_pending = Some(self.t);
        }
        self.rk.set_state(self.t, &self.y);
        self.rk.h_cap = f64::INFINITY;
        self.ev
            .start(self.sys, self.r, &mut self.sc, &self.seg, &self.y, forced);
    }

    fn handle(&mut self, kind: EventKind) -> Flow {
        self.rec.event();
        if let Segment::Sliding(_) = self.seg {
            self.rec.slide_to(self.t);
        }
        self.rec.sample(self.t, &self.y);
        match kind {
            EventKind::Lower(i) | EventKind::Upper(i) => {
                self.bound(i, matches!(kind, EventKind::Upper(_)))
            }
            EventKind::Surface(a) => {
                let surface = &self.sys.surfaces[a];
                if surface.constraint && !self.sys.tree_state(self.r, &self.y).in_constraint {
                    self.rec.left_domain();
                    return Flow::End;
                }
                if surface.region {
                    self.reclassify(SurfaceRef::Atom(a));
                } else {
                    self.restart(None);
                }
                Flow::Continue
            }
            EventKind::Switch { d, s, .. } => {
                self.reclassify(SurfaceRef::Switch { d, s });
                Flow::Continue
            }
            EventKind::Exit(side) => {
                self.leave_slide(side);
                Flow::Continue
            }
        }
    }

    /// An event on `surface`; while sliding, any event re-decides the slide
    /// on its own surface (the sides' leaves or modes may have changed).
    fn reclassify(&mut self, surface: SurfaceRef) {
        let surface = match self.seg {
            Segment::Sliding(sl) => sl.surface,
            Segment::Smooth(_) => surface,
        };
        let y = self.y.clone();
        self.apply(surface, &y);
    }

    /// Classifies `surface` at `y` and starts the segment it decides.
    fn apply(&mut self, surface: SurfaceRef, y: &[f64]) {
        let c = classify(self.sys, self.r, surface, y, &mut self.sc);
        let star = self.sc.star.clone();
        let at_star = self.sys.tree_state(self.r, &star);
        self.rec.root(self.t, at_star.root);
        if c.repulsive {
            let leaves = c.sides.map_or(vec![], |(m, p)| vec![m.leaf, p.leaf]);
            self.rec.repulsive(self.t, &star, leaves);
        }
        match c.decision {
            Decision::Slide(sl) => {
                self.y.copy_from_slice(&star);
                self.seg = Segment::Sliding(sl);
                self.rec
                    .slide_start(self.t, vec![sl.minus.leaf, sl.plus.leaf]);
                self.rec.update(self.t, sl.shown, at_star.root);
                self.restart(None);
            }
            Decision::Go { d, sign } => {
                self.y.copy_from_slice(&self.sc.probe);
                self.seg = Segment::Smooth(d);
                let ts = self.sys.tree_state(self.r, &self.y);
                self.rec.update(self.t, d.leaf, ts.root);
                self.restart((sign != 0).then_some((surface, sign)));
            }
        }
        self.rec.sample(self.t, &self.y);
    }

    /// α reached 1 (Minus) or 0 (Plus): continue on that side's field.
    fn leave_slide(&mut self, side: Side) {
        let Segment::Sliding(sl) = self.seg else {
            return;
        };
        let (d, sign) = match side {
            Side::Minus => (sl.minus, -1),
            Side::Plus => (sl.plus, 1),
        };
        // Start strictly on the chosen side so the surface's event function
        // begins with the sign it is given.
        self.sc.star.copy_from_slice(&self.y);
        let y = self.y.clone();
        let scale = 1.0 + y.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        place_on_side(
            self.sys,
            self.r,
            sl.surface,
            &y,
            sign,
            1e-6 * scale,
            &mut self.sc,
        );
        self.y.copy_from_slice(&self.sc.probe);
        self.seg = Segment::Smooth(d);
        let ts = self.sys.tree_state(self.r, &self.y);
        self.rec.update(self.t, d.leaf, ts.root);
        self.restart(Some((sl.surface, sign)));
    }

    /// A box bound of state `i`: wrap if periodic, else the run ends.
    fn bound(&mut self, i: usize, upper: bool) -> Flow {
        let (Some((lo, hi)), true) = (self.sys.domain[i], self.sys.periodic[i]) else {
            self.rec.left_domain();
            return Flow::End;
        };
        self.y[i] = if upper {
            lo + (self.y[i] - hi).max(0.0)
        } else {
            hi + (self.y[i] - lo).min(0.0)
        };
        match self.seg {
            Segment::Sliding(sl) => {
                let y = self.y.clone();
                self.apply(sl.surface, &y);
            }
            Segment::Smooth(_) => {
                // Atoms need not be periodic (θ > 0 flips at the wrap).
                let (d, ts) = self.sys.discrete_at(self.r, &self.y);
                self.seg = Segment::Smooth(d);
                self.rec.update(self.t, d.leaf, ts.root);
                self.rec.sample(self.t, &self.y);
                self.restart(None);
            }
        }
        Flow::Continue
    }
}
