"""takeapart's CartesianDMP side by side with movement_primitives.dmp.CartesianDMP (issue 3).

Both are fitted to the same 3 s, 1 kHz pose trajectory (a curved path, a 90° rotation about a tilted
axis, from rest to rest) with the same number of weights (N per dimension, 6 dimensions), once with
0.1 mm / 0.1° of measurement noise and once clean, and rolled out at 1 kHz. The error is against the
clean trajectory. movement_primitives runs with its default gains (α_y = 25) and with ours (α_y = 48).

    python benchmarks/dmp_vs_movement_primitives.py

Prints a table, then (last line) one JSON object with the same figures.
"""

from __future__ import annotations

import os

# One BLAS thread unless told otherwise: a control process should not spawn BLAS threads, and on a shared
# machine OpenBLAS's threads made a 10001 x 100 Gram matrix take 400 ms instead of 3 ms.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json
import math
import time
from collections.abc import Callable
from functools import partial
from typing import TypeVar

import numpy as np
from movement_primitives.dmp import CartesianDMP as MPCartesianDMP

from takeapart.primitives import CartesianDMP
from takeapart.primitives.quaternion import quat_exp, quat_mul, rotation_error

T = TypeVar("T")
DURATION = 3.0
RATE = 1000.0


def clean_trajectory() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.arange(round(DURATION * RATE) + 1) / RATE
    s = t / DURATION
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = np.column_stack([0.1 * s, 0.05 * np.sin(np.pi * s), 0.03 * (1 - np.cos(np.pi * s))])
    axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    q = quat_mul(quat_exp([0.0, 0.0, 0.2]), quat_exp(0.5 * math.radians(90.0) * s[:, None] * axis))
    return t, p, q


def rms(p: np.ndarray, q: np.ndarray, p_ref: np.ndarray, q_ref: np.ndarray) -> tuple[float, float]:
    """RMS position error (mm) and rotation error (degrees)."""
    n = min(len(p), len(p_ref))
    ep = np.linalg.norm(p[:n] - p_ref[:n], axis=1)
    eq = np.linalg.norm(rotation_error(q[:n], q_ref[:n]), axis=1)
    return 1e3 * float(np.sqrt(np.mean(ep**2))), math.degrees(float(np.sqrt(np.mean(eq**2))))


def best_of_3(fit: Callable[[], T]) -> tuple[float, T]:
    """Smallest wall time (ms) of three calls, and the last result (the machine is shared)."""
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        result = fit()
        best = min(best, 1e3 * (time.perf_counter() - t0))
    return best, result


def main() -> None:
    t, p, q = clean_trajectory()
    rng = np.random.default_rng(0)
    p_noisy = p + rng.normal(0.0, 1e-4, p.shape)
    q_noisy = quat_mul(quat_exp(0.5 * rng.normal(0.0, math.radians(0.1), (len(t), 3))), q)
    rows = []
    for data, (pd, qd) in (("noisy", (p_noisy, q_noisy)), ("clean", (p, q))):
        fit_ms, ours = best_of_3(partial(CartesianDMP.fit, t, pd, qd))
        roll = ours.rollout(1.0 / RATE)
        rows.append(
            (
                data,
                "takeapart (α_z = 48)",
                6 * ours.n_kernels,
                *rms(roll.positions, roll.quaternions, p, q),
                fit_ms,
            )
        )
        for alpha in (25.0, 48.0):
            theirs = MPCartesianDMP(
                execution_time=DURATION,
                dt=1.0 / RATE,
                n_weights_per_dim=ours.n_kernels,
                alpha_y=alpha,
                beta_y=alpha / 4,
            )
            fit_ms, _ = best_of_3(partial(theirs.imitate, t, np.hstack([pd, qd])))
            _, y = theirs.open_loop()
            rows.append(
                (
                    data,
                    f"movement_primitives (α_y = {alpha:g})",
                    theirs.get_weights().size,
                    *rms(y[:, :3], y[:, 3:], p, q),
                    fit_ms,
                )
            )
    header = ("data", "implementation", "weights", "pos RMS mm", "rot RMS °", "fit ms")
    print("{:<6} {:<32} {:>7} {:>11} {:>10} {:>8}".format(*header))
    print("-" * 79)
    for data, name, n_w, e_p, e_q, fit_ms in rows:
        print(f"{data:<6} {name:<32} {n_w:>7d} {e_p:>11.4f} {e_q:>10.4f} {fit_ms:>8.1f}")
    out = [
        {
            "data": d,
            "implementation": n,
            "weights": w,
            "pos_rms_mm": round(a, 5),
            "rot_rms_deg": round(b, 5),
            "fit_ms": round(f, 2),
        }
        for d, n, w, a, b, f in rows
    ]
    print(json.dumps({"rows": out}))


if __name__ == "__main__":
    main()
