# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Every Python file of this package starts with the project's licence header.

ament_copyright is not on PyPI, so this is its check in small: the first lines (after a
shebang) are ``# Copyright <year> MirrorBot developers`` and
``# SPDX-License-Identifier: Apache-2.0`` (the licence in the repository's LICENSE file).
"""
from pathlib import Path
import re

import pytest

PKG = Path(__file__).resolve().parents[1]
HEADER = re.compile(r'# Copyright 20\d\d(-20\d\d)? MirrorBot developers\n'
                    r'# SPDX-License-Identifier: Apache-2\.0\n')
#: Files other work is editing right now: they get the header once it lands (remove them here).
EXCLUDE = set()


@pytest.mark.linter
def test_copyright():
    missing = []
    for path in sorted(PKG.rglob('*.py')):
        rel = path.relative_to(PKG).as_posix()
        if any(part.startswith(('.', '_')) and part != '__init__.py'
               for part in path.relative_to(PKG).parts) or rel in EXCLUDE:
            continue
        text = path.read_text(encoding='utf-8')
        if text.startswith('#!'):
            text = text.split('\n', 1)[1] if '\n' in text else ''
        if not HEADER.match(text):
            missing.append(rel)
    assert not missing, 'no licence header: ' + ', '.join(missing)
