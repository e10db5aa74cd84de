#!/usr/bin/python3
"""Turns the CSVs of one bench/run into bench/results/summary.md and the work-precision PNGs.

  report.py WORK_DIR RESULTS_DIR

Accuracy of a method at a tolerance = the worst relative error over the points it solved:
  err_Z = max |Z - Z_ref| / max(Z_ref, 1e-3 Y),  err_P = max |P - P_ref| / max(|P_ref|, 1e-3 max|P_ref|)
(the floors keep points where the mass sticks, Z_ref = 0, from dividing by zero). Z_ref is the exact
closed form for the linear model; otherwise a tight-tolerance (rtol 1e-12) nlharvest run: exact
stick-slip for the exact-stick-slip method, and tanh with the same eps for every tanh method (so the
regularisation error is not counted as integration error). A tolerance counts as reaching the target
only if every point settled and err_Z <= 1e-6; each method's time at equal accuracy is its cheapest
such tolerance.
"""
import csv
import math
import os
import platform
import subprocess
import sys
from collections import defaultdict

TARGET = 1e-6
Y = 0.246
WN = 2 * math.pi
FRICTION_MODELS = {"linear+coulomb", "cubic+coulomb", "polynomial+coulomb"}
MODELS = ["linear", "cubic", "polynomial", "linear+coulomb", "cubic+coulomb", "polynomial+coulomb"]
LABELS = {
    "nlharvest_exact": "nlharvest, exact stick-slip (automatic: Dormand-Prince)",
    "nlharvest_exact_bdf": "nlharvest, exact stick-slip (CVODE BDF)",
    "nlharvest_exact_adams": "nlharvest, exact stick-slip (CVODE Adams)",
    "nlharvest_tanh": "nlharvest, tanh (automatic)",
    "nlharvest_exact_plain": "nlharvest, exact stick-slip (automatic), no Floquet multipliers",
    "nlharvest_tanh_plain": "nlharvest, tanh (automatic), no Floquet multipliers",
    "nlharvest_tanh_bdf": "nlharvest, tanh (CVODE BDF)",
    "nlharvest_tanh_adams": "nlharvest, tanh (CVODE Adams)",
    "odeint_dopri5": "Boost.Odeint runge_kutta_dopri5, tanh",
    "scipy_RK45": "SciPy solve_ivp RK45, tanh",
    "scipy_LSODA": "SciPy solve_ivp LSODA, tanh",
    "scipy_Radau": "SciPy solve_ivp Radau, tanh",
}


def read(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return list(csv.DictReader(f))


def fnum(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def fmt(x, digits=3):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"


class References:
    def __init__(self, work):
        self.ref = {}
        for kind in ("exact", "tanh"):
            for r in read(os.path.join(work, f"reference_{kind}.csv")):
                if r["settled"] == "1":
                    self.ref[(kind, r["model"], int(r["point"]))] = (fnum(r["Z_m"]), fnum(r["P_harvest_W"]))
        self.pmax = defaultdict(float)
        for (kind, model, _), (_, p) in self.ref.items():
            self.pmax[(kind, model)] = max(self.pmax[(kind, model)], abs(p))

    def kind(self, method, model):
        return "exact" if method.startswith("nlharvest_exact") or model not in FRICTION_MODELS else "tanh"

    def get(self, method, model, point, Omega):
        kind = self.kind(method, model)
        key = (kind, model, point)
        if model == "linear":  # closed form |Z/Y| = m w^2 / |k - m w^2 + i c w|, P = c w^2 Z^2 / 2
            w = Omega * WN
            Z = Y * w * w / math.hypot(WN * WN - w * w, 1.55 * w)
            return Z, 0.5 * 1.55 * w * w * Z * Z, self.pmax.get((kind, model), 0.0)
        if key not in self.ref:
            return None
        Z, P = self.ref[key]
        return Z, P, self.pmax[(kind, model)]


def errors(rows, refs, points=None):
    """Worst err_Z, err_P, all settled, mean CPU s/point, mean RHS/point, n, over rows (one method, one rtol)."""
    ez = ep = 0.0
    ok = True
    cpu = rhs = 0.0
    n = 0
    for r in rows:
        p = int(r["point"])
        if points is not None and (r["model"], p) not in points:
            continue
        ref = refs.get(r["method"], r["model"], p, fnum(r["Omega"]))
        if ref is None:
            continue
        n += 1
        cpu += fnum(r["cpu_seconds"])
        rhs += max(fnum(r["rhs_evaluations"]), 0)
        if r["settled"] != "1":
            ok = False
            continue
        Zr, Pr, pmax = ref
        ez = max(ez, abs(fnum(r["Z_m"]) - Zr) / max(Zr, 1e-3 * Y))
        ep = max(ep, abs(fnum(r["P_harvest_W"]) - Pr) / max(abs(Pr), 1e-3 * pmax, 1e-300))
    if n == 0:
        return None
    return dict(ez=ez if ok else math.inf, ep=ep if ok else math.inf, settled=ok, cpu=cpu / n, rhs=rhs / n, n=n,
                cpu_total=cpu)


def by_method_rtol(rows):
    d = defaultdict(list)
    for r in rows:
        d[(r["method"], fnum(r["rtol"]))].append(r)
    return d


def machine():
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    nproc = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    load = open("/proc/loadavg").read().split()[:3] if os.path.exists("/proc/loadavg") else ["?"] * 3
    return model, nproc, load


def gnuplot_wp(path, series, title):
    """series: list of (label, [(cpu, err, rhs)], dashed). Two log-log panels: error vs CPU time and vs RHS."""
    data = path + ".dat"
    with open(data, "w") as f:
        for label, pts, _ in series:
            f.write(f"# {label}\n")
            for cpu, err, rhs in pts:
                f.write(f"{cpu:.6g} {err:.6g} {rhs:.6g}\n")
            f.write("\n\n")
    plots_t, plots_r = [], []
    for i, (label, pts, dashed) in enumerate(series):
        style = f"linespoints lw 2 pt {i + 4} ps 1.2" + (" dt 2" if dashed else "")
        plots_t.append(f"'{data}' index {i} using 1:2 with {style} title '{label}' noenhanced")
        plots_r.append(f"'{data}' index {i} using 3:2 with {style} title '{label}' noenhanced")
    script = f"""set terminal pngcairo size 1400,640 enhanced font 'Sans,10'
set output '{path}'
set multiplot layout 1,2 title '{title}'
set logscale xy
set grid
set format y '10^{{%L}}'
set format x '10^{{%L}}'
set key below maxrows 3 width -2
set ylabel 'worst relative error in Z'
set xlabel 'CPU time per steady-state point [s]'
set arrow 1 from graph 0, first {TARGET} to graph 1, first {TARGET} nohead dt 3 lc rgb 'gray40'
plot {', '.join(plots_t)}
set xlabel 'right-hand-side evaluations per point'
plot {', '.join(plots_r)}
unset multiplot
set output
"""
    subprocess.run(["gnuplot"], input=script, text=True, check=True)
    os.remove(data)


LADDERS = ("ladder_nlharvest_exact", "ladder_nlharvest_tanh", "ladder_nlharvest_exact_plain", "ladder_nlharvest_tanh_plain",
           "ladder_nlharvest_exact_bdf", "ladder_nlharvest_tanh_bdf",
           "ladder_nlharvest_exact_adams",
           "ladder_nlharvest_tanh_adams", "ladder_odeint", "ladder_scipy_RK45", "ladder_scipy_LSODA",
           "ladder_scipy_Radau")


def pick(method, work):
    """Prints the cheapest tolerance at which `method` reached the target on its C++ ladder points."""
    refs = References(work)
    rows = []
    for name in LADDERS:
        rows += [r for r in read(os.path.join(work, name + ".csv")) if r["method"] == method]
    best = None
    for (m, rtol), group in by_method_rtol(rows).items():
        e = errors(group, refs)
        if e and e["settled"] and e["ez"] <= TARGET and (best is None or e["cpu"] < best[1]):
            best = (rtol, e["cpu"])
    if best:
        print(f"{best[0]:g}")


def main():
    if sys.argv[1] == "--pick":
        pick(sys.argv[2], sys.argv[3])
        return
    work, results = sys.argv[1], sys.argv[2]
    os.makedirs(results, exist_ok=True)
    refs = References(work)
    ladder = []
    for name in LADDERS:
        ladder += read(os.path.join(work, name + ".csv"))
    groups = by_method_rtol(ladder)
    scipy_points = {(r["model"], int(r["point"])) for r in ladder if r["method"].startswith("scipy_")}
    cpp_points = {(r["model"], int(r["point"])) for r in ladder if r["method"] == "odeint_dopri5"}
    methods = [m for m in LABELS if any(k[0] == m for k in groups)]

    def ladder_of(method, points):
        out = []
        for (m, rtol), rows in sorted(groups.items(), key=lambda kv: -kv[0][1]):
            if m != method:
                continue
            e = errors(rows, refs, points)
            if e:
                out.append((rtol, e))
        return out

    def equal_accuracy(method, points):
        best = None
        for rtol, e in ladder_of(method, points):
            if e["settled"] and e["ez"] <= TARGET and (best is None or e["cpu"] < best[1]["cpu"]):
                best = (rtol, e)
        return best

    lines = []
    model, nproc, load = machine()
    lines += ["# nlharvest benchmarks", "",
              f"Machine: {model}, nproc = {nproc}, load average at the end of the run {' '.join(load)} "
              f"(the machine is shared: times are CPU times of the computing thread, wall times are in the CSVs). "
              f"Python {platform.python_version()}; command: `bench/run`.", ""]

    # ---- 1. equal accuracy ----
    eps = open(os.path.join(work, "eps.txt")).read().strip() if os.path.exists(os.path.join(work, "eps.txt")) else "?"
    lines += ["## 1. Figure-2 sweep by time integration, at equal accuracy", "",
              f"Six models of Section 2 at Y = Ymax = 0.246 m, Omega in [0.2, 3]; tanh regularisation "
              f"eps = {eps} m/s for every tanh method. Every method starts each point from the same "
              "first-harmonic orbit and uses nlharvest's steady-state rule (settled when the period-boundary "
              "state repeats to 20 rtol x Z; a Newton shooting step on the period map after the first period "
              "and after each further one while it contracts; at most 400 periods; the peers re-implement "
              "it). Errors are the worst over the points against the reference: the closed form for the "
              "linear model, otherwise nlharvest at rtol 1e-12 (exact stick-slip for the exact method, tanh "
              "with the same eps for the tanh methods). A method's time is that of its cheapest tolerance "
              f"with every point settled and err_Z <= {TARGET:g}. Times are CPU milliseconds per "
              "steady-state point.", ""]
    for label, points, what in (("SciPy subset", scipy_points, "the SciPy subset"),
                                ("C++ subset", cpp_points, "the C++ subset")):
        if not points:
            continue
        per_model = defaultdict(int)
        for mdl, _ in points:
            per_model[mdl] += 1
        lines += [f"### On {what}: {len(points)} points ({min(per_model.values())} per model)", "",
                  "| method | rtol | err Z | err P | CPU ms/point | RHS evals/point | nlharvest tanh / this | "
                  "nlharvest tanh CVODE BDF / this | nlharvest exact / this |",
                  "|---|---|---|---|---|---|---|---|---|"]
        rows_md = []
        eq = {}
        for m in methods:
            if label == "C++ subset" and m.startswith("scipy_"):
                continue
            eq[m] = equal_accuracy(m, points)
        for m in methods:
            if m not in eq:
                continue
            b = eq[m]
            if b is None:
                lad = ladder_of(m, points)
                best_e = min((e["ez"] for _, e in lad), default=math.nan)
                rows_md.append(f"| {LABELS[m]} | none reached {TARGET:g} (best err Z {fmt(best_e)}) | | | | | | | |")
                continue
            rtol, e = b
            ratios = []
            for ref_m in ("nlharvest_tanh", "nlharvest_tanh_bdf", "nlharvest_exact"):
                r = eq.get(ref_m)
                ratios.append(fmt(r[1]["cpu"] / e["cpu"]) if r else "n/a")
            rows_md.append(f"| {LABELS[m]} | {rtol:g} | {fmt(e['ez'])} | {fmt(e['ep'])} | {fmt(1e3 * e['cpu'])} | "
                           f"{fmt(e['rhs'])} | {' | '.join(ratios)} |")
        lines += rows_md + [""]
    lines += ["A ratio below 1 means nlharvest is faster. The exact-stick-slip column compares a different "
              "(unregularised) problem; it is what nlharvest users run. RHS evaluations of CVODE, Radau and "
              "LSODA exclude their (analytic) Jacobian evaluations.", ""]

    # ---- full 200-point sweep ----
    full = read(os.path.join(work, "full_sweep.csv"))
    if full:
        lines += ["### The full sweep (6 models x 200 points) at each C++ method's equal-accuracy tolerance", "",
                  "| method | rtol | points | CPU s total | wall s total | RHS evals total | err Z (reference points) | "
                  "unsettled |", "|---|---|---|---|---|---|---|---|"]
        fg = by_method_rtol(full)
        for (m, rtol), rows in fg.items():
            e = errors(rows, refs)
            cpu = sum(fnum(r["cpu_seconds"]) for r in rows)
            wall = sum(fnum(r["seconds"]) for r in rows)
            rhs = sum(max(fnum(r["rhs_evaluations"]), 0) for r in rows)
            uns = sum(r["settled"] != "1" for r in rows)
            lines.append(f"| {LABELS.get(m, m)} | {rtol:g} | {len(rows)} | {fmt(cpu)} | {fmt(wall)} | {fmt(rhs)} | "
                         f"{fmt(e['ez'] if e else math.nan)} | {uns} |")
        lines.append("")

    # ---- regularisation error ----
    moving, creep = [], []
    for (kind, mdl, p), (Z, _) in refs.ref.items():
        if kind == "tanh" and mdl in FRICTION_MODELS and ("exact", mdl, p) in refs.ref:
            Ze = refs.ref[("exact", mdl, p)][0]
            if Ze > 0.01 * Y:
                moving.append(abs(Z - Ze) / Ze)
            elif Ze == 0.0:
                creep.append(Z)
    if moving:
        text = (f"Regularisation error (tanh eps = {eps} m/s vs exact stick-slip, both at rtol 1e-12, friction "
                f"models): where the exact solution moves (Z > 0.01 Y, {len(moving)} points) the relative "
                f"difference in Z is {fmt(min(moving))} to {fmt(max(moving))}")
        if creep:
            text += (f"; where the exact mass stays stuck ({len(creep)} points, Z = 0) the tanh model creeps with "
                     f"Z up to {fmt(max(creep))} m")
        lines += [text + ". This, not the integrator, limits a tanh model's accuracy.", ""]
    # reference cross-check: tightest Odeint vs the nlharvest tanh reference
    od = [(rt, rows) for (m, rt), rows in groups.items() if m == "odeint_dopri5"]
    if od:
        rt, rows = min(od, key=lambda x: x[0])
        e = errors(rows, refs)
        if e:
            lines += [f"Reference cross-check: Boost.Odeint at rtol {rt:g} (an independent integrator) agrees with the "
                      f"nlharvest rtol-1e-12 references to err Z = {fmt(e['ez'])}, err P = {fmt(e['ep'])}.", ""]

    # why nlharvest points did not settle (the peers count the same way: not settled within 400 periods)
    log = os.path.join(work, "ladder.log")
    if os.path.exists(log):
        reasons = defaultdict(int)
        for line in open(log):
            parts = line.split(" point ")
            if len(parts) > 1:
                reasons[(parts[0].split(" rtol")[0], "no periodic steady state" in line)] += 1
        if reasons:
            items = [f"{k[0]}: {v} ({'not settled within 400 periods' if k[1] else 'integration failure'})"
                     for k, v in sorted(reasons.items())]
            lines += ["Points nlharvest did not settle (all tolerances together; from `ladder.log`): " +
                      "; ".join(items) + ".", ""]

    # ---- 2. work-precision ----
    for tag, points, title in (("scipy", scipy_points, "all methods, SciPy subset"),
                               ("cpp", cpp_points, "C++ methods, C++ subset")):
        if not points:
            continue
        series = []
        for m in methods:
            if tag == "cpp" and m.startswith("scipy_"):
                continue
            # in tolerance order (loose to tight), so a line shows what tightening the tolerance buys
            pts = [(e["cpu"], max(e["ez"], 1e-13), e["rhs"]) for _, e in ladder_of(m, points) if e["settled"]]
            if pts:
                series.append((LABELS[m], pts, m.startswith("nlharvest_exact")))
        png = os.path.join(results, f"work_precision_{tag}.png")
        gnuplot_wp(png, series, f"Work-precision, Figure-2 sweep ({title}); dashed: exact stick-slip")
    lines += ["## 2. Work-precision", "",
              "![work-precision, all methods](work_precision_scipy.png)", "",
              "![work-precision, C++ methods](work_precision_cpp.png)", "",
              "Each marker is one tolerance (lines run from loose to tight); tolerances at which some point "
              "did not settle are left out. Per-tolerance numbers:", "",
              "| method | rtol | points | err Z | err P | CPU ms/point | RHS/point | unsettled |", "|---|---|---|---|---|---|---|---|"]
    for m in methods:
        pts = scipy_points if m.startswith("scipy_") else cpp_points
        for rtol, e in ladder_of(m, pts):
            lines.append(f"| {LABELS[m]} | {rtol:g} | {e['n']} | {fmt(e['ez'])} | {fmt(e['ep'])} | "
                         f"{fmt(1e3 * e['cpu'])} | {fmt(e['rhs'])} | {'' if e['settled'] else 'some'} |")
    lines.append("")

    # ---- 3. HB ----
    hb = read(os.path.join(work, "hb.csv"))
    if hb:
        lines += ["## 3. Harmonic balance", "",
                  f"First-harmonic HB (`solve_first_harmonic` + `harmonic_power_split`), a level curve of "
                  f"{hb[0]['points']} values of Y at Omega = 1, repeated for at least 0.3 s of CPU:", "",
                  "| model | CPU microseconds per point |", "|---|---|"]
        for r in hb:
            lines.append(f"| {r['model']} | {fmt(1e6 * fnum(r['cpu_seconds_per_point']))} |")
        lines.append("")
    mh = read(os.path.join(work, "multi_harmonic.csv"))
    if mh:
        lines += ["Multi-harmonic HB (`continue_in_frequency`: pseudo-arclength continuation over Omega in "
                  "[0.2, 3], Floquet stability at every point; `sweep_frequency`: the 200 sweep frequencies, "
                  "each started from the previous solution), library defaults otherwise; CPU time:", "",
                  "| " + " | ".join(mh[0].keys()) + " |",
                  "|" + "---|" * len(mh[0])]
        for r in mh:
            lines.append("| " + " | ".join(r.values()) + " |")
        lines.append("")
    else:
        lines += ["Multi-harmonic HB with continuation: not measured (not in the library at the time of this run).", ""]

    # ---- 4. identification ----
    ident = read(os.path.join(work, "identify.csv"))
    lines += ["## 4. Identification", ""]
    if ident:
        lines += ["`nlh-identify --no-plots` (model selection loop: fit, diagnose, add effects, refit) timed from "
                  "outside; `tool_seconds` and `simulations` are what the tool reports in report.json. The tool "
                  "does not split its time into fitting, simulation and diagnosis, so neither does this table.", "",
                  "| " + " | ".join(ident[0].keys()) + " |", "|" + "---|" * len(ident[0])]
        for r in ident:
            lines.append("| " + " | ".join(r.values()) + " |")
    else:
        lines.append("Not measured: `nlh-identify` did not exist at the time of this run.")
    lines.append("")

    # ---- 5. scaling ----
    sc = read(os.path.join(work, "scaling.csv"))
    th = {}
    if sc:
        th = {int(fnum(r["threads_or_zeta"])): r for r in sc if r["kind"] == "threads"}
        lines += ["## 5. Scaling", ""]
        if 1 in th and 2 in th:
            t1, t2 = fnum(th[1]["seconds"]), fnum(th[2]["seconds"])
            n = int(th[1]["points"])
            c1, c2 = fnum(th[1].get("process_cpu_s")), fnum(th[2].get("process_cpu_s"))
            lines += [f"Six-model Figure-2 sweep ({n} points, exact stick-slip, default tolerances) with "
                      "`nlh::app::parallel_map`; each configuration ran twice, alternating, and keeps its faster "
                      "run (wall time). Process CPU time separates parallel overhead (more CPU for the same work) "
                      "from cores taken by other jobs (same CPU, no wall-time gain):", "",
                      "| threads | wall s | points/s | speed-up | process CPU s |", "|---|---|---|---|---|",
                      f"| 1 | {fmt(t1)} | {fmt(n / t1)} | 1 | {fmt(c1)} |",
                      f"| 2 | {fmt(t2)} | {fmt(n / t2)} | {fmt(t1 / t2)} | {fmt(c2)} |", ""]
        zs = [r for r in sc if r["kind"] == "zeta"]
        if zs:
            lines += ["One steady state as the damping ratio falls (polynomial model, c1 = 2 zeta m wn lost, "
                      "c3 = 0.0263, Omega = 0.5, where the cubic term adds little damping; default tolerances), "
                      "with the shooting step (library default) and without it (`shooting_after = 0`), CPU time:", "",
                      "| zeta | CPU s, shooting | periods | CPU s, plain (shooting_after = 0) | periods | "
                      "plain / shooting | Z difference |", "|---|---|---|---|---|---|---|"]
            d = defaultdict(dict)
            for r in zs:
                d[fnum(r["threads_or_zeta"])][r["shooting_after"]] = r
            for zeta in sorted(d, reverse=True):
                s = next((r for k, r in d[zeta].items() if k != "0"), None)
                p = d[zeta].get("0")
                if not s or not p:
                    continue
                dz = abs(fnum(s["Z_m"]) - fnum(p["Z_m"])) / fnum(p["Z_m"])
                lines.append(f"| {zeta:g} | {fmt(fnum(s['seconds']))} | {s['periods']} | {fmt(fnum(p['seconds']))} | "
                             f"{p['periods']} | {fmt(fnum(p['seconds']) / fnum(s['seconds']))} | {fmt(dz)} |")
            lines.append("")

    # ---- 6. shards ----
    shard = os.path.join(work, "shard_check.txt")
    lines += ["## 6. `--shard K/N`", "", open(shard).read().strip() if os.path.exists(shard) else "Not checked.", ""]

    # ---- targets ----
    lines += ["## Targets", ""]
    pts = scipy_points
    def best_nlh(points):
        cands = [equal_accuracy(m, points) for m in ("nlharvest_tanh",)]  # the default: automatic choice
        cands = [c for c in cands if c]
        return min(cands, key=lambda c: c[1]["cpu"]) if cands else None

    eq_t = best_nlh(pts) if pts else None
    eq_e = equal_accuracy("nlharvest_exact", pts) if pts else None
    eq_l = equal_accuracy("scipy_LSODA", pts) if pts else None
    eq_o = equal_accuracy("odeint_dopri5", cpp_points) if cpp_points else None
    eq_to = best_nlh(cpp_points) if cpp_points else None
    if eq_t and eq_l:
        ratio = eq_l[1]["cpu"] / eq_t[1]["cpu"]
        lines.append(f"- Sweep >= 1000x faster than SciPy LSODA at equal accuracy: nlharvest (tanh, automatic integrator) is "
                     f"{fmt(ratio)}x faster: **{'met' if ratio >= 1000 else 'not met'}**.")
        if eq_e:
            best_exact = eq_e
            lines.append(f"  nlharvest's exact stick-slip mode (automatic integrator; a different, unregularised problem "
                         f"at the same accuracy target) is {fmt(eq_l[1]['cpu'] / best_exact[1]['cpu'])}x faster than "
                         "LSODA on tanh.")
    base = read(os.path.join(work, "baseline_lsoda_eps1e-3.csv"))
    if base and eq_e:
        settled = [r for r in base if r["settled"] == "1"]
        if settled:
            lsoda_ms = 1e3 * sum(fnum(r["cpu_seconds"]) for r in settled) / len(settled)
            exact_ms = 1e3 * eq_e[1]["cpu"]
            lines.append(f"- The issue's baseline, SciPy LSODA on tanh eps 1e-3 at rtol 1e-8 ({len(settled)} of {len(base)} "
                         f"points settled): {fmt(lsoda_ms)} ms/point, against {fmt(exact_ms)} ms/point for nlharvest's exact "
                         f"stick-slip at equal accuracy: {fmt(lsoda_ms / exact_ms)}x: "
                         f"**{'met' if lsoda_ms / exact_ms >= 1000 else 'not met'}** (>= 1000x).")
    if eq_to and eq_o:
        ratio = eq_o[1]["cpu"] / eq_to[1]["cpu"]
        lines.append(f"- Sweep faster than Boost.Odeint at equal accuracy: nlharvest (tanh, automatic integrator) takes "
                     f"{fmt(1 / ratio)}x Odeint's time: **{'met' if ratio > 1 else 'not met'}**.")
        # The peers compute no stability: the like-for-like figure leaves the Floquet multipliers out.
        eq_p = equal_accuracy("nlharvest_tanh_plain", cpp_points)
        if eq_p:
            lines.append(f"  Without the Floquet multipliers (what the peers compute) it takes "
                         f"{fmt(eq_p[1]['cpu'] / eq_o[1]['cpu'])}x Odeint's time.")
    if eq_t and eq_l:
        eq_p = equal_accuracy("nlharvest_tanh_plain", pts)
        if eq_p:
            lines.append(f"- Without the Floquet multipliers, nlharvest (tanh) is {fmt(eq_l[1]['cpu'] / eq_p[1]['cpu'])}x "
                         "faster than SciPy LSODA.")
    if hb:
        worst = max(fnum(r["cpu_seconds_per_point"]) for r in hb)
        lines.append(f"- First-harmonic HB ~1 microsecond per point: {fmt(1e6 * worst)} us worst over the models: "
                     f"**{'met' if worst <= 2e-6 else 'not met'}**.")
    if 1 in th and 2 in th:
        sp = fnum(th[1]["seconds"]) / fnum(th[2]["seconds"])
        c1, c2 = fnum(th[1].get("process_cpu_s")), fnum(th[2].get("process_cpu_s"))
        t1, t2 = fnum(th[1]["seconds"]), fnum(th[2]["seconds"])
        lines.append(f"- 2 threads >= 1.8x one thread: {fmt(sp)}x on wall time: **{'met' if sp >= 1.8 else 'not met'}**. "
                     f"The process got {fmt(c1 / t1, 2)} cores' worth of CPU with 1 thread and {fmt(c2 / t2, 2)} with 2 "
                     f"(CPU / wall; load average {' '.join(load)} on {nproc} cores), and the 2-thread run used "
                     f"{fmt(c2 / c1)}x the CPU of the 1-thread run: when the second thread gains no CPU the machine, "
                     "not the parallel map, limits the speed-up, and this target needs an idle machine to judge.")
    sim = read(os.path.join(work, "simulate.csv"))
    if sim:
        before = fnum(sim[0]["cpu_ms_per_simulation"])
        auto = [r for r in sim if r["choice"] == "automatic"]
        if auto:
            sp = before / fnum(auto[0]["cpu_ms_per_simulation"])
            lines.append(f"- One identification-sized simulation (`bench_simulate`: 25 s at 200 Hz, linear + Coulomb, "
                         f"rtol 1e-7) >= 5x faster than before ({sim[0]['choice']}): automatic ({auto[0]['integrator']}) "
                         f"is {fmt(sp)}x faster, error {fmt(fnum(auto[0]['max_error_over_z_rms']))} x rms(z) against "
                         f"{fmt(fnum(sim[0]['max_error_over_z_rms']))} before: **{'met' if sp >= 5 else 'not met'}**.")
    lines.append("")
    with open(os.path.join(results, "summary.md"), "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
