"""The counting statistics the report's verdicts rest on: Wilson intervals, the sign test, Holm's adjustment."""

import pytest

from epg.evaluation.stats import paired_counts, wilson
from epg.report.push_budget import holm


def test_holm_multiplies_by_the_tests_left_and_never_decreases_in_rank_order():
    # by hand: sorted 0.01, 0.02, 0.04, 0.3 -> 4 x 0.01, 3 x 0.02, max(0.06, 2 x 0.04), max(0.08, 0.3)
    assert holm([0.04, 0.01, 0.3, 0.02]) == pytest.approx([0.08, 0.04, 0.3, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])  # capped at 1
    assert holm([0.03]) == [0.03] and holm([]) == []


def test_sign_test_and_wilson_on_known_counts():
    episodes = [{"a": {"success": True}, "b": {"success": False}}] * 6 + [{"a": {"success": True},
                                                                          "b": {"success": True}}] * 4
    c = paired_counts(episodes, "a", "b")
    assert (c["a_only"], c["b_only"]) == (6, 0) and c["sign_test_p"] == pytest.approx(2 / 2**6)
    lo, hi = wilson(8, 10)
    assert lo == pytest.approx(0.490, abs=1e-3) and hi == pytest.approx(0.943, abs=1e-3)
    assert wilson(0, 0) == (0.0, 1.0)
