#!/usr/bin/python3
"""The SAE prediction's fit and its check (docs/RESULTS.md, "A prediction to trust").

Bakes the bundled models at 128-1024 with point and least-squares texels, in two configurations:
object-space normals stored in 16 bits (where the atlas's own error shows) and the defaults
(tangent-space normals, 8 bits). Each report.json gives the measured SAE (the bake's own sample
points, seed 1), the prediction bake() made (sae.predicted, metric/energy.h modelledSae) and the
prediction's terms (sae.terms); each result is measured again on the points of seed 2
(`sigparam eval --seed 2`).

It then fits the model's five coefficients (metric/energy.h SaeModel), for each kind of texels, on
the bakes at 256-1024, both configurations: non-negative coefficients minimizing the sum of
log(measured / predicted)² over both sample sets (Nelder-Mead). It prints the coefficients fitted on
every model (to put into saeModel, core/src/metric/energy.cpp) and the table of measured / predicted
for every bake: with the prediction the binary made, and out of sample, with the coefficients fitted
on the other three models.

  scripts/fit_prediction.py [--cli build/sigparam] [--jobs 2] [--json docs/prediction.json]
  scripts/fit_prediction.py --from docs/prediction.json      # fit and tables again, no bakes

With --target-counts it instead bakes every bundled model with --target-sae at TARGETS, in both
configurations, with --cli and (when given) with --before-cli (a build of another commit), and
prints, for each, the sizes baked and the SAE measured: how often the prediction's first size was
the last.
"""
import argparse
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = ["lion-head", "mushroom", "nefertiti", "fandisk"]
SIZES = [128, 256, 512, 1024]
FIT_SIZES = [256, 512, 1024]
TERMS = ["taylor", "kink", "hot", "border", "quantization"]
TARGETS = {"object16": [0.01, 0.003, 0.001], "default": [0.01, 0.005]}
CONFIGS = {"object16": ["--normal-space", "object", "--bits", "16"], "default": []}


def bake_cell(cli, tmp, cell):
    model, size, texels, config = cell
    data = os.path.join(ROOT, "tests", "data")
    out = os.path.join(tmp, f"{model}-{size}-{texels}-{config}")
    subprocess.run([cli, "bake", os.path.join(data, model + "-low.glb"), "--signal",
                    os.path.join(data, model + "-high.glb"), "--size", str(size), "--texels", texels,
                    "--seed", "1", "--no-preview", "-q", "-o", out] + CONFIGS[config], check=True)
    with open(os.path.join(out, "report.json")) as f:
        r = json.load(f)
    ev = subprocess.run([cli, "eval", os.path.join(out, "result.glb"), "--signal",
                         os.path.join(data, model + "-high.glb"), "--seed", "2", "--json"],
                        check=True, capture_output=True, text=True)
    seed2 = json.loads(ev.stdout)["sae_rms"]
    print(f"{model} {size} {texels} {config}: measured {r['sae']['measured']:.5g} / {seed2:.5g}, "
          f"predicted {r['sae']['predicted']:.5g}", file=sys.stderr)
    return {"model": model, "size": size, "texels": texels, "config": config,
            "measured": r["sae"]["measured"], "measured_seed2": seed2,
            "predicted": r["sae"]["predicted"], "predicted_taylor": r["sae"]["predicted_taylor"],
            "terms": r["sae"]["terms"], "charts": r["charts"], "utilization": r["utilization"]}


def modelled(row, c):
    t = row["terms"]
    return math.sqrt(max(sum(ci * t[name] for ci, name in zip(c, TERMS)), 1e-300) / t["area"])


def cost(rows, c):
    """Σ over the rows and both sample sets of log(measured / predicted)²."""
    return sum(math.log(row[m] / modelled(row, c)) ** 2 for row in rows for m in ("measured", "measured_seed2"))


def nelder_mead(f, x0, steps=4000):
    n = len(x0)
    pts = [list(x0)] + [[x + (0.5 if i == j else 0) for j, x in enumerate(x0)] for i in range(n)]
    vals = [f(p) for p in pts]
    for _ in range(steps):
        order = sorted(range(n + 1), key=lambda i: vals[i])
        pts, vals = [pts[i] for i in order], [vals[i] for i in order]
        centre = [sum(p[j] for p in pts[:-1]) / n for j in range(n)]
        def along(t):
            return [c + t * (w - c) for c, w in zip(centre, pts[-1])]
        r = along(-1)
        fr = f(r)
        if fr < vals[0]:
            e = along(-2)
            fe = f(e)
            pts[-1], vals[-1] = (e, fe) if fe < fr else (r, fr)
        elif fr < vals[-2]:
            pts[-1], vals[-1] = r, fr
        else:
            k = along(0.5)
            fk = f(k)
            if fk < vals[-1]:
                pts[-1], vals[-1] = k, fk
            else:
                pts = [pts[0]] + [[a + 0.5 * (b - a) for a, b in zip(pts[0], p)] for p in pts[1:]]
                vals = [vals[0]] + [f(p) for p in pts[1:]]
    i = min(range(n + 1), key=lambda i: vals[i])
    return pts[i]


def fit(rows):
    """Non-negative coefficients of TERMS (c = x², so that any can be 0) minimizing cost(rows, c),
    from several starts; the best."""
    best, best_cost = None, float("inf")
    for start in (1.0, 0.3, 3.0):
        x = nelder_mead(lambda x: cost(rows, [v * v for v in x]), [start] * len(TERMS))
        c = [v * v for v in x]
        if cost(rows, c) < best_cost:
            best, best_cost = c, cost(rows, c)
    return best


def run_all(fn, cells, jobs):
    """results.py's run_all, imported only where bakes run (results.py needs matplotlib)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from results import run_all as run
    return run(fn, cells, jobs)


def target_counts(args):
    data = os.path.join(ROOT, "tests", "data")
    clis = [c for c in (args.before_cli, args.cli) if c]  # without --before-cli: this build's columns only
    cells = [(cli, m, c, t) for cli in clis for c in CONFIGS for t in TARGETS[c] for m in MODELS]

    def run(cell):
        cli, model, config, target = cell
        with tempfile.TemporaryDirectory() as out:
            subprocess.run([cli, "bake", os.path.join(data, model + "-low.glb"), "--signal",
                            os.path.join(data, model + "-high.glb"), "--target-sae", str(target),
                            "--no-preview", "-q", "-o", out] + CONFIGS[config], check=True)
            with open(os.path.join(out, "report.json")) as f:
                r = json.load(f)
        return r["sae"]["baked_sizes"], r["sae"]["measured"], r["seconds"]["total"]

    res = dict(run_all(run, cells, args.jobs))
    names = ["before", "after"] if len(clis) == 2 else ["this build"]
    print("| model | config | target | " + " | ".join(f"{n}: sizes baked | SAE | seconds" for n in names) + " |")
    print("|---|---|---:|" + "---|---:|---:|" * len(names))
    bakes = {cli: 0 for cli in clis}
    for config in CONFIGS:
        for target in TARGETS[config]:
            for m in MODELS:
                cols = []
                for cli in clis:
                    sizes, sae, seconds = res[(cli, m, config, target)]
                    bakes[cli] += len(sizes)
                    cols.append(f"{', '.join(map(str, sizes))} | {sae:.4g} | {seconds:.2f}")
                print(f"| {m} | {config} | {target} | " + " | ".join(cols) + " |")
    n = sum(len(TARGETS[c]) for c in CONFIGS) * len(MODELS)
    print(f"\n{n} bakes: " + ", ".join(f"{bakes[cli]} sizes baked {name}" for cli, name in zip(clis, names)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", default=os.path.join(ROOT, "build", "sigparam"))
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", default=os.path.join(ROOT, "docs", "prediction.json"))
    ap.add_argument("--from", dest="source", default=None, help="read the bakes from this JSON instead")
    ap.add_argument("--target-counts", action="store_true", help="--target-sae bake counts (see above)")
    ap.add_argument("--before-cli", default=None, help="with --target-counts: the binary to compare with (optional)")
    args = ap.parse_args()
    if args.target_counts:
        return target_counts(args)
    if args.source:
        with open(args.source) as f:
            rows = json.load(f)
    else:
        cells = [(m, s, t, c) for c in CONFIGS for t in ["point", "lsq"] for m in MODELS for s in SIZES]
        with tempfile.TemporaryDirectory() as tmp:
            rows = [r for _, r in run_all(lambda c: bake_cell(args.cli, tmp, c), cells, args.jobs)]
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)

    def sample(texels, models):
        return [r for r in rows if r["texels"] == texels and r["model"] in models and r["size"] in FIT_SIZES]

    # The shipped coefficients: fitted on every model. Out of sample: each model predicted by the
    # coefficients fitted on the other three.
    held_out = {}
    for texels in ["point", "lsq"]:
        c = fit(sample(texels, MODELS))
        print(f"fitted ({texels} texels, {len(sample(texels, MODELS))} bakes, both sample sets): " +
              ", ".join(f"{n} {v:.4g}" for n, v in zip(TERMS, c)))
        for m in MODELS:
            held_out[(texels, m)] = fit(sample(texels, [x for x in MODELS if x != m]))

    print("\n| model | config | texels | size | charts | measured (seed 1) | measured (seed 2) | predicted "
          "| measured / predicted | out of sample: measured / predicted | Taylor alone: measured / predicted |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    worst = {}
    for r in sorted(rows, key=lambda r: (r["config"], r["texels"], MODELS.index(r["model"]), r["size"])):
        out = modelled(r, held_out[(r["texels"], r["model"])])
        ratios = [r[m] / r["predicted"] for m in ("measured", "measured_seed2")]
        out_ratios = [r[m] / out for m in ("measured", "measured_seed2")]
        print(f"| {r['model']} | {r['config']} | {r['texels']} | {r['size']} | {r['charts']} | {r['measured']:.5g} | "
              f"{r['measured_seed2']:.5g} | {r['predicted']:.5g} | {ratios[0]:.2f}, {ratios[1]:.2f} | "
              f"{out_ratios[0]:.2f}, {out_ratios[1]:.2f} | {r['measured'] / r['predicted_taylor']:.2f} |")
        if r["size"] in FIT_SIZES:
            for key, values in ((("in", r["texels"]), ratios), (("out", r["texels"]), out_ratios)):
                worst.setdefault(key, []).extend(values)
    print()
    for (kind, texels), v in sorted(worst.items()):
        within = sum(0.7 <= x <= 1.3 for x in v)
        print(f"{texels} texels, {'the shipped coefficients' if kind == 'in' else 'out of sample'}, 256-1024, "
              f"both sample sets: {within} of {len(v)} within ±30 %, measured / predicted {min(v):.2f} to {max(v):.2f}")

if __name__ == "__main__":
    main()
