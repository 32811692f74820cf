//! H2 of Theorem 4 (`theorem4.exit_time`): a finite τ_i after which the
//! state has left Ω_i \ S_0. From a certificate checked on cl(Ω_i \ S_0):
//! `progress` (V̇ ≤ −c ⇒ τ = (V_hi − V_lo)/c) or `decay` (V̇ ≤ −λV with
//! V ≥ V_lo > 0 ⇒ τ = ln(V_hi/V_lo)/λ); or assumed from the spec, unless
//! an equilibrium of the leaf's field inside Ω_i \ S_0 refutes it.

use super::{format_state, Check, CheckKind, Engine, Verdict};
use crate::design::Design;
use crate::dynamics::abstraction::Abstraction;
use crate::dynamics::lie::lie;
use crate::dynamics::solve::{Answer, Query, Solver, SolverSettings, Witness};
use crate::expr::decimal::{
    lower_of_literal, lower_short, shortest, upper_of_literal, upper_short,
};
use crate::expr::{DerivativeStop, ExprId, Op2};
use crate::spec::{Certificate, ExitTime};

/// Steps of bisection when a bound of V is computed.
const BISECTIONS: usize = 24;

/// H2 for one leaf: its check, τ_i and the queries asked.
pub(super) struct LeafExitTime {
    pub(super) check: Check,
    /// τ_i when proved or assumed (not yet checked finite).
    pub(super) tau: Option<f64>,
    pub(super) queries: usize,
}

/// τ_i with its verdict, and the check.
pub(super) fn exit_time(
    design: &Design,
    abs: &Abstraction,
    leaf: usize,
    settings: SolverSettings,
) -> LeafExitTime {
    let name = design.model.leaves[leaf].name.clone();
    let path = format!("{}.exit_time", design.model.leaves[leaf].path);
    let set = match abs.outside_success(design, leaf) {
        Some(set) => set,
        None => outside_success(design, leaf),
    };
    // The certificate is checked on the set Ω_i \ S_0 itself, not on an
    // over-approximation of its closure: V̇ is continuous on each mode's
    // closure, so V̇ ≤ −c on the set gives it on the closure, and sup/inf
    // of V agree. A witness then lies in the set, so a refutation is real.
    let region = set;
    let mut ctx = Ctx {
        design,
        settings,
        queries: 0,
        millis: 0,
        z3_checks: 0,
        swept: 0,
    };
    let never_outside = ctx.ask(Query::from(set)) == Answer::No;
    let Finding {
        verdict,
        tau,
        witness,
        detail,
    } = match ctx.design.model.leaves[leaf].exit_time.clone() {
        _ if never_outside => Finding::new(Verdict::Proved, Some(0.0), None, format!("Ω_{name} \\ S_0 is empty: `{name}` only runs inside S_0, so τ = 0")),
        Some(ExitTime::Progress(c)) => ctx.certificate(region, abs, leaf, &c, false),
        Some(ExitTime::Decay(c)) => ctx.certificate(region, abs, leaf, &c, true),
        Some(ExitTime::Assume(t)) => match ctx.equilibrium(set, leaf) {
            Some(w) => Finding::new(Verdict::Refuted, None, Some(w.clone()), equilibrium_detail(ctx.design, &name, &w.state, Some(t))),
            None => Finding::new(Verdict::Assumed, Some(t), None, format!("τ = {} assumed by the spec (no equilibrium of `{name}`'s field was found in Ω_{name} \\ S_0)", shortest(t))),
        },
        None => match ctx.equilibrium(set, leaf) {
            Some(w) => Finding::new(Verdict::Refuted, None, Some(w.clone()), equilibrium_detail(ctx.design, &name, &w.state, None)),
            None => Finding::new(Verdict::Unknown, None, None, format!("no exit-time certificate or assumption for `{name}`; add \"exit_time\" to the leaf")),
        },
    };
    // An assumed τ is the spec's word (z3 only failed to refute it), and so
    // is an unknown for want of any exit-time statement.
    let unstated = ctx.design.model.leaves[leaf].exit_time.is_none();
    let engine = match verdict {
        Verdict::Assumed => Engine::Spec,
        Verdict::Unknown if unstated => Engine::Spec,
        _ => super::decided_by(ctx.z3_checks + abs.z3_checks, ctx.swept + abs.swept),
    };
    let check = Check::new(
        CheckKind::Theorem4ExitTime,
        vec![name],
        verdict,
        detail,
        path,
    )
    .witnessed(witness)
    .engine(engine)
    .millis(ctx.millis);
    LeafExitTime {
        check,
        tau,
        queries: ctx.queries,
    }
}

fn equilibrium_detail(design: &Design, name: &str, w: &[f64], assumed: Option<f64>) -> String {
    let what = match assumed {
        Some(t) => format!("the assumed τ = {} cannot hold", shortest(t)),
        None => "no finite exit time exists".into(),
    };
    format!("at {} (or within a certified box around it) the field of `{name}` vanishes: an equilibrium inside Ω_{name} \\ S_0, so {what}", format_state(design, w))
}

/// Ω_i \ S_0 as a state predicate.
fn outside_success(design: &Design, leaf: usize) -> ExprId {
    let node = design.tree.leaf_node(leaf);
    let (omega, root_success) = (
        design.regions.operating[node],
        design.regions.metadata[0].success,
    );
    let lowered = design
        .regions
        .lower_all(&design.model.pool, &[omega, root_success]);
    let not_success = design.model.pool.not(lowered[1]);
    design.model.pool.and([lowered[0], not_success])
}

/// What an exit-time argument shows: the verdict, τ when known, a
/// certified witness when refuted, and the report's detail.
struct Finding {
    verdict: Verdict,
    tau: Option<f64>,
    witness: Option<Witness>,
    detail: String,
}

impl Finding {
    fn new(
        verdict: Verdict,
        tau: Option<f64>,
        witness: Option<Witness>,
        detail: String,
    ) -> Finding {
        Finding {
            verdict,
            tau,
            witness,
            detail,
        }
    }
}

/// A certificate under check, with what each step of the check needs.
struct CertificateCheck<'c> {
    /// Ω_i \ S_0, where V must decrease.
    region: ExprId,
    abs: &'c Abstraction,
    leaf: usize,
    c: &'c Certificate,
    /// A decay certificate (V̇ ≤ −λV), else progress (V̇ ≤ −c).
    decay: bool,
    /// `-c` or `-c·V`, for messages.
    rate_text: String,
    /// V as written, for messages.
    v_text: String,
}

/// A surface g = 0 where this leaf's part (leaf i) meets a part of leaf j,
/// with the terms 0 and k (the rate, times V for decay) the sliding
/// condition is built from.
#[derive(Clone, Copy)]
struct SlidingSurface {
    i: usize,
    j: usize,
    g: ExprId,
    zero: ExprId,
    k: ExprId,
}

struct Ctx<'a> {
    design: &'a Design,
    settings: SolverSettings,
    queries: usize,
    millis: u64,
    z3_checks: u64,
    swept: u64,
}

impl Ctx<'_> {
    fn ask(&mut self, q: Query) -> Answer {
        let s = Solver::new(&self.design.model, self.settings).ask(q);
        self.queries += s.calls;
        self.millis += s.millis;
        self.z3_checks += u64::from(s.z3_checks);
        self.swept += u64::from(s.swept);
        s.answer
    }

    /// A state of `set` where the leaf's field vanishes, certified over
    /// the reals (at the point, or by Miranda's theorem on a box around it).
    fn equilibrium(&mut self, set: ExprId, leaf: usize) -> Option<Witness> {
        let field = self.design.closed_loop(leaf);
        let pool = &self.design.model.pool;
        let zero = pool.num(0.0);
        let exact: Vec<ExprId> = field
            .iter()
            .map(|&f| pool.binary(Op2::Eq, f, zero))
            .collect();
        let exact = pool.and(exact.into_iter().chain([set]));
        match self.ask(Query::from(exact)) {
            Answer::Yes(w) => Some(w),
            _ => None,
        }
    }

    /// Checks a progress or decay certificate.
    fn certificate(
        &mut self,
        region: ExprId,
        abs: &Abstraction,
        leaf: usize,
        c: &Certificate,
        decay: bool,
    ) -> Finding {
        let v_text = self.design.model.show(c.v);
        if let Some(unusable) = self.discontinuous(c, &v_text) {
            return unusable;
        }
        let rate_text = if decay {
            format!("-{}·V", shortest(c.rate))
        } else {
            format!("-{}", shortest(c.rate))
        };
        let cert = CertificateCheck {
            region,
            abs,
            leaf,
            c,
            decay,
            rate_text,
            v_text,
        };
        if let Some(failure) = self.decrease_in_modes(&cert) {
            return failure;
        }
        if let Some(failure) = self.sliding(&cert) {
            return failure;
        }
        self.proved_tau(&cert)
    }

    /// Unknown when V is not continuous (a jump voids the decrease
    /// argument), on the space or across the wrap of a periodic state.
    fn discontinuous(&self, c: &Certificate, v_text: &str) -> Option<Finding> {
        if crate::dynamics::closure::discontinuous(&self.design.model.pool, c.v) {
            return Some(Finding::new(
                Verdict::Unknown,
                None,
                None,
                format!("V = {v_text} is not continuous; give a smooth certificate"),
            ));
        }
        // A periodic state wraps: V must take the same values on both sides
        // of the wrap. Through sin/cos it does; any other use (V = −θ jumps
        // by 2π there) voids the decrease argument.
        let model = &self.design.model;
        let v = model.states.iter().enumerate().find_map(|(j, &v)| {
            (model.periodic[j] && crate::dynamics::occurs_outside_trig(&model.pool, c.v, v))
                .then_some(v)
        })?;
        let name = &model.pool.var(v).name;
        Some(Finding::new(
            Verdict::Unknown,
            None,
            None,
            format!("V = {v_text} is not continuous across the wrap of the periodic state `{name}` (it uses `{name}` outside sin/cos); write V with sin({name}) and cos({name})"),
        ))
    }

    /// d/dt V ≤ −c (or −c·V) along each smooth mode of the leaf's field on
    /// the region: refuted at a state where it fails, or unknown.
    fn decrease_in_modes(&mut self, cert: &CertificateCheck) -> Option<Finding> {
        let (region, c, decay) = (cert.region, cert.c, cert.decay);
        let (rate_text, v_text) = (&cert.rate_text, &cert.v_text);
        let field = &cert.abs.fields[cert.leaf];
        for (_, mode, smooth) in &field.modes {
            let states = self.design.model.states.clone();
            let pool = &self.design.model.pool;
            let vdot = match lie(pool, c.v, smooth, &states) {
                Ok(vdot) => vdot,
                Err(stop) => {
                    return Some(Finding::new(
                        Verdict::Unknown,
                        None,
                        None,
                        format!("could not check d/dt V <= {rate_text}: {stop}"),
                    ))
                }
            };
            let rate = pool.num(c.rate);
            let bound = if decay {
                pool.binary(Op2::Mul, rate, c.v)
            } else {
                rate
            };
            let bound = pool.unary(crate::expr::Op1::Neg, bound);
            let too_slow = pool.binary(Op2::Gt, vdot, bound);
            let q = pool.and([region, *mode, too_slow]);
            match self.ask(Query::from(q)) {
                Answer::No => {}
                Answer::Yes(w) => {
                    let got = self.value(vdot, &w.state);
                    let detail = format!("at {}: d/dt V = {} > {rate_text} (V = {v_text}), so the certificate fails on cl(Ω \\ S_0)", format_state(self.design, &w.state), shortest(got));
                    return Some(Finding::new(Verdict::Refuted, None, Some(w), detail));
                }
                Answer::Maybe(why) => {
                    return Some(Finding::new(
                        Verdict::Unknown,
                        None,
                        None,
                        format!("could not check d/dt V <= {rate_text}: {why}"),
                    ))
                }
            }
        }
        None
    }

    /// τ from V's range on the region and the rate, once the decrease is
    /// shown (unknown when V cannot be bounded, or a decay certificate's V
    /// is not bounded away from 0).
    fn proved_tau(&mut self, cert: &CertificateCheck) -> Finding {
        let (c, decay) = (cert.c, cert.decay);
        let (lo, hi) = match self.v_bounds(cert.region, c) {
            Ok(b) => b,
            Err(why) => return Finding::new(Verdict::Unknown, None, None, why),
        };
        // lo, hi and the rate stand for the decimals they are read as,
        // which may lie up to half an ulp beyond the f64: where they are
        // not exact, widen by an ulp the way that enlarges τ.
        use super::upward::{is_its_decimal, next_down, next_up};
        let widen = |x: f64, up: bool| match (is_its_decimal(x), up) {
            (true, _) => x,
            (false, true) => next_up(x),
            (false, false) => next_down(x),
        };
        // What the solver proved, for the message: V ∈ [lo, hi] as decimals.
        let range = format!("[{}, {}]", lower_of_literal(lo), upper_of_literal(hi));
        let (lo, hi, rate) = (widen(lo, false), widen(hi, true), widen(c.rate, false));
        let tau = if decay {
            if lo <= 0.0 {
                return Finding::new(Verdict::Unknown, None, None, format!("V is not bounded away from 0 on cl(Ω \\ S_0) (the best lower bound found is {}); a decay certificate needs V ≥ V_lo > 0: give \"bounds\" with V_lo > 0 if they hold, or use \"progress\"", lower_short(lo)));
            }
            super::upward::decay_tau(lo, hi, rate)
        } else {
            super::upward::progress_tau(lo, hi, rate)
        };
        let kind = if decay {
            format!("decay: d/dt V ≤ -{}·V", shortest(c.rate))
        } else {
            format!("progress: d/dt V ≤ -{}", shortest(c.rate))
        };
        // V's range and τ printed short, each on its safe side: the
        // interval only grows and τ only rises.
        Finding::new(
            Verdict::Proved,
            Some(tau),
            None,
            format!(
                "{kind} on cl(Ω \\ S_0) with V ∈ {range} there, so τ ≤ {}",
                upper_short(tau)
            ),
        )
    }

    /// On a surface where Ω_i meets a neighbour j, Filippov solutions may
    /// slide with f_s = (L_i f_j − L_j f_i) / (L_i − L_j) (L = L_f g), the
    /// combination tangent to g = 0, wherever f_i pushes toward j's side
    /// and f_j pushes back or is tangent. The certificate must decrease V
    /// along f_s too (with f_j = 0 beyond the surface the state simply
    /// stops there). Checked on the surface points inside Ω_i \ S_0, per
    /// pair of modes, both orientations, and the degenerate L_i = L_j = 0.
    fn sliding(&mut self, cert: &CertificateCheck) -> Option<Finding> {
        use crate::dynamics::abstraction::Target;
        let (abs, leaf, region, c, decay) = (cert.abs, cert.leaf, cert.region, cert.c, cert.decay);
        let (rate_text, v_text) = (&cert.rate_text, &cert.v_text);
        let mut seen: Vec<(usize, ExprId)> = Vec::new();
        for m in abs.moves_from_leaf(leaf) {
            let Target::Part(q) = m.target else { continue };
            let (i, j) = (abs.parts[m.from].leaf, abs.parts[q].leaf);
            if i != leaf || j == leaf || seen.contains(&(q, m.crossed.g)) {
                continue;
            }
            seen.push((q, m.crossed.g));
            let g = m.crossed.g;
            let pool = &self.design.model.pool;
            let zero = pool.num(0.0);
            let rate = pool.num(c.rate);
            let k = if decay {
                pool.binary(Op2::Mul, rate, c.v)
            } else {
                rate
            };
            let on = pool.binary(Op2::Eq, g, zero);
            let surface = SlidingSurface { i, j, g, zero, k };
            let options = match self.sliding_violations(cert, &surface) {
                Ok(options) => options,
                Err(stop) => {
                    let name_j = &self.design.model.leaves[j].name;
                    let detail = format!("could not check d/dt V <= {rate_text} along sliding on the surface shared with `{name_j}`: {stop}");
                    return Some(Finding::new(Verdict::Unknown, None, None, detail));
                }
            };
            let pool = &self.design.model.pool;
            // Only where the two regions meet.
            let neighbour = crate::dynamics::closure::closure(pool, abs.parts[q].formula);
            let q = pool.and([on, region, neighbour, options]);
            let name_j = self.design.model.leaves[j].name.clone();
            match self.ask(Query::from(q)) {
                Answer::No => {}
                Answer::Yes(w) => {
                    let detail = format!("at {}: the fields of this leaf and of `{name_j}` can hold the state on their shared surface (Filippov sliding), and along the sliding motion d/dt V > {rate_text} (V = {v_text}), so the certificate fails there", format_state(self.design, &w.state));
                    return Some(Finding::new(Verdict::Refuted, None, Some(w), detail));
                }
                Answer::Maybe(why) => {
                    return Some(Finding::new(
                        Verdict::Unknown,
                        None,
                        None,
                        format!("could not check d/dt V <= {rate_text} along sliding on the surface shared with `{name_j}`: {why}"),
                    ))
                }
            }
        }
        None
    }

    /// Where sliding on `surface` breaks the certificate, over every pair
    /// of modes (of this leaf's field and the neighbour's).
    fn sliding_violations(
        &self,
        cert: &CertificateCheck,
        surface: &SlidingSurface,
    ) -> Result<ExprId, DerivativeStop> {
        let (abs, c) = (cert.abs, cert.c);
        let SlidingSurface { i, j, g, zero, k } = *surface;
        let states = self.design.model.states.clone();
        let pool = &self.design.model.pool;
        let mut options = Vec::new();
        for (_, mi, fi) in &abs.fields[i].modes {
            for (_, mj, fj) in &abs.fields[j].modes {
                let li = lie(pool, g, fi, &states)?;
                let lj = lie(pool, g, fj, &states)?;
                let vi = lie(pool, c.v, fi, &states)?;
                let vj = lie(pool, c.v, fj, &states)?;
                // ∇V·(L_i f_j − L_j f_i) versus −k·(L_i − L_j).
                let a = pool.binary(Op2::Mul, li, vj);
                let b = pool.binary(Op2::Mul, lj, vi);
                let num = pool.binary(Op2::Sub, a, b);
                let d = pool.binary(Op2::Sub, li, lj);
                let kd = pool.binary(Op2::Mul, k, d);
                let bound = pool.unary(crate::expr::Op1::Neg, kd);
                // i pushes up, j back (D ≥ 0): violation num > −k·D.
                let up = [
                    pool.binary(Op2::Ge, li, zero),
                    pool.binary(Op2::Le, lj, zero),
                    pool.binary(Op2::Gt, d, zero),
                    pool.binary(Op2::Gt, num, bound),
                ];
                // i pushes down, j back (D ≤ 0): violation num < −k·D.
                let down = [
                    pool.binary(Op2::Le, li, zero),
                    pool.binary(Op2::Ge, lj, zero),
                    pool.binary(Op2::Lt, d, zero),
                    pool.binary(Op2::Lt, num, bound),
                ];
                // Both tangent: any combination, so f_j alone too.
                let neg_k = pool.unary(crate::expr::Op1::Neg, k);
                let flat = [
                    pool.binary(Op2::Eq, li, zero),
                    pool.binary(Op2::Eq, lj, zero),
                    pool.binary(Op2::Gt, vj, neg_k),
                ];
                let up = pool.and(up);
                let down = pool.and(down);
                let flat = pool.and(flat);
                let any = pool.or([up, down, flat]);
                options.push(pool.and([*mi, *mj, any]));
            }
        }
        Ok(pool.or(options))
    }

    fn value(&self, e: ExprId, w: &[f64]) -> f64 {
        let vars = crate::dynamics::abstraction::state_vars(self.design, w);
        crate::expr::Program::compile(&self.design.model.pool, &[e]).eval(&vars)[0]
    }

    /// [V_lo, V_hi] on the region: the given bounds (verified) or computed.
    fn v_bounds(&mut self, region: ExprId, c: &Certificate) -> Result<(f64, f64), String> {
        if let Some((lo, hi)) = c.bounds {
            let pool = &self.design.model.pool;
            let (l, h) = (pool.num(lo), pool.num(hi));
            let below = pool.binary(Op2::Lt, c.v, l);
            let above = pool.binary(Op2::Gt, c.v, h);
            let out = pool.or([below, above]);
            let q = pool.and([region, out]);
            return match self.ask(Query::from(q)) {
                Answer::No => Ok((lo, hi)),
                Answer::Yes(w) => Err(format!(
                    "the given bounds [{}, {}] do not hold: V = {} at {}",
                    shortest(lo),
                    shortest(hi),
                    shortest(self.value(c.v, &w.state)),
                    format_state(self.design, &w.state)
                )),
                Answer::Maybe(why) => Err(format!("could not check the given bounds: {why}")),
            };
        }
        let start = match self.ask(Query::from(region)) {
            Answer::Yes(w) => self.value(c.v, &w.state),
            Answer::No => return Ok((0.0, 0.0)),
            Answer::Maybe(why) => {
                return Err(format!("could not find a state of cl(Ω \\ S_0): {why}"))
            }
        };
        let hi = self.bound(region, c.v, start, true)?;
        let lo = self.bound(region, c.v, start, false)?;
        Ok((lo, hi))
    }

    /// A proved upper (or lower) bound of `v` on `region`, starting from a
    /// value `start` that `v` takes there: the constants of the region's
    /// own comparisons first, then doubling and bisection.
    fn bound(&mut self, region: ExprId, v: ExprId, start: f64, upper: bool) -> Result<f64, String> {
        let mut candidates = self.constants_compared_with(region, v);
        candidates.retain(|&c| if upper { c >= start } else { c <= start });
        candidates.sort_by(|a, b| {
            if upper {
                a.total_cmp(b)
            } else {
                b.total_cmp(a)
            }
        });
        for c in candidates {
            if self.bound_holds(region, v, c, upper)? {
                return Ok(c);
            }
        }
        let dir = if upper { 1.0 } else { -1.0 };
        let (mut fails, mut step) = (start, 1f64.max(start.abs()));
        let mut holds = start + dir * step;
        let mut tries = 0;
        while !self.bound_holds(region, v, holds, upper)? {
            fails = holds;
            step *= 2.0;
            holds = start + dir * step;
            tries += 1;
            if tries > 60 {
                return Err(format!(
                    "V is unbounded {} on cl(Ω \\ S_0): give the states a `domain`, or the certificate \"bounds\" if V is bounded where the leaf runs",
                    if upper { "above" } else { "below" }
                ));
            }
        }
        for _ in 0..BISECTIONS {
            let mid = 0.5 * (fails + holds);
            if self.bound_holds(region, v, mid, upper)? {
                holds = mid;
            } else {
                fails = mid;
            }
        }
        Ok(holds)
    }

    /// Is v ≤ c (upper) or v ≥ c everywhere on the region?
    fn bound_holds(
        &mut self,
        region: ExprId,
        v: ExprId,
        c: f64,
        upper: bool,
    ) -> Result<bool, String> {
        let pool = &self.design.model.pool;
        let k = pool.num(c);
        let beyond = pool.binary(if upper { Op2::Gt } else { Op2::Lt }, v, k);
        let q = pool.and([region, beyond]);
        match self.ask(Query::from(q)) {
            Answer::No => Ok(true),
            Answer::Yes(_) => Ok(false),
            // Not proved is enough to move on to a larger bound; only a
            // timeout stops the search (it would time out again).
            a @ Answer::Maybe(_) if !a.is_timeout() => Ok(false),
            Answer::Maybe(why) => Err(format!(
                "could not bound V: {why}; give the certificate \"bounds\": [V_lo, V_hi] (docs/certificates.md), which ctbt only has to check"
            )),
        }
    }

    /// Constants c of comparisons `v ⋈ c`, `c − v ⋈ 0` or `v − c ⋈ 0`
    /// inside the region's formula.
    fn constants_compared_with(&mut self, region: ExprId, v: ExprId) -> Vec<f64> {
        use crate::expr::Node;
        let pool = &self.design.model.pool;
        let vars = crate::eval::parameter_values(self.design);
        let constant = |e: ExprId| {
            pool.free_vars(e)
                .iter()
                .all(|x| matches!(pool.var(*x).kind, crate::expr::VarKind::Param(_)))
        };
        let other_side = |a: ExprId, b: ExprId| {
            if a == v {
                Some(b)
            } else if b == v {
                Some(a)
            } else {
                None
            }
        };
        let mut out = Vec::new();
        for t in pool.topological(&[region]) {
            let Node::Binary(op, a, b) = *pool.node(t) else {
                continue;
            };
            if !op.is_comparison() {
                continue;
            }
            let direct = other_side(a, b);
            let shifted = [a, b].into_iter().find_map(|side| match *pool.node(side) {
                Node::Binary(crate::expr::Op2::Sub, x, y) => other_side(x, y),
                _ => None,
            });
            for c in [direct, shifted].into_iter().flatten() {
                if constant(c) {
                    out.push(crate::expr::Program::compile(pool, &[c]).eval(&vars)[0]);
                }
            }
        }
        out
    }
}
