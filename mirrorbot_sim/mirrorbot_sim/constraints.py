# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Declarative parameter constraints: one table of :class:`Rule` per owner, one :func:`check`.

Used for the student models' hyperparameters (``models.py``) and meant for ROS node
parameters too.  ROS-free and NumPy-free: values are plain Python ``bool`` / ``int`` /
``float`` / ``str``, or tuples/lists of them (NumPy scalars pass as well, through the
:mod:`numbers` ABCs).

Example
-------
>>> RULES = (Rule("rate", float, low=0, low_open=True, description="learning rate"),
...          Rule("grid", int, low=1, shape=2),
...          Rule("mode", str, choices=("inside", "outside")),
...          Rule("limit", int, low=1, allow_none=True))
>>> check(RULES, {"rate": 0.1, "grid": (4, 6), "mode": "inside", "limit": None}, "demo")
>>> check(RULES, {"rate": 0.0}, "demo")
Traceback (most recent call last):
...
ValueError: demo: rate=0.0: expected a float > 0 (learning rate)
>>> check(RULES, {"grid": (4, 0)}, "demo")
Traceback (most recent call last):
...
ValueError: demo: grid=(4, 0): expected 2 ints >= 1
>>> check(RULES, {"mode": "middle"}, "demo")
Traceback (most recent call last):
...
ValueError: demo: mode='middle': expected 'inside' or 'outside'
"""
from __future__ import annotations

import math
import numbers
import os
import tempfile
from dataclasses import dataclass

__all__ = ["Rule", "check", "rule_table", "seed_arg", "check_output"]

_TYPE_NAMES = {bool: ("a bool", "bools"), int: ("an int", "ints"), float: ("a float", "floats"),
               str: ("a string", "strings")}


def _is_bool(v):
    """Python bool or NumPy's (``numpy.bool_``), without importing NumPy."""
    return isinstance(v, bool) or (
        type(v).__module__ == "numpy" and type(v).__name__ in ("bool", "bool_")
    )


@dataclass(frozen=True)
class Rule:
    """What one parameter may be.

    Parameters
    ----------
    name : str
        The parameter's name (as the owner spells it: keyword, ROS parameter name).
    type : {bool, int, float, str}
        The value's type; for ``shape`` rules the type of each element.  ``float``
        accepts ints too; ``int`` and ``float`` reject bools; numbers must be finite.
    low, high : number, optional
        Inclusive bounds (numbers only); ``low_open`` / ``high_open`` make them exclusive.
    choices : tuple, optional
        The only values allowed.
    shape : int, optional
        ``None``: a single value.  ``n``: a tuple or list of ``n`` values, each checked
        against ``type``, the bounds and ``choices``.
    allow_none : bool
        ``None`` is allowed too (typically "off").
    description : str
        One short phrase, shown in the error message and usable in generated docs.
    """

    name: str
    type: type
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple | None = None
    shape: int | None = None
    allow_none: bool = False
    description: str = ""

    def __post_init__(self):
        if self.type not in _TYPE_NAMES:
            raise TypeError(
                f"Rule {self.name!r}: type must be bool, int, float or str, got {self.type!r}"
            )
        if self.shape is not None and (not isinstance(self.shape, int) or self.shape < 1):
            raise TypeError(f"Rule {self.name!r}: shape must be a positive int or None")

    # -- the text of what is expected -----------------------------------------------
    def expected(self):
        """What the rule allows, in words, e.g. ``"a float in (0, 1]"`` or ``"2 ints >= 1"``."""
        one, many = _TYPE_NAMES[self.type]
        if self.choices is not None:
            text = " or ".join(repr(c) for c in self.choices)
            if self.shape is not None:
                text = f"{self.shape} of {text}"
        else:
            text = one if self.shape is None else f"{self.shape} {many}"
            text += self._range_text()
        return text + (" or None" if self.allow_none else "")

    def _range_text(self):
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            return f" in {'(' if self.low_open else '['}{lo}, {hi}{')' if self.high_open else ']'}"
        if lo is not None:
            return f" {'>' if self.low_open else '>='} {lo}"
        if hi is not None:
            return f" {'<' if self.high_open else '<='} {hi}"
        return ""

    # -- checking -------------------------------------------------------------------
    def _element_ok(self, v):
        t = self.type
        if t is bool:
            ok = _is_bool(v)
        elif t is str:
            ok = isinstance(v, str)
        elif _is_bool(v):
            ok = False
        elif t is int:
            ok = isinstance(v, numbers.Integral)
        else:
            ok = isinstance(v, numbers.Real) and math.isfinite(v)
        if not ok:
            return False
        if self.choices is not None and v not in self.choices:
            return False
        if self.low is not None and (v < self.low or (self.low_open and v == self.low)):
            return False
        if self.high is not None and (v > self.high or (self.high_open and v == self.high)):
            return False
        return True

    def ok(self, value):
        """True if ``value`` satisfies the rule."""
        if value is None:
            return self.allow_none
        if self.shape is None:
            return self._element_ok(value)
        if not isinstance(value, (tuple, list)) or len(value) != self.shape:
            return False
        return all(self._element_ok(v) for v in value)

    def check(self, value, owner=""):
        """Raise ``ValueError`` (one line: owner, parameter, value, expected) unless ok."""
        if not self.ok(value):
            where = f"{owner}: " if owner else ""
            why = f" ({self.description})" if self.description else ""
            raise ValueError(f"{where}{self.name}={value!r}: expected {self.expected()}{why}")

    def normalise(self, value):
        """``value`` with a list made a tuple for ``shape`` rules (as JSON and YAML give them)."""
        if self.shape is not None and isinstance(value, list):
            return tuple(value)
        return value


def rule_table(rules):
    """``{name: Rule}`` of a sequence of rules; ``ValueError`` on a name given twice."""
    table = {}
    for r in rules:
        if r.name in table:
            raise ValueError(f"rule {r.name!r} given twice")
        table[r.name] = r
    return table


def check(rules, values, owner=""):
    """Check every entry of ``values`` (a mapping name -> value) that has a rule in ``rules``.

    ``rules`` is a sequence of :class:`Rule` or a ``{name: Rule}`` mapping.  Names without a
    rule are not checked (unknown names are the owner's business); rules whose name is not
    in ``values`` are skipped.  Raises ``ValueError`` at the first violation, naming
    ``owner``, the parameter, its value and what was expected.
    """
    table = rules if isinstance(rules, dict) else rule_table(rules)
    for name, value in values.items():
        rule = table.get(name)
        if rule is not None:
            rule.check(value, owner)


def seed_arg(text):
    """``argparse`` type of a command's seed: a non-negative integer (NumPy's seeds are).

    >>> seed_arg("7")
    7
    >>> seed_arg("-1")
    Traceback (most recent call last):
    ...
    argparse.ArgumentTypeError: expected a non-negative integer seed, got '-1'
    """
    import argparse
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer seed, got {text!r}")
    return value


def check_output(path, flag="--out", directory=False):
    """Check before a command's work that ``path`` can be written; returns ``path``.

    A command that trains, evaluates or renders for minutes must not lose that work to an
    output it cannot write, so it calls this first.  The directory (``path`` itself when
    ``directory``, else its parent) is created as the writer would create it, a temporary
    file is made and removed in it (the writers save atomically through one), and a file name
    that does not exist yet is itself created and removed (a name too long fails only there).
    Raises a one-line ``ValueError`` naming ``flag``, the path and what is wrong.

    >>> check_output("/proc/x.npz")
    Traceback (most recent call last):
    ...
    ValueError: --out /proc/x.npz: cannot write there (No such file or directory)
    """
    text = os.fspath(path)
    if not text:
        raise ValueError(f"{flag}: expected a path, got ''")
    if os.path.isdir(text) and not directory:
        raise ValueError(f"{flag} {text}: is a directory, expected a file name")
    if os.path.exists(text) and directory and not os.path.isdir(text):
        raise ValueError(f"{flag} {text}: is a file, expected a directory")
    where = os.path.abspath(text) if directory else os.path.dirname(os.path.abspath(text))
    existing = where
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise ValueError(f"{flag} {text}: cannot write there ({existing} is a file, not a folder)")
    try:
        os.makedirs(where, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp_check_", dir=where)
        os.close(fd)
        os.unlink(tmp)
        if not directory and not os.path.exists(text):
            # the name itself too (a name too long for the file system fails only here)
            os.close(os.open(text, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
            os.unlink(text)
    except OSError as exc:
        raise ValueError(f"{flag} {text}: cannot write there ({exc.strerror or exc})") from None
    return text
