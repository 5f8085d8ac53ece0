#!/usr/bin/python3
"""Quality results: SAE versus texture size for the three metrics on the bundled models.

Runs `sigparam bake` for every model, metric and size, reads report.json, and writes
and prints the Markdown tables of docs/RESULTS.md; writes docs/results.png (log-log plot) and the raw numbers (--json).

  scripts/results.py [--cli build/sigparam] [--models lion-head,mushroom] [--sizes 64,128,256,512]
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
METRICS = ["linear", "constant", "stretch"]


def bake(cli, model, metric, size, out, extra):
    data = os.path.join(ROOT, "tests", "data")
    cmd = [cli, "bake", os.path.join(data, model + "-low.glb"), "--signal",
           os.path.join(data, model + "-high.glb"), "--metric", metric, "--size", str(size),
           "--bits", "16", "-q", "-o", out] + extra
    subprocess.run(cmd, check=True)
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


def area_to_reach(sizes, sae, target):
    """Texture area (texels) at which the log-log SAE curve reaches `target` (interpolated)."""
    pts = list(zip([s * s for s in sizes], sae))
    for (a0, e0), (a1, e1) in zip(pts, pts[1:]):
        if (e0 - target) * (e1 - target) <= 0 and e0 != e1:
            t = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(a0) + t * (math.log(a1) - math.log(a0)))
    # Extrapolate from the last two points.
    (a0, e0), (a1, e1) = pts[-2], pts[-1]
    slope = (math.log(e1) - math.log(e0)) / (math.log(a1) - math.log(a0))
    return math.exp(math.log(a1) + (math.log(target) - math.log(e1)) / slope)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "sigparam"))
    ap.add_argument("--models", default="lion-head,mushroom")
    ap.add_argument("--sizes", default="64,128,256,512")
    ap.add_argument("--plot", default=os.path.join(ROOT, "docs", "results.png"))
    ap.add_argument("--json", default=os.path.join(ROOT, "docs", "results.json"))
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    models = args.models.split(",")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for model in models:
            results[model] = {}
            for metric in METRICS:
                rows = []
                for size in sizes:
                    out = os.path.join(tmp, f"{model}-{metric}-{size}")
                    r = bake(args.cli, model, metric, size, out, [])
                    rows.append({"size": size, "sae": r["sae"]["measured"], "predicted": r["sae"]["predicted"],
                                 "charts": r["charts"], "utilization": r["utilization"],
                                 "flipped": r["flipped_triangles"], "overlap": r["overlapping_texels"],
                                 "seconds": r["seconds"]["total"]})
                    print(f"{model} {metric} {size}: SAE {rows[-1]['sae']:.6g} "
                          f"(predicted {rows[-1]['predicted']:.6g}), util {rows[-1]['utilization']:.3f}",
                          file=sys.stderr)
                results[model][metric] = rows
    with open(args.json, "w") as f:
        json.dump(results, f, indent=1)

    fig, axes = plt.subplots(1, len(models), figsize=(5.5 * len(models), 4.5), squeeze=False)
    lines = []
    for ax, model in zip(axes[0], models):
        for metric, style in zip(METRICS, ["o-", "s--", "^:"]):
            rows = results[model][metric]
            ax.loglog([r["size"] for r in rows], [r["sae"] for r in rows], style, label=metric, base=2)
        ax.set_title(model)
        ax.set_xlabel("texture size N (N×N texels)")
        ax.set_ylabel("measured RMS SAE (normal units)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        # Table.
        lines.append(f"### {model}\n")
        lines.append("| size | " + " | ".join(f"{m} SAE" for m in METRICS) + " | linear lowest |")
        lines.append("|---:|" + "---:|" * len(METRICS) + ":---:|")
        for i, size in enumerate(sizes):
            vals = [results[model][m][i]["sae"] for m in METRICS]
            lines.append(f"| {size} | " + " | ".join(f"{v:.5g}" for v in vals) +
                         f" | {'yes' if vals[0] == min(vals) else 'NO'} |")
        lin = [r["sae"] for r in results[model]["linear"]]
        for base in ["stretch", "constant"]:
            target = results[model][base][-1]["sae"]
            a = area_to_reach(sizes, lin, target)
            lines.append(f"\nTexture area the linear metric needs to reach the {base} metric's SAE at "
                         f"{sizes[-1]} ({target:.5g}): {a:,.0f} texels = {a / sizes[-1] ** 2:.3f} of "
                         f"{sizes[-1]}².")
        util = results[model]["linear"][-1]
        lines.append(f"\nCharts: {util['charts']}; utilization at {sizes[-1]}: {util['utilization']:.3f}; "
                     f"flipped triangles and overlapping texels in every output: "
                     f"{sum(r['flipped'] + r['overlap'] for m in METRICS for r in results[model][m])}.\n")
    fig.tight_layout()
    fig.savefig(args.plot, dpi=110)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
