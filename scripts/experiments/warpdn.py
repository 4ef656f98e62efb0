"""Session-5 pitch experiments (issue 12; docs/stretch-diagnosis.md section 5)."""
import sys, os, subprocess, tempfile, statistics as st
sys.path.insert(0, "/work/shared/tools/peers"); sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import peercommon as pc, stretch_bench as sb
from concurrent.futures import ProcessPoolExecutor
lp = os.environ.get("LPVOX_BIN", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "target", "release", "lpvox"))
files = sb.shared_files(sb.SPEECH); seen = {}; keep = []
for p, s in files:
    seen[s] = seen.get(s, 0) + 1
    if seen[s] <= 2: keep.append(p)
def one(p):
    x, fs = pc.load_mono(p)
    with tempfile.TemporaryDirectory() as t:
        subprocess.run([lp, "resynth", p, "-o", t + "/a.wav", "--pitch-scale", "%.9f" % (1/1.2), "--output-rate", "input", "-q"], check=True)
        y, yfs = pc.load_mono(t + "/a.wav")
    return sb.envelope_warp(x, fs, y, yfs)
with ProcessPoolExecutor(2) as ex: w = list(ex.map(one, keep))
print("warp at x1/1.2: median %.3f, min %.3f max %.3f" % (st.median(w), min(w), max(w)))
