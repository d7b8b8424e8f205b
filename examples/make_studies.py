#!/usr/bin/env python3
"""Write the paper's optimization studies (PHYSICS.md §11.7 runs 3-4) as job files.

Every study is examples/optimization_uncoupled.json with another spar layout (a built-in preset,
printed by `rotoropt presets NAME`) and/or the 3 % lag-damping margin. The coupled studies and
the margin studies start from the uncoupled optimum rounded to integers, as the paper does.

Usage: python3 examples/make_studies.py [path/to/rotoropt]   (default: target/release/rotoropt)
"""
import copy
import json
import subprocess
import sys

ROTOROPT = sys.argv[1] if len(sys.argv) > 1 else "target/release/rotoropt"
UNCOUPLED_OPTIMUM = {"theta1": -33.0, "theta2": 90.0, "theta3": 20.0}
# The 3 % margin (PHYSICS.md §11.4): the project default reads it as a decay rate σ ≤ −0.03;
# the alternative reading (the paper's exponent doubled, §8.3) is σ ≤ −0.015.
MARGIN = {"modes": ["1L"], "margin": {"reading": "decay_rate", "sigma_max": -0.03}}
MARGIN_DLOG = {"modes": ["1L"], "margin": {"reading": "doubled_logarithm", "margin": 0.03}}
COUPLED = ["flap-positive", "flap-negative", "lag-positive", "lag-negative"]

base = json.load(open("examples/optimization_uncoupled.json"))


def preset_spar(name):
    out = subprocess.run([ROTOROPT, "presets", name], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["spar"]


def write(name, doc):
    with open(f"examples/{name}.json", "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


for layup in COUPLED:
    doc = copy.deepcopy(base)
    doc["blade"]["spar"] = preset_spar(layup)
    doc["blade"]["spar"]["design_variables"] = dict(UNCOUPLED_OPTIMUM)
    write(f"optimization_{layup.replace('-', '_')}", doc)
    for suffix, m in [("margin", MARGIN), ("margin_dlog", MARGIN_DLOG)]:
        margin = copy.deepcopy(doc)
        margin["constraints"]["stability"] = m
        write(f"optimization_{layup.replace('-', '_')}_{suffix}", margin)

for suffix, m in [("margin", MARGIN), ("margin_dlog", MARGIN_DLOG)]:
    doc = copy.deepcopy(base)
    doc["blade"]["spar"]["design_variables"] = dict(UNCOUPLED_OPTIMUM)
    doc["constraints"]["stability"] = m
    write(f"optimization_uncoupled_{suffix}", doc)
