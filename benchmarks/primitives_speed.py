"""Speed of the signal layer (issue 3): fitting a 10 s, 1 kHz pose trajectory, and the cost of one
control step (DMP + three PhaseSignals, direction filters, frame) as a 1 kHz Python loop pays it.

    python benchmarks/primitives_speed.py [--repeats 5] [--steps 20000]

Prints a table, then (last line) one JSON object with the same figures.
"""

from __future__ import annotations

import os

# One BLAS thread unless told otherwise: a control process should not spawn BLAS threads, and on a shared
# machine OpenBLAS's threads made a 10001 x 100 Gram matrix take 400 ms instead of 3 ms.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import math
import time
from collections.abc import Callable

import numpy as np

from takeapart.primitives import (
    CartesianDMP,
    DirectionFilter,
    PhaseSignal,
    PhaseSignalStack,
    RotationDirectionFilter,
    frame_from_tangent,
)
from takeapart.primitives.quaternion import quat_exp, quat_mul


def trajectory(duration: float, rate: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A curved path with a 90° rotation, from rest to rest, with 0.1 mm and 0.1° of noise."""
    t = np.arange(round(duration * rate) + 1) / rate
    s = t / duration
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = np.column_stack([0.1 * s, 0.05 * np.sin(2 * np.pi * s), 0.03 * (1 - np.cos(np.pi * s))])
    axis = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    q = quat_exp(0.5 * math.radians(90.0) * s[:, None] * axis)
    rng = np.random.default_rng(seed)
    p = p + rng.normal(0.0, 1e-4, p.shape)
    q = quat_mul(quat_exp(0.5 * rng.normal(0.0, math.radians(0.1), (len(t), 3))), q)
    return t, p, q


def best_of(repeats: int, fn: Callable[[], object]) -> float:
    """Smallest wall time of ``repeats`` calls (s): the least disturbed by the other processes."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def per_call_us(steps: int, repeats: int, make: Callable[[], Callable[[int], object]]) -> float:
    """Best-of-``repeats`` mean cost (µs) of one call of the loop body ``make()`` returns."""
    best = math.inf
    for _ in range(repeats):
        body = make()
        t0 = time.perf_counter()
        for i in range(steps):
            body(i)
        best = min(best, (time.perf_counter() - t0) / steps)
    return best * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=20000)
    args = parser.parse_args()
    for option, value, low in (("--repeats", args.repeats, 1), ("--steps", args.steps, 1)):
        if value < low:
            parser.error(f"{option} {value}: expected at least {low}")

    t, p, q = trajectory(10.0, 1000.0)
    # Fitted once before the timing: the first fit imports SciPy (about 2 s), which --repeats 1 timed.
    dmp = CartesianDMP.fit(t, p, q)
    fit_s = best_of(args.repeats, lambda: CartesianDMP.fit(t, p, q))
    x = np.exp(-dmp.alpha_x * t / dmp.tau)
    rng = np.random.default_rng(1)
    force = PhaseSignal.fit_on(dmp, x, rng.normal(size=(len(t), 3)))
    torque = PhaseSignal.fit_on(dmp, x, rng.normal(size=(len(t), 3)))
    tangent = PhaseSignal.fit_on(dmp, x, rng.normal(size=(len(t), 3)))
    stack = PhaseSignalStack([force, torque, tangent])
    values = rng.normal(size=(len(t), 3))  # drawn outside the timing, which is of the fit alone
    fit_signal_s = best_of(args.repeats, lambda: PhaseSignal.fit_on(dmp, x, values))
    dt = 1e-3
    steps = args.steps

    def dmp_loop() -> Callable[[int], object]:
        state = dmp.start_state()
        return lambda i: dmp.step(state, dt, 0.8)

    def dmp_stack_loop() -> Callable[[int], object]:
        state = dmp.start_state()

        def body(i: int) -> object:
            dmp.step(state, dt, 0.8)
            return stack.signals(state.x)

        return body

    def dmp_three_loop() -> Callable[[int], object]:
        state = dmp.start_state()

        def body(i: int) -> object:
            dmp.step(state, dt, 0.8)
            return force.signal(state.x), torque.signal(state.x), tangent.signal(state.x)

        return body

    def dmp_stopping_loop() -> Callable[[int], object]:
        state = dmp.start_state()
        measured_p = p[0].copy()
        measured_q = q[0].copy()
        return lambda i: dmp.step(state, dt, 0.8, actual_position=measured_p, actual_quaternion=measured_q)

    def filter_loop() -> Callable[[int], object]:
        f = DirectionFilter(dt)
        return lambda i: f.update(p[i % len(p)])

    def rot_filter_loop() -> Callable[[int], object]:
        f = RotationDirectionFilter(dt)
        return lambda i: f.update(q[i % len(q)])

    def frame_loop() -> Callable[[int], object]:
        tv = (0.3, -0.4, 0.866)
        return lambda i: frame_from_tangent(tv)

    rows = [
        ("dmp_step_us", "DMP step (ν = 0.8)", per_call_us(steps, args.repeats, dmp_loop)),
        (
            "dmp_step_phase_stop_us",
            "DMP step with phase stopping",
            per_call_us(steps, args.repeats, dmp_stopping_loop),
        ),
        (
            "dmp_plus_stack_us",
            "DMP step + 3 PhaseSignals (stack)",
            per_call_us(steps, args.repeats, dmp_stack_loop),
        ),
        (
            "dmp_plus_three_us",
            "DMP step + 3 PhaseSignals (one by one)",
            per_call_us(steps, args.repeats, dmp_three_loop),
        ),
        ("direction_filter_us", "DirectionFilter.update", per_call_us(steps, args.repeats, filter_loop)),
        (
            "rotation_filter_us",
            "RotationDirectionFilter.update",
            per_call_us(steps, args.repeats, rot_filter_loop),
        ),
        ("frame_us", "frame_from_tangent", per_call_us(steps, args.repeats, frame_loop)),
    ]
    figures: dict[str, float | int] = {
        "fit_10s_1kHz_ms": fit_s * 1e3,
        "fit_phase_signal_10s_ms": fit_signal_s * 1e3,
        "n_kernels": dmp.n_kernels,
    }
    print(f"{'what':<42} {'value':>10}")
    print("-" * 53)
    print(f"{'CartesianDMP.fit, 10 s at 1 kHz (ms)':<42} {fit_s * 1e3:>10.1f}")
    print(f"{'PhaseSignal.fit, 10 s at 1 kHz, 3-D (ms)':<42} {fit_signal_s * 1e3:>10.1f}")
    print(f"{'kernels':<42} {dmp.n_kernels:>10d}")
    for key, label, us in rows:
        figures[key] = us
        print(f"{label + ' (µs)':<42} {us:>10.2f}")
    figures["openblas_threads"] = int(os.environ["OPENBLAS_NUM_THREADS"])
    print(f"{'OpenBLAS threads':<42} {figures['openblas_threads']:>10d}")
    print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in figures.items()}))


if __name__ == "__main__":
    main()
