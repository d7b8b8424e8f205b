#!/usr/bin/env python3
"""Peer optimizers for an rotoropt `optimization` job: scipy SLSQP and COBYLA.

Drives the project's own `analysis` job (through the release binary, `BINARY run FILE`) on
the same problem the `optimization` job solves (src/optimization.rs, `plan` and `analyse`),
the way a new user with scipy would, and prints a Markdown comparison table.  Used to judge
the project's own optimizer ("the optimizer must find what standard optimizers find on the
same model").

The problem, read from JOB.json (an `optimization` document):

  minimize  J(x) = result["objective"]                      x = the spar ply angles, degrees
  subject to, for each mode window [lo, hi] in constraints.frequencies (omega = per_rev of the
  first entry of result["frequencies"] with that `mode` name):
      g_lower = 1 - omega/lo <= 0,    g_upper = omega/hi - 1 <= 0
  and, for each mode in constraints.stability.modes (the Floquet mode of that name in
  result["stability"]["modes"] with the largest real part sigma; zeta its damping ratio),
  the reading of constraints.stability.margin (src/stability/constraint.rs):
      plain:              g = sigma / sigma_ref
      decay_rate:         g = 1 - sigma / sigma_max
      damping_ratio:      g = 1 - zeta / zeta_min
      doubled_logarithm:  g = 1 - sigma / (-margin/2)
  and lower <= x <= upper from design_variables.  The start is blade.spar.design_variables.
  Variables are ordered by name (as the job's BTreeMap orders them).

Each evaluation is one analysis document: the job minus `design_variables`, `constraints` and
`optimizer`, with kind = "analysis", blade.spar.design_variables = the trial design and, when a
gradient is needed, "sensitivities": true.  Exact gradients come from result["sensitivities"]
(per degree: objective, frequencies[mode][var], damping[mode][var] = d sigma,
damping_ratio[mode][var]) and are chain-ruled into the constraint gradients.  If the binary
reports its sensitivities as failed ({"error": ...}) the gradient falls back to central
differences of complete analyses (0.5 degree, as the project's fallback) and this is counted.
Evaluations are cached by design rounded to 1e-10, so SLSQP's separate fun/jac calls and
COBYLA's per-constraint calls run one analysis per design.  Note that unlike the project's
optimizer, the stability gradient is always the exact one (no "modeled constant" threshold).

Settings (scipy defaults otherwise):
  SLSQP   jac = exact sensitivities, bounds = design_variables, ftol = 1e-10,
          maxiter = --maxiter (default 100).  A failed analysis (non-zero exit) ends the run;
          it is counted and the last SLSQP iterate is reported.
  COBYLA  no gradients (analyses without sensitivities), bounds added as inequality
          constraints x - lower >= 0 and upper - x >= 0, rhobeg = 5 degrees, tol = 1e-6
          (final trust-region radius, degrees), maxiter = --cobyla-maxiter (function
          evaluations, default scipy's 1000).  A failed analysis returns J = 1e3 and g = +10
          (an infeasible, expensive point) and is counted.

At each optimum the KKT residual of the true problem is evaluated with exact gradients: active
set = constraints with g >= -1e-4 plus bounds within 1e-6 degrees (gradients -e_i / +e_i),
multipliers lambda >= 0 by scipy.optimize.nnls on grad J + sum lambda_i grad g_i = 0, residual
= 2-norm of the NNLS residual (also reported as "KKT rel" = residual/|J|, per degree).

Usage:
  peer_optimizers.py JOB.json [--starts "a,b,c;d,e,f"] [--random N --seed S]
                     [--methods slsqp,cobyla] [--maxiter 100] [--cobyla-maxiter 1000]
                     [--binary /tmp/rotoropt-bin] [--json OUT.json] [--project]
                     [--scale-objective] [--project-each-start [--project-method M]
                     [--keep-max-cycles]]
  peer_optimizers.py --tabulate A.json [B.json ...] [--peers slsqp/scaled,cobyla]
                     [--table OUT.md]

--scale-objective optimizes J/|J(start)| (J is ~1e-3 with gradients ~1e-5 per degree, so
SLSQP's absolute ftol and unit initial Hessian see a nearly flat objective); the KKT check is
always of the unscaled problem.  --project also runs the project's own optimizer on JOB.json (`BINARY run JOB.json`) and adds
its optimum, with the same KKT check, as a row "project".

--project-each-start runs the project's own optimizer from every start: a copy of JOB.json
with blade.spar.design_variables = the start (variables in name order), optimizer.method = M
when --project-method M is given, and optimizer.max_cycles deleted unless --keep-max-cycles
(the example files set 15, meant for the paper's method; SQP's default is 60 iterations), run
as `BINARY run FILE` (result JSON on stdout).  A row "project-<result method>" per start keeps
optimum.design, J = optimum.analysis.objective, max g (this script's constraint function on
the optimum analysis, no extra run), the result's status, optimum.kkt.relative_residual (the
project's, relative to its objective scale J(start)), analyses = sum of starts[*].evaluations,
the wall time, and this script's own KKT check (one more analysis).  The project folds
balanced ply angles (+theta/-theta pairs in every wall) to [0, 90]; J is exactly even in them,
so compare J, not designs.

--tabulate merges the --json files of earlier runs and prints, per (job, start), the project's
row beside the peers (--peers, labels as in the method column), with "project vs best peer" =
J_project / min(J_peers) - 1 and PASS when max g <= 1e-6 and that is <= +0.2 %, plus a
summary (passes, worst, median); --table writes it to a file too.  Needs only numpy and scipy.
"""

import argparse
import copy
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import minimize, nnls

ACTIVE_G = -1e-4
ACTIVE_BOUND = 1e-6
FAILED_J = 1e3
FAILED_G = 10.0
FD_STEP = 0.5


class AnalysisFailed(Exception):
    pass


class Problem:
    """The optimization job's problem, evaluated by the project's analysis job."""

    def __init__(self, job, binary, workdir):
        self.binary = binary
        self.workdir = workdir
        self.names = sorted(job["design_variables"])
        dv = job["design_variables"]
        self.lower = np.array([float(dv[n].get("lower", -90.0)) for n in self.names])
        self.upper = np.array([float(dv[n].get("upper", 90.0)) for n in self.names])
        start = job["blade"]["spar"]["design_variables"]
        self.x0 = np.array([float(start[n]) for n in self.names])
        cons = job.get("constraints")
        if cons is None:  # the job's defaults (src/optimization.rs, ConstraintSpec::default)
            cons = {"frequencies": {"1L": [0.6, 0.8], "1F": [1.08, 1.18], "1T": [2.5, 6.5]},
                    "stability": {"modes": ["1L"], "margin": {"reading": "plain", "sigma_ref": 0.01}}}
        self.windows = sorted(cons.get("frequencies",
                                       {"1L": [0.6, 0.8], "1F": [1.08, 1.18], "1T": [2.5, 6.5]}).items())
        self.stability = cons.get("stability")
        if self.stability is not None:
            self.stability = {"modes": self.stability.get("modes", ["1L"]),
                              "margin": self.stability.get("margin",
                                                           {"reading": "plain", "sigma_ref": 0.01})}
        self.gnames = []
        for mode, _ in self.windows:
            self.gnames += [f"{mode}_lower", f"{mode}_upper"]
        if self.stability:
            self.gnames += [f"{m}_damping" for m in self.stability["modes"]]
        base = copy.deepcopy(job)
        for k in ("design_variables", "constraints", "optimizer"):
            base.pop(k, None)
        base["kind"] = "analysis"
        self.base = base
        self.cache = {}
        self.reset_counters()

    def reset_counters(self):
        self.n_analyses = 0
        self.n_sens = 0
        self.n_failed = 0
        self.n_fd = 0
        self.failures = []
        self.history = []  # (x, J, max g) of every analysis run, in order

    def _run(self, x, sens):
        doc = copy.deepcopy(self.base)
        doc["blade"]["spar"]["design_variables"] = {n: float(v) for n, v in zip(self.names, x)}
        if sens:
            doc["sensitivities"] = True
        fd, path = tempfile.mkstemp(suffix=".json", dir=self.workdir)
        with os.fdopen(fd, "w") as f:
            json.dump(doc, f)
        self.n_analyses += 1
        self.n_sens += bool(sens)
        try:
            p = subprocess.run([self.binary, "run", path], capture_output=True, text=True)
        finally:
            os.unlink(path)
        if p.returncode != 0:
            self.n_failed += 1
            msg = (p.stdout.strip() or p.stderr.strip())[-400:]
            self.failures.append({"design": list(map(float, x)), "exit": p.returncode, "output": msg})
            return None
        return json.loads(p.stdout)

    def _values(self, r):
        J = float(r["objective"])
        freq = {}
        for f in r["frequencies"]:
            freq.setdefault(f["mode"], float(f["per_rev"]))
        g = []
        for mode, (lo, hi) in self.windows:
            w = freq[mode]
            g += [1.0 - w / lo, w / hi - 1.0]
        if self.stability:
            m = self.stability["margin"]
            for mode in self.stability["modes"]:
                cands = [fm for fm in r["stability"]["modes"] if fm["mode"] == mode]
                if not cands:
                    raise AnalysisFailed(f"Floquet mode {mode} not identified")
                fm = max(cands, key=lambda c: c["real_part"])
                g.append(self._margin(m, fm["real_part"], fm["damping_ratio"])[0])
        return J, np.array(g)

    @staticmethod
    def _margin(m, sigma, zeta):
        """(g, slope, uses_zeta): g = c0 + slope * (sigma or zeta)."""
        rd = m["reading"]
        if rd == "plain":
            return sigma / m["sigma_ref"], 1.0 / m["sigma_ref"], False
        if rd == "decay_rate":
            return 1.0 - sigma / m["sigma_max"], -1.0 / m["sigma_max"], False
        if rd == "damping_ratio":
            return 1.0 - zeta / m["zeta_min"], -1.0 / m["zeta_min"], True
        if rd == "doubled_logarithm":
            sl = -0.5 * m["margin"]
            return 1.0 - sigma / sl, -1.0 / sl, False
        raise ValueError(f"unknown margin reading {rd}")

    def _gradients(self, r):
        s = r.get("sensitivities")
        if not isinstance(s, dict) or "error" in s:
            return None
        v = lambda d: np.array([float(d[n]) for n in self.names])
        dJ = v(s["objective"])
        dg = []
        for mode, (lo, hi) in self.windows:
            dw = v(s["frequencies"][mode])
            dg += [-dw / lo, dw / hi]
        if self.stability:
            m = self.stability["margin"]
            for mode in self.stability["modes"]:
                _, slope, uses_zeta = self._margin(m, 0.0, 0.0)
                d = s["damping_ratio" if uses_zeta else "damping"][mode]
                dg.append(slope * v(d))
        return dJ, np.array(dg)

    def evaluate(self, x, grad=False):
        """dict(ok, J, g, dJ, dg) at x; cached by design rounded to 1e-10."""
        x = np.asarray(x, dtype=float)
        key = tuple(np.round(x, 10))
        e = self.cache.get(key)
        if e is not None and (not grad or not e["ok"] or e["dJ"] is not None):
            return e
        r = self._run(x, grad)
        if r is None:
            e = {"ok": False, "J": FAILED_J, "g": np.full(len(self.gnames), FAILED_G),
                 "dJ": None, "dg": None}
        else:
            J, g = self._values(r)
            e = {"ok": True, "J": J, "g": g, "dJ": None, "dg": None}
            if grad:
                gr = self._gradients(r)
                if gr is None:
                    gr = self._central_differences(x)
                e["dJ"], e["dg"] = gr
        self.history.append((x.tolist(), e["J"], float(np.max(e["g"]))))
        self.cache[key] = e
        return e

    def _central_differences(self, x):
        self.n_fd += 1
        n = len(x)
        dJ = np.zeros(n)
        dg = np.zeros((len(self.gnames), n))
        for i in range(n):
            xp, xm = x.copy(), x.copy()
            xp[i] += FD_STEP
            xm[i] -= FD_STEP
            p, q = self.evaluate(xp), self.evaluate(xm)
            if not (p["ok"] and q["ok"]):
                raise AnalysisFailed("central-difference analysis failed")
            dJ[i] = (p["J"] - q["J"]) / (2 * FD_STEP)
            dg[:, i] = (p["g"] - q["g"]) / (2 * FD_STEP)
        return dJ, dg

    def kkt(self, x):
        e = self.evaluate(x, grad=True)
        if not e["ok"]:
            return {"residual": None, "relative": None, "active": [], "multipliers": []}
        cols, names = [], []
        for i, gi in enumerate(e["g"]):
            if gi >= ACTIVE_G:
                cols.append(e["dg"][i])
                names.append(self.gnames[i])
        for i, n in enumerate(self.names):
            unit = np.zeros(len(self.names))
            unit[i] = 1.0
            if x[i] - self.lower[i] <= ACTIVE_BOUND:
                cols.append(-unit)
                names.append(f"{n}>=lower")
            if self.upper[i] - x[i] <= ACTIVE_BOUND:
                cols.append(unit)
                names.append(f"{n}<=upper")
        dJ = e["dJ"]
        if cols:
            lam, res = nnls(np.array(cols).T, -dJ)
        else:
            lam, res = np.zeros(0), float(np.linalg.norm(dJ))
        # Relative: per degree, as a fraction of |J| (|grad J| itself vanishes at symmetric
        # stationary points such as all-0 or all-90 degree plies).
        return {"residual": float(res), "relative": float(res / max(abs(e["J"]), 1e-300)),
                "grad_J_norm": float(np.linalg.norm(dJ)),
                "grad_J": dJ.tolist(), "active": names, "multipliers": lam.tolist(),
                "g": dict(zip(self.gnames, e["g"].tolist()))}


def run_slsqp(prob, x0, maxiter, scale=1.0):
    state = {"last": np.array(x0, float)}

    def need(x, grad):
        e = prob.evaluate(np.clip(x, prob.lower, prob.upper), grad)
        if not e["ok"]:
            raise AnalysisFailed(f"analysis failed at {list(map(float, x))}")
        return e

    cons = [{"type": "ineq", "fun": lambda x: -need(x, True)["g"],
             "jac": lambda x: -need(x, True)["dg"]}]
    try:
        res = minimize(lambda x: need(x, True)["J"] / scale, x0,
                       jac=lambda x: need(x, True)["dJ"] / scale,
                       method="SLSQP", bounds=list(zip(prob.lower, prob.upper)), constraints=cons,
                       callback=lambda xk: state.__setitem__("last", np.array(xk)),
                       options={"ftol": 1e-10, "maxiter": maxiter})
        return np.clip(res.x, prob.lower, prob.upper), bool(res.success), str(res.message), int(res.nit)
    except AnalysisFailed as err:
        return state["last"], False, f"stopped: {err}", None


def run_cobyla(prob, x0, maxfev, scale=1.0):
    f = lambda x: prob.evaluate(x)["J"] / scale
    cons = [{"type": "ineq", "fun": lambda x: -prob.evaluate(x)["g"]},
            {"type": "ineq", "fun": lambda x: x - prob.lower},
            {"type": "ineq", "fun": lambda x: prob.upper - x}]
    res = minimize(f, x0, method="COBYLA", constraints=cons, tol=1e-6,
                   options={"rhobeg": 5.0, "maxiter": maxfev})
    return np.array(res.x), bool(res.success), str(res.message), int(getattr(res, "nfev", 0) or 0)


def run_project(prob, job_path, binary):
    t = time.time()
    p = subprocess.run([binary, "run", job_path], capture_output=True, text=True)
    wall = time.time() - t
    if p.returncode != 0:
        return None, wall, f"exit {p.returncode}: {(p.stdout or p.stderr)[-300:]}", None
    r = json.loads(p.stdout)
    x = np.array([float(r["optimum"]["design"][n]) for n in prob.names])
    # `evaluations` in a record is cumulative (true-problem evaluations so far).
    n_eval = max((int(it.get("evaluations") or 0) for it in r["iterations"]), default=0)
    return x, wall, f"{r['status']}: {r.get('message', '')}", {"cycles": len(r["iterations"]),
                                                              "evaluations": n_eval,
                                                              "objective": r["optimum"]["analysis"]["objective"]}


def run_project_from(prob, job, x0, binary, method, keep_max_cycles, workdir):
    """The project's optimizer from the start x0 (see --project-each-start)."""
    doc = copy.deepcopy(job)
    doc["blade"]["spar"]["design_variables"] = {n: float(v) for n, v in zip(prob.names, x0)}
    opt = doc.setdefault("optimizer", {})
    if method:
        opt["method"] = method
    if not keep_max_cycles:
        opt.pop("max_cycles", None)
    fd, path = tempfile.mkstemp(suffix=".json", dir=workdir)
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f)
    t = time.time()
    try:
        p = subprocess.run([binary, "run", path], capture_output=True, text=True)
    finally:
        os.unlink(path)
    wall = time.time() - t
    row = {"method": "project-" + (method or "default"), "start": list(map(float, x0)),
           "wall_s": wall, "success": False, "optimizer": opt}
    if p.returncode != 0:
        row["message"] = f"exit {p.returncode}: {(p.stdout.strip() or p.stderr.strip())[-400:]}"
        return row
    r = json.loads(p.stdout)
    row["method"] = "project-" + str(r.get("method") or method or "default")
    o = r["optimum"]
    x = np.array([float(o["design"][n]) for n in prob.names])
    J, g = prob._values(o["analysis"])
    row.update(success=True, status=r.get("status"), message=f"{r.get('status')}: {r.get('message', '')}",
               optimum=dict(zip(prob.names, x.tolist())), J=float(o["analysis"]["objective"]),
               J_recomputed=J, max_g=float(np.max(g)), g=dict(zip(prob.gnames, g.tolist())),
               project_kkt=o.get("kkt"),
               kkt_rel_project=(o.get("kkt") or {}).get("relative_residual"),
               analyses=sum(int(st.get("evaluations") or 0) for st in r.get("starts", [])),
               iterations=sum(int(st.get("iterations") or 0) for st in r.get("starts", [])),
               symmetric_variables=r.get("symmetric_variables"),
               starts_summary=[{k: st.get(k) for k in ("initial_design", "design", "objective",
                                                       "max_constraint", "termination", "message",
                                                       "evaluations", "iterations")}
                               for st in r.get("starts", [])])
    prob.reset_counters()
    row["kkt"] = prob.kkt(x)
    return row


def _sig(v, n=6):
    return "-" if v is None else f"{v:.{n}g}"


def _e(v):
    return "-" if v is None else f"{v:.1e}"


def tabulate(files, peers, out=None):
    """Comparison table of --project-each-start rows against the peers, per (job, start)."""
    groups = {}  # (job, start key) -> {method: row}
    order = []
    for fn in files:
        with open(fn) as f:
            d = json.load(f)
        study = os.path.splitext(os.path.basename(d["job"]))[0].replace("optimization_", "")
        for r in d["results"]:
            key = (study, tuple(round(v, 6) for v in r["start"]))
            if key not in groups:
                groups[key] = {}
                order.append(key)
            groups[key].setdefault(r["method"], r)
    projects = sorted({m for g in groups.values() for m in g if m.startswith("project-")},
                      key=lambda m: (m != "project-sqp", m))
    cols = projects + peers
    lines = []
    head = ["study", "start"]
    for m in cols:
        head += [f"{m} J", "max g", "KKT rel", "an.", "s"] + (["status"] if m.startswith("project-") else [])
    hdr2 = []
    for m in projects:
        hdr2 += [f"{m} vs best peer", "pass"]
    lines.append("| " + " | ".join(head + hdr2) + " |")
    lines.append("|" + "---|" * (len(head) + len(hdr2)))
    stats = {m: [] for m in projects}  # (key, rel % or None, feasible, pass)
    for key in order:
        g = groups[key]
        if not any(m in g for m in projects):
            continue
        cells = [key[0], fmt(key[1]).replace(".000", "")]
        for m in cols:
            r = g.get(m)
            if r is None:
                cells += ["-"] * (6 if m.startswith("project-") else 5)
                continue
            if "J" not in r:
                cells += [f"failed: {r.get('message', '')[:40]}"] + ["-"] * (5 if m.startswith("project-") else 4)
                continue
            kr = r.get("kkt_rel_project") if m.startswith("project-") else (r.get("kkt") or {}).get("relative")
            cells += [_sig(r["J"]), f"{r['max_g']:.1e}", _e(kr), str(r.get("analyses", "-")),
                      f"{r['wall_s']:.1f}"]
            if m.startswith("project-"):
                cells.append(str(r.get("status", "-")))
        best = [g[m]["J"] for m in peers if m in g and "J" in g[m] and g[m]["max_g"] <= 1e-6]
        for m in projects:
            r = g.get(m)
            if not best:
                cells += ["no feasible peer", "-"]
                continue
            if r is None or "J" not in r:
                cells += ["-", "FAIL"]
                stats[m].append((key, None, False, False))
                continue
            rel = (r["J"] / min(best) - 1.0) * 100.0
            feas = r["max_g"] <= 1e-6
            ok = feas and rel <= 0.2
            cells += [f"{rel:+.3f} %", "PASS" if ok else ("FAIL (infeasible)" if not feas else "FAIL")]
            stats[m].append((key, rel, feas, ok))
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Best peer = the lower J of the feasible (max g <= 1e-6) rows of " + ", ".join(peers)
                 + ". KKT rel: project's optimum.kkt.relative_residual (inf-norm residual / J(start), "
                 "active set g >= -1e-3); peers': this script's NNLS 2-norm residual / |J(opt)|, per "
                 "degree, active set g >= -1e-4. an. = analyses (project: sum of starts[*].evaluations).")
    for m in projects:
        st = stats[m]
        if not st:
            continue
        n_pass = sum(1 for s_ in st if s_[3])
        infeas = [s_ for s_ in st if s_[1] is None or not s_[2]]
        feas = [s_ for s_ in st if s_[1] is not None and s_[2]]
        rels = [s_[1] for s_ in st if s_[1] is not None]
        med = float(np.median(rels)) if rels else float("nan")
        line = f"Summary {m}: {n_pass}/{len(st)} starts pass"
        if feas:
            w = max(feas, key=lambda s_: s_[1])
            line += f"; worst feasible {w[1]:+.3f} % ({w[0][0]} from {fmt(w[0][1])})"
        if infeas:
            line += f"; {len(infeas)} infeasible or failed (" + "; ".join(
                f"{s_[0][0]} from {fmt(s_[0][1])}" for s_ in infeas) + ")"
        line += f"; median {med:+.3f} % over {len(rels)} starts with a result."
        lines.append(line)
    text = "\n".join(lines) + "\n"
    print(text)
    if out:
        with open(out, "w") as f:
            f.write(text)


def fmt(x):
    return "(" + ", ".join(f"{v:.3f}" for v in x) + ")"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("job", nargs="?")
    ap.add_argument("--starts", help='semicolon-separated designs, e.g. "15,30,15;12,22,7"')
    ap.add_argument("--random", type=int, default=0, help="number of uniform random starts in the box")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--methods", default="slsqp,cobyla")
    ap.add_argument("--maxiter", type=int, default=100, help="SLSQP iterations")
    ap.add_argument("--cobyla-maxiter", type=int, default=1000, help="COBYLA function evaluations")
    ap.add_argument("--binary", default="/tmp/rotoropt-bin")
    ap.add_argument("--json", help="write all results here")
    ap.add_argument("--project", action="store_true", help="also run the project's optimizer")
    ap.add_argument("--scale-objective", action="store_true",
                    help="optimize J/|J(start)| instead of J (not a scipy default; off by default)")
    ap.add_argument("--project-each-start", action="store_true",
                    help="run the project's optimizer from every start as well")
    ap.add_argument("--project-method", help="optimizer.method for --project-each-start")
    ap.add_argument("--keep-max-cycles", action="store_true",
                    help="keep the job's optimizer.max_cycles for --project-each-start")
    ap.add_argument("--tabulate", nargs="+", metavar="JSON",
                    help="print the project-vs-peers table of earlier --json files and exit")
    ap.add_argument("--peers", default="slsqp/scaled,cobyla", help="peer rows for --tabulate")
    ap.add_argument("--table", help="--tabulate: also write the table here")
    a = ap.parse_args()
    if a.tabulate:
        tabulate(a.tabulate, [m.strip() for m in a.peers.split(",") if m.strip()], a.table)
        return
    if not a.job:
        ap.error("JOB.json is required")

    with open(a.job) as f:
        job = json.load(f)
    workdir = tempfile.mkdtemp(prefix="peer-opt-")
    prob = Problem(job, a.binary, workdir)
    starts = []
    if a.starts:
        for s in a.starts.split(";"):
            v = [float(t) for t in s.split(",")]
            if len(v) != len(prob.names):
                ap.error(f"start {s!r} needs {len(prob.names)} values ({', '.join(prob.names)})")
            starts.append(np.array(v))
    if a.random:
        rng = np.random.default_rng(a.seed)
        starts += [rng.uniform(prob.lower, prob.upper) for _ in range(a.random)]
    if not starts:
        starts = [prob.x0]

    rows = []
    if a.project:
        prob.reset_counters()
        x, wall, msg, info = run_project(prob, a.job, a.binary)
        row = {"method": "project", "start": prob.x0.tolist(), "message": msg, "wall_s": wall,
               "success": x is not None, "project": info}
        if x is not None:
            e = prob.evaluate(x)
            row.update(optimum=dict(zip(prob.names, x.tolist())), J=e["J"],
                       max_g=float(np.max(e["g"])), kkt=prob.kkt(x),
                       analyses=info["evaluations"] or None)
        rows.append(row)
        print(f"project: {msg}", file=sys.stderr)

    if a.project_each_start:
        for x0 in starts:
            row = run_project_from(prob, job, x0, a.binary, a.project_method, a.keep_max_cycles,
                                   workdir)
            rows.append(row)
            print(f"{row['method']} from {fmt(x0)}: {row['message']} (J={row.get('J')}, "
                  f"max g={row.get('max_g')}, analyses={row.get('analyses')}, "
                  f"{row['wall_s']:.1f} s)", file=sys.stderr)

    for method in [m.strip().lower() for m in a.methods.split(",") if m.strip()]:
        for x0 in starts:
            prob.reset_counters()
            t = time.time()
            scale = 1.0
            if a.scale_objective:
                e0 = prob.evaluate(x0, grad=(method == "slsqp"))
                scale = abs(e0["J"]) if e0["ok"] and e0["J"] != 0 else 1.0
            if method == "slsqp":
                x, ok, msg, nit = run_slsqp(prob, x0, a.maxiter, scale)
            elif method == "cobyla":
                x, ok, msg, nit = run_cobyla(prob, x0, a.cobyla_maxiter, scale)
            else:
                ap.error(f"unknown method {method}")
            wall = time.time() - t
            counts = {"analyses": prob.n_analyses, "with_sensitivities": prob.n_sens,
                      "failed": prob.n_failed, "fd_fallbacks": prob.n_fd}
            failures, history = prob.failures, prob.history
            e = prob.evaluate(x)
            label = method + ("/scaled" if a.scale_objective else "")
            row = {"method": label, "objective_scale": scale, "start": list(map(float, x0)),
                   "optimum": dict(zip(prob.names, map(float, x))), "J": e["J"],
                   "max_g": float(np.max(e["g"])), "analyses": counts["analyses"], "counts": counts,
                   "iterations": nit, "wall_s": wall, "success": ok, "message": msg,
                   "failures": failures, "history": history}
            row["kkt"] = prob.kkt(x)
            rows.append(row)
            print(f"{method} from {fmt(x0)}: {msg} ({counts})", file=sys.stderr)

    print(f"Job: {a.job}  variables: {', '.join(prob.names)}  constraints: {', '.join(prob.gnames)}")
    print()
    print("| method | start | optimum | J | max g | KKT residual | KKT rel (/deg) | analyses | wall s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        opt = fmt(r["optimum"].values()) if "optimum" in r else "-"
        k = r.get("kkt") or {}
        kr = f"{k['residual']:.2e}" if k.get("residual") is not None else "-"
        kl = f"{k['relative']:.2e}" if k.get("relative") is not None else "-"
        J = f"{r['J']:.7e}" if "J" in r else "-"
        mg = f"{r['max_g']:.2e}" if "max_g" in r else "-"
        an = r.get("analyses")
        an = "-" if an is None else str(an)
        fails = r.get("counts", {}).get("failed", 0)
        if fails:
            an += f" ({fails} failed)"
        print(f"| {r['method']} | {fmt(r['start'])} | {opt} | {J} | {mg} | {kr} | {kl} | {an} | {r['wall_s']:.1f} |")
    print()
    for r in rows:
        k = r.get("kkt") or {}
        print(f"- {r['method']} from {fmt(r['start'])}: success={r['success']}; {r['message']}; "
              f"active={k.get('active')} lambda={[round(v, 6) for v in k.get('multipliers', [])]}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"job": a.job, "variables": prob.names, "constraints": prob.gnames,
                       "results": rows}, f, indent=1)
    try:
        os.rmdir(workdir)
    except OSError:
        pass


if __name__ == "__main__":
    main()
