#!/usr/bin/env python3
"""Which segments cost a round trip its PESQ: the round trip's output spliced into the input
over one class of phone only (silence, unvoiced consonants, voiced), 10 ms Hann cross-fades.

    /tmp/stretch/venv/bin/python scripts/stretch_splice.py INPUT.wav ROUNDTRIP.wav

INPUT must be a file of the shared set (its phone alignment is read from ../align/UTT.tsv
beside its wav/ folder). Prints PESQ-WB of the whole round trip (after lag alignment), of
"only CLASS" (the round trip over that class, the input elsewhere) and "all but CLASS".
Set-up: see scripts/stretch_bench.py.
"""
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "..", "shared", "tools", "peers"))
import peercommon as pc  # noqa: E402

x, fs = pc.load_mono(sys.argv[1])
y, yfs = pc.load_mono(sys.argv[2])
y = pc.resample(y, yfs, fs)
x, y, lag = pc.align(x, y, fs)
utt = os.path.basename(sys.argv[1])[:-4]
root = os.path.dirname(os.path.dirname(sys.argv[1]))
with open(os.path.join(root, "align", utt + ".tsv")) as fh:
    rows = [line.strip().split("\t") for line in fh][1:]
UNVOICED = {"S", "SH", "F", "TH", "HH", "P", "T", "K", "CH"}
# 0 silence, 1 unvoiced consonant, 2 voiced
cls = np.zeros(len(x), dtype=int)
for r in rows:
    s0, s1, phone = int(float(r[0]) * fs), int(float(r[1]) * fs), r[2]
    cls[s0:s1] = 0 if phone == "sil" else (1 if phone in UNVOICED else 2)


def smooth(mask):
    k = np.hanning(int(0.01 * fs) + 1)
    return np.convolve(mask.astype(float), k / k.sum(), "same")


print("all %.3f" % pc.pesq_scores(x, y, fs)["pesq_wb"])
for name, c in (("silence", 0), ("unvoiced", 1), ("voiced", 2)):
    m = smooth(cls == c)
    only = pc.pesq_scores(x, m * y + (1 - m) * x, fs)["pesq_wb"]
    but = pc.pesq_scores(x, (1 - m) * y + m * x, fs)["pesq_wb"]
    print("only %-8s %.3f   all but %.3f" % (name, only, but))
