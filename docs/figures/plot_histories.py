#!/usr/bin/env python3
"""SVG plots of optimization histories (no plotting library needed).

Usage: python3 docs/figures/plot_histories.py RESULT_DIR
where RESULT_DIR holds `rotoropt run examples/optimization_NAME.json --out RESULT_DIR/NAME.json`
(and, for the hub-load bars, the start designs analysed as `RESULT_DIR/start_NAME.json`)
outputs. Writes docs/figures/convergence_feasible.svg (J/J_start per cycle, feasible-start
studies) and docs/figures/convergence_margin.svg (max g per cycle, 3 % margin studies, doubled-
logarithm reading).
"""
import json
import os
import sys

COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"]


def svg_plot(series, title, ylabel, path, y_ref=None):
    w, h, ml, mr, mt, mb = 640, 400, 70, 170, 40, 50
    xs = [x for _, pts in series for x, _ in pts]
    ys = [y for _, pts in series for _, y in pts] + ([y_ref] if y_ref is not None else [])
    x0, x1 = 0, max(xs) or 1
    y0, y1 = min(ys), max(ys)
    pad = 0.05 * (y1 - y0 or 1)
    y0, y1 = y0 - pad, y1 + pad
    sx = lambda x: ml + (w - ml - mr) * (x - x0) / (x1 - x0)
    sy = lambda y: mt + (h - mt - mb) * (1 - (y - y0) / (y1 - y0))
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{w/2 - mr/2}" y="22" text-anchor="middle" font-size="14">{title}</text>',
           f'<line x1="{ml}" y1="{h-mb}" x2="{w-mr}" y2="{h-mb}" stroke="black"/>',
           f'<line x1="{ml}" y1="{mt}" x2="{ml}" y2="{h-mb}" stroke="black"/>',
           f'<text x="{(ml + w - mr)/2}" y="{h-12}" text-anchor="middle">optimization cycle</text>',
           f'<text x="16" y="{(mt + h - mb)/2}" text-anchor="middle" transform="rotate(-90 16 {(mt + h - mb)/2})">{ylabel}</text>']
    for i in range(0, int(x1) + 1, max(1, int(x1) // 8 or 1)):
        out.append(f'<text x="{sx(i)}" y="{h-mb+16}" text-anchor="middle">{i}</text>')
    for k in range(6):
        y = y0 + (y1 - y0) * k / 5
        out.append(f'<text x="{ml-6}" y="{sy(y)+4}" text-anchor="end">{y:.3g}</text>')
        out.append(f'<line x1="{ml}" y1="{sy(y)}" x2="{w-mr}" y2="{sy(y)}" stroke="#ddd"/>')
    if y_ref is not None:
        out.append(f'<line x1="{ml}" y1="{sy(y_ref)}" x2="{w-mr}" y2="{sy(y_ref)}" stroke="black" stroke-dasharray="4 3"/>')
    for i, (name, pts) in enumerate(series):
        c = COLORS[i % len(COLORS)]
        d = " ".join(f"{sx(x):.1f},{sy(y):.1f}" for x, y in pts)
        out.append(f'<polyline points="{d}" fill="none" stroke="{c}" stroke-width="2"/>')
        for x, y in pts:
            out.append(f'<circle cx="{sx(x):.1f}" cy="{sy(y):.1f}" r="3" fill="{c}"/>')
        out.append(f'<text x="{w-mr+10}" y="{mt+18*i+10}" fill="{c}">{name}</text>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def history(d, name, key):
    r = json.load(open(os.path.join(d, name + ".json")))
    it = r["iterations"]
    j0 = it[0]["objective"]
    if key == "objective":
        return [(i["iteration"], i["objective"] / j0) for i in it]
    return [(i["iteration"], i["max_constraint"]) for i in it]


d = sys.argv[1]
here = os.path.dirname(os.path.abspath(__file__))
feasible = ["uncoupled", "flap_positive", "flap_negative", "lag_positive", "lag_negative"]
svg_plot([(n, history(d, n, "objective")) for n in feasible],
         "Feasible starts: J / J(start)", "J / J(start)",
         os.path.join(here, "convergence_feasible.svg"))
svg_plot([(n, history(d, n + "_margin_dlog", "max_constraint")) for n in feasible],
         "3 % margin (σ ≤ −0.015): worst constraint", "max g", 
         os.path.join(here, "convergence_margin.svg"), y_ref=0.0)


def svg_bars(groups, labels, title, path):
    """Grouped bars: groups = [(name, [(label, values...)])], one panel per group."""
    comps = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]
    panel_w, h, ml, mt, mb = 300, 300, 60, 50, 40
    w = ml + panel_w * len(groups) + 20
    vmax = max(v for _, series in groups for _, vals in series for v in vals)
    sy = lambda v: mt + (h - mt - mb) * (1 - v / vmax)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="11">',
           f'<rect width="{w}" height="{h}" fill="white"/>',
           f'<text x="{w/2}" y="18" text-anchor="middle" font-size="14">{title}</text>']
    for k in range(5):
        v = vmax * k / 4
        out.append(f'<text x="{ml-4}" y="{sy(v)+4}" text-anchor="end">{v*1e3:.2f}</text>')
        out.append(f'<line x1="{ml}" y1="{sy(v)}" x2="{w-20}" y2="{sy(v)}" stroke="#eee"/>')
    out.append(f'<text x="14" y="{h/2}" transform="rotate(-90 14 {h/2})" text-anchor="middle">4/rev amplitude ×10⁻³</text>')
    for gi, (name, series) in enumerate(groups):
        x0 = ml + gi * panel_w
        out.append(f'<text x="{x0 + panel_w/2}" y="{mt-14}" text-anchor="middle">{name}</text>')
        bw = (panel_w - 20) / (len(comps) * (len(series) + 0.5))
        for ci, c in enumerate(comps):
            for si, (lab, vals) in enumerate(series):
                x = x0 + 10 + (ci * (len(series) + 0.5) + si) * bw
                col = COLORS[si % len(COLORS)]
                out.append(f'<rect x="{x:.1f}" y="{sy(vals[ci]):.1f}" width="{bw*0.95:.1f}" height="{sy(0)-sy(vals[ci]):.1f}" fill="{col}"/>')
            xc = x0 + 10 + (ci * (len(series) + 0.5) + len(series) / 2) * bw
            out.append(f'<text x="{xc:.1f}" y="{h-mb+14}" text-anchor="middle">{c}</text>')
    for si, lab in enumerate(labels):
        out.append(f'<rect x="{ml + 10 + si*110}" y="{h-16}" width="10" height="10" fill="{COLORS[si]}"/>')
        out.append(f'<text x="{ml + 24 + si*110}" y="{h-7}">{lab}</text>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def hub(doc):
    h = doc["hub_loads_4p"]
    return [h[c] for c in ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]]


starts = [n for n in feasible if os.path.exists(os.path.join(d, "start_" + n + ".json"))]
if starts:
    groups = []
    for n in starts:
        s = json.load(open(os.path.join(d, "start_" + n + ".json")))
        o = json.load(open(os.path.join(d, n + ".json")))["optimum"]["analysis"]
        groups.append((n, [("start", hub(s)), ("optimum", hub(o))]))
    svg_bars(groups, ["start", "optimum"], "4/rev hub loads, start vs optimum (Figs 11–15 analogue)",
             os.path.join(here, "hub_loads_4p.svg"))
