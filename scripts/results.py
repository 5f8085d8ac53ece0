#!/usr/bin/python3
"""Quality results: SAE versus texture size for the three metrics on the bundled models.

Runs `sigparam bake` for every model, metric and size, reads report.json, and writes
and prints the Markdown tables of docs/RESULTS.md; writes docs/results.png (log-log plot) and the raw numbers (--json).

  scripts/results.py [--cli build/sigparam] [--models lion-head,mushroom] [--sizes 64,128,256,512] [--jobs 2] [--seed 1]

With --compare-texels it instead bakes the linear metric with point and with least-squares texels
(--texels point|lsq) on every bundled model at 64-512, and prints the table of docs/RESULTS.md
"Least-squares texels" (measured SAE of each, their ratio, the utilization); plot docs/texels.png.

With --compare-charts it instead bakes the linear metric with fixed and with budget-aware chart
counts (--chart-count fixed|budget), point and least-squares texels, on every bundled model at
64-512, and prints the table of docs/RESULTS.md "A chart count that fits the budget"; plot
docs/chart-budget.png.

With --stretch-fractions L1,L2,... it instead bakes the two signal metrics at every λ of the list (on
lion-head and mushroom at 64-512 and fandisk at 256-1024 unless --models/--sizes say otherwise), prints
the table of docs/RESULTS.md "Stretch fraction" and, per metric and λ, the geometric mean over models
and sizes of SAE(λ) / SAE(best λ of that model and size): the defaults of
core/include/sigparam/param/parameterize_chart.h are the λ with the lowest mean.
"""
import concurrent.futures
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
SEED = 1  # --seed: the SAE sample points of every bake


def bake(cli, model, metric, size, out, extra):
    # Object space: the metrics are compared on the signal they optimize (docs/ARCHITECTURE.md,
    # "The metric"); tangent-space maps are measured by scripts/normal-space-results.sh.
    data = os.path.join(ROOT, "tests", "data")
    cmd = [cli, "bake", os.path.join(data, model + "-low.glb"), "--signal",
           os.path.join(data, model + "-high.glb"), "--metric", metric, "--size", str(size),
           "--bits", "16", "--seed", str(SEED), "--normal-space", "object", "-q", "-o", out] + extra
    subprocess.run(cmd, check=True)
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


def run_all(fn, cells, jobs):
    """fn over cells, `jobs` at a time, results in the order of cells; the first failure cancels
    the bakes not yet started and is raised."""
    with concurrent.futures.ThreadPoolExecutor(jobs) as pool:
        futures = [pool.submit(fn, c) for c in cells]
        try:
            for f in concurrent.futures.as_completed(futures):
                f.result()
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        return [(c, f.result()) for c, f in zip(cells, futures)]


def sweep_stretch_fractions(args):
    lambdas = [float(x) for x in args.stretch_fractions.split(",")]
    models = args.models.split(",") if args.models else ["lion-head", "mushroom", "fandisk"]
    def sizes_of(model):
        if args.sizes:
            return [int(s) for s in args.sizes.split(",")]
        return [256, 512, 1024] if model == "fandisk" else [64, 128, 256, 512]
    signal_metrics = ["linear", "constant"]
    cells = [(m, met, s, lam) for m in models for met in signal_metrics for s in sizes_of(m)
             for lam in lambdas]
    sae = {}
    with tempfile.TemporaryDirectory() as tmp:
        def run(cell):
            m, met, s, lam = cell
            out = os.path.join(tmp, f"{m}-{met}-{s}-{lam}")
            r = bake(args.cli, m, met, s, out, ["--stretch-fraction", repr(lam)])
            if r["flipped_triangles"] or r["overlapping_texels"]:
                raise RuntimeError(f"{cell}: invalid atlas")
            print(f"{m} {met} {s} λ={lam}: SAE {r['sae']['measured']:.6g}", file=sys.stderr)
            return r["sae"]["measured"]
        for cell, v in run_all(run, cells, args.jobs):
            sae[cell] = v
    with open(args.json, "w") as f:
        json.dump([{"model": c[0], "metric": c[1], "size": c[2], "stretch_fraction": c[3], "sae": v}
                   for c, v in sae.items()], f, indent=1)
    lines = ["| model | size | metric | " + " | ".join(f"λ = {lam:g}" for lam in lambdas) + " |",
             "|---|---:|---|" + "---:|" * len(lambdas)]
    for m in models:
        for s in sizes_of(m):
            for met in signal_metrics:
                vals = [sae[(m, met, s, lam)] for lam in lambdas]
                lines.append(f"| {m} | {s} | {met} | " +
                             " | ".join((f"**{v:.4g}**" if v == min(vals) else f"{v:.4g}") for v in vals) + " |")
    lines.append("")
    lines.append("| metric | " + " | ".join(f"λ = {lam:g}" for lam in lambdas) + " |")
    lines.append("|---|" + "---:|" * len(lambdas))
    for met in signal_metrics:
        means = []
        for lam in lambdas:
            logs = []
            for m in models:
                for s in sizes_of(m):
                    best = min(sae[(m, met, s, l)] for l in lambdas)
                    logs.append(math.log(sae[(m, met, s, lam)] / best))
            means.append(math.exp(sum(logs) / len(logs)))
        lines.append(f"| {met} | " + " | ".join((f"**{v:.3f}**" if v == min(means) else f"{v:.3f}")
                                              for v in means) + " |")
    print("\n".join(lines))


def comparison_grid(args):
    """The models and sizes of a comparison: every bundled model at 64-512 unless --models/--sizes say otherwise."""
    models = args.models.split(",") if args.models else ["lion-head", "mushroom", "nefertiti", "fandisk"]
    sizes = [int(x) for x in args.sizes.split(",")] if args.sizes else [64, 128, 256, 512]
    return models, sizes


def bake_cells(args, cells, names, extra):
    """Bakes each cell (model, size, ...) with the linear metric and the options extra(cell), args.jobs
    at a time; writes args.json (one object per cell, its fields named by `names`) and returns
    {cell: figures}."""
    with tempfile.TemporaryDirectory() as tmp:
        def run(cell):
            r = bake(args.cli, cell[0], "linear", cell[1], os.path.join(tmp, "-".join(map(str, cell))), extra(cell))
            print(f"{' '.join(map(str, cell))}: SAE {r['sae']['measured']:.6g}, {r['charts']} charts", file=sys.stderr)
            return {"sae": r["sae"]["measured"], "utilization": r["utilization"], "charts": r["charts"],
                    "bake_seconds": r["seconds"]["bake"], "seconds": r["seconds"]["total"]}
        res = dict(run_all(run, cells, args.jobs))
    with open(args.json, "w") as f:
        json.dump([{**dict(zip(names, c)), **v} for c, v in res.items()], f, indent=1)
    return res


def sae_axes(ax, title, legend_size=None):
    ax.set_title(title)
    ax.set_xlabel("texture size N")
    ax.set_ylabel("measured RMS SAE")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=legend_size)


def compare_texels(args):
    models, sizes = comparison_grid(args)
    modes = ["point", "lsq"]
    cells = [(m, s, mode) for m in models for s in sizes for mode in modes]
    res = bake_cells(args, cells, ["model", "size", "texels"], lambda c: ["--texels", c[2]])
    lines = ["| model | size | point SAE | lsq SAE | lsq / point | utilization | charts |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    fig, axes = plt.subplots(1, len(models), figsize=(4.5 * len(models), 4), squeeze=False)
    for ax, m in zip(axes[0], models):
        for mode, style in zip(modes, ["o-", "s--"]):
            ax.loglog(sizes, [res[(m, s, mode)]["sae"] for s in sizes], style, label=f"{mode} texels", base=2)
        sae_axes(ax, m)
        for s in sizes:
            p, q = res[(m, s, "point")], res[(m, s, "lsq")]
            lines.append(f"| {m} | {s} | {p['sae']:.5g} | {q['sae']:.5g} | {q['sae'] / p['sae']:.3f} | "
                         f"{p['utilization']:.3f} | {p['charts']} |")
    fig.tight_layout()
    fig.savefig(args.plot, dpi=110)
    print("\n".join(lines))


def compare_charts(args):
    """Fixed versus budget-aware chart counts (--chart-count fixed|budget), point and least-squares
    texels, on every bundled model at 64-512; prints the table of docs/RESULTS.md "A chart count that
    fits the budget"; plot docs/chart-budget.png."""
    models, sizes = comparison_grid(args)
    cells = [(m, s, t, c) for m in models for s in sizes for t in ["point", "lsq"] for c in ["fixed", "budget"]]
    res = bake_cells(args, cells, ["model", "size", "texels", "chart_count"],
                     lambda c: ["--texels", c[2], "--chart-count", c[3]])
    lines = ["| model | size | texels | fixed: charts, utilization, SAE | budget: charts, utilization, SAE "
             "| budget / fixed | seconds fixed, budget |",
             "|---|---:|---|---|---|---:|---|"]
    fig, axes = plt.subplots(1, len(models), figsize=(4.5 * len(models), 4), squeeze=False)
    for ax, m in zip(axes[0], models):
        for t in ["point", "lsq"]:
            for c, style in zip(["fixed", "budget"], ["o-", "s--"]):
                ax.loglog(sizes, [res[(m, s, t, c)]["sae"] for s in sizes], style, label=f"{t}, {c}", base=2)
            for s in sizes:
                a, b = res[(m, s, t, "fixed")], res[(m, s, t, "budget")]
                lines.append(f"| {m} | {s} | {t} | {a['charts']}, {a['utilization']:.3f}, {a['sae']:.5g} | "
                             f"{b['charts']}, {b['utilization']:.3f}, {b['sae']:.5g} | {b['sae'] / a['sae']:.3f} | "
                             f"{a['seconds']:.2f}, {b['seconds']:.2f} |")
        sae_axes(ax, m, legend_size=7)
    fig.tight_layout()
    fig.savefig(args.plot, dpi=110)
    print("\n".join(lines))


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
    ap.add_argument("--models", default=None, help="default lion-head,mushroom")
    ap.add_argument("--sizes", default=None, help="default 64,128,256,512")
    ap.add_argument("--seed", type=int, default=1, help="SAE sample seed of every bake (default 1)")
    ap.add_argument("--plot", default=os.path.join(ROOT, "docs", "results.png"))
    ap.add_argument("--json", default=None,
                    help="raw numbers (default docs/results.json, or docs/stretch-fractions.json)")
    ap.add_argument("--jobs", type=int, default=1, help="bakes run at once (>= 1); seconds in the JSON "
                    "are then measured under load")
    ap.add_argument("--stretch-fractions", default=None, help="sweep these λ instead (see above)")
    ap.add_argument("--compare-texels", action="store_true", help="point versus least-squares texels (see above)")
    ap.add_argument("--compare-charts", action="store_true", help="fixed versus budget-aware chart counts (see above)")
    args = ap.parse_args()
    if args.jobs < 1:
        ap.error("--jobs must be at least 1")
    global SEED
    SEED = args.seed
    # A comparison mode: its function and the name of its JSON and plot in docs/.
    for enabled, compare, name in ((args.compare_texels, compare_texels, "texels"),
                                   (args.compare_charts, compare_charts, "chart-budget")):
        if enabled:
            args.json = args.json or os.path.join(ROOT, "docs", name + ".json")
            if args.plot == os.path.join(ROOT, "docs", "results.png"):
                args.plot = os.path.join(ROOT, "docs", name + ".png")
            compare(args)
            return
    if args.stretch_fractions:
        args.json = args.json or os.path.join(ROOT, "docs", "stretch-fractions.json")
        sweep_stretch_fractions(args)
        return
    args.json = args.json or os.path.join(ROOT, "docs", "results.json")
    args.models = args.models or "lion-head,mushroom"
    args.sizes = args.sizes or "64,128,256,512"
    sizes = [int(s) for s in args.sizes.split(",")]
    models = args.models.split(",")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        def run(cell):
            model, metric, size = cell
            r = bake(args.cli, model, metric, size, os.path.join(tmp, f"{model}-{metric}-{size}"), [])
            row = {"size": size, "sae": r["sae"]["measured"], "predicted": r["sae"]["predicted"],
                   "charts": r["charts"], "utilization": r["utilization"],
                   "flipped": r["flipped_triangles"], "overlap": r["overlapping_texels"],
                   "seconds": r["seconds"]["total"], "stretch_fraction": r["stretch_fraction"]}
            print(f"{model} {metric} {size}: SAE {row['sae']:.6g} (predicted {row['predicted']:.6g}), "
                  f"util {row['utilization']:.3f}", file=sys.stderr)
            return row
        cells = [(model, metric, size) for model in models for metric in METRICS for size in sizes]
        rows = [row for _, row in run_all(run, cells, args.jobs)]
        for (model, metric, size), row in zip(cells, rows):
            results.setdefault(model, {}).setdefault(metric, []).append(row)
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
