//! What one run observed, and the bookkeeping that builds it.

use crate::tree::Status;

/// A change of the active leaf.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    pub t: f64,
    pub from: usize,
    pub to: usize,
}

/// A time span of attractive sliding on one surface.
#[derive(Clone, Debug, PartialEq)]
pub struct SlidingSpan {
    pub t_start: f64,
    pub t_end: f64,
    /// The leaves on the two sides (one when the surface is inside a
    /// controller), in tree order.
    pub leaves: Vec<usize>,
}

/// A repulsive surface point met by a run (Theorem 3's condition fails
/// there; the run followed the tree's choice).
#[derive(Clone, Debug, PartialEq)]
pub struct Repulsion {
    pub t: f64,
    pub state: Vec<f64>,
    pub leaves: Vec<usize>,
}

/// A maximal time span in Ω_leaf \ S_0 (for exit-time evidence).
#[derive(Clone, Debug, PartialEq)]
pub struct Visit {
    pub leaf: usize,
    pub t_start: f64,
    pub t_end: f64,
    /// False when the run ended (horizon, domain exit, limit) inside it.
    pub exited: bool,
}

impl Visit {
    pub fn duration(&self) -> f64 {
        self.t_end - self.t_start
    }
}

/// One point of a recorded trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub state: Vec<f64>,
    pub leaf: usize,
}

/// Everything one simulation run observed.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    pub initial: Vec<f64>,
    pub final_state: Vec<f64>,
    /// The time the run ended (the horizon unless it stopped early).
    pub t_end: f64,
    /// Accepted integration steps.
    pub steps: usize,
    pub rejected_steps: usize,
    pub field_evaluations: usize,
    /// Located events (surface crossings, slide entries/exits, wraps).
    pub events: usize,
    pub transitions: Vec<Transition>,
    pub sliding: Vec<SlidingSpan>,
    pub repulsive: Vec<Repulsion>,
    pub reached_success: bool,
    pub time_to_success: Option<f64>,
    /// The run ended on leaving the domain box ∩ constraint.
    pub left_domain: bool,
    /// Why the run stopped before the horizon, other than leaving the domain.
    pub stopped: Option<String>,
    pub visits: Vec<Visit>,
    /// Step ends and event points, when recording was asked for.
    pub trajectory: Vec<Sample>,
}

/// Builds a [`Run`] as the integration proceeds.
pub(crate) struct Recorder {
    run: Run,
    leaf: Option<usize>,
    /// The open visit: (leaf, start) while outside S_0.
    visit: Option<(usize, f64)>,
    record: bool,
}

impl Recorder {
    pub fn new(initial: &[f64], record: bool) -> Recorder {
        Recorder {
            run: Run {
                initial: initial.to_vec(),
                final_state: initial.to_vec(),
                t_end: 0.0,
                steps: 0,
                rejected_steps: 0,
                field_evaluations: 0,
                events: 0,
                transitions: Vec::new(),
                sliding: Vec::new(),
                repulsive: Vec::new(),
                reached_success: false,
                time_to_success: None,
                left_domain: false,
                stopped: None,
                visits: Vec::new(),
                trajectory: Vec::new(),
            },
            leaf: None,
            visit: None,
            record,
        }
    }

    pub fn reached(&self) -> bool {
        self.run.reached_success
    }

    pub fn events(&self) -> usize {
        self.run.events
    }

    pub fn event(&mut self) {
        self.run.events += 1;
    }

    /// The root's status seen at time t (success counts even at an isolated
    /// surface point).
    pub fn root(&mut self, t: f64, root: Status) {
        if root == Status::Success && !self.run.reached_success {
            self.run.reached_success = true;
            self.run.time_to_success = Some(t);
        }
    }

    /// The leaf driving the flow from time t on, and the root status there.
    pub fn update(&mut self, t: f64, leaf: usize, root: Status) {
        self.root(t, root);
        if let Some(prev) = self.leaf {
            if prev != leaf {
                self.run.transitions.push(Transition {
                    t,
                    from: prev,
                    to: leaf,
                });
            }
        }
        self.leaf = Some(leaf);
        let want = (root != Status::Success).then_some(leaf);
        if self.visit.map(|v| v.0) != want {
            self.close_visit(t, true);
            self.visit = want.map(|l| (l, t));
        }
    }

    fn close_visit(&mut self, t: f64, exited: bool) {
        if let Some((leaf, t_start)) = self.visit.take() {
            // Zero-length visits (a corner met at one instant) say nothing.
            if t > t_start || !exited {
                self.run.visits.push(Visit {
                    leaf,
                    t_start,
                    t_end: t,
                    exited,
                });
            }
        }
    }

    pub fn slide_start(&mut self, t: f64, mut leaves: Vec<usize>) {
        leaves.sort_unstable();
        leaves.dedup();
        if let Some(last) = self.run.sliding.last_mut() {
            // The same slide resumed after an event on another surface.
            if last.t_end == t && last.leaves == leaves {
                return;
            }
        }
        self.run.sliding.push(SlidingSpan {
            t_start: t,
            t_end: t,
            leaves,
        });
    }

    pub fn slide_to(&mut self, t: f64) {
        if let Some(last) = self.run.sliding.last_mut() {
            last.t_end = t;
        }
    }

    pub fn repulsive(&mut self, t: f64, state: &[f64], mut leaves: Vec<usize>) {
        leaves.sort_unstable();
        leaves.dedup();
        self.run.repulsive.push(Repulsion {
            t,
            state: state.to_vec(),
            leaves,
        });
    }

    pub fn sample(&mut self, t: f64, y: &[f64]) {
        if self.record {
            let leaf = self.leaf.unwrap_or(0);
            self.run.trajectory.push(Sample {
                t,
                state: y.to_vec(),
                leaf,
            });
        }
    }

    pub fn left_domain(&mut self) {
        self.run.left_domain = true;
    }

    pub fn stop(&mut self, why: String) {
        self.run.stopped = Some(why);
    }

    pub fn finish(mut self, t: f64, y: &[f64], rk: &super::rk::Dopri5) -> Run {
        self.close_visit(t, false);
        self.run.t_end = t;
        self.run.final_state = y.to_vec();
        self.run.steps = rk.accepted;
        self.run.rejected_steps = rk.rejected;
        self.run.field_evaluations = rk.evaluations;
        self.run
    }
}
