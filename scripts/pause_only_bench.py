#!/usr/bin/env python3
"""`lpvox stretch --pause-only` against the plain stretch: length, speech and pause durations,
round-trip quality (issue 12, "Transients and silences").

Set-up (once), as for scripts/stretch_bench.py:

    python3 -m venv /tmp/stretch/venv
    /tmp/stretch/venv/bin/pip install numpy scipy soundfile pesq pystoi
    cargo build --release

Usage (repo root):

    /tmp/stretch/venv/bin/python scripts/pause_only_bench.py [WAV|DIR ...] [--tempos 0.8,1.25]
        [--json OUT.jsonl]

With no WAV or DIR it reads the shared speech set (../shared/data/speech, or $LPVOX_SPEECH_DIR;
79 files of 7 speakers). Nothing is written to the repository.

For each file, tempo T and mode (plain: `--tempo T`; pause: `--tempo T --pause-only`; wW:
`--tempo T --pause-weight W`, with `--modes plain,pause,w3`):

    len_ms    output duration - input duration / T, milliseconds (one stretch)
    speech    speech duration of the output over the input's, minus 1, percent: speech is what
              is not quiet, quiet being a run of 30 ms or more of 10 ms frames (20 ms Hamming
              windows, as lpvox's analysis at 100 frames/s) more than 30 dB under the file's
              loud level (99th-percentile frame RMS): lpvox's own silence gate; the output is
              gated at the input's loud level (its own moves with the share of quiet frames)
    pause     the same for the quiet time (the input's pauses, all quiet runs of 30 ms or more)
    note      share of files where lpvox printed the --pause-only note (the pauses could not
              absorb the change; the speech took the rest)
    speech_a  `speech` over the files with no note (the pauses absorbed the change)
    pesq      PESQ wide-band of the round trip (T, then 1/T in the same mode) against the
              input, after lag alignment (../shared/tools/peers/peercommon.py)
    stoi      STOI of the same round trip
    pesq_a    `pesq` over the files with no note either way (in pause mode; the plain row
              scores the same files). Where a note was printed the round trip is no inverse.

Medians over the files of each speaker, then the median and range over the speakers.
"""
import argparse
import concurrent.futures as cf
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared"))
sys.path.insert(0, os.path.join(SHARED, "tools", "peers"))
sys.path.insert(0, HERE)
import numpy as np  # noqa: E402
import peercommon as pc  # noqa: E402
from stretch_bench import files_of  # noqa: E402

LPVOX = os.path.join(ROOT, "target", "release", "lpvox")
HOP_S, WINDOW_S, GATE_DB, MIN_QUIET_S = 0.010, 0.020, 30.0, 0.030


def quiet_mask(x, fs, loud=None):
    """Per 10 ms frame: whether it lies in a quiet run (see the module docstring), and the loud
    level (`loud` if given: the input's, so the output is gated as the input was)."""
    hop, win = int(round(HOP_S * fs)), int(round(WINDOW_S * fs))
    w = np.hamming(win)
    n = int(np.ceil(len(x) / hop))
    pad = np.concatenate([np.zeros(win), x, np.zeros(2 * win)])
    rms = np.empty(n)
    for m in range(n):
        start = int(round((m + 0.5) * hop - win / 2)) + win
        seg = pad[start:start + win] * w
        rms[m] = np.sqrt(np.dot(seg, seg) / np.dot(w, w))
    if loud is None:
        loud = np.sort(rms)[int(round((n - 1) * 0.99))] if n else 0.0
    below = rms < loud * 10 ** (-GATE_DB / 20)
    quiet = np.zeros(n, bool)
    m = 0
    while m < n:
        if not below[m]:
            m += 1
            continue
        s = m
        while m < n and below[m]:
            m += 1
        if (m - s) * HOP_S >= MIN_QUIET_S:
            quiet[s:m] = True
    return quiet, loud


def durations(x, fs, loud=None):
    """(speech, quiet) seconds, and the loud level used."""
    q, loud = quiet_mask(x, fs, loud)
    return float((~q).sum() * HOP_S), float(q.sum() * HOP_S), loud


def run(argv):
    p = subprocess.run(argv, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError("%s: %s" % (" ".join(argv), p.stderr.strip()))
    return p.stderr


def flags_of(mode):
    """plain; pause (--pause-only); wW (--pause-weight W)."""
    if mode == "pause":
        return ["--pause-only"]
    if mode.startswith("w"):
        return ["--pause-weight", mode[1:]]
    return []


def one(path, speaker, tempo, mode, tmp):
    x, fs = pc.load_mono(path)
    flags = flags_of(mode)
    base = os.path.join(tmp, "%s_%s_%s" % (os.path.basename(path), tempo, mode))
    a, b = base + ".a.wav", base + ".b.wav"
    stretch = lambda src, dst, t: [LPVOX, "stretch", src, "-o", dst, "--tempo", "%.9f" % t,  # noqa: E731
                                   "--output-rate", "input", "--float"] + flags
    err = run(stretch(path, a, tempo))
    y, _ = pc.load_mono(a)
    err_back = run(stretch(a, b, 1.0 / tempo))
    z, _ = pc.load_mono(b)
    s_in, p_in, loud = durations(x, fs)
    s_out, p_out, _ = durations(y, fs, loud)
    r, d, _ = pc.align(x, z, fs)
    q = pc.pesq_scores(r, d, fs)
    st = pc.stoi_scores(r, d, fs)
    for f in (a, b):
        os.remove(f)
    return {
        "file": os.path.basename(path), "speaker": speaker, "tempo": tempo, "mode": mode,
        "len_ms": 1000.0 * (len(y) - len(x) / tempo) / fs,
        "speech": 100.0 * (s_out / s_in - 1.0) if s_in else None,
        "pause": 100.0 * (p_out / p_in - 1.0) if p_in else None,
        "speech_in_s": s_in, "pause_in_s": p_in,
        "note": "--pause-only:" in err,
        "note_back": "--pause-only:" in err_back,
        "pesq": q.get("pesq_wb"), "stoi": st.get("stoi"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("inputs", nargs="*")
    ap.add_argument("--tempos", default="0.8,1.25")
    ap.add_argument("--modes", default="plain,pause",
                    help="plain, pause (--pause-only), wW (--pause-weight W); the absorbed "
                         "columns need pause")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json")
    args = ap.parse_args()
    files = files_of(args.inputs)
    tempos = [float(t) for t in args.tempos.split(",")]
    modes = args.modes.split(",")
    rows = []
    with tempfile.TemporaryDirectory() as tmp, cf.ThreadPoolExecutor(args.jobs) as pool:
        jobs = [pool.submit(one, f, s, t, m, tmp)
                for f, s in files for t in tempos for m in modes]
        for j in jobs:
            rows.append(j.result())
    if args.json:
        with open(args.json, "w") as fh:
            for r in rows:
                fh.write(json.dumps(r) + "\n")
    speakers = sorted({r["speaker"] for r in rows})
    for r in rows:
        mate = [q for q in rows if q["file"] == r["file"] and q["tempo"] == r["tempo"]
                and q["mode"] == "pause"]
        absorbed = bool(mate) and not mate[0]["note"]
        both = absorbed and not mate[0]["note_back"]
        r["speech_a"] = r["speech"] if absorbed else None
        r["pesq_a"] = r["pesq"] if both else None
    keys = ["len_ms", "speech", "speech_a", "pause", "note", "pesq", "pesq_a", "stoi"]
    print("%d files, %d speakers; medians per speaker, then median [min, max] over speakers"
          % (len(files), len(speakers)))
    print("| tempo | mode | " + " | ".join(keys) + " |")
    print("|" + " --- |" * (len(keys) + 2))
    for t in tempos:
        for m in modes:
            cells = []
            for k in keys:
                per = []
                for s in speakers:
                    v = [r[k] for r in rows if r["speaker"] == s and r["tempo"] == t
                         and r["mode"] == m and r[k] is not None]
                    if v:
                        per.append(float(np.mean(v)) if k == "note" else statistics.median(v))
                if not per:
                    cells.append("-")
                    continue
                fmt = "%.0f%%" if k == "note" else (
                    "%.3f" if k in ("pesq", "pesq_a", "stoi") else "%+.1f")
                scale = 100.0 if k == "note" else 1.0
                cells.append("%s [%s, %s]" % tuple(
                    fmt % (scale * v) for v in (statistics.median(per), min(per), max(per))))
            print("| %s | %s | %s |" % (t, m, " | ".join(cells)))
    # Per speaker, the pause mode.
    med = lambda v: statistics.median(v) if v else float("nan")  # noqa: E731
    print("\nper speaker (--pause-only): files, absorbed, speech % (all; absorbed), pause %,"
          " max |len| ms, round-trip PESQ of the files absorbed both ways: pause-only / plain")
    for t in tempos if "pause" in modes else []:
        for s in speakers:
            rs = [r for r in rows if r["speaker"] == s and r["tempo"] == t and r["mode"] == "pause"]
            ps = [r for r in rows if r["speaker"] == s and r["tempo"] == t and r["mode"] == "plain"]
            print("  T=%s %-12s n=%2d absorbed %2d speech %+6.1f%% (%+6.1f%%) pause %+7.1f%%"
                  "  |len| %.1f  pesq %.3f / %.3f (n=%d)"
                  % (t, s, len(rs), sum(not r["note"] for r in rs),
                     med([r["speech"] for r in rs]),
                     med([r["speech_a"] for r in rs if r["speech_a"] is not None]),
                     med([r["pause"] for r in rs if r["pause"] is not None]),
                     max(abs(r["len_ms"]) for r in rs),
                     med([r["pesq_a"] for r in rs if r["pesq_a"] is not None]),
                     med([r["pesq_a"] for r in ps if r["pesq_a"] is not None]),
                     sum(r["pesq_a"] is not None for r in rs)))


if __name__ == "__main__":
    main()
