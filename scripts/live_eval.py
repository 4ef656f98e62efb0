#!/usr/bin/env python3
"""Live (real-time) lip-sync accuracy against the offline default, leave-one-speaker-out.

For each cached fold model (a reference set trained without that speaker, from the issue-10
LOSO runs: MODELS/seed-K/<speaker>.json) the speaker's files are lip-synced offline
(`lpvox lipsync --refs FOLD`) and live at each look-ahead (`examples/live_predict.rs`, the
stream's offline mode), and scored with the shared scorer (../shared/tools/eval_lipsync.py).
Prints per look-ahead the mean over speakers and seeds of mouth-shape accuracy, balanced shape
recall and closures caught, and the per-speaker table with --per-speaker.

  cargo build --release --bin lpvox --example live_predict
  python3 scripts/live_eval.py --models /tmp/lm2/models/syn --seeds 1,2 --lookaheads 80,0
  python3 scripts/live_eval.py --models OFFLINE_SETS --live-models CAUSAL_SETS --seeds 1
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import shared_speech
from shared_speech import ROOT, SHARED
SCORER = os.path.join(ROOT, '..', 'shared', 'tools', 'eval_lipsync.py')
LPVOX = os.path.join(ROOT, 'target', 'release', 'lpvox')
PREDICT = os.path.join(ROOT, 'target', 'release', 'examples', 'live_predict')


def speakers():
    """speaker -> list of wav paths, over the shared speech folders."""
    return {s: [u['wav'] for u in rows] for s, rows in shared_speech.speakers().items()}


def score(pred, speaker):
    r = subprocess.run([sys.executable, SCORER, '--data', SHARED, '--pred', pred, '--json',
                        '--speakers', speaker], check=True, capture_output=True, text=True)
    return json.loads(r.stdout)


def metrics(s):
    v = s['viseme']
    return {'shape': v['accuracy'], 'balanced': v['balanced_recall'],
            'closures': s['closures']['caught_rate']}


def short_cues(pred):
    """(mouth cues, cues of one 30 fps frame or less) over a folder's predictions, each file's
    last cue left out (it may be cut by the end)."""
    cues = short = 0
    for name in os.listdir(pred):
        if not name.endswith('.json'):
            continue
        with open(os.path.join(pred, name)) as f:
            cs = json.load(f).get('mouthCues', [])[:-1]
        cues += len(cs)
        short += sum(1 for c in cs if c['end'] - c['start'] < 1.5 / 30)
    return cues, short


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--models', default='/tmp/lm2/models/syn')
    ap.add_argument('--live-models', default=None,
                    help='fold sets for the live rows (default: --models), e.g. sets trained '
                         'with a short right context')
    ap.add_argument('--seeds', default='1,2')
    ap.add_argument('--lookaheads', default='80,0')
    ap.add_argument('--per-speaker', action='store_true')
    ap.add_argument('--min-hold', default=None, help='the live mode\'s minimum hold (default 2)')
    args = ap.parse_args()
    spk = speakers()
    modes = ['offline'] + ['live%s' % l for l in args.lookaheads.split(',')]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds.split(','):
            for speaker, files in sorted(spk.items()):
                def fold_set(models):
                    return os.path.join(models, 'seed-' + seed, speaker + '.json')
                fold = fold_set(args.models)
                live_fold = fold_set(args.live_models or args.models)
                if not (os.path.isfile(fold) and os.path.isfile(live_fold)):
                    print('no fold model', fold, 'or', live_fold, file=sys.stderr)
                    continue
                row = {'seed': seed, 'speaker': speaker}
                for mode in modes:
                    pred = os.path.join(tmp, seed, speaker, mode)
                    os.makedirs(pred, exist_ok=True)
                    if mode == 'offline':
                        subprocess.run([LPVOX, 'lipsync', '--refs', fold, '-f', 'json', '-O', pred]
                                       + files, check=True, capture_output=True)
                    else:
                        hold = ['--min-hold', args.min_hold] if args.min_hold else []
                        subprocess.run([PREDICT] + hold + [live_fold, mode[4:], pred] + files,
                                       check=True)
                    row[mode] = metrics(score(pred, speaker))
                    row[mode]['cues'], row[mode]['short'] = short_cues(pred)
                rows.append(row)
    keys = ['shape', 'balanced', 'closures']
    if args.per_speaker:
        print('seed speaker ' + ' '.join('%s:%s' % (m, k) for m in modes for k in keys))
        for r in rows:
            print(r['seed'], r['speaker'], ' '.join(
                'n/a' if r[m][k] is None else '%.3f' % r[m][k] for m in modes for k in keys))
    print('mean over %d speaker-folds (seeds %s)' % (len(rows), args.seeds))
    def mean(m, k):
        vals = [r[m][k] for r in rows if r[m][k] is not None]
        return sum(vals) / len(vals)
    for m in modes:
        means = {k: mean(m, k) for k in keys}
        diff = ''
        if m != 'offline':
            diff = '  vs offline: ' + ', '.join(
                '%s %+.3f' % (k, means[k] - mean('offline', k)) for k in keys)
        cues = sum(r[m]['cues'] for r in rows)
        short = sum(r[m]['short'] for r in rows)
        print('%-9s shape %.3f  balanced %.3f  closures %.3f%s; single-frame cues %d of %d' % (
            m, means['shape'], means['balanced'], means['closures'], diff, short, cues))


if __name__ == '__main__':
    main()
