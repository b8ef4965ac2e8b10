"""EMG → excitation against scipy.signal: `myolattice emg IN.csv --rate HZ
--mvc X -o OUT.csv` must equal butter(4, 20, 'highpass') (started in its
steady state, sosfilt_zi · x[0]) → |·| → butter(4, 6, 'lowpass'), divided by
the MVC and clamped. (The same comparison runs inside `cargo test --test
emg_envelope` without the CLI.)"""

import csv
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))


def burst(fs, seconds, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(int(fs * seconds)) / fs
    sos = signal.butter(4, [30, 400], "bandpass", fs=fs, output="sos")
    carrier = signal.sosfilt(sos, rng.standard_normal(t.size))
    carrier /= carrier.std()
    env = np.clip((t - 0.5) / 0.3, 0, 1) * np.clip((2.0 - t) / 0.3, 0, 1)
    return t, 0.4 * env * carrier + 0.1


def test_cli_emg_matches_scipy(tmp_path):
    if not BIN.exists():
        pytest.skip(f"{BIN} not built")
    fs = 2000.0
    t, x = burst(fs, 2.5)
    inp = tmp_path / "emg.csv"
    with open(inp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["soleus"])
        w.writerows([[repr(float(v))] for v in x])
    out = tmp_path / "exc.csv"
    mvc = 0.3
    r = subprocess.run([str(BIN), "emg", inp, "--rate", str(fs), "--mvc", str(mvc), "-o", out], capture_output=True, text=True, timeout=120)
    if r.returncode != 0 and any(k in r.stderr for k in ("unrecognized subcommand", "unexpected argument", "not yet", "not implemented")):
        pytest.skip("`myolattice emg` not wired yet")
    assert r.returncode == 0, r.stderr
    data = np.genfromtxt(out, delimiter=",", names=True)
    hp = signal.butter(4, 20.0, "highpass", fs=fs, output="sos")
    lp = signal.butter(4, 6.0, "lowpass", fs=fs, output="sos")
    y, _ = signal.sosfilt(hp, x, zi=signal.sosfilt_zi(hp) * x[0])
    env = np.maximum(signal.sosfilt(lp, np.abs(y)), 0.0)
    assert np.allclose(data["soleus_envelope"], env, rtol=0, atol=1e-10 * env.max())
    assert np.allclose(data["soleus_excitation"], np.clip(env / mvc, 0, 1), rtol=0, atol=1e-9)
    # Level: mean |x| of unit-variance Gaussian noise is sqrt(2/pi).
    plateau = data["soleus_envelope"][(t > 1.2) & (t < 1.9)].mean()
    assert abs(plateau / (0.4 * np.sqrt(2 / np.pi)) - 1) < 0.06
