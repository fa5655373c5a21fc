#!/usr/bin/env python3
"""What a physicist would write instead: the flocking step (docs/MODEL.md §1) as a tuned numba loop.

    python3 scripts/bench_numba.py [--n 100] [--seconds 3]

The comparison point of issue 6 ("a well-tuned numba loop ... about 1.9 ns per pair" at
N = 100). The loop visits each pair i < j once, adds its terms to both agents, uses
sin θ_j cos θ_i − cos θ_j sin θ_i with sin/cos once per agent, and one sqrt and one division
per pair — the same arithmetic as the engine's reference. It checks itself against a plain
NumPy step first, then prints µs per step and ns per pair on this machine (one thread).
Needs numpy and numba (`pip install numba`).
"""

import argparse
import time

import numpy as np
from numba import njit


@njit(cache=False)
def prologue(th, fx, fy, ft, cnt, c, s):
    """sin and cos once per agent; the sums zeroed."""
    for i in range(th.shape[0]):
        c[i] = np.cos(th[i])
        s[i] = np.sin(th[i])
        fx[i] = 0.0
        fy[i] = 0.0
        ft[i] = 0.0
        cnt[i] = 0.0


@njit(cache=False)
def update(x, y, th, v, k, dt, fx, fy, ft, cnt, c, s):
    """Explicit Euler from the sums (docs/MODEL.md §1; no neighbours: the sums count 0)."""
    for i in range(x.shape[0]):
        inv = 1.0 / cnt[i] if cnt[i] > 0.0 else 0.0
        x[i] += dt * (v * c[i] + fx[i] * inv)
        y[i] += dt * (v * s[i] + fy[i] * inv)
        th[i] += dt * (k * ft[i] * inv)


@njit(cache=False, fastmath=False)
def step(x, y, th, r2, v, k, dt, fx, fy, ft, cnt, c, s):
    n = x.shape[0]
    prologue(th, fx, fy, ft, cnt, c, s)
    for i in range(n):
        xi, yi, ci, si = x[i], y[i], c[i], s[i]
        ax = 0.0
        ay = 0.0
        at = 0.0
        an = 0.0
        for j in range(i + 1, n):
            dx = x[j] - xi
            dy = y[j] - yi
            d2 = dx * dx + dy * dy
            if d2 < r2:
                inv = 1.0 / np.sqrt(d2)
                coef = inv - inv * inv
                px = coef * dx
                py = coef * dy
                pt = s[j] * ci - c[j] * si
                ax += px
                ay += py
                at += pt
                an += 1.0
                fx[j] -= px
                fy[j] -= py
                ft[j] -= pt
                cnt[j] += 1.0
        fx[i] += ax
        fy[i] += ay
        ft[i] += at
        cnt[i] += an
    update(x, y, th, v, k, dt, fx, fy, ft, cnt, c, s)


@njit(cache=False, fastmath=True)
def step_branch_free(x, y, th, r2, v, k, dt, fx, fy, ft, cnt, c, s):
    """The same step written for SIMD: no branch in the pair loop, fastmath reductions."""
    n = x.shape[0]
    prologue(th, fx, fy, ft, cnt, c, s)
    for i in range(n):
        xi, yi, ci, si = x[i], y[i], c[i], s[i]
        ax = 0.0
        ay = 0.0
        at = 0.0
        an = 0.0
        for j in range(i + 1, n):
            dx = x[j] - xi
            dy = y[j] - yi
            d2 = dx * dx + dy * dy
            w = 1.0 if d2 < r2 else 0.0
            inv = 1.0 / np.sqrt(d2)
            coef = w * (inv - inv * inv)
            px = coef * dx
            py = coef * dy
            pt = w * (s[j] * ci - c[j] * si)
            ax += px
            ay += py
            at += pt
            an += w
            fx[j] -= px
            fy[j] -= py
            ft[j] -= pt
            cnt[j] += w
        fx[i] += ax
        fy[i] += ay
        ft[i] += at
        cnt[i] += an
    update(x, y, th, v, k, dt, fx, fy, ft, cnt, c, s)


def numpy_step(x, y, th, r, v, k, dt):
    dx = x[None, :] - x[:, None]
    dy = y[None, :] - y[:, None]
    d = np.hypot(dx, dy)
    near = (d < r) & ~np.eye(len(x), dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        coef = np.where(near, 1.0 / d - 1.0 / d**2, 0.0)
    cnt = near.sum(axis=1)
    inv = np.where(cnt > 0, 1.0 / np.maximum(cnt, 1), 0.0)
    sx = (coef * dx).sum(axis=1) * inv
    sy = (coef * dy).sum(axis=1) * inv
    st = np.where(near, np.sin(th[None, :] - th[:, None]), 0.0).sum(axis=1) * inv
    return (x + dt * (v * np.cos(th) + sx), y + dt * (v * np.sin(th) + sy), th + dt * k * st)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--r", type=float, default=2.0)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    n = args.n
    x, y = rng.uniform(0, 10, n), rng.uniform(0, 10, n)
    th = rng.uniform(0, 2 * np.pi, n)
    bufs = [np.zeros(n) for _ in range(6)]
    r2, v, k, dt = args.r**2, 0.1, 1.0, 0.01
    for name, fn in [("branchy", step), ("branch-free, fastmath", step_branch_free)]:
        # Correctness against NumPy over 100 steps.
        a = [x.copy(), y.copy(), th.copy()]
        b = [x.copy(), y.copy(), th.copy()]
        for _ in range(100):
            fn(a[0], a[1], a[2], r2, v, k, dt, *bufs)
            b = list(numpy_step(b[0], b[1], b[2], args.r, v, k, dt))
        worst = max(np.max(np.abs(p - q)) for p, q in zip(a, b))
        assert worst < 1e-9, f"numba ({name}) and NumPy differ by {worst}"
        xs, ys, ths = x.copy(), y.copy(), th.copy()
        steps = 0
        t0 = time.thread_time()
        while time.thread_time() - t0 < args.seconds:
            for _ in range(100):
                fn(xs, ys, ths, r2, v, k, dt, *bufs)
            steps += 100
        per_step = (time.thread_time() - t0) / steps
        pairs = n * (n - 1) / 2
        print(
            f"numba ({name}) N = {n}, r = {args.r}: {per_step * 1e6:.2f} µs per step, "
            f"{per_step / pairs * 1e9:.3f} ns per pair (agrees with NumPy to {worst:.1e})"
        )


if __name__ == "__main__":
    main()
