#!/usr/bin/env python3
"""Issue 13's speed table: lpvox against the tool a user would otherwise run.

Whole processes, CPU time (user + sys of the child, from wait4), median of N runs; each
lpvox/peer pair is run alternately in the same call, so both see the same machine load.
The input is made with sox from the bundled samples (festival voices, 16 kHz, 16-bit mono),
looped to 10 minutes (and 20 minutes for lipsync).

Usage: python3 scripts/speed_bench.py [--lpvox target/release/lpvox] [--runs 5]
                                      [--only analyze,resynth,stretch,robot,vocoder,lipsync]
                                      [--work DIR] [--json]
Needs: sox, praat (Debian's praat CLI), soundstretch, rubberband (rubberband-cli). Python 3
standard library only. Build first: cargo build --release.
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SAMPLES = ["slt-fox-16k-s16.wav", "ked-hello-16k-s16.wav", "slt-calibration-16k-s16.wav"]

# Praat: the LPC the issue names (order 24, the analysis's 60 frames/s and 33.3 ms window,
# pre-emphasis from 50 Hz), computed on the file as read (16 kHz). Nothing is saved: the
# Praat figure is the read and the analysis only, which favours Praat.
PRAAT_LPC = """form x
 sentence wav x
endform
s = Read from file: wav$
lpc = To LPC (autocorrelation): 24, 1/30, 1/60, 50
"""
# Praat's residual resynthesis: inverse filter, then filter the residual, saved as WAV.
PRAAT_RESYNTH = """form x
 sentence wav x
 sentence out x
endform
s = Read from file: wav$
lpc = To LPC (autocorrelation): 24, 1/30, 1/60, 50
selectObject: s, lpc
res = Filter (inverse)
selectObject: res, lpc
y = Filter: "no"
Save as WAV file: out$
"""


def cpu_seconds(cmd, out_path=None):
    """Runs `cmd` (stdout and stderr to /dev/null); returns (user+sys CPU s, peak RSS MB)."""
    if out_path and os.path.exists(out_path):
        os.remove(out_path)
    with open(os.devnull, "wb") as null:
        p = subprocess.Popen(cmd, stdout=null, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(p.pid, 0)
        err = p.stderr.read().decode(errors="replace")
        p.stderr.close()
        p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"speed_bench: {' '.join(cmd)} failed ({p.returncode}): {err.strip()[:400]}")
    return usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0


def make_input(work, seconds):
    path = os.path.join(work, f"speech-{seconds}s.wav")
    if os.path.exists(path):
        return path
    loop = os.path.join(work, "loop.wav")
    if not os.path.exists(loop):
        subprocess.run(["sox", *[os.path.join(REPO, "samples", s) for s in SAMPLES], loop],
                       check=True)
    loop_s = float(subprocess.run(["soxi", "-D", loop], check=True, capture_output=True,
                                  text=True).stdout)
    repeats = int(seconds / loop_s) + 1
    subprocess.run(["sox", loop, "-b", "16", path, "repeat", str(repeats), "trim", "0",
                    str(seconds)], check=True)
    return path


def median_pairs(commands, runs):
    """commands: [(label, argv, out_path)]; runs them in turn, `runs` times; medians."""
    times = {label: [] for label, _, _ in commands}
    rss = {label: 0.0 for label, _, _ in commands}
    for _ in range(runs):
        for label, argv, out in commands:
            t, m = cpu_seconds(argv, out)
            times[label].append(t)
            rss[label] = max(rss[label], m)
    return {label: (statistics.median(ts), rss[label], ts) for label, ts in times.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lpvox", default=os.path.join(REPO, "target", "release", "lpvox"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--only", default="analyze,resynth,stretch,robot,vocoder,lipsync")
    ap.add_argument("--work", help="keep inputs and outputs here (default: a temporary folder)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line per row")
    args = ap.parse_args()
    only = set(args.only.split(","))
    for tool in ["sox", "soxi", "praat", "soundstretch", "rubberband"]:
        if shutil.which(tool) is None:
            sys.exit(f"speed_bench: {tool} is not installed")
    if not os.access(args.lpvox, os.X_OK):
        sys.exit(f"speed_bench: no lpvox binary at {args.lpvox} (cargo build --release)")
    work = args.work or tempfile.mkdtemp(prefix="lpvox-speed-")
    os.makedirs(work, exist_ok=True)
    lp = args.lpvox
    x10 = make_input(work, 600)
    out = lambda name: os.path.join(work, name)  # noqa: E731
    praat_lpc = out("lpc.praat")
    praat_rs = out("resynth.praat")
    with open(praat_lpc, "w") as f:
        f.write(PRAAT_LPC)
    with open(praat_rs, "w") as f:
        f.write(PRAAT_RESYNTH)

    rows = []  # (job, lpvox s, peer label, peer s, audio s, lpvox rss)

    def pair(job, lp_cmd, lp_out, peers, audio_s):
        cmds = [("lpvox", lp_cmd, lp_out)] + peers
        r = median_pairs(cmds, args.runs)
        for label, _, _ in peers:
            rows.append((job, r["lpvox"], label, r[label], audio_s))
        if not peers:
            rows.append((job, r["lpvox"], None, None, audio_s))

    if "analyze" in only:
        praat = [("Praat To LPC (autocorrelation) 24",
                  ["praat", "--run", praat_lpc, x10], None)]
        pair("analyze (20 kHz, JSON)", [lp, "analyze", x10, "-o", out("an.json")],
             out("an.json"), praat, 600)
        pair("analyze --formants (JSON)",
             [lp, "analyze", x10, "--formants", "-o", out("anf.json")], out("anf.json"),
             praat, 600)
    if "resynth" in only:
        pair("resynth --excitation residual",
             [lp, "resynth", x10, "--excitation", "residual", "-o", out("rs.wav")], out("rs.wav"),
             [("Praat Filter (inverse) + Filter",
               ["praat", "--run", praat_rs, x10, out("praat-rs.wav")], out("praat-rs.wav"))],
             600)
    if "stretch" in only:
        pair("stretch --tempo 0.6667",
             [lp, "stretch", x10, "--tempo", "0.6667", "-o", out("st.wav")], out("st.wav"),
             [("soundstretch -tempo=-33.3 -speech",
               ["soundstretch", x10, out("ss.wav"), "-tempo=-33.3", "-speech"], out("ss.wav")),
              ("sox tempo -s 0.6667",
               ["sox", x10, out("sox.wav"), "tempo", "-s", "0.6667"], out("sox.wav")),
              ("rubberband -t 1.5 (R2)",
               ["rubberband", "-t", "1.5", x10, out("rb.wav")], out("rb.wav"))], 600)
    if "robot" in only:
        pair("robot", [lp, "robot", x10, "-o", out("rob.wav")], out("rob.wav"), [], 600)
    if "vocoder" in only:
        pair("resynth --excitation vocoder",
             [lp, "resynth", x10, "--excitation", "vocoder", "-o", out("voc.wav")],
             out("voc.wav"), [], 600)
    if "lipsync" in only:
        x20 = make_input(work, 1200)
        pair("lipsync -f json, 1200 s", [lp, "lipsync", x20, "-f", "json", "-o", out("ls.json")],
             out("ls.json"), [], 1200)
        pair("lipsync -f rhubarb-tsv, 1200 s",
             [lp, "lipsync", x20, "-f", "rhubarb-tsv", "-o", out("ls.tsv")], out("ls.tsv"), [],
             1200)

    print(f"CPU time (user+sys), whole process, median of {args.runs}; input {x10} (600 s)")
    print("| job | lpvox | × real time | peak RSS | peer | peer CPU | lpvox ÷ peer |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for job, (t, m, ts), label, peer, audio_s in rows:
        if label is None:
            print(f"| `{job}` | {t:.3f} s | {audio_s / t:.0f}× | {m:.0f} MB | | | |")
        else:
            pt = peer[0]
            print(f"| `{job}` | {t:.3f} s | {audio_s / t:.0f}× | {m:.0f} MB | {label} | "
                  f"{pt:.3f} s | {t / pt:.2f} |")
        if args.json:
            print(json.dumps({"job": job, "lpvox_s": ts, "peer": label,
                              "peer_s": peer[2] if peer else None, "audio_s": audio_s}))
    if not args.work:
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
