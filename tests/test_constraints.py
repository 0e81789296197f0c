"""mirrorbot_sim.constraints: the declarative parameter rules."""
import doctest

import numpy as np
import pytest

from mirrorbot_sim import constraints
from mirrorbot_sim.constraints import Rule, check, rule_table


def test_doctests():
    assert doctest.testmod(constraints).failed == 0


@pytest.mark.parametrize(
    "rule,good,bad",
    [
        (
            Rule("r", float, low=0, low_open=True), [1e-9, 3, 2.5, np.float32(0.1)],
            [0, -1, True, "1", float("nan"), None]
        ),
        (Rule("f", float, low=0, high=1, high_open=True), [0, 0.5], [1, 1.0, -0.1, float("inf")]),
        (Rule("i", int, low=1), [1, 50, np.int64(3)], [0, 1.5, 2.0, False]),
        (Rule("b", bool), [True, False, np.bool_(True)], [0, 1, "true", None]),
        (Rule("s", str, choices=("a", "b")), ["a", "b"], ["c", None, 1]),
        (
            Rule("g", int, low=1, shape=2), [(1, 2), [3, 4]],
            [(1,), (1, 2, 3), (0, 2), 5, (1.5, 2), "ab"]
        ),
        (Rule("n", float, low=0, allow_none=True), [None, 0, 2.0], [-1, "x"]),
    ],
)
def test_rule_accepts_and_rejects(rule, good, bad):
    for v in good:
        assert rule.ok(v), v
        rule.check(v)
    for v in bad:
        assert not rule.ok(v), v
        with pytest.raises(ValueError):
            rule.check(v)


def test_message_is_one_line_naming_owner_parameter_value_and_expectation():
    rules = (Rule("sigma", float, low=0, shape=3, low_open=True, description="SOM widths"),
             Rule("mode", str, choices=("x", "y"), allow_none=True))
    with pytest.raises(ValueError) as e:
        check(rules, {"sigma": (1.0, 0.0, 2.0)}, "HierarchicalStudent")
    assert str(e.value) == ("HierarchicalStudent: sigma=(1.0, 0.0, 2.0): expected 3 floats > 0 "
                            "(SOM widths)")
    with pytest.raises(ValueError, match=r"^mode='z': expected 'x' or 'y' or None$"):
        check(rules, {"mode": "z"})
    check(rules, {"other": object(), "mode": None})        # names without a rule are not checked


def test_table_helpers():
    r = Rule("g", int, shape=2)
    assert r.normalise([1, 2]) == (1, 2) and Rule("x", int).normalise([1]) == [1]
    assert set(rule_table([r, Rule("h", int)])) == {"g", "h"}
    with pytest.raises(ValueError, match="twice"):
        rule_table([r, r])
    with pytest.raises(TypeError):
        Rule("t", list)
    assert Rule("a", float, low=0, high=1, low_open=True).expected() == "a float in (0, 1]"
    assert Rule("b", int, high=9).expected() == "an int <= 9"
