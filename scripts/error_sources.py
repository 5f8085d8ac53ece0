#!/usr/bin/python3
"""Where the measured SAE comes from (docs/RESULTS.md, "Where the error is").

1. The bundled models baked for a smooth analytic signal (examples/smooth_signal.cpp: the low mesh
   split 8x8 per triangle, carrying _SIGNAL) with the three metrics: does the linear metric win when
   the signal has no kinks inside the low triangles?
2. `sigparam eval --breakdown` of the 512 bakes: the error's share within one texel of interior edges
   and of chart borders, against the predicted SAE (paper §4.1 Taylor model).

  scripts/error_sources.py [--build build] [--models lion-head,mushroom] [--sizes 128,512]
Prints Markdown tables and writes --json (default docs/error-sources.json).
"""
import argparse
import json
import os
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
METRICS = ["linear", "constant", "stretch"]


def run(cmd):
    return subprocess.run(cmd, check=True, capture_output=True, text=True).stdout


def bake(cli, low, high, kind, metric, size, out, charts):
    run([cli, "bake", low, "--signal", high, "--signal-kind", kind, "--metric", metric,
         "--size", str(size), "--bits", "16", "--charts", charts, "--threads", "2",
         "--normal-space", "object", "-q", "-o", out])  # the signal the metric sees
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


def breakdown(cli, out, high):
    ev = json.loads(run([cli, "eval", os.path.join(out, "result.glb"), "--signal", high,
                         "--breakdown", "--json"]))
    near = {"interior": [0.0, 0.0], "border": [0.0, 0.0]}
    for b in ev["breakdown"]:
        if b["to"] is not None and b["to"] <= 1.0:
            near[b["edge"]][0] += b["area_fraction"]
            near[b["edge"]][1] += b["error_share"]
    near["worst"] = {str(w["fraction"]): w["error_share"] for w in ev["worst_samples"]}
    return ev["sae_rms"], near


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--models", default="lion-head,mushroom")
    ap.add_argument("--sizes", default="128,512")
    ap.add_argument("--json", default=os.path.join(ROOT, "docs", "error-sources.json"))
    args = ap.parse_args()
    cli = os.path.join(args.build, "sigparam")
    maker = os.path.join(args.build, "sigparam_smooth_signal")
    data = os.path.join(ROOT, "tests", "data")
    sizes = [int(s) for s in args.sizes.split(",")]
    top = max(sizes)
    res = {"smooth": {}, "breakdown": []}
    with tempfile.TemporaryDirectory() as tmp:
        for model in args.models.split(","):
            low = os.path.join(data, model + "-low.glb")
            real = os.path.join(data, model + "-high.glb")
            smooth = os.path.join(tmp, model + "-smooth.glb")
            run([maker, low, smooth])
            for charts in ["auto", "components"]:
                for size in sizes:
                    for metric in METRICS:
                        out = os.path.join(tmp, "out")
                        rep = bake(cli, low, smooth, "attribute:_SIGNAL", metric, size, out, charts)
                        res["smooth"].setdefault(model, {}).setdefault(charts, {}).setdefault(
                            str(size), {})[metric] = {"measured": rep["sae"]["measured"],
                                                      "predicted": rep["sae"]["predicted_taylor"],
                                                      "charts": rep["charts"]}
                        if size == top and metric != "stretch":
                            rms, near = breakdown(cli, out, smooth)
                            res["breakdown"].append({
                                "model": model, "signal": "smooth", "charts": charts,
                                "metric": metric, "measured": rms,
                                "predicted": rep["sae"]["predicted_taylor"], "near": near})
            for metric in ["linear", "constant"]:
                out = os.path.join(tmp, "out")
                rep = bake(cli, low, real, "normal", metric, top, out, "auto")
                rms, near = breakdown(cli, out, real)
                res["breakdown"].append({"model": model, "signal": "scan normal", "charts": "auto",
                                         "metric": metric, "measured": rms,
                                         "predicted": rep["sae"]["predicted_taylor"], "near": near})
    with open(args.json, "w") as f:
        json.dump(res, f, indent=1)

    print("### Smooth signal: measured SAE (16-bit)\n")
    print("| model | charts | size | linear | constant | stretch | lowest |")
    print("|---|---|---:|---:|---:|---:|---|")
    for model, by_charts in res["smooth"].items():
        for charts, by_size in by_charts.items():
            for size, r in by_size.items():
                n = r["linear"]["charts"]
                best = min(METRICS, key=lambda m: r[m]["measured"])
                print(f"| {model} | {charts} ({n}) | {size} | " +
                      " | ".join(f"{r[m]['measured']:.3g}" for m in METRICS) + f" | {best} |")
    print(f"\n### Breakdown at {top} (`sigparam eval --breakdown`)\n")
    print("| model | signal | charts | metric | measured | predicted | measured / predicted |"
          " within 1 texel of an interior edge: area, error | of a chart border: area, error |"
          " error of the worst 0.01 %, 1 % of the samples |")
    print("|---|---|---|---|---:|---:|---:|---|---|---|")
    for b in res["breakdown"]:
        ni, nb, worst = b["near"]["interior"], b["near"]["border"], b["near"]["worst"]
        ratio = b["measured"] / b["predicted"] if b["predicted"] > 0 else float("inf")
        print(f"| {b['model']} | {b['signal']} | {b['charts']} | {b['metric']} | "
              f"{b['measured']:.3g} | {b['predicted']:.3g} | {ratio:.1f} | "
              f"{ni[0]:.2f}, {ni[1]:.2f} | {nb[0]:.2f}, {nb[1]:.2f} | "
              f"{worst['0.0001']:.2f}, {worst['0.01']:.2f} |")


if __name__ == "__main__":
    main()
