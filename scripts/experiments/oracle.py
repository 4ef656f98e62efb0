"""Session-5 pitch experiments (issue 12; docs/stretch-diagnosis.md section 5)."""
import sys, os, subprocess, tempfile
sys.path.insert(0, "/work/shared/tools/peers")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import numpy as np, scipy.signal as ss
import peercommon as pc
import stretch_bench as sb
files = sb.shared_files(sb.SPEECH)
seen = {}; keep = []
for p, s in files:
    seen[s] = seen.get(s, 0) + 1
    if seen[s] <= int(sys.argv[1]): keep.append((p, s))
lp = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "target", "release", "lpvox")
cut = 16000 / 2 / 1.2
sos = ss.butter(10, cut, "low", fs=16000, output="sos")
soh = ss.butter(10, cut, "high", fs=16000, output="sos")
for p, s in keep:
    x, fs = pc.load_mono(p)
    xl = ss.sosfiltfilt(sos, x)
    q_lp = pc.pesq_scores(x, xl, fs)["pesq_wb"]
    with tempfile.TemporaryDirectory() as t:
        a, b = t + "/a.wav", t + "/b.wav"
        subprocess.run([lp, "resynth", p, "-o", a, "--pitch-scale", "1.2", "--output-rate", "input", "-q"], check=True)
        subprocess.run([lp, "resynth", a, "-o", b, "--pitch-scale", "%.9f" % (1/1.2), "--output-rate", "input", "-q"], check=True)
        y, _ = pc.load_mono(b)
    ra, da, lag = pc.align(x, y, fs)
    q = pc.pesq_scores(ra, da, fs)["pesq_wb"]
    # oracle: replace da's band above cut by ra's
    n = min(len(ra), len(da))
    do = ss.sosfiltfilt(sos, da[:n]) + ss.sosfiltfilt(soh, ra[:n])
    qo = pc.pesq_scores(ra[:n], do, fs)["pesq_wb"]
    # how much energy is above cut in y vs x (dB)
    ex = 10*np.log10(np.mean(ss.sosfiltfilt(soh, ra[:n])**2)+1e-20)
    ey = 10*np.log10(np.mean(ss.sosfiltfilt(soh, da[:n])**2)+1e-20)
    print("%-12s %-28s lowpassed-input %.2f  roundtrip %.2f  +oracle-highband %.2f  hb in %.1f dB out %.1f dB" % (s, os.path.basename(p), q_lp, q, qo, ex, ey), flush=True)
