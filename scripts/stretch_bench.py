#!/usr/bin/env python3
"""Time-stretch and pitch-change round trips: lpvox beside sox, SoundTouch and Rubber Band.

Set-up (once; Debian packages sox, libsox-fmt-all, soundstretch, rubberband-cli; for the
held-out speech also espeak-ng, festival, festvox-kallpc16k, festvox-us-slt-hts, flite and
optionally alsa-utils and codec2-examples, whose recordings are real speech):

    python3 -m venv /tmp/stretch/venv
    /tmp/stretch/venv/bin/pip install numpy scipy soundfile pesq pystoi praat-parselmouth
    cargo build --release

Usage (repo root):

    /tmp/stretch/venv/bin/python scripts/stretch_bench.py [WAV|DIR ...] [--per-speaker]
        [--rows 0.95,0.8,0.5,pitch1.2] [--methods lpvox,sox,soundstretch,rb_r2,rb_r3]
        [--variant LABEL='LPVOX ARGS' ...] [--files-per-speaker N] [--json OUT.jsonl]
    /tmp/stretch/venv/bin/python scripts/stretch_bench.py --make-heldout /tmp/stretch/heldout
    /tmp/stretch/venv/bin/python scripts/stretch_bench.py /tmp/stretch/heldout --per-speaker

With no WAV or DIR it reads the shared speech set (../shared/data/speech, or
$LPVOX_SPEECH_DIR: 79 files of 7 speakers, grouped by speaker from each folder's
metadata.tsv); files elsewhere are grouped by their name up to the last `_` (the held-out set
is written as VOICE_N.wav). Nothing is written to the repository; audio goes to a temporary
folder.

Rows: `T` is a tempo round trip, the input stretched by tempo T (0.95: 5 % longer) and the
result by 1/T; `pitchS` a pitch round trip, F0 x S then x 1/S. Methods and their commands:

    lpvox         lpvox stretch IN -o OUT --tempo T --output-rate input   (resynth --pitch-scale S)
    lpvox_vocoder the same with --excitation vocoder
    sox           sox -R IN OUT tempo -s T                  (pitch: sox -R IN OUT pitch CENTS)
    soundstretch  soundstretch IN OUT -tempo=P -speech       (pitch: -pitch=SEMITONES -speech)
    rb_r2         rubberband -q -T T IN OUT                 (pitch: -p SEMITONES; R2, the default)
    rb_r3         rubberband -q -3 -T T IN OUT              (R3, "finer")
    rb_r3f        rubberband -q -3 -F ...                   (R3 with its formants kept: -F)
    --variant NAME='ARGS': lpvox with extra flags (e.g. --variant hop5='--analysis-fps 200')

Scores, every one measured against the input:

    pesq     PESQ wide-band of the round trip, after lag alignment (../shared/tools/peers/
             peercommon.py: align, pesq_scores)
    stoi     STOI of the round trip (same alignment)
    f0       after ONE stretch: Praat F0 (10 ms) of the output at time t over the input's at
             t * T (frame-aligned, lpc-facts.md), divided by the target (1, or S): the median
             ratio, and the share of frames voiced in both within +-2 %
    len_ms   after one stretch: output duration - input duration / T, milliseconds
    warp     pitch rows, after one change: the frequency warp of the LPC envelope (order 18,
             pre-emphasised, frames Praat calls voiced in both) that best maps the input's onto
             the output's, median; 1.00 = formants kept, S = formants moved with the pitch
    step     after one stretch: the largest sample-to-sample step of the output over the
             input's (clicks make it > 1)

The table prints medians over files (per speaker with --per-speaker, then the median over
speakers). Peer results are cached in --cache (default /tmp/stretch/bench-cache.jsonl) keyed
by method, row, file and the file's size and modification time; lpvox is always run.
"""
import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

import shared_speech

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared"))
PEERS = os.path.join(SHARED, "tools", "peers")
sys.path.insert(0, PEERS)
import numpy as np  # noqa: E402
import peercommon as pc  # noqa: E402

SPEECH = os.environ.get("LPVOX_SPEECH_DIR") or os.path.join(SHARED, "data", "speech")
PEER_METHODS = ["sox", "soundstretch", "rb_r2", "rb_r3"]
DEFAULT_METHODS = ["lpvox"] + PEER_METHODS
DEFAULT_ROWS = ["0.95", "0.8", "0.5", "pitch1.2"]
PEER_LABELS = {"sox": "sox tempo -s / pitch", "soundstretch": "soundstretch -speech",
               "rb_r2": "Rubber Band R2", "rb_r3": "Rubber Band R3",
               "rb_r3f": "Rubber Band R3 -F"}


# ------------------------------------------------------------------------------- commands

def lpvox_argv(lpvox, extra, src, dst, tempo=None, pitch=None):
    if pitch is not None:
        cmd = [lpvox, "resynth", src, "-o", dst, "--pitch-scale", "%.9f" % pitch]
    else:
        cmd = [lpvox, "stretch", src, "-o", dst, "--tempo", "%.9f" % tempo]
    return cmd + ["--output-rate", "input", "-q"] + extra


def peer_argv(method, src, dst, tempo=None, pitch=None):
    semitones = 12.0 * math.log2(pitch) if pitch is not None else None
    if method == "sox":
        if pitch is not None:
            return ["sox", "-R", src, dst, "pitch", "%.4f" % (100.0 * semitones)]
        return ["sox", "-R", src, dst, "tempo", "-s", "%.9f" % tempo]
    if method == "soundstretch":
        if pitch is not None:
            return ["soundstretch", src, dst, "-pitch=%.6f" % semitones, "-speech"]
        return ["soundstretch", src, dst, "-tempo=%.6f" % (100.0 * tempo - 100.0), "-speech"]
    if method in ("rb_r2", "rb_r3", "rb_r3f"):
        engine = {"rb_r2": [], "rb_r3": ["-3"], "rb_r3f": ["-3", "-F"]}[method]
        if pitch is not None:
            return ["rubberband", "-q"] + engine + ["-p", "%.6f" % semitones, src, dst]
        return ["rubberband", "-q"] + engine + ["-T", "%.9f" % tempo, src, dst]
    raise ValueError(method)


def method_argv(method, variants, lpvox, src, dst, tempo=None, pitch=None):
    if method == "lpvox":
        return lpvox_argv(lpvox, [], src, dst, tempo, pitch)
    if method == "lpvox_vocoder":
        return lpvox_argv(lpvox, ["--excitation", "vocoder"], src, dst, tempo, pitch)
    if method in variants:
        return lpvox_argv(lpvox, variants[method], src, dst, tempo, pitch)
    return peer_argv(method, src, dst, tempo, pitch)


def parse_row(row):
    """'0.8' -> (tempo 0.8, None); 'pitch1.2' -> (None, 1.2)."""
    if row.startswith("pitch"):
        return None, float(row[5:])
    return float(row), None


# -------------------------------------------------------------------------------- metrics

def aligned_f0(x, fs, y, yfs, tempo, target):
    """Praat F0 of output frame t over the input's at t * tempo (both voiced), over target:
    (median ratio, share within 2 %)."""
    import parselmouth
    pi = parselmouth.Sound(x, sampling_frequency=fs).to_pitch(time_step=0.01)
    po = parselmouth.Sound(y, sampling_frequency=yfs).to_pitch(time_step=0.01)
    fi, ti = pi.selected_array["frequency"], pi.xs()
    fo, to = po.selected_array["frequency"], po.xs()
    j = np.clip(np.round((to * tempo - ti[0]) / 0.01).astype(int), 0, len(fi) - 1)
    both = (fo > 0) & (fi[j] > 0)
    if both.sum() < 5:
        return None, None
    r = fo[both] / fi[j][both] / target
    return float(np.median(r)), float(np.mean(np.abs(r - 1.0) <= 0.02))


def lpc_envelopes(x, fs, times, order=18, win_s=0.03, nfft=1024):
    """Log LPC envelopes (dB, order 18, pre-emphasised, Hann window) at `times` (s)."""
    from scipy.linalg import solve_toeplitz
    n = int(win_s * fs)
    w = np.hanning(n)
    xe = np.append(x[0], x[1:] - 0.97 * x[:-1])
    out = []
    for t in times:
        c = int(t * fs)
        seg = xe[max(c - n // 2, 0):max(c - n // 2, 0) + n]
        if len(seg) < n:
            out.append(None)
            continue
        s = seg * w
        r = np.correlate(s, s, "full")[n - 1:n + order]
        if r[0] <= 1e-12:
            out.append(None)
            continue
        r[0] *= 1.0 + 1e-6
        a = solve_toeplitz(r[:order], r[1:order + 1])
        A = np.fft.rfft(np.concatenate([[1.0], -a]), nfft)
        out.append(-20.0 * np.log10(np.maximum(np.abs(A), 1e-9)))
    return out


def envelope_warp(x, fs, y, yfs, tempo=1.0):
    """The warp alpha (0.7-1.4) with out_env(f) ~ in_env(f / alpha) over 300-5000 Hz (mean
    removed), median over frames Praat calls voiced in both."""
    import parselmouth
    y = pc.resample(y, yfs, fs)
    pi = parselmouth.Sound(x, sampling_frequency=fs).to_pitch(time_step=0.01)
    po = parselmouth.Sound(y, sampling_frequency=fs).to_pitch(time_step=0.01)
    fi, ti = pi.selected_array["frequency"], pi.xs()
    fo, to = po.selected_array["frequency"], po.xs()
    j = np.clip(np.round((to * tempo - ti[0]) / 0.01).astype(int), 0, len(fi) - 1)
    both = np.nonzero((fo > 0) & (fi[j] > 0))[0][::2]
    if len(both) < 5:
        return None
    nfft = 1024
    freqs = np.arange(nfft // 2 + 1) * fs / nfft
    band = (freqs >= 300) & (freqs <= 5000)
    alphas = np.exp(np.linspace(math.log(0.7), math.log(1.4), 141))
    e_in = lpc_envelopes(x, fs, ti[j[both]])
    e_out = lpc_envelopes(y, fs, to[both])
    best = []
    for a_env, b_env in zip(e_in, e_out):
        if a_env is None or b_env is None:
            continue
        target = b_env[band] - b_env[band].mean()
        errs = []
        for al in alphas:
            warped = np.interp(freqs[band] / al, freqs, a_env)
            errs.append(np.mean((warped - warped.mean() - target) ** 2))
        best.append(alphas[int(np.argmin(errs))])
    return float(np.median(best)) if best else None


def max_step(x):
    return float(np.max(np.abs(np.diff(x)))) if len(x) > 1 else 0.0


def score(x, fs, fwd, back, tempo, pitch):
    y, yfs = pc.load_mono(back)
    y = pc.resample(y, yfs, fs)
    ra, da, lag = pc.align(x, y, fs)
    q = pc.pesq_scores(ra, da, fs)
    s = pc.stoi_scores(ra, da, fs)
    f, ffs = pc.load_mono(fwd)
    t = tempo if tempo is not None else 1.0
    target = pitch if pitch is not None else 1.0
    f0r, f0w = aligned_f0(x, fs, f, ffs, t, target)
    out = {"pesq": q.get("pesq_wb"), "stoi": s.get("stoi"), "lag": lag,
           "f0": f0r, "f0_2pct": f0w,
           "len_ms": 1000.0 * (len(f) / ffs - len(x) / fs / t),
           "step": max_step(pc.resample(f, ffs, fs)) * t / max(max_step(x), 1e-12)}
    if pitch is not None:
        out["warp"] = envelope_warp(x, fs, f, ffs)
    return out


# ----------------------------------------------------------------------------- the files

def shared_files(root):
    """(path, speaker) for every file of the shared set, from the metadata tables."""
    return [(u["wav"], u["speaker"]) for u in shared_speech.utterances(root)
            if os.path.isfile(u["wav"])]


def files_of(args):
    if not args:
        if not os.path.isdir(SPEECH):
            sys.exit("no speech set at %s (set LPVOX_SPEECH_DIR or name files)" % SPEECH)
        return shared_files(SPEECH)
    out = []
    for a in args:
        if os.path.isdir(a):
            if any(os.path.isfile(os.path.join(a, d, "metadata.tsv")) for d in os.listdir(a)):
                out += shared_files(a)
                continue
            for name in sorted(os.listdir(a)):
                if name.endswith(".wav"):
                    out.append((os.path.join(a, name), speaker_of(name)))
        else:
            out.append((a, speaker_of(os.path.basename(a))))
    return out


def speaker_of(name):
    stem = os.path.splitext(name)[0]
    return stem.rsplit("_", 1)[0] if "_" in stem else stem


# ----------------------------------------------------------------------- held-out speech

HELDOUT_TEXT = [
    "The north wind and the sun were disputing which was the stronger, when a traveler came "
    "along wrapped in a warm cloak.",
    "They agreed that the one who first succeeded in making the traveler take his cloak off "
    "should be considered stronger than the other.",
    "Then the north wind blew as hard as he could, but the more he blew the more closely did "
    "the traveler fold his cloak around him.",
    "When the sunlight strikes raindrops in the air, they act as a prism and form a rainbow.",
    "People look, but no one ever finds it. Linear prediction models the vocal tract as an "
    "all pole filter.",
]


def make_heldout(out):
    """Speech no one tuned to, 16 kHz mono 16-bit, as VOICE_N.wav in `out`: espeak-ng (two
    voices), festival kal_diphone and HTS slt, flite kal16, awb, rms and slt (the
    peers' make_test_speech.sh text), and the real recordings that Debian packages ship
    (alsa-utils' voice prompts, codec2-examples' speech_orig_16k), cut at pauses."""
    os.makedirs(out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="heldout_")

    def to16k(src, dst, extra=()):
        subprocess.run(["sox", "-R", src, "-b", "16", "-c", "1", dst, "gain", "-3", "rate",
                        "-v", "16000", "gain", "-n", "-1"] + list(extra), check=True)

    voices = []
    if shutil.which("espeak-ng"):
        voices += [("espeak_us", ["espeak-ng", "-v", "en-us", "-s", "160", "-w", "{raw}", "{text}"]),
                   ("espeak_f3", ["espeak-ng", "-v", "en-us+f3", "-s", "150", "-w", "{raw}",
                                  "{text}"])]
    if shutil.which("flite"):
        for v in ("kal16", "awb", "rms", "slt"):
            voices.append(("flite_" + v, ["flite", "-voice", v, "-t", "{text}", "-o", "{raw}"]))
    if shutil.which("text2wave"):
        for v, name in (("kal_diphone", "festival_kal"), ("cmu_us_slt_arctic_hts", "festival_slt")):
            voices.append((name, ["text2wave", "-eval", "(voice_%s)" % v, "{txtfile}", "-o",
                                  "{raw}"]))
    written = []
    for name, tmpl in voices:
        for i, text in enumerate(HELDOUT_TEXT):
            raw = os.path.join(work, "%s_%d_raw.wav" % (name, i))
            txtfile = os.path.join(work, "t%d.txt" % i)
            with open(txtfile, "w") as fh:
                fh.write(text + "\n")
            argv = [a.format(raw=raw, text=text, txtfile=txtfile) for a in tmpl]
            r = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            if r.returncode != 0 or not os.path.isfile(raw):
                print("skipped %s: %s failed" % (name, argv[0]), file=sys.stderr)
                break
            dst = os.path.join(out, "%s_%d.wav" % (name, i + 1))
            to16k(raw, dst)
            written.append(dst)
    alsa = "/usr/share/sounds/alsa"
    prompts = ["Front_Center", "Front_Left", "Front_Right", "Rear_Center", "Rear_Left",
               "Rear_Right", "Side_Left", "Side_Right"]
    if os.path.isfile(os.path.join(alsa, "Front_Center.wav")):
        # Real speech, one studio voice: two files of four prompts each.
        for k in range(2):
            srcs = [os.path.join(alsa, p + ".wav") for p in prompts[4 * k:4 * k + 4]]
            dst = os.path.join(out, "alsa_%d.wav" % (k + 1))
            subprocess.run(["sox", "-R"] + srcs + ["-b", "16", "-c", "1", dst, "gain", "-3",
                                                   "rate", "-v", "16000", "gain", "-n", "-1"],
                           check=True)
            written.append(dst)
    codec2 = "/usr/share/codec2/raw/speech_orig_16k.wav"
    if os.path.isfile(codec2):
        # Real speech, one male voice (about 30 s): cut into pieces of about 6 s.
        dur = float(subprocess.run(["soxi", "-D", codec2], capture_output=True,
                                   text=True).stdout)
        k = 0
        for start in np.arange(0.0, dur - 3.0, 6.0):
            k += 1
            dst = os.path.join(out, "codec2_%d.wav" % k)
            to16k(codec2, dst, ["trim", "%.3f" % start, "6"])
            written.append(dst)
    shutil.rmtree(work, ignore_errors=True)
    print("wrote %d files to %s" % (len(written), out))


# ------------------------------------------------------------------------------- the run

def file_key(path):
    st = os.stat(path)
    return "%s|%d|%d" % (os.path.abspath(path), st.st_size, int(st.st_mtime))


def one(job):
    path, method, row, argv_fwd_bwd = job
    tempo, pitch = parse_row(row)
    x, fs = pc.load_mono(path)
    with tempfile.TemporaryDirectory(prefix="sb_") as tmp:
        fwd = os.path.join(tmp, "fwd.wav")
        back = os.path.join(tmp, "back.wav")
        a, b = argv_fwd_bwd(fwd, back)
        for cmd in (a, b):
            r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            if r.returncode != 0:
                return {"error": "%s: %s" % (" ".join(cmd[:2]), r.stderr.decode()[-200:])}
        return score(x, fs, fwd, back, tempo, pitch)


class Job:
    """A picklable forward+backward command pair."""

    def __init__(self, method, variants, lpvox, path, row):
        self.method, self.variants, self.lpvox, self.path, self.row = (
            method, variants, lpvox, path, row)

    def __call__(self, fwd, back):
        tempo, pitch = parse_row(self.row)
        m, v, lp = self.method, self.variants, self.lpvox
        if pitch is not None:
            return (method_argv(m, v, lp, self.path, fwd, pitch=pitch),
                    method_argv(m, v, lp, fwd, back, pitch=1.0 / pitch))
        return (method_argv(m, v, lp, self.path, fwd, tempo=tempo),
                method_argv(m, v, lp, fwd, back, tempo=1.0 / tempo))


def med(v):
    v = [x for x in v if x is not None]
    return statistics.median(v) if v else None


def fmt(v, key):
    if v is None:
        return "-"
    if key in ("pesq",):
        return "%.2f" % v
    if key in ("stoi", "f0", "f0_2pct", "warp", "step"):
        return "%.3f" % v if key != "f0_2pct" else "%.2f" % v
    if key == "len_ms":
        return "%+.1f" % v
    return "%.3g" % v


def print_tables(results, files, methods, rows, per_speaker, keys):
    speakers = sorted({s for _, s in files})
    by_file = {p: s for p, s in files}
    print("\n%d files, %d speakers; medians over files (over speakers' medians in "
          "brackets when --per-speaker)" % (len(files), len(speakers)))
    for key in keys:
        print("\n%s | %s" % (key, " | ".join(methods)))
        print("| row | " + " | ".join(methods) + " |")
        print("|---" * (len(methods) + 1) + "|")
        for row in rows:
            cells = []
            vals = {}
            for m in methods:
                v = [r.get(key) for (p, mm, rr), r in results.items() if mm == m and rr == row]
                vals[m] = med(v)
            peers = [vals[m] for m in methods if m in PEER_METHODS and vals[m] is not None]
            best = max(peers) if peers and key in ("pesq", "stoi") else None
            for m in methods:
                c = fmt(vals[m], key)
                if best is not None and vals[m] is not None and vals[m] >= best:
                    c = "**%s**" % c
                cells.append(c)
            print("| %s | %s |" % (row, " | ".join(cells)))
    if not per_speaker:
        return
    for row in rows:
        for key in ("pesq",):
            print("\n%s, row %s, per speaker (n files)" % (key, row))
            print("| speaker | " + " | ".join(methods) + " | lpvox - best peer |")
            print("|---" * (len(methods) + 2) + "|")
            for spk in speakers:
                vals = {}
                for m in methods:
                    v = [r.get(key) for (p, mm, rr), r in results.items()
                         if mm == m and rr == row and by_file[p] == spk]
                    vals[m] = med(v)
                n = sum(1 for p, s in files if s == spk)
                peers = [vals[m] for m in methods if m in PEER_METHODS and vals[m] is not None]
                lead = methods[0]
                diff = (vals[lead] - max(peers)) if peers and vals[lead] is not None else None
                print("| %s (%d) | %s | %s |" % (spk, n, " | ".join(fmt(vals[m], key)
                                                                    for m in methods),
                                                 "%+.2f" % diff if diff is not None else "-"))


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="*", help="WAV files or folders (default: the shared set)")
    ap.add_argument("--lpvox", default=os.path.join(ROOT, "target", "release", "lpvox"))
    ap.add_argument("--rows", default=",".join(DEFAULT_ROWS))
    ap.add_argument("--methods", default=None,
                    help="comma-separated (default lpvox,sox,soundstretch,rb_r2,rb_r3 and the "
                         "variants)")
    ap.add_argument("--variant", action="append", default=[],
                    help="NAME='extra lpvox flags': another lpvox row")
    ap.add_argument("--files-per-speaker", type=int, default=0,
                    help="only the first N files of each speaker (0: all)")
    ap.add_argument("--per-speaker", action="store_true")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--cache", default="/tmp/stretch/bench-cache.jsonl")
    ap.add_argument("--json", default=None, help="append every result as a JSON line here")
    ap.add_argument("--keys", default="pesq,stoi,f0,f0_2pct,len_ms,warp,step")
    ap.add_argument("--make-heldout", metavar="DIR", default=None,
                    help="write the held-out speech to DIR and exit")
    a = ap.parse_args()
    if a.make_heldout:
        make_heldout(a.make_heldout)
        return
    variants = {}
    for v in a.variant:
        name, _, args = v.partition("=")
        variants[name] = args.split()
    methods = (a.methods.split(",") if a.methods
               else ["lpvox"] + list(variants) + PEER_METHODS)
    rows = a.rows.split(",")
    files = files_of(a.inputs)
    if a.files_per_speaker:
        seen = {}
        keep = []
        for p, s in files:
            seen[s] = seen.get(s, 0) + 1
            if seen[s] <= a.files_per_speaker:
                keep.append((p, s))
        files = keep
    cache = {}
    if a.cache and os.path.isfile(a.cache):
        with open(a.cache) as fh:
            for line in fh:
                try:
                    e = json.loads(line)
                    cache[e["key"]] = e["result"]
                except (ValueError, KeyError):
                    pass
    versions = hashlib.sha1("".join(pc.tool_version(c) for c in (
        ["sox", "--version"], ["rubberband", "--version"])).encode()).hexdigest()[:8]
    results, todo = {}, []
    for p, _ in files:
        for m in methods:
            for row in rows:
                key = "%s|%s|%s|%s" % (m, row, file_key(p), versions)
                if m in PEER_METHODS and key in cache:
                    results[(p, m, row)] = cache[key]
                else:
                    todo.append(((p, m, row), key,
                                 (p, m, row, Job(m, variants, a.lpvox, p, row))))
    print("%d round trips to run (%d cached)" % (len(todo), len(results)), file=sys.stderr)
    with cf.ProcessPoolExecutor(max_workers=max(a.jobs, 1)) as ex:
        futs = {ex.submit(one, job): (ident, key) for ident, key, job in todo}
        done = 0
        for fut in cf.as_completed(futs):
            ident, key = futs[fut]
            r = fut.result()
            results[ident] = r
            done += 1
            if "error" in r:
                print("error %s: %s" % (ident, r["error"]), file=sys.stderr)
            elif ident[1] in PEER_METHODS and a.cache:
                with open(a.cache, "a") as fh:
                    fh.write(json.dumps({"key": key, "result": r}) + "\n")
            if a.json:
                with open(a.json, "a") as fh:
                    fh.write(json.dumps({"file": ident[0], "method": ident[1], "row": ident[2],
                                         **r}) + "\n")
            if done % 50 == 0:
                print("%d/%d" % (done, len(todo)), file=sys.stderr)
    print_tables(results, files, methods, rows, a.per_speaker, a.keys.split(","))


if __name__ == "__main__":
    main()
