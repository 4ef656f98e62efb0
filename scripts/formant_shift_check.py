#!/usr/bin/env python3
"""Formant shift on real speech: lpvox --formant-shift beside Praat's "Change gender".

Usage (repo root, peers' venv):
  /tmp/peers/venv/bin/python scripts/formant_shift_check.py [--ratio 1.2] [--files WAV ...]

For each file, F1-F3 medians over Praat-voiced frames (Praat Formant (burg), 5 formants,
ceiling 5500 Hz before and 5500 x ratio after: ../shared/tools/peers/bench_effects.py's
formant_medians) and the Praat F0 median, for
  lpvox      lpvox resynth --formant-shift RATIO (residual excitation)
  lpvox_voc  lpvox resynth --formant-shift RATIO --excitation vocoder
  praat      parselmouth "Change gender" 75, 600, RATIO, 0 (pitch unchanged), 1, 1
Prints the median (over files) of each method's F1/F2/F3 ratios to the input and its F0 ratio.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
PEERS = os.path.normpath(os.path.join(ROOT, "..", "shared", "tools", "peers"))
sys.path.insert(0, PEERS)
sys.path.insert(0, HERE)
import numpy as np  # noqa: E402
import peercommon as pc  # noqa: E402
from bench_effects import formant_medians  # noqa: E402
from synth_quality import DEFAULT_FILES, SPEECH  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lpvox", default=os.path.join(ROOT, "target", "release", "lpvox"))
    ap.add_argument("--ratio", type=float, default=1.2)
    ap.add_argument("--files", nargs="*", default=None)
    ap.add_argument("--extra", default="", help="more lpvox flags, space-separated")
    a = ap.parse_args()
    files = a.files or [os.path.join(SPEECH, f) for f in DEFAULT_FILES]
    import parselmouth
    from parselmouth.praat import call
    rows = {m: [] for m in ("lpvox", "lpvox_voc", "praat")}
    with tempfile.TemporaryDirectory() as tmp:
        for wav in files:
            x, fs = pc.load_mono(wav)
            before = formant_medians(x, fs, 5500.0)
            f0_in = pc.f0_stats(x, fs)["f0_median_hz"]
            outs = {}
            for m, extra in (("lpvox", []), ("lpvox_voc", ["--excitation", "vocoder"])):
                out = os.path.join(tmp, m + ".wav")
                subprocess.run([a.lpvox, "resynth", wav, "-o", out, "--float",
                                "--formant-shift", str(a.ratio)] + extra + a.extra.split(), check=True,
                               stderr=subprocess.DEVNULL)
                y, yfs = pc.load_mono(out)
                outs[m] = (pc.resample(y, yfs, fs), fs)
            snd = parselmouth.Sound(x, sampling_frequency=fs)
            outs["praat"] = (call(snd, "Change gender", 75.0, 600.0, a.ratio, 0.0, 1.0,
                                  1.0).values[0].copy(), fs)
            for m, (y, yfs) in outs.items():
                after = formant_medians(y, yfs, 5500.0 * a.ratio)
                f0 = pc.f0_stats(y, yfs)["f0_median_hz"]
                rows[m].append(list(after / before) + [f0 / f0_in if f0 and f0_in else np.nan])
    print("formant shift %.2f, n=%d files: median (over files) of output/input" % (
        a.ratio, len(files)))
    print("%-10s %8s %8s %8s %8s" % ("method", "F1", "F2", "F3", "F0"))
    for m, r in rows.items():
        cols = list(zip(*r))
        print("%-10s %s" % (m, " ".join("%8.3f" % statistics.median(
            [v for v in c if np.isfinite(v)]) for c in cols)))


if __name__ == "__main__":
    main()
