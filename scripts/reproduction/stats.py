"""Small statistics over plain lists (pyarrow gives the columns; nothing else is needed)."""

from __future__ import annotations

import math
from collections import defaultdict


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


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a share k/n (z = 1.96); (0, 1) when n = 0."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


def share(ok: list[bool]) -> dict:
    """A share of runs with its 95 % Wilson interval."""
    k, n = sum(ok), len(ok)
    lo, hi = wilson(k, n)
    return {"share": k / n if n else None, "k": k, "n": n, "lo": lo, "hi": hi}


def log_half_crossing(xs: list[float], ys: list[float], i: int, level: float = 0.5) -> float:
    """Where `ys` crosses `level` between xs[i − 1] and xs[i], interpolated in ln x."""
    a, b = ys[i - 1], ys[i]
    frac = (level - a) / (b - a) if b != a else 1.0
    return math.exp(math.log(xs[i - 1]) + frac * (math.log(xs[i]) - math.log(xs[i - 1])))


def bessel_ratio(x: float) -> float:
    """I1(x)/I0(x), x ≥ 0: from the two power series up to x = 50 (their terms peak near
    m = x/2, so 400 terms reach double precision), beyond it from the asymptotic expansion
    1 − 1/(2x) − 1/(8x²) − 1/(8x³) − 25/(128x⁴) (Abramowitz & Stegun 9.7.1; the next term is
    below 10⁻⁹ there)."""
    if x == 0:
        return 0.0
    if x > 50:
        return 1 - 1 / (2 * x) - 1 / (8 * x ** 2) - 1 / (8 * x ** 3) - 25 / (128 * x ** 4)
    i0 = i1 = 0.0
    t0, t1 = 1.0, x / 2
    for m in range(400):
        i0 += t0
        i1 += t1
        t0 *= (x / 2) ** 2 / ((m + 1) * (m + 1))
        t1 *= (x / 2) ** 2 / ((m + 1) * (m + 2))
        if t0 < 1e-17 * i0 and t1 < 1e-17 * i1:
            break
    return i1 / i0


def mean_field_polarization(k: float, d: float) -> float:
    """The polarization R of the N → ∞ noisy Kuramoto flock: the largest root of
    R = I1(K R / D) / I0(K R / D), which is 0 for K ≤ 2D (by bisection)."""
    if d <= 0:
        return 1.0
    if k <= 2 * d:
        return 0.0
    lo, hi = 1e-12, 1.0
    for _ in range(100):
        mid = (lo + hi) / 2
        if bessel_ratio(k * mid / d) > mid:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


def half_polarization_x() -> float:
    """x½ with I1(x½)/I0(x½) = 1/2: the mean-field flock has R = 1/2 at K = 2·x½·D, that is
    at K_½ = x½·K_c with K_c = 2D."""
    lo, hi = 0.0, 10.0
    for _ in range(100):
        mid = (lo + hi) / 2
        if bessel_ratio(mid) < 0.5:
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2


# The effective white-noise strength of each noise scheme (MODEL.md §1.3): D_eff = s²/(2 dt)
# for a per-step increment of standard deviation s.
D_EFF = {
    "euler-maruyama": lambda d, dt: d,
    "drift-d": lambda d, dt: d * d * dt / 2,
    "drift-sqrt2d": lambda d, dt: d * dt,
}


def by(rows_: list[dict], *keys: str) -> dict:
    """Rows grouped by the values of `keys` (rounded, so that float grid values match)."""
    out = defaultdict(list)
    for row in rows_:
        out[tuple(round(row[k], 9) if isinstance(row[k], float) else row[k]
                  for k in keys)].append(row)
    return out
