#!/usr/bin/env python3
"""Time-stretch quality and speed of lpvox beside sox and Rubber Band, on real speech.

Usage (repo root, peers' venv):
  /tmp/peers/venv/bin/python scripts/stretch_roundtrip.py [--lpvox target/release/lpvox]
      [--files WAV ...] [--speed-file WAV] [--repeats 5] [--per-file]

Round trip: every method stretches each file to twice its duration and back (tempo 0.5, then
2), and the result is scored against the input with the peers' metric code
(../shared/tools/peers/peercommon.py: PESQ wide-band, STOI, MCD), lag-aligned because sox and
Rubber Band add latency. Pitch after one stretch to twice the duration: Praat's F0 of the input
at t against the output's at 2t, frame-aligned (../shared/tools/peers/bench_stretch.py's
aligned_f0_ratio), plus the output/input duration ratio.

Speed: wall time of whole processes (start-up, decode, stretch, write) stretching one longer
file (default: the 26.7 s mfa_acoustic_corpus) by 1.5, median of --repeats, for
`lpvox stretch` (residual and vocoder), `rubberband -t 1.5` (R2, the CLI default),
`rubberband -3` (R3) and `sox tempo -s`.

Methods: lpvox (residual excitation, LP-PSOLA), lpvox_vocoder (pulse/noise), sox_tempo
(`sox tempo -s`, WSOLA for speech), rubberband (R2 engine), rubberband_r3 (R3 "finer").
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared"))
PEERS = os.path.join(SHARED, "tools", "peers")
sys.path.insert(0, PEERS)
sys.path.insert(0, HERE)
import peercommon as pc  # noqa: E402
from bench_stretch import aligned_f0_ratio  # noqa: E402
from synth_quality import DEFAULT_FILES, SPEECH  # noqa: E402

METHODS = ["lpvox", "lpvox_vocoder", "sox_tempo", "rubberband", "rubberband_r3"]


def argv(method, lpvox, src, dst, duration_scale):
    tempo = 1.0 / duration_scale
    if method == "lpvox":
        return [lpvox, "stretch", src, "-o", dst, "--duration-scale", "%.6f" % duration_scale]
    if method == "lpvox_vocoder":
        return [lpvox, "stretch", src, "-o", dst, "--duration-scale", "%.6f" % duration_scale,
                "--excitation", "vocoder"]
    if method == "sox_tempo":
        return ["sox", "-R", src, dst, "tempo", "-s", "%.6f" % tempo]
    if method == "rubberband":
        return ["rubberband", "-q", "-t", "%.6f" % duration_scale, src, dst]
    if method == "rubberband_r3":
        return ["rubberband", "-q", "-3", "-t", "%.6f" % duration_scale, src, dst]
    raise ValueError(method)


def run(cmd):
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lpvox", default=os.path.join(ROOT, "target", "release", "lpvox"))
    ap.add_argument("--files", nargs="*", default=None)
    ap.add_argument("--speed-file", default=os.path.join(
        SPEECH, "mfa-testdata-male", "wav", "mfa_acoustic_corpus.wav"))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--per-file", action="store_true")
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--skip-speed", action="store_true")
    a = ap.parse_args()
    files = a.files or [os.path.join(SPEECH, f) for f in DEFAULT_FILES]
    table = {m: [] for m in METHODS}
    with tempfile.TemporaryDirectory() as tmp:
        if not a.skip_quality:
            for wav in files:
                x, fs = pc.load_mono(wav)
                row = {}
                for m in METHODS:
                    slow = os.path.join(tmp, m + "_slow.wav")
                    back = os.path.join(tmp, m + "_back.wav")
                    run(argv(m, a.lpvox, wav, slow, 2.0))
                    run(argv(m, a.lpvox, slow, back, 0.5))
                    y, yfs = pc.load_mono(back)
                    y = pc.resample(y, yfs, fs)
                    q = pc.quality(x, y, fs, do_align=True, do_mcd=True)
                    s, sfs = pc.load_mono(slow)
                    ratio, within5, _ = aligned_f0_ratio(x, fs, s, sfs, 2.0)
                    row[m] = {"pesq_wb": q.get("pesq_wb"), "stoi": q.get("stoi"),
                              "mcd_db": q.get("mcd_db"), "f0_ratio_x2": ratio,
                              "f0_within5_x2": within5,
                              "duration_ratio_x2": len(s) / sfs / (len(x) / fs)}
                    table[m].append(row[m])
                if a.per_file:
                    print(os.path.basename(wav), json.dumps(row), flush=True)
            keys = ["pesq_wb", "stoi", "mcd_db", "f0_ratio_x2", "f0_within5_x2",
                    "duration_ratio_x2"]
            print("round trip x2 then x0.5 vs input (n=%d files; median [min-max]); F0 and "
                  "duration after x2" % len(files))
            print("%-15s %s" % ("method", "  ".join("%-19s" % k for k in keys)))
            for m in METHODS:
                cells = []
                for k in keys:
                    v = [r[k] for r in table[m] if r.get(k) is not None]
                    cells.append("%-19s" % ("%.3f [%.2f-%.2f]" % (statistics.median(v), min(v),
                                                                  max(v)) if v else "-"))
                print("%-15s %s" % (m, "  ".join(cells)))
        if not a.skip_speed:
            x, fs = pc.load_mono(a.speed_file)
            dur = len(x) / fs
            print("\nspeed: stretch x1.5 of %s (%.1f s), whole process, median of %d" % (
                os.path.basename(a.speed_file), dur, a.repeats))
            times = {}
            for m in METHODS:
                out = os.path.join(tmp, m + "_speed.wav")
                cmd = argv(m, a.lpvox, a.speed_file, out, 1.5)
                run(cmd)  # warm the page cache
                ts = []
                for _ in range(a.repeats):
                    t0 = time.perf_counter()
                    run(cmd)
                    ts.append(time.perf_counter() - t0)
                times[m] = statistics.median(ts)
            for m in METHODS:
                print("%-15s %8.3f s  %7.0fx real time  %5.2fx rubberband's speed" % (
                    m, times[m], dur / times[m], times["rubberband"] / times[m]))


if __name__ == "__main__":
    main()
