#!/usr/bin/env python3
"""Quality of lpvox resynthesis on real speech, beside the peer vocoders.

Usage (from the repo root, with the peers' venv):
  /tmp/peers/venv/bin/python scripts/synth_quality.py [--lpvox target/release/lpvox]
      [--label NAME -- LPVOX_RESYNTH_ARGS ...] [--peers praat_pulse,codec2,world_dio,world_harvest]
      [--files FILE ...] [--mcd] [--json OUT.jsonl]

Every method runs on the same 16 kHz files (default: 16 utterances, 7 speakers, from
../shared/data/speech) and is scored against the input with the peers' own metric code
(../shared/tools/peers/peercommon.py: PESQ wide-band and narrow-band, STOI, optional MCD), with
no lag alignment (every method here is zero-latency except Codec 2, which bench_codec2.py
aligns itself). lpvox writes at its analysis rate (20 kHz by default); the metric code resamples
to the reference rate with scipy's resample_poly.

Peers are run through the scripts in ../shared/tools/peers (bench_lpc_resynth.py for Praat's
LPC with pulse/noise excitation, bench_codec2.py for Codec 2 at 3200 bit/s, bench_world.py for
WORLD), one process per file, and cached in /tmp/lpvox-peer-cache.jsonl.

Several lpvox configurations can be compared in one run: repeat `--label NAME -- ARGS` groups,
e.g.  --label impulse -- --excitation vocoder --pulse impulse --label glottal -- --excitation vocoder
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHARED = os.path.normpath(os.path.join(ROOT, "..", "shared"))
PEERS = os.path.join(SHARED, "tools", "peers")
sys.path.insert(0, PEERS)
import peercommon as pc  # noqa: E402

SPEECH = os.path.join(SHARED, "data", "speech")
DEFAULT_FILES = [
    "vctk-4spk/wav/p225_003.wav", "vctk-4spk/wav/p225_008.wav",
    "vctk-4spk/wav/p226_003.wav", "vctk-4spk/wav/p226_008.wav",
    "vctk-4spk/wav/p227_003.wav", "vctk-4spk/wav/p227_008.wav",
    "vctk-4spk/wav/p228_003.wav", "vctk-4spk/wav/p228_008.wav",
    "cmu-arctic-samples/wav/aew_arctic_a0001.wav", "cmu-arctic-samples/wav/aew_arctic_a0002.wav",
    "cmu-arctic-samples/wav/axb_arctic_a0004.wav", "cmu-arctic-samples/wav/axb_arctic_a0005.wav",
    "mfa-testdata-male/wav/mfa_apex.wav", "mfa-testdata-male/wav/mfa_bottle.wav",
    "mfa-testdata-male/wav/mfa_thoughts.wav", "mfa-testdata-male/wav/mfa_words.wav",
]
CACHE = "/tmp/lpvox-peer-cache.jsonl"
METRICS = ("pesq_wb", "pesq_nb", "stoi", "mcd_db")


def parse_groups(argv):
    """Split `--label NAME -- ARGS...` groups off the command line."""
    groups, rest, i = [], [], 0
    while i < len(argv):
        if argv[i] == "--label":
            name = argv[i + 1]
            i += 2
            if i < len(argv) and argv[i] == "--":
                i += 1
            args = []
            while i < len(argv) and argv[i] != "--label":
                args.append(argv[i])
                i += 1
            groups.append((name, args))
        else:
            rest.append(argv[i])
            i += 1
    return groups, rest


def load_cache():
    out = {}
    if os.path.exists(CACHE):
        with open(CACHE) as f:
            for line in f:
                d = json.loads(line)
                out[(d["peer"], d["wav"], d.get("mcd", False))] = d["scores"]
    return out


def save_cache(peer, wav, mcd, scores):
    with open(CACHE, "a") as f:
        f.write(json.dumps({"peer": peer, "wav": wav, "mcd": mcd, "scores": scores}) + "\n")


def run_json(argv):
    p = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, check=True)
    return json.loads(p.stdout.decode().strip().splitlines()[-1])


def peer_scores(peer, wav, mcd, cache):
    key = (peer, wav, mcd)
    if key in cache:
        return cache[key]
    py = sys.executable
    extra = ["--mcd"] if mcd else []
    if peer == "praat_pulse":
        d = run_json([py, os.path.join(PEERS, "bench_lpc_resynth.py"), wav, "--only",
                      "praat_pulse", "--repeats", "1"] + extra)
        r = d["results"]["praat_pulse"]
    elif peer == "codec2":
        d = run_json([py, os.path.join(PEERS, "bench_codec2.py"), wav, "--repeats", "1"])
        r = d["results"]["3200"]["vs_original"]
    elif peer in ("world_dio", "world_harvest"):
        d = run_json([py, os.path.join(PEERS, "bench_world.py"), wav, "--only", peer,
                      "--repeats", "1"] + extra)
        r = d["results"][peer]
    else:
        raise SystemExit("unknown peer %s" % peer)
    scores = {k: r.get(k) for k in METRICS if r.get(k) is not None}
    cache[key] = scores
    save_cache(peer, wav, mcd, scores)
    return scores


def lpvox_scores(binary, args, wav, mcd, tmp):
    out = os.path.join(tmp, "out.wav")
    subprocess.run([binary, "resynth", wav, "-o", out, "--float"] + args, check=True,
                   stderr=subprocess.DEVNULL)
    x, fs = pc.load_mono(wav)
    y, yfs = pc.load_mono(out)
    y = pc.resample(y, yfs, fs)
    q = pc.quality(x, y, fs, do_align=False, do_mcd=mcd)
    return {k: q.get(k) for k in METRICS if q.get(k) is not None}


def main():
    groups, rest = parse_groups(sys.argv[1:])
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lpvox", default=os.path.join(ROOT, "target", "release", "lpvox"))
    ap.add_argument("--peers", default="praat_pulse,codec2")
    ap.add_argument("--files", nargs="*", default=None)
    ap.add_argument("--mcd", action="store_true")
    ap.add_argument("--json", default=None, help="append per-file results here")
    ap.add_argument("--per-file", action="store_true", help="print every file's scores")
    a = ap.parse_args(rest)
    if not groups:
        groups = [("lpvox vocoder", ["--excitation", "vocoder"])]
    files = a.files or [os.path.join(SPEECH, f) for f in DEFAULT_FILES]
    peers = [p for p in a.peers.split(",") if p]
    cache = load_cache()
    table = {}
    with tempfile.TemporaryDirectory() as tmp:
        for wav in files:
            wav = os.path.abspath(wav)
            row = {}
            for name, args in groups:
                row[name] = lpvox_scores(a.lpvox, args, wav, a.mcd, tmp)
            for p in peers:
                row[p] = peer_scores(p, wav, a.mcd, cache)
            for name, scores in row.items():
                table.setdefault(name, []).append(scores)
            if a.per_file:
                print(os.path.basename(wav), json.dumps(row), flush=True)
            if a.json:
                with open(a.json, "a") as f:
                    f.write(json.dumps({"wav": wav, "scores": row}) + "\n")
    cols = [m for m in METRICS if any(m in s for rows in table.values() for s in rows)]
    print("%-28s %s   (n=%d files; median [min-max])" % ("method", "  ".join(
        "%-20s" % c for c in cols), len(files)))
    for name, rows in table.items():
        cells = []
        for c in cols:
            v = [r[c] for r in rows if r.get(c) is not None]
            cells.append("%-20s" % ("%.3f [%.2f-%.2f]" % (statistics.median(v), min(v), max(v))
                                    if v else "-"))
        print("%-28s %s" % (name, "  ".join(cells)))


if __name__ == "__main__":
    main()
