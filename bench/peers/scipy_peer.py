#!/usr/bin/python3
"""SciPy peer of the Figure-2 sweep: solve_ivp's integrators (RK45, LSODA, Radau), sgn -> tanh(v/eps).

Reads the workload from cases.csv (written by `bench_sweep cases`: coefficients, the first-harmonic
start and the amplitude scale of every point) and applies the same steady-state rule as
nlh::SteadyStateSolver (include/nlharvest/steady_state.hpp; keep the two in step): settled when the
state at the period boundary repeats to max(settle_tol, 20 rtol) x amplitude; after
`shooting_after` plain periods a Newton step on the period map (monodromy by two perturbed periods),
again after every further period, until two shots fail to halve the residual or 20 shots.

The solver classes behind solve_ivp are stepped directly (one continuous run instead of one
solve_ivp call per period, which would restart the step-size selection every period): extrema are
found at velocity zeros on the dense output with brentq (what solve_ivp's events do) and the powers
are integrated as two extra states, so Z and P are computed as nlharvest computes them. Radau and
LSODA get the analytic Jacobian (nlharvest's CVODE has one too). Absolute tolerances per
component are rtol x (scale, scale w, F0 scale, F0 scale), as nlharvest's.

  scipy_peer.py --cases cases.csv --method RK45 --eps 1e-3 --rtols 1e-6,1e-8 --stride 25 --out rows.csv
"""
import argparse
import csv
import math
import sys
import time

import numpy as np
from scipy.integrate import LSODA, RK45, Radau
from scipy.optimize import brentq

SOLVERS = {"RK45": RK45, "LSODA": LSODA, "Radau": Radau}


def make_problem(c, eps):
    m, k, c1, c3, fs = c["m_kg"], c["k_N_m"], c["c1_N_s_m"], c["c3_N_s3_m3"], c["fs_N"]
    w, Y = c["omega_rad_s"], c["Y_m"]
    harvested = c["c1_harvested"] == 1
    F0 = m * w * w * Y
    count = [0]
    sin, tanh = math.sin, math.tanh

    def rhs(t, y):
        count[0] += 1
        z, v = y[0], y[1]
        f1, f3, ff = c1 * v, c3 * v * v * v, fs * tanh(v / eps)
        fh = (f1 if harvested else 0.0) + f3
        fl = (0.0 if harvested else f1) + ff
        return [v, (F0 * sin(w * t) - f1 - f3 - ff - k * z) / m, fh * v, fl * v]

    def jac(t, y):
        v = y[1]
        sech2 = 1.0 - tanh(v / eps) ** 2
        dfv = c1 + 3 * c3 * v * v + fs * sech2 / eps
        dfh = (c1 if harvested else 0.0) + 3 * c3 * v * v
        dfl = (0.0 if harvested else c1) + fs * sech2 / eps
        fh = (c1 * v if harvested else 0.0) + c3 * v ** 3
        fl = (0.0 if harvested else c1 * v) + fs * tanh(v / eps)
        return np.array([[0.0, 1.0, 0.0, 0.0],
                         [-k / m, -dfv / m, 0.0, 0.0],
                         [0.0, fh + v * dfh, 0.0, 0.0],
                         [0.0, fl + v * dfl, 0.0, 0.0]])

    return rhs, jac, count, F0


class Stream:
    """A continuous run of one SciPy solver, stopping at requested times by dense-output interpolation."""

    def __init__(self, cls, rhs, jac, rtol, atol):
        self.cls, self.rhs, self.jac, self.rtol, self.atol = cls, rhs, jac, rtol, atol
        self.on_extremum = None

    def reset(self, t0, y0, first_step=None):
        kw = dict(rtol=self.rtol, atol=self.atol)
        if self.cls is not RK45:
            kw["jac"] = self.jac
        if first_step:
            kw["first_step"] = first_step
        self.solver = self.cls(self.rhs, t0, np.asarray(y0, dtype=float), 1e30, **kw)
        self.t_done, self.y_done = t0, np.asarray(y0, dtype=float)

    def advance_to(self, t_end):
        s = self.solver
        while True:
            if s.t >= t_end:
                dense = s.dense_output()
                ye = dense(t_end)
                self._events(dense, self.t_done, self.y_done, t_end, ye)
                self.t_done, self.y_done = t_end, ye
                return ye
            if s.t > self.t_done:
                dense = s.dense_output()
                self._events(dense, self.t_done, self.y_done, s.t, s.y)
                self.t_done, self.y_done = s.t, s.y.copy()
            msg = s.step()
            if msg is not None or s.status == "failed":
                raise RuntimeError(f"{self.cls.__name__} failed: {msg}")

    def last_step(self):
        return self.solver.step_size

    def _events(self, dense, ta, ya, tb, yb):
        if self.on_extremum is None or not (ya[1] * yb[1] < 0.0):
            return
        tr = brentq(lambda t: dense(t)[1], ta, tb, xtol=4 * np.finfo(float).eps)
        self.on_extremum(dense(tr)[0])


def steady_state(c, cls, eps, rtol, settle_tol, shooting_after, max_periods):
    rhs, jac, count, F0 = make_problem(c, eps)
    w, scale = c["omega_rad_s"], c["scale_m"]
    atol = rtol * np.array([scale, scale * w, F0 * scale, F0 * scale])
    s = Stream(cls, rhs, jac, rtol, atol)
    ext = [0.0, 0.0]

    def note(z):
        ext[0], ext[1] = min(ext[0], z), max(ext[1], z)

    s.on_extremum = note
    T = 2 * math.pi / w
    t0 = 0.0
    y = np.array([c["z0_m"], c["v0_m_s"], 0.0, 0.0])
    s.reset(t0, y)
    tol = max(settle_tol, 20.0 * rtol)
    periods, plain, shots, failed_shots, last_residual = 0, 0, 0, 0, math.inf
    for _ in range(max_periods):
        start = y
        ext[0] = ext[1] = start[0]
        end = s.advance_to(t0 + T)
        y = end
        note(end[0])
        periods += 1
        plain += 1
        Z = 0.5 * (ext[1] - ext[0])
        ref = max(Z, scale * 1e-6)
        F = np.array([end[0] - start[0], end[1] - start[1]])
        residual = max(abs(F[0]) / ref, abs(F[1]) / (ref * w))
        t_start = t0
        t0 += T
        if residual <= tol:
            return dict(Z=0.0 if Z < 1e-14 else Z, P_harvest=(end[2] - start[2]) / T, P_loss=(end[3] - start[3]) / T,
                        periods=periods, rhs=count[0], settled=1)
        if shots > 0 and residual > 0.5 * last_residual:
            failed_shots += 1
        last_residual = residual
        if shooting_after > 0 and plain >= shooting_after and failed_shots < 2 and shots < 20:
            shots += 1
            dt = s.last_step()
            x = np.array([start[0], start[1]])
            J = np.zeros((2, 2))
            for j in range(2):
                h = 1e-6 * (ref if j == 0 else ref * w)
                xp = x.copy()
                xp[j] += h
                s.reset(t_start, [xp[0], xp[1], 0.0, 0.0], dt)
                e = s.advance_to(t_start + T)
                periods += 1
                J[:, j] = (np.array([e[0], e[1]]) - end[:2]) / h
                J[j, j] -= 1.0
            det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
            zn, vn = end[0], end[1]  # fallback: the plain iterate
            if math.isfinite(det) and abs(det) > 1e-14:
                zt = x[0] - (J[1, 1] * F[0] - J[0, 1] * F[1]) / det
                vt = x[1] - (-J[1, 0] * F[0] + J[0, 0] * F[1]) / det
                if math.isfinite(zt) and math.isfinite(vt) and abs(zt - x[0]) < 10 * ref:
                    zn, vn = zt, vt
            y = np.array([zn, vn, 0.0, 0.0])
            s.reset(t0, y, dt)
            plain = shooting_after - 1
    return dict(Z=math.nan, P_harvest=math.nan, P_loss=math.nan, periods=periods, rhs=count[0], settled=0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", required=True)
    ap.add_argument("--method", choices=sorted(SOLVERS), required=True)
    ap.add_argument("--eps", type=float, default=1e-3)
    ap.add_argument("--rtols", default="1e-8")
    ap.add_argument("--settle-factor", type=float, default=20.0)
    ap.add_argument("--shooting-after", type=int, default=1)
    ap.add_argument("--max-periods", type=int, default=400)
    ap.add_argument("--stride", type=int, default=1)
    ap.add_argument("--offset", type=int, default=0)
    ap.add_argument("--models", default="")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    models = set(a.models.split(",")) if a.models else None
    with open(a.cases) as f:
        cases = []
        for r in csv.DictReader(f):
            c = {key: (r[key] if key == "model" else float(r[key])) for key in r}
            c["point"] = int(c["point"])
            if c["point"] % a.stride == a.offset and (models is None or c["model"] in models):
                cases.append(c)
    cls = SOLVERS[a.method]
    with open(a.out, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["method", "model", "rtol", "settle_tol", "point", "Omega", "Z_m", "P_harvest_W", "P_loss_W",
                      "periods", "rhs_evaluations", "seconds", "cpu_seconds", "settled"])
        for rtol in [float(x) for x in a.rtols.split(",")]:
            for c in cases:
                w0, c0 = time.perf_counter(), time.thread_time()
                try:
                    r = steady_state(c, cls, a.eps, rtol, a.settle_factor * rtol, a.shooting_after, a.max_periods)
                except (RuntimeError, ValueError, FloatingPointError) as e:
                    print(f"scipy_peer: {a.method} {c['model']} point {c['point']} rtol {rtol}: {e}",
                          file=sys.stderr)
                    r = dict(Z=math.nan, P_harvest=math.nan, P_loss=math.nan, periods=0, rhs=-1, settled=0)
                cpu, wall = time.thread_time() - c0, time.perf_counter() - w0
                out.writerow([f"scipy_{a.method}", c["model"], f"{rtol:.3g}", f"{a.settle_factor * rtol:.3g}",
                              c["point"], repr(c["Omega"]), repr(r["Z"]), repr(r["P_harvest"]), repr(r["P_loss"]),
                              r["periods"], r["rhs"], f"{wall:.6g}", f"{cpu:.6g}", r["settled"]])
                f.flush()


if __name__ == "__main__":
    main()
