#!/usr/bin/env python3
"""Latency of `lpvox lipsync --live`: every line's emittedAt - time over WAV files piped in.

  python3 scripts/live_latency.py --lookaheads 80,0 FILE.wav...   (after cargo build --release)
Prints per look-ahead the line count, the p50/p99/p100 of emittedAt - time and the bound
(look-ahead + one 10 ms analysis hop), and fails if any line exceeds it.
"""
import argparse
import json
import os
import subprocess
import sys

LPVOX = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                     'target', 'release', 'lpvox')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--lookaheads', default='80,0')
    ap.add_argument('files', nargs='+')
    args = ap.parse_args()
    ok = True
    for la in args.lookaheads.split(','):
        lat = []
        for f in args.files:
            with open(f, 'rb') as inp:
                r = subprocess.run([LPVOX, 'lipsync', '--live', '--lookahead-ms', la], stdin=inp,
                                   capture_output=True, text=True, check=True)
            for line in r.stdout.splitlines():
                o = json.loads(line)
                lat.append(o['emittedAt'] - o['time'])
        lat.sort()
        q = lambda p: lat[min(len(lat) - 1, int(p * (len(lat) - 1) + 0.5))]
        bound = float(la) / 1000 + 0.010
        # Times and positions are printed to 0.1 ms.
        over = sum(1 for v in lat if v > bound + 1e-4)
        ok &= over == 0
        print('look-ahead %s ms: %d lines from %d files; emittedAt - time p50 %.1f ms, p99 %.1f ms, '
              'p100 %.1f ms; bound %.1f ms; %d over' % (la, len(lat), len(args.files), 1000 * q(0.5),
                                                        1000 * q(0.99), 1000 * lat[-1], 1000 * bound, over))
    sys.exit(0 if ok else 1)


if __name__ == '__main__':
    main()
