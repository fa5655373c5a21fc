"""Small statistics over plain lists (pyarrow gives the columns; nothing else is needed)."""

from __future__ import annotations

import math


def mean(xs: list[float]) -> float:
    return sum(xs) / len(xs)


def sd(xs: list[float]) -> float:
    """Standard deviation with ddof = 1 (as summary.parquet's `_std`)."""
    if len(xs) < 2:
        return float("nan")
    m = mean(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


def ranks(xs: list[float]) -> list[float]:
    """Ranks from 1, ties sharing their mean rank."""
    order = sorted(range(len(xs)), key=lambda i: xs[i])
    out = [0.0] * len(xs)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and xs[order[j + 1]] == xs[order[i]]:
            j += 1
        for k in range(i, j + 1):
            out[order[k]] = (i + j) / 2 + 1
        i = j + 1
    return out


def spearman(xs: list[float], ys: list[float]) -> float:
    """Spearman's rank correlation; NaN when one side is constant."""
    rx, ry = ranks(xs), ranks(ys)
    mx, my = mean(rx), mean(ry)
    cov = sum((a - mx) * (b - my) for a, b in zip(rx, ry))
    vx = sum((a - mx) ** 2 for a in rx)
    vy = sum((b - my) ** 2 for b in ry)
    if vx == 0 or vy == 0:
        return float("nan")
    return cov / math.sqrt(vx * vy)


def first_crossing(xs: list[float], ys: list[float], level: float) -> float | None:
    """The x where ys first reaches `level`, linearly interpolated between grid values."""
    for i, (x, y) in enumerate(zip(xs, ys)):
        if y >= level:
            if i == 0:
                return x
            x0, y0 = xs[i - 1], ys[i - 1]
            return x0 + (level - y0) * (x - x0) / (y - y0)
    return None


def onset(xs: list[float], ok: list[bool]) -> float | None:
    """The smallest x from which `ok` holds at every larger x of the grid (None if it does not
    hold at the last one)."""
    found = None
    for x, good in sorted(zip(xs, ok), reverse=True):
        if not good:
            break
        found = x
    return found


def nearest(values: list[float], want: float) -> float:
    """The grid value nearest to `want`."""
    return min(values, key=lambda v: abs(v - want))


def ou_theta_err(d_eff: float, k: float, n: int) -> float:
    """The linearized estimate of θ_err for a synchronized flock on a complete graph: each
    heading an Ornstein–Uhlenbeck deviation of variance D_eff/K from the mean, θ_err the mean
    |θ_j − θ_ref| of two independent ones, E|X| = σ√(2/π) with σ² = 2 D_eff/K, over N agents of
    which the reference contributes 0: (2/√π)·√(D_eff/K)·(N − 1)/N."""
    return 2 / math.sqrt(math.pi) * math.sqrt(d_eff / k) * (n - 1) / n


def circular_mean_deg(thetas: list[float]) -> tuple[float, float]:
    """The mean heading in degrees (0 = east, counter-clockwise) and the mean resultant
    length R."""
    c = mean([math.cos(t) for t in thetas])
    s = mean([math.sin(t) for t in thetas])
    return math.degrees(math.atan2(s, c)) % 360, math.hypot(c, s)


def compass(deg: float) -> str:
    """The nearest of 16 compass points (0° = E, counter-clockwise, so 90° = N)."""
    names = ["E", "ENE", "NE", "NNE", "N", "NNW", "NW", "WNW",
             "W", "WSW", "SW", "SSW", "S", "SSE", "SE", "ESE"]
    return names[round(deg / 22.5) % 16]


def angle_gap_deg(a: float, b: float) -> float:
    """The circular distance between two angles in degrees."""
    d = abs(a - b) % 360
    return min(d, 360 - d)
