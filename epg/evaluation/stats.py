"""Counting statistics of the evaluation and the checks: Wilson intervals and the paired sign test.

Pure functions of counts, in a module of their own so that the stages that only report counts (evaluation,
baselines' gates, the study) do not depend on the push-gain check's code.
"""

from __future__ import annotations

import numpy as np


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (0, 1 for n = 0)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return float(max(0.0, mid - half)), float(min(1.0, mid + half))


def paired_counts(episodes: list[dict], a: str, b: str) -> dict:
    """Targets freed by ``a`` only and by ``b`` only, and the two-sided exact sign test (McNemar) p-value."""
    from math import comb

    only_a = sum(e[a]["success"] and not e[b]["success"] for e in episodes)
    only_b = sum(e[b]["success"] and not e[a]["success"] for e in episodes)
    k, m = min(only_a, only_b), only_a + only_b
    p = min(1.0, 2 * sum(comb(m, i) for i in range(k + 1)) / 2**m) if m else 1.0
    return {f"{a}_only": only_a, f"{b}_only": only_b, "sign_test_p": p}
