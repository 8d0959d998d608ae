#!/usr/bin/env python3
"""A synthetic road-test record of a creep-groan event, for `groan analyze` to show on a
fresh clone (Python 3, standard library only; deterministic: rerunning it rewrites the
same file, which a test checks).

    python3 assets/road_test/make_road_test.py assets/road_test/synthetic_creep_groan.csv

5 kHz, 3.2 s, two channels, as a road test records them:
- caliper acceleration x [m/s^2]: held (0-0.5 s), breakaway as decaying 180 Hz impulses at
  random intervals of 8-40 ms (0.5-1.1 s), a double-period groan at 40 Hz (a large slip of a
  third of the period, a small one of two thirds, as the paper's stage A; 1.1-1.9 s), a
  single-period stick-slip sawtooth at 86 Hz (stage B; 1.9-2.7 s), held again (2.7-3.2 s);
  noise of 0.03 m/s^2 rms throughout, the slips of amplitude 1 m/s^2.
- microphone [Pa]: the same motion through a resonant path (120 Hz, damping 0.2) scaled
  to about 0.2 Pa, with its own noise of 2 mPa rms.
Not a measurement: the answers are known (`tests/signal_cli.rs` checks them).
"""
import math
import sys

RATE = 5000.0
SPAN = 3.2


class Lcg:
    """The tests' pseudo-random sequence (tests/common/mod.rs), bit for bit."""

    def __init__(self, seed):
        self.state = seed

    def next(self):
        self.state = (self.state * 6364136223846793005 + 1442695040888963407) % (1 << 64)
        return (self.state >> 11) / float(1 << 53)

    def gauss(self):
        return sum(self.next() for _ in range(12)) - 6.0


def ramp(tau, length, a):
    """A sawtooth sub-cycle: a slow rise from -a to a over `length` s, then the drop."""
    return a * (2.0 * tau / length - 1.0)


def caliper(rng):
    n = int(SPAN * RATE)
    x = [0.0] * n
    for i in range(n):
        t = i / RATE
        if 1.1 <= t < 1.9:
            p = 1.0 / 40.0
            tau = (t - 1.1) % p
            x[i] = ramp(tau, p / 3.0, 1.0) if tau < p / 3.0 else ramp(tau - p / 3.0, 2.0 * p / 3.0, 0.5)
        elif 1.9 <= t < 2.7:
            p = 1.0 / 86.0
            x[i] = ramp((t - 1.9) % p, p, 1.0)
    t = 0.5 + 0.01
    while t < 1.1:
        a = 0.5 + 0.5 * rng.next()
        i0 = int(t * RATE)
        for k in range(int(0.03 * RATE)):
            if i0 + k >= n:
                break
            s = k / RATE
            x[i0 + k] += a * math.exp(-s / 0.003) * math.sin(2.0 * math.pi * 180.0 * s)
        t += 0.008 + 0.032 * rng.next()
    return [v + 0.03 * rng.gauss() for v in x]


def microphone(x, rng):
    """x through a two-pole resonance at 120 Hz, damping 0.2 (semi-implicit Euler)."""
    w, z, h = 2.0 * math.pi * 120.0, 0.2, 1.0 / RATE
    y = v = 0.0
    out = []
    for u in x:
        v += h * (u - 2.0 * z * w * v - w * w * y)
        y += h * v
        out.append(0.2 * y * w * w + 0.002 * rng.gauss())
    return out


def main(path):
    rng = Lcg(2026)
    x = caliper(rng)
    mic = microphone(x, rng)
    with open(path, "w", newline="\n") as f:
        f.write("time [s],caliper acceleration x [m/s^2],microphone [Pa]\n")
        for i, (a, p) in enumerate(zip(x, mic)):
            f.write("%.4f,%.6e,%.6e\n" % (i / RATE, a, p))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "synthetic_creep_groan.csv")
