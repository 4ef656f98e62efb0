#!/usr/bin/env python3
"""Scores every LOSO fold set of one or more configurations on the held-out voices, so that a
training change is judged on voices no set has heard by many sets instead of one.

    python3 scripts/heldout_folds.py --lpvox target/release/lpvox \\
        --data /work/corpus/heldout [--eval-args=--closure-bias=0.5] NAME=DIR [NAME=DIR ...]

Each DIR is an `lpvox eval --loso --models-dir` folder (seed-N/<speaker>.json). Every set in it
(7 speakers x the seeds) is scored with `lpvox eval --data DATA --refs SET --json`. A fold set
is trained on six real speakers plus the synthetic corpus, never on the held-out voices, so
each is a fair held-out measurement; their spread shows how much of a difference between
configurations is the training's own noise. Prints, per configuration, the mean and standard
deviation over the sets of shapes macro, balanced recall, closures caught and false, 13-class
strict macro, and each voice's shapes.
"""

import argparse
import glob
import json
import os
import statistics
import subprocess
import sys

KEYS = ["shape_macro", "balanced_recall", "closures_caught", "closures_false", "strict_macro"]


def score(lpvox, data, refs, extra):
    out = subprocess.run(
        [lpvox, "eval", "--data", data, "--refs", refs, "--json"] + extra,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lpvox", default="target/release/lpvox")
    ap.add_argument("--data", default="/work/corpus/heldout")
    ap.add_argument(
        "--eval-args",
        default="",
        help="more `lpvox eval` flags for every set, given with '=', e.g. --eval-args=--shape-prior-exponent=0.7",
    )
    ap.add_argument("configs", nargs="+", help="NAME=DIR")
    args = ap.parse_args()
    rows = []
    for spec in args.configs:
        name, _, folder = spec.partition("=")
        sets = sorted(glob.glob(os.path.join(folder, "seed-*", "*.json")))
        if not sets:
            sys.exit(f"heldout_folds.py: no seed-*/*.json in {folder}")
        reports = [score(args.lpvox, args.data, s, args.eval_args.split()) for s in sets]
        summaries = [r["summary"] for r in reports]
        voices = sorted(reports[0]["per_speaker"])
        stats = {}
        for k in KEYS + [f"shape_{v}" for v in voices]:
            vals = [s[k] for s in summaries]
            stats[k] = (statistics.mean(vals), statistics.stdev(vals) if len(vals) > 1 else 0.0)
        rows.append((name, len(sets), stats, voices))
    print("config            sets  " + "  ".join(f"{k:>15}" for k in KEYS))
    for name, n, stats, _ in rows:
        print(f"{name:<16} {n:>5}  " + "  ".join(f"{stats[k][0]:.3f} +- {stats[k][1]:.3f}" for k in KEYS))
    print()
    voices = rows[0][3]
    print("config            " + "  ".join(f"{v:>22}" for v in voices))
    for name, _, stats, _ in rows:
        print(f"{name:<16}  " + "  ".join(f"{stats['shape_' + v][0]:>14.3f} +- {stats['shape_' + v][1]:.3f}" for v in voices))


if __name__ == "__main__":
    main()
