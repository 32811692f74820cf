#!/usr/bin/env python3
"""Reference for benches/sim.rs: the published pendulum's closed loop
(specs/pendulum-published.json) as a user would simulate it with
scipy.integrate.solve_ivp — the behavior tree evaluated inside the
right-hand side, events to detect the leaf switch and success — from the
same kind of initial states (uniform over the domain box), horizon 30, the
same method (Dormand–Prince 5(4), "RK45") and tolerances as `ctbt simulate`.

Prints runs per second on one core. Skipped (exit 0, with a message) when
scipy is not installed.

    python3 benches/scipy_pendulum.py [RUNS]
"""

import math
import random
import sys
import time

try:
    from scipy.integrate import solve_ivp
except ImportError:
    print("scipy_pendulum: scipy is not installed; skipped (pip install scipy)")
    sys.exit(0)

K_E, U_M, K_TH, K_OM = 1.0, 2.0, 3.0, 2.0
L_TH, L_OM, EPS_A, EPS_B = 1.0, 1.0, 0.4, 0.05
RTOL, ATOL, HORIZON = 1e-8, 1e-10, 30.0


def delta(th, om):
    return math.sqrt(L_TH * (math.cos(th) - 1.0) ** 2 + L_OM * om * om)


def sgn(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


def rhs(t, y):
    th, om = float(y[0]), float(y[1])
    if delta(th, om) <= EPS_A:  # Sequence[swing_up, balance]: balance runs
        u = K_TH * math.sin(th) + K_OM * om
    else:  # swing_up runs
        e = om * om / 2.0 + math.cos(th) - 1.0
        u = min(max(K_E * e * sgn(om * math.cos(th)), -U_M), U_M)
    return [om, math.sin(th) - u * math.cos(th)]


def switch(t, y):
    return EPS_A - delta(float(y[0]), float(y[1]))


def success(t, y):
    return EPS_B - delta(float(y[0]), float(y[1]))


def one_run(th0, om0):
    sol = solve_ivp(rhs, (0.0, HORIZON), [th0, om0], method="RK45",
                    rtol=RTOL, atol=ATOL, events=[switch, success])
    hits = sol.t_events[1]
    return hits[0] if len(hits) else None, sol.nfev


def main():
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    rng = random.Random(1)
    starts = [(rng.uniform(-math.pi, math.pi), rng.uniform(-4.0, 4.0)) for _ in range(runs)]
    reached, nfev, times = 0, 0, []
    for th0, om0 in starts:
        t0 = time.perf_counter()
        t_hit, n = one_run(th0, om0)
        times.append(time.perf_counter() - t0)
        reached += t_hit is not None
        nfev += n
    elapsed = sum(times)
    median = sorted(times)[len(times) // 2]
    # Runs that slide on delta = eps_a chatter (the tree is evaluated in the
    # right-hand side) and take orders of magnitude longer: report both.
    print(f"scipy solve_ivp RK45 + events: {runs} runs in {elapsed:.2f} s = "
          f"{runs / elapsed:.2f} runs/s on one core (median run {median * 1e3:.1f} ms = "
          f"{1 / median:.0f} runs/s; slowest {max(times):.1f} s); {reached} reached success; "
          f"{nfev / runs:.0f} field evaluations per run")


if __name__ == "__main__":
    main()
