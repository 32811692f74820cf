//! Dormand–Prince 5(4) with step-size control and dense output.
//!
//! Why our own and not a crate (diffsol, ode_solvers, differential-equations):
//! the simulation needs (1) the dense-output polynomial of every accepted
//! step, to sample event functions *inside* the step and locate crossings on
//! it (double crossings within one step are otherwise invisible); (2) to
//! cut a step at an event time and restart from a modified state (a
//! projected sliding state, a wrapped angle) without the solver's internal
//! state going stale; and (3) a right-hand side that changes between steps
//! (the active leaf's field, the Filippov sliding field). The crates offer
//! dense output or event hooks as callbacks on their own stepping loop, not
//! the stepwise control these need, and a DP5 stepper is ~200 lines.
//!
//! The tableau, the error estimate and the 4th-order continuous extension are
//! those of Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5 and §II.6
//! (the DOPRI5 code). The stepper allocates only in [`Dopri5::new`].

// Index loops over the stage vectors follow the tableau's notation.
#![allow(clippy::needless_range_loop)]

/// Error tolerances: a component's error is scaled by `atol + rtol·|y|`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    pub rtol: f64,
    pub atol: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-8,
            atol: 1e-10,
        }
    }
}

/// Why a step could not be taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepError {
    /// The step size fell below what f64 time can resolve (stiffness, a
    /// singular field, or NaN that shrinking does not cure).
    StepTooSmall { t: f64 },
}

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error estimate: 5th-order minus embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output (Shampine's 4th-order interpolant as in DOPRI5's CONTD5).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// One accepted step, as [`Dopri5::step`] reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub t0: f64,
    pub t1: f64,
}

/// A Dormand–Prince 5(4) stepper for ẏ = f(t, y).
#[derive(Clone, Debug)]
pub struct Dopri5 {
    n: usize,
    pub tol: Tolerances,
    /// Largest step size (event sampling relies on steps not being huge).
    pub h_max: f64,
    /// A cap for the next steps only, set by the caller (event functions'
    /// time scales); `INFINITY` for none.
    pub h_cap: f64,
    t: f64,
    y: Vec<f64>,
    /// Proposed size of the next step (0 = choose one).
    h: f64,
    k: [Vec<f64>; 7],
    stage: Vec<f64>,
    y_new: Vec<f64>,
    /// k[0] holds f(t, y) (first same as last after an accepted step).
    fsal: bool,
    /// Dense output of the last accepted step: y(t0 + θh) coefficients.
    dense: [Vec<f64>; 5],
    last: Option<(f64, f64)>,
    pub accepted: usize,
    pub rejected: usize,
    pub evaluations: usize,
}

impl Dopri5 {
    pub fn new(n: usize, tol: Tolerances) -> Dopri5 {
        let v = || vec![0.0; n];
        Dopri5 {
            n,
            tol,
            h_max: f64::INFINITY,
            h_cap: f64::INFINITY,
            t: 0.0,
            y: v(),
            h: 0.0,
            k: [v(), v(), v(), v(), v(), v(), v()],
            stage: v(),
            y_new: v(),
            fsal: false,
            dense: [v(), v(), v(), v(), v()],
            last: None,
            accepted: 0,
            rejected: 0,
            evaluations: 0,
        }
    }

    pub fn t(&self) -> f64 {
        self.t
    }

    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// f(t, y) at the current state, when known (after an accepted step).
    pub fn derivative(&self) -> Option<&[f64]> {
        self.fsal.then_some(&self.k[0][..])
    }

    /// The step size the next [`Dopri5::step`] will try first.
    pub fn next_step_size(&self) -> f64 {
        self.h
    }

    /// Moves to a new state (after an event, a projection, a wrap, or a
    /// change of field). Keeps the proposed step size, which is still a good
    /// guess; forgets f(t, y) because the state or the field changed.
    pub fn set_state(&mut self, t: f64, y: &[f64]) {
        self.t = t;
        self.y.copy_from_slice(y);
        self.fsal = false;
    }

    /// Forgets the proposed step size too (the next step estimates one).
    pub fn restart(&mut self, t: f64, y: &[f64]) {
        self.set_state(t, y);
        self.h = 0.0;
    }

    /// Takes one accepted step towards `t_end` (never past it), retrying
    /// with smaller steps as the error control demands. Afterwards
    /// [`Dopri5::dense`] interpolates within the step.
    pub fn step<F>(&mut self, f: &mut F, t_end: f64) -> Result<Step, StepError>
    where
        F: FnMut(f64, &[f64], &mut [f64]),
    {
        if !self.fsal {
            f(self.t, &self.y, &mut self.k[0]);
            self.evaluations += 1;
            self.fsal = true;
        }
        if self.h <= 0.0 {
            self.h = self.initial_step(f, t_end);
        }
        let mut after_reject = false;
        loop {
            let remaining = t_end - self.t;
            let h = self.h.min(self.h_max).min(self.h_cap).min(remaining);
            let h_min = 16.0 * f64::EPSILON * self.t.abs().max(1.0);
            if h < h_min && h < remaining {
                return Err(StepError::StepTooSmall { t: self.t });
            }
            self.stages(f, h);
            let err = self.error_norm(h);
            if err <= 1.0 {
                self.accept(h, err, after_reject, remaining);
                let t0 = self.t;
                // Landing exactly on t_end avoids a sliver step from rounding.
                self.t = if h >= remaining { t_end } else { t0 + h };
                return Ok(Step { t0, t1: self.t });
            }
            self.rejected += 1;
            after_reject = true;
            // NaN (a field undefined past a surface) shrinks hard.
            let fac = if err.is_finite() {
                (0.9 * err.powf(-0.2)).max(0.2)
            } else {
                0.1
            };
            self.h = h * fac;
        }
    }

    /// The six new stages of a step of size `h` into `k[1..7]`, and the
    /// 5th-order solution into `y_new` (k[6] = f(t + h, y_new)).
    fn stages<F>(&mut self, f: &mut F, h: f64)
    where
        F: FnMut(f64, &[f64], &mut [f64]),
    {
        let (t, n) = (self.t, self.n);
        let rows: [(f64, &[f64]); 5] = [
            (C2, &[A21]),
            (C3, &[A31, A32]),
            (C4, &[A41, A42, A43]),
            (C5, &[A51, A52, A53, A54]),
            (1.0, &[A61, A62, A63, A64, A65]),
        ];
        for (s, (c, a)) in rows.iter().enumerate() {
            for i in 0..n {
                let mut acc = 0.0;
                for (j, aj) in a.iter().enumerate() {
                    acc += aj * self.k[j][i];
                }
                self.stage[i] = self.y[i] + h * acc;
            }
            let (_, rest) = self.k.split_at_mut(s + 1);
            f(t + c * h, &self.stage, &mut rest[0]);
        }
        for i in 0..n {
            let k = &self.k;
            self.y_new[i] = self.y[i]
                + h * (A71 * k[0][i]
                    + A73 * k[2][i]
                    + A74 * k[3][i]
                    + A75 * k[4][i]
                    + A76 * k[5][i]);
        }
        let (_, rest) = self.k.split_at_mut(6);
        f(t + h, &self.y_new, &mut rest[0]);
        self.evaluations += 6;
    }

    /// Hairer's RMS norm of the embedded error estimate.
    fn error_norm(&self, h: f64) -> f64 {
        let k = &self.k;
        let mut sum = 0.0;
        for i in 0..self.n {
            let e = h
                * (E1 * k[0][i]
                    + E3 * k[2][i]
                    + E4 * k[3][i]
                    + E5 * k[4][i]
                    + E6 * k[5][i]
                    + E7 * k[6][i]);
            let scale = self.tol.atol + self.tol.rtol * self.y[i].abs().max(self.y_new[i].abs());
            sum += (e / scale).powi(2);
        }
        let norm = (sum / self.n.max(1) as f64).sqrt();
        if norm.is_nan() {
            f64::INFINITY
        } else {
            norm
        }
    }

    /// Stores the dense output, moves to y_new, proposes the next size.
    fn accept(&mut self, h: f64, err: f64, after_reject: bool, remaining: f64) {
        let k = &self.k;
        for i in 0..self.n {
            let dy = self.y_new[i] - self.y[i];
            let bspl = h * k[0][i] - dy;
            self.dense[0][i] = self.y[i];
            self.dense[1][i] = dy;
            self.dense[2][i] = bspl;
            self.dense[3][i] = dy - h * k[6][i] - bspl;
            self.dense[4][i] = h
                * (D1 * k[0][i]
                    + D3 * k[2][i]
                    + D4 * k[3][i]
                    + D5 * k[4][i]
                    + D6 * k[5][i]
                    + D7 * k[6][i]);
        }
        self.last = Some((self.t, h));
        std::mem::swap(&mut self.y, &mut self.y_new);
        self.k.swap(0, 6);
        self.accepted += 1;
        // Growth is capped at 10× per step, and at 1× right after a
        // rejection (the standard safeguard against oscillating sizes).
        let cap = if after_reject { 1.0 } else { 10.0 };
        let fac = (0.9 * err.max(1e-10).powf(-0.2)).clamp(0.2, cap);
        // A step truncated to land on t_end says nothing about the size the
        // error allows; keep the larger of the two.
        let proposed = h * fac;
        self.h = if h >= remaining {
            proposed.max(self.h)
        } else {
            proposed
        };
    }

    /// Hairer's starting step heuristic (HINIT).
    fn initial_step<F>(&mut self, f: &mut F, t_end: f64) -> f64
    where
        F: FnMut(f64, &[f64], &mut [f64]),
    {
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..self.n {
            let sk = self.tol.atol + self.tol.rtol * self.y[i].abs();
            d0 += (self.y[i] / sk).powi(2);
            d1 += (self.k[0][i] / sk).powi(2);
        }
        let n = self.n.max(1) as f64;
        let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
        let span = (t_end - self.t).abs().max(f64::MIN_POSITIVE);
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(span).min(self.h_max);
        for i in 0..self.n {
            self.stage[i] = self.y[i] + h0 * self.k[0][i];
        }
        f(self.t + h0, &self.stage, &mut self.k[1]);
        self.evaluations += 1;
        let mut d2 = 0.0;
        for i in 0..self.n {
            let sk = self.tol.atol + self.tol.rtol * self.y[i].abs();
            d2 += ((self.k[1][i] - self.k[0][i]) / sk).powi(2);
        }
        let d2 = (d2 / n).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(0.2)
        };
        (100.0 * h0).min(h1).min(span).min(self.h_max)
    }

    /// The last accepted step as (t0, h).
    pub fn last_step(&self) -> Option<(f64, f64)> {
        self.last
    }

    /// y(t0 + θ·h) on the last accepted step, θ ∈ [0, 1] (4th order).
    pub fn dense(&self, theta: f64, out: &mut [f64]) {
        let d = &self.dense;
        let th1 = 1.0 - theta;
        for (i, o) in out.iter_mut().enumerate().take(self.n) {
            *o = d[0][i] + theta * (d[1][i] + th1 * (d[2][i] + theta * (d[3][i] + th1 * d[4][i])));
        }
    }

    /// y(t) on the last accepted step (t within it).
    pub fn dense_at(&self, t: f64, out: &mut [f64]) {
        let (t0, h) = self.last.unwrap_or((self.t, 1.0));
        let theta = if h > 0.0 { (t - t0) / h } else { 0.0 };
        self.dense(theta.clamp(0.0, 1.0), out);
    }
}

/// Integrates ẏ = f(t, y) from (t0, y0) to t_end; returns y(t_end).
///
/// A convenience for smooth systems (no events); the simulator drives
/// [`Dopri5`] step by step instead.
pub fn integrate<F>(
    f: &mut F,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    tol: Tolerances,
) -> Result<Vec<f64>, StepError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let mut rk = Dopri5::new(y0.len(), tol);
    rk.restart(t0, y0);
    while rk.t() < t_end {
        rk.step(f, t_end)?;
    }
    Ok(rk.y().to_vec())
}
