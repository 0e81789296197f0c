# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Docstring style (pydocstyle through ament_pep257; the ament_python template test).

The ignore list is ament's default (D100-D107: no docstring is demanded; D203; D404) with the
changes the code base follows: the summary starts on the first line (D212 kept, D213
ignored), summaries describe rather than command (D401), and a summary may start with an
identifier (D403: ``rclpy``, ``word``). D413, D416 and D417 are Google-style section rules;
sections here are numpy-style (an underlined ``Example``) or free-form.
"""
from pathlib import Path

from ament_pep257.main import main
import pytest

PKG = Path(__file__).resolve().parents[1]
IGNORE = ['D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107', 'D203', 'D213',
          'D401', 'D403', 'D404', 'D413', 'D416', 'D417']
#: Files other work is editing right now: checked again once it lands (remove them here).
EXCLUDE = set()


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(monkeypatch):
    monkeypatch.chdir(PKG)
    argv = [str(PKG), '--ignore', *IGNORE]
    if EXCLUDE:
        argv += ['--exclude', *(str(PKG / f) for f in EXCLUDE)]
    rc = main(argv=argv)
    assert rc == 0, 'Found code style errors / warnings'
