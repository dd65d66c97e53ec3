#!/usr/bin/env python3
"""Plots the scatter pass's time against the number of lights, culled and not, from the CSV that
tools/bench_lights.sh writes: log-log axes, one line each. Plain SVG (no plotting library is
installed on the CI machine). Usage: plot_lights.py CSV SVG DEVICE"""
import csv
import math
import sys


def main(src, dst, device):
    rows = [r for r in csv.DictReader(open(src))]
    n = [float(r["lights"]) for r in rows]
    series = [("culled (default)", "#c0392b", [float(r["culled_ms"]) for r in rows]),
              ("--no-cull", "#2c3e50", [float(r["unculled_ms"]) for r in rows])]
    floor = [float(r["floor_ms"]) for r in rows]
    W, H, L, R, T, B = 640, 400, 70, 20, 40, 60
    lo_x, hi_x = math.log10(min(n)) - 0.1, math.log10(max(n)) + 0.1
    ys = [v for _, _, s in series for v in s] + floor
    lo_y, hi_y = math.floor(math.log10(min(ys))), math.ceil(math.log10(max(ys)))
    X = lambda v: L + (math.log10(v) - lo_x) / (hi_x - lo_x) * (W - L - R)
    Y = lambda v: H - B - (math.log10(v) - lo_y) / (hi_y - lo_y) * (H - T - B)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<text x="{W / 2}" y="20" text-anchor="middle" font-size="14">Scatter pass, 1280×720, point street lights in 100 m fog</text>',
           f'<text x="{W / 2}" y="{H - 12}" text-anchor="middle">lights in the scene ({device}; tools/bench_lights.sh)</text>',
           f'<text x="16" y="{H / 2}" text-anchor="middle" transform="rotate(-90 16 {H / 2})">GPU time, ms (timestamp queries)</text>']
    for e in range(lo_y, hi_y + 1):
        y = Y(10 ** e)
        out.append(f'<line x1="{L}" x2="{W - R}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{L - 6}" y="{y + 4:.1f}" text-anchor="end">{10 ** e:g}</text>')
    for v in n:
        x = X(v)
        out.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{T}" y2="{H - B}" stroke="#eee"/>')
        out.append(f'<text x="{x:.1f}" y="{H - B + 16}" text-anchor="middle">{v:g}</text>')
    for k, (label, colour, s) in enumerate(series):
        pts = " ".join(f"{X(a):.1f},{Y(b):.1f}" for a, b in zip(n, s))
        out.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-width="2"/>')
        out += [f'<circle cx="{X(a):.1f}" cy="{Y(b):.1f}" r="3" fill="{colour}"/>' for a, b in zip(n, s)]
        out.append(f'<text x="{L + 12}" y="{T + 16 + 16 * k}" fill="{colour}">{label}</text>')
    # The floor pass on the host's clock (lavapipe's timestamps around it are unreliable).
    f = sorted(floor)[len(floor) // 2]
    if f > 10 ** lo_y:
        out.append(f'<line x1="{L}" x2="{W - R}" y1="{Y(f):.1f}" y2="{Y(f):.1f}" stroke="#7f8c8d" stroke-dasharray="4 3"/>')
        out.append(f'<text x="{W - R - 4}" y="{Y(f) - 4:.1f}" text-anchor="end" fill="#7f8c8d">floor pass {f:.0f} ms (host clock)</text>')
    out.append("</svg>\n")
    open(dst, "w").write("\n".join(out))
    print("wrote", dst)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
