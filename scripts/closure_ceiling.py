#!/usr/bin/env python3
"""How far can a decoder take the network's closure evidence? (issue 10)

For each speaker of the shared speech set, its leave-one-speaker-out fold set (MODELS/seed-K/
<speaker>.json, from `lpvox eval --loso --models-dir MODELS`) gives every 10 ms frame a soft
distribution over the mouth shapes: the live stream's weights at a 200 ms look-ahead, which sees
the network's whole context (`examples/live_predict.rs --weights 100`). Thresholding the weight
of A (closed lips) and keeping runs of at least a minimum length gives closure cues; they are
scored as `lpvox eval` and ../shared/tools/eval_lipsync.py score closures (an M/B/P run of
>= 50 ms is caught when a cue overlaps it widened by 20 ms each side; a cue overlapping no M/B/P
run so widened is false). The printed curve is what a decoder reading A's weight alone can
reach; the offline decoder's own point (`lpvox eval`) can be compared with it.

  cargo build --release --example live_predict
  python3 scripts/closure_ceiling.py --models /tmp/lm3/models/synaug --seeds 1

With --breakdown PRED_DIR (the lpvox JSON of `lpvox eval --loso --pred-dir PRED_DIR`) it prints
instead what the decoder's false A cues lie on (the label phone they overlap most) and what the
missed closure runs were drawn as (the cue value covering most of the run).
"""
import argparse
import os
import subprocess
import sys
import tempfile

from shared_speech import ROOT, SHARED, phones, speakers

PREDICT = os.path.join(ROOT, 'target', 'release', 'examples', 'live_predict')
CLOSED = {'M', 'B', 'P'}
FRAME_S = 0.01


def closure_runs(labels):
    """The runs of M/B/P among a file's phone labels (adjacent ones merged), as [start, end]."""
    runs = []
    for start, end, phone in labels:
        if phone in CLOSED:
            if runs and abs(runs[-1][1] - start) < 1e-6:
                runs[-1][1] = end
            else:
                runs.append([start, end])
    return runs


def cues_from(times, a_weights, threshold, min_s):
    """Runs of frames whose A weight exceeds `threshold`, at least `min_s` long."""
    cues, start = [], None
    for i, w in enumerate(a_weights + [0.0]):
        if w > threshold and start is None:
            start = i
        elif w <= threshold and start is not None:
            s, e = times[start], times[i - 1] + FRAME_S
            if e - s >= min_s - 1e-9:
                cues.append((s, e))
            start = None
    return cues


def score(files, threshold, min_s):
    caught = runs_total = cues_total = false = 0
    for runs, times, a in files:
        cues = cues_from(times, a, threshold, min_s)
        for s, e in runs:
            if e - s < 0.05 - 1e-9:
                continue
            runs_total += 1
            caught += any(cs < e + 0.02 and ce > s - 0.02 for cs, ce in cues)
        for cs, ce in cues:
            cues_total += 1
            false += not any(s - 0.02 < ce and e + 0.02 > cs for s, e in runs)
    return caught / max(runs_total, 1), false / max(cues_total, 1), cues_total


def breakdown(pred_dir):
    """False A cues by the phone under them; missed closure runs by the shape drawn."""
    import collections
    import glob
    import json
    under_false, drawn_missed = collections.Counter(), collections.Counter()
    cues_a = runs_total = 0
    for path in glob.glob(os.path.join(pred_dir, '*', '*.json')):
        folder, stem = path.split(os.sep)[-2], os.path.splitext(os.path.basename(path))[0]
        align = os.path.join(SHARED, folder, 'align', stem + '.tsv')
        labels = phones(align)
        runs = closure_runs(labels)
        with open(path) as f:
            cues = json.load(f)['mouthCues']
        for c in cues:
            if c['value'] != 'A':
                continue
            cues_a += 1
            if any(s - 0.02 < c['end'] and e + 0.02 > c['start'] for s, e in runs):
                continue
            overlap = collections.Counter()
            for a, b, p in labels:
                o = min(b, c['end']) - max(a, c['start'])
                if o > 0:
                    overlap[p] += o
            under_false[overlap.most_common(1)[0][0]] += 1
        for s, e in runs:
            if e - s < 0.05 - 1e-9:
                continue
            runs_total += 1
            if any(c['value'] == 'A' and c['start'] < e + 0.02 and c['end'] > s - 0.02 for c in cues):
                continue
            drawn = collections.Counter()
            for c in cues:
                o = min(e, c['end']) - max(s, c['start'])
                if o > 0:
                    drawn[c['value']] += o
            drawn_missed[drawn.most_common(1)[0][0]] += 1
    false_total, missed_total = sum(under_false.values()), sum(drawn_missed.values())
    print(f'A cues {cues_a}, false {false_total}; closure runs {runs_total}, missed {missed_total}')
    print('false A cues by the phone under them:',
          ', '.join(f'{p} {n}' for p, n in under_false.most_common(10)))
    print('missed closures by the shape drawn:',
          ', '.join(f'{p} {n}' for p, n in drawn_missed.most_common()))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--breakdown', metavar='PRED_DIR', help='break down a prediction folder instead')
    ap.add_argument('--models', help='MODELS dir of seed-K/<speaker>.json')
    ap.add_argument('--seeds', default='1', help='comma-separated seeds (default 1)')
    ap.add_argument('--lookahead-ms', default='200')
    args = ap.parse_args()
    if not os.path.isdir(SHARED):
        sys.exit(f'closure_ceiling: the shared speech set is not at {SHARED} (set LPVOX_SPEECH_DIR)')
    if args.breakdown:
        return breakdown(args.breakdown)
    if not args.models:
        sys.exit('closure_ceiling: give --models MODELS (or --breakdown PRED_DIR)')
    if not os.path.isfile(PREDICT):
        sys.exit('closure_ceiling: build the example first: cargo build --release --example live_predict')
    files = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds.split(','):
            for speaker, items in sorted(speakers().items()):
                fold = os.path.join(args.models, f'seed-{seed}', f'{speaker}.json')
                if not os.path.isfile(fold):
                    sys.exit(f'closure_ceiling: no fold set {fold}')
                out = os.path.join(tmp, f'{seed}-{speaker}')
                subprocess.run([PREDICT, '--weights', '100', fold, args.lookahead_ms, out]
                               + [u['wav'] for u in items], check=True)
                for u in items:
                    stem, align = u['utt'], u['align']
                    times, a = [], []
                    with open(os.path.join(out, stem + '.weights.tsv')) as f:
                        for line in f:
                            v = line.split('\t')
                            times.append(float(v[0]))
                            a.append(float(v[1]))
                    files.append((closure_runs(phones(align)), times, a))
    print('shortest cue  A weight >  caught  false  cues')
    for min_s in (0.02, 0.04, 0.06):
        for threshold in (0.2, 0.3, 0.4, 0.5, 0.6, 0.7):
            c, f, n = score(files, threshold, min_s)
            print(f'{1000 * min_s:8.0f} ms  {threshold:10.1f}  {c:6.3f} {f:6.3f} {n:5d}')


if __name__ == '__main__':
    main()
