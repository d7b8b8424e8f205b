#!/usr/bin/env python3
"""The paper's Figs 5-10 as theta1 sweeps of baseline B and A1-D1 (docs/forward_flight.md).

Each layup's spar (a built-in preset) replaces the baseline-A spar of
examples/analysis_paper.json; a `sweep` job of `analysis` over theta1 is run for each, and every
4/rev hub load and the 1L decay rate are printed divided by their baseline-B value at theta1 = 0,
as the paper plots them (a sigma ratio above 1 is more damping).

Usage: python3 examples/theta1_trends.py [rotoropt] [structure]
  rotoropt   path to the binary (default target/release/rotoropt)
  structure  settings.structure: linear (default) or moderate_deflection
"""
import copy
import json
import subprocess
import sys
import tempfile

ROTOROPT = sys.argv[1] if len(sys.argv) > 1 else "target/release/rotoropt"
STRUCTURE = sys.argv[2] if len(sys.argv) > 2 else "linear"
LAYUPS = ["baseline-b", "a1", "b1", "c1", "d1"]
THETA1 = [0, 10, 20, 30, 45]
LOADS = ["Fz", "Fx", "Fy", "Mx", "My", "Mz"]

base = json.load(open("examples/analysis_paper.json"))


def preset_spar(name):
    out = subprocess.run([ROTOROPT, "presets", name], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["spar"]


def sweep(layup):
    doc = copy.deepcopy(base)
    doc["kind"] = "sweep"
    doc["of"] = "analysis"
    doc["blade"]["spar"] = preset_spar(layup)
    doc.setdefault("settings", {})["structure"] = STRUCTURE
    doc["sweep"] = {"variable": "theta1", "values": THETA1}
    with tempfile.NamedTemporaryFile("w", suffix=".json") as job, tempfile.NamedTemporaryFile(
        "r", suffix=".json"
    ) as out:
        json.dump(doc, job)
        job.flush()
        subprocess.run([ROTOROPT, "run", job.name, "--out", out.name], check=True,
                       capture_output=True)
        return json.load(open(out.name))["points"]


def sigma_1l(result):
    modes = [m for m in result["stability"]["modes"] if m["mode"] == "1L"]
    return modes[0]["real_part"]


rows = {layup: sweep(layup) for layup in LAYUPS}
ref = rows["baseline-b"][0]["result"]
print(f"structure: {STRUCTURE}")
print("| layup | θ1 | " + " | ".join(f"{k}4" for k in LOADS) + " | σ_1L | J |")
print("|---" * (len(LOADS) + 4) + "|")
for layup, points in rows.items():
    for pt in points:
        r = pt["result"]
        loads = [r["hub_loads_4p"][k] / ref["hub_loads_4p"][k] for k in LOADS]
        sig = sigma_1l(r) / sigma_1l(ref)
        j = r["objective"] / ref["objective"]
        print(f"| {layup} | {pt['value']:g} | " + " | ".join(f"{v:.2f}" for v in loads)
              + f" | {sig:.2f} | {j:.2f} |")
print(f"reference (baseline B, θ1 = 0): J = {ref['objective']:.4e}, "
      + ", ".join(f"{k}4 = {ref['hub_loads_4p'][k]:.3e}" for k in LOADS)
      + f", σ_1L = {sigma_1l(ref):.5f}")
