# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Command-line value parsing shared by ``mirrorbot train`` and ``mirrorbot evaluate``."""
from __future__ import annotations

import json


def parse_seeds(text):
    """'0-7' -> [0..7]; '0,2,5' -> [0, 2, 5]."""
    out = []
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            a, b = part.split("-", 1) if not part.startswith("-") else (part, None)
            lo, hi = int(a), int(b)
            if hi < lo:
                raise ValueError(f"seed range {part!r} is empty")
            out.extend(range(lo, hi + 1))
        else:
            out.append(int(part))
    if not out:
        raise ValueError(f"no seeds in {text!r}")
    return out


def parse_overrides(items):
    """``KEY=VALUE`` strings -> dict; VALUE parsed as JSON when possible (lists -> tuples)."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        try:
            val = json.loads(v)
        except json.JSONDecodeError:
            val = v
        out[k.strip()] = tuple(val) if isinstance(val, list) else val
    return out
