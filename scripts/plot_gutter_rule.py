#!/usr/bin/python3
"""Plot of docs/RESULTS.md "Bilinear gutters": SAE versus texture size per bundled model, for point and
least-squares texels with footprint and bilinear gutters, from the lines of
scripts/gutter-rule-results.sh (model size texels rule charts utilization SAE bake-seconds).

  scripts/gutter-rule-results.sh 1 > runs.txt && scripts/plot_gutter_rule.py runs.txt docs/gutter-rule.png
"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plot_gutter_rule.py RUNS.txt OUT.png")
    sae = {}
    for line in open(sys.argv[1]):
        f = line.split()
        if len(f) != 8:
            continue
        sae[(f[0], f[2], f[3], int(f[1]))] = float(f[6])
    models = sorted({k[0] for k in sae})
    fig, axes = plt.subplots(1, len(models), figsize=(4.5 * len(models), 4), squeeze=False)
    for ax, model in zip(axes[0], models):
        for texels, colour in (("point", "tab:blue"), ("lsq", "tab:red")):
            for rule, style in (("footprint", "--"), ("bilinear", "-")):
                sizes = sorted(k[3] for k in sae if k[:3] == (model, texels, rule))
                ax.loglog(sizes, [sae[(model, texels, rule, s)] for s in sizes], style, color=colour,
                          marker="o", base=2, label=f"{texels}, {rule}")
        ax.set_title(model)
        ax.set_xlabel("texture size N (N×N texels)")
        ax.set_ylabel("measured RMS SAE (object space, 16 bit)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=100)


if __name__ == "__main__":
    main()
