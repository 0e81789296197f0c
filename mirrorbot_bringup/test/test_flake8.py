# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""flake8 over this package with the rules of its setup.cfg (the ament_python template test)."""
from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

PKG = Path(__file__).resolve().parents[1]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch):
    # ament_flake8 looks for AMENT_IGNORE files below the working directory: the package's
    monkeypatch.chdir(PKG)
    rc, errors = main_with_errors(argv=['--config', str(PKG / 'setup.cfg'), str(PKG)])
    assert rc == 0, \
        'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
