#!/usr/bin/env python3
"""Do m and n separate better in a spectrum that can show zeros than in the LPC envelope? (issue 10)

A nasal's murmur has anti-resonances (zeros) that an all-pole envelope cannot draw, so one
might expect the LPC envelope to blur m with n and an FFT spectrum to keep them apart. This
probe tests that on the shared speech set: every 10 ms frame inside a labelled M or N (15 ms from
its edges) gets 40 mel bands (0-8 kHz, per-utterance mean removed) of either
  lpc  the order-20 autocorrelation LPC envelope of the 25 ms Hamming frame (as lpvox), or
  fft  the frame's own power spectrum (which shows the zeros), or
  both,
optionally with the bands of the frames 30, 60 and 100 ms either side (the transitions). A
class-balanced logistic regression is trained leave-one-speaker-out; printed is the balanced
accuracy (mean of m and n recall) per left-out speaker and its mean.

Needs numpy, scipy and scikit-learn (e.g. a venv: pip install numpy scipy scikit-learn).

  python3 scripts/nasal_probe.py [--context]
"""
import argparse
import os
import sys
import wave

import numpy as np
from scipy.linalg import solve_toeplitz
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from shared_speech import SHARED, phones, utterances

RATE_HZ, WINDOW, HOP, NFFT, ORDER, BANDS = 16000, 400, 160, 512, 20, 40
CONTEXT = (-10, -6, -3, 0, 3, 6, 10)


def mel_filters():
    mel = lambda hz: 2595 * np.log10(1 + hz / 700)
    hz = lambda m: 700 * (10 ** (m / 2595) - 1)
    edges = hz(np.linspace(0, mel(RATE_HZ / 2), BANDS + 2))
    freqs = np.arange(NFFT // 2 + 1) * RATE_HZ / NFFT
    f = np.zeros((BANDS, len(freqs)))
    for b in range(BANDS):
        lo, mid, hi = edges[b:b + 3]
        f[b] = np.clip(np.minimum((freqs - lo) / (mid - lo), (hi - freqs) / (hi - mid)), 0, None)
    return f / (f.sum(1, keepdims=True) + 1e-12)


def band_features(x, filters):
    """Per frame: log mel bands of the LPC envelope and of the power spectrum."""
    x = np.append(x[0], x[1:] - 0.98 * x[:-1])
    window = np.hamming(WINDOW)
    lpc, fft = [], []
    for i in range((len(x) - WINDOW) // HOP + 1):
        frame = x[i * HOP:i * HOP + WINDOW] * window
        r = np.correlate(frame, frame, 'full')[WINDOW - 1:WINDOW + ORDER]
        r[0] = r[0] * (1 + 1e-9) + 1e-12
        a = solve_toeplitz(r[:ORDER], r[1:ORDER + 1])
        gain = max(r[0] - a @ r[1:ORDER + 1], 1e-15)
        envelope = gain / np.abs(np.fft.rfft(np.r_[1, -a], NFFT)) ** 2
        lpc.append(np.log(filters @ envelope + 1e-15))
        fft.append(np.log(filters @ np.abs(np.fft.rfft(frame, NFFT)) ** 2 + 1e-15))
    lpc, fft = np.array(lpc), np.array(fft)
    return lpc - lpc.mean(0), fft - fft.mean(0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--context', action='store_true', help='add the frames 30, 60, 100 ms either side')
    args = ap.parse_args()
    if not os.path.isdir(SHARED):
        sys.exit(f'nasal_probe: the shared speech set is not at {SHARED} (set LPVOX_SPEECH_DIR)')
    filters = mel_filters()
    feats = {'lpc': [], 'fft': []}
    is_m, speaker_of = [], []
    for row in utterances():
        with wave.open(row['wav']) as w:
            x = np.frombuffer(w.readframes(w.getnframes()), dtype=np.int16) / 32768.0
        bands = dict(zip(('lpc', 'fft'), band_features(x, filters)))
        n = len(bands['lpc'])
        for start, end, phone in phones(row['align']):
            if phone not in ('M', 'N'):
                continue
            for t in np.arange(start + 0.015, end - 0.015, 0.01):
                i = int(round((t - 0.0125) / 0.01))
                if not 0 <= i < n:
                    continue
                offsets = CONTEXT if args.context else (0,)
                for k in feats:
                    feats[k].append(np.concatenate(
                        [bands[k][min(max(i + o, 0), n - 1)] for o in offsets]))
                is_m.append(phone == 'M')
                speaker_of.append(row['speaker'])
    y, groups = np.array(is_m), np.array(speaker_of)
    feats = {k: np.array(v) for k, v in feats.items()}
    feats['both'] = np.hstack([feats['lpc'], feats['fft']])
    print(f'frames: m {y.sum()}, n {(~y).sum()}; context: {"yes" if args.context else "no"}')
    for name in ('lpc', 'fft', 'both'):
        scores = []
        for speaker in sorted(set(groups)):
            train, test = groups != speaker, groups == speaker
            scaler = StandardScaler().fit(feats[name][train])
            model = LogisticRegression(C=0.1, max_iter=2000, class_weight='balanced')
            model.fit(scaler.transform(feats[name][train]), y[train])
            pred = model.predict(scaler.transform(feats[name][test]))
            recall_m = pred[y[test]].mean() if y[test].any() else np.nan
            recall_n = (~pred[~y[test]]).mean() if (~y[test]).any() else np.nan
            scores.append((speaker, (recall_m + recall_n) / 2))
        per = ' '.join(f'{s} {b:.2f}' for s, b in scores)
        print(f'{name:4s}  mean {np.nanmean([b for _, b in scores]):.3f}  ({per})')


if __name__ == '__main__':
    main()
