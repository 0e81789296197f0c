"""scripts/probe_vision_width.py: the width it is given reaches the code the HM area learns on.

The probe's claim (docs/models.md, Part 1, "A wider vision Gaussian") compares HM codes
learned on vision codes of other widths; here a short run checks that the training and test
streams were coded with the probe's width (the input norm it reports), that the package's
width is back afterwards, and that a width that is not a positive number is refused in one line.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_vision_width  # noqa: E402

from mirrorbot_student import codes  # noqa: E402


def _norm(width):
    """Mean ||[vision, motor]|| of a few poses coded with Gaussians ``width`` units wide."""
    kept, codes.VISION_SIGMA = codes.VISION_SIGMA, width
    try:
        x = np.linspace(0.2, 1.8, 7)
        y = np.linspace(-0.8, 0.8, 7)
        v = codes.vision_code(x, y, np.zeros(7))
    finally:
        codes.VISION_SIGMA = kept
    return float(np.linalg.norm(np.c_[v, np.ones(7)], axis=1).mean())


def test_the_streams_are_coded_with_the_probes_width(monkeypatch, capsys):
    monkeypatch.setattr(codes, "VISION_SIGMA", codes.VISION_SIGMA)   # restored after the test
    width_1 = _norm(1.0)
    probe_vision_width.main(["--vision-sigma", "3", "--hm-only", "--steps", "5000",
                             "--report", "5000"])
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert row["vision_sigma"] == 3.0 and row["at_step"] == 5000
    # a Gaussian 3 units wide sums about sqrt(3) times the squares of one 1 unit wide
    assert row["input_norm"] > 1.5 * width_1
    assert abs(row["input_norm"] - _norm(3.0)) < 0.15
    assert 0.0 < row["mean_rs"] < 1.0 and row["units_above_half"] >= 0.0


def _refused(argv, capsys):
    """The probe's one-line refusal of ``argv`` (exit code 2)."""
    with pytest.raises(SystemExit) as e:
        probe_vision_width.main(argv)
    assert e.value.code == 2
    return capsys.readouterr().err.strip().splitlines()[-1]


@pytest.mark.parametrize("width", ["0", "-1", "nan"])
def test_a_width_that_is_not_positive_is_refused(width, capsys):
    err = _refused(["--vision-sigma", width, "--hm-only"], capsys)
    assert "--vision-sigma must be a positive number" in err
    assert codes.VISION_SIGMA == 1.0


@pytest.mark.parametrize("stop", ["3000", "0", "505000"])
def test_an_hm_stop_off_the_schedule_is_refused(stop, capsys):
    err = _refused(["--vision-sigma", "2", "--hm-stop", stop], capsys)
    assert "--hm-stop must be a positive multiple of 5000 up to --steps" in err


def test_the_streams_are_coded_with_the_probes_motor_amplitude(monkeypatch, capsys):
    monkeypatch.setattr(codes, "VISION_SIGMA", codes.VISION_SIGMA)
    monkeypatch.setattr(codes, "_EYE4", codes._EYE4)                  # restored after the test
    probe_vision_width.main(["--vision-sigma", "1", "--motor-amplitude", "3", "--hm-only",
                             "--steps", "5000", "--report", "5000"])
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert row["motor_amplitude"] == 3.0
    assert codes.motor_code(2).tolist() == [0.0, 0.0, 3.0, 0.0]
    # ||[v, 3 m]||^2 = ||v||^2 + 9 against ||v||^2 + 1 at the package's amplitude
    v2 = _norm(1.0) ** 2 - 1.0
    assert abs(row["input_norm"] - np.sqrt(v2 + 9.0)) < 0.15


@pytest.mark.parametrize("amplitude", ["0", "-2", "inf"])
def test_a_motor_amplitude_that_is_not_positive_is_refused(amplitude, capsys):
    err = _refused(["--vision-sigma", "1", "--motor-amplitude", amplitude], capsys)
    assert "--motor-amplitude must be a positive number" in err
    assert codes.motor_code(0).tolist() == [1.0, 0.0, 0.0, 0.0]


def test_the_decay_gated_in_one_equation_reaches_the_hm_kernel(monkeypatch, capsys):
    """--decay-mode gated-bu: the HM area (fast backend) learns through the reference kernel
    with gated="bu"; both modules' kernels are restored after the test."""
    from mirrorbot_student import kernels, kernels_fast
    seen = []
    reference = kernels.train_hm

    def spy(*args, **kw):
        seen.append(kw.get("gated"))
        return reference(*args, **kw)

    monkeypatch.setattr(kernels, "train_hm", spy)
    monkeypatch.setattr(kernels_fast, "train_hm", kernels_fast.train_hm)
    monkeypatch.setattr(codes, "VISION_SIGMA", codes.VISION_SIGMA)
    probe_vision_width.main(["--vision-sigma", "1", "--decay-mode", "gated-bu", "--hm-only",
                             "--steps", "5000", "--report", "5000"])
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert row["decay_mode"] == "gated-bu" and row["at_step"] == 5000
    assert seen and set(seen) == {"bu"}
    assert 0.0 < row["mean_rs"] < 1.0
