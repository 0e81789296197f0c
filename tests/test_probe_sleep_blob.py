"""scripts/probe_sleep_blob.py --weights: the HM code's statistics of trained weights.

docs/models.md (Part 1, the fresh training seeds) reports the hierarchical `paper` HM code of
weights trained by ``mirrorbot train`` with this mode. Here: the statistics are those of the
weights' own code (checked against an independent count on the shipped hierarchical weights),
and a single-layer file is refused in one line.
"""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_sleep_blob  # noqa: E402

from mirrorbot_student.models import M, V, encode_demos, load_model  # noqa: E402
from mirrorbot_student.training import training_data  # noqa: E402

WEIGHTS = ROOT / "bags" / "weights"


def test_weights_mode_reports_the_weights_own_code(capsys):
    probe_sleep_blob.main(["--weights", str(WEIGHTS / "hierarchical.npz"),
                           "--test-steps", "300", "--test-seed", "5"])
    row = json.loads(capsys.readouterr().out.strip())
    model = load_model(WEIGHTS / "hierarchical.npz")
    Z, _ = encode_demos(training_data("hierarchical", 300, 5))
    r = np.asarray(model.hm_activation(Z[:, V], Z[:, M]))
    assert row["units_above_half"] == pytest.approx(np.mean(np.sum(r > 0.5, axis=1)))
    assert row["mean_rs"] == pytest.approx(r.mean())
    assert row["distinct_strongest"] == len(set(np.argmax(r, axis=1).tolist()))
    assert row["config"] == model.config and row["n_steps_trained"] == model.n_steps_seen_


def test_weights_mode_refuses_a_single_layer_in_one_line():
    with pytest.raises(SystemExit) as exc:
        probe_sleep_blob.main(["--weights", str(WEIGHTS / "single.npz")])
    msg = str(exc.value)
    assert msg.startswith("probe_sleep_blob: ") and "hierarchical" in msg and "\n" not in msg


def test_training_mode_still_needs_a_blob(capsys):
    with pytest.raises(SystemExit):
        probe_sleep_blob.main(["--steps", "5000"])
    assert "--blob is required" in capsys.readouterr().err
