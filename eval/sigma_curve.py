#!/usr/bin/python3
"""The error bar's calibration curve as a figure: true |error| against σ,
pooled over the valid textured pixels of the cases of one or more make eval
runs (results.json; eval/run.py's score_sigma bins), the held-out and the
development cases apart.

    /usr/bin/python3 eval/sigma_curve.py OUT.png RESULTS.json [RESULTS.json ...]

docs/sigma_curve.png is this script on the runs docs/accuracy.md quotes."""
import json
import math
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def pooled(cases, results, split, s="ours256"):
    """Per σ bin: pixels, pixel-weighted median σ, RMS error, pixel-weighted
    median error, share within ±2σ."""
    rows = None
    for c in cases:
        if c["split"] != split or s not in results.get(c["id"], {}):
            continue
        bins = results[c["id"]][s].get("sigma_bins") or []
        if rows is None:
            rows = [[0, 0.0, 0.0, 0.0, 0.0] for _ in bins]
        for k, b in enumerate(bins):
            n = b[2]
            if not n:
                continue
            rows[k][0] += n
            rows[k][1] += b[6] * n
            rows[k][2] += b[4] ** 2 * n
            rows[k][3] += b[5] * n
            rows[k][4] += b[3] * n
    out = []
    for n, ms, se, me, cov in rows or []:
        if n:
            out.append((n, ms / n, math.sqrt(se / n), me / n, cov / n))
    return out


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    cases, results = [], {}
    for p in sys.argv[2:]:
        with open(p) as f:
            j = json.load(f)
        for c in j["cases"]:
            if c["id"] not in results:
                cases.append(c)
                results[c["id"]] = j["results"][c["id"]]
    fig, ax = plt.subplots(1, 2, figsize=(10, 4.2))
    top = 0
    for split, colour in (("held", "tab:red"), ("dev", "tab:blue")):
        r = pooled(cases, results, split)
        if not r:
            continue
        sig = [x[1] for x in r]
        top = max(top, max(sig), max(x[2] for x in r))
        label = "held-out" if split == "held" else "development"
        ax[0].plot(sig, [x[2] for x in r], "o-", color=colour, label=label + ": RMS |error|")
        ax[0].plot(sig, [x[3] for x in r], "s--", color=colour, label=label + ": median |error|")
        ax[1].plot(sig, [100 * x[4] for x in r], "o-", color=colour, label=label)
    ax[0].plot([0, top], [0, top], "k:", label="|error| = σ")
    ax[0].plot([0, top], [0, 0.674 * top], "k-.", lw=0.8, label="median of |N(0, σ²)| = 0.674σ")
    ax[0].set_xlabel("σ (median of the bin), mm")
    ax[0].set_ylabel("true |error|, mm")
    ax[0].legend(fontsize=7)
    ax[0].set_title("error against the error bar")
    ax[1].axhspan(90, 98, color="0.9", label="target 90–98 %")
    ax[1].axhline(95.4, color="k", ls=":", lw=0.8, label="Gaussian: 95.4 %")
    ax[1].set_ylim(60, 101)
    ax[1].set_xlabel("σ (median of the bin), mm")
    ax[1].set_ylabel("valid pixels within ±2σ, %")
    ax[1].legend(fontsize=7, loc="lower right")
    ax[1].set_title("coverage per σ bin")
    fig.tight_layout()
    fig.savefig(sys.argv[1], dpi=90)


if __name__ == "__main__":
    main()
