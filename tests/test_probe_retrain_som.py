"""scripts/retrain_som.py: a new SOM on the HM area of a trained hierarchical model.

docs/models.md compares SOM settings on the *same* HM area with it. Without ``--set`` it must
give back the SOM ``mirrorbot train`` made (the trainer's blocks: other blocks give another
map, which once made it differ by up to 0.55 per weight); with ``--set`` only the SOM changes.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import retrain_som  # noqa: E402

from mirrorbot_student.models import load_model  # noqa: E402
from mirrorbot_student.training import train_one  # noqa: E402

#: one SOM map: the probe compares maps on one HM area, map by map
SMALL = {"som_grid": (6, 6), "som_sigma": (3.0, 0.1, 0.01), "grid_shape": (8, 8), "som_maps": 1}


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("som") / "h.npz"
    train_one("hierarchical", "best", 6000, 3, out, overrides=SMALL, progress=False)
    return out


def test_without_set_it_gives_back_the_trained_som(trained, tmp_path):
    retrain_som.main(["--weights", str(trained), "--out", str(tmp_path / "same.npz")])
    a, b = load_model(trained), load_model(tmp_path / "same.npz")
    for name in ("w_bu_", "w_td_", "hm_n_", "w_som_", "som_key_sum_", "som_key_count_"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_other_blocks_or_a_set_change_only_the_som(trained, tmp_path):
    retrain_som.main(["--weights", str(trained), "--out", str(tmp_path / "b.npz"),
                      "--block", "3000"])
    retrain_som.main(["--weights", str(trained), "--out", str(tmp_path / "g.npz"),
                      "--set", "som_grid=[7,7]"])
    a = load_model(trained)
    for f in ("b.npz", "g.npz"):
        b = load_model(tmp_path / f)
        assert np.array_equal(a.w_bu_, b.w_bu_) and np.array_equal(a.w_td_, b.w_td_)
        assert a.w_som_.shape != b.w_som_.shape or not np.array_equal(a.w_som_, b.w_som_), f
    assert load_model(tmp_path / "g.npz").w_som_.shape[0] == 49


def test_a_som_seed_draws_another_map_and_repeats(trained, tmp_path):
    for f in ("s1.npz", "s1b.npz"):
        retrain_som.main(["--weights", str(trained), "--out", str(tmp_path / f),
                          "--som-seed", "1"])
    a, b, c = (load_model(p) for p in (trained, tmp_path / "s1.npz", tmp_path / "s1b.npz"))
    assert np.array_equal(a.w_bu_, b.w_bu_) and np.array_equal(a.w_td_, b.w_td_)
    assert not np.allclose(a.w_som_, b.w_som_, atol=1e-3)
    for name in ("w_som_", "som_key_sum_", "som_key_count_"):
        assert np.array_equal(getattr(b, name), getattr(c, name)), name


def test_a_bad_block_is_refused_by_name(trained, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        retrain_som.main(["--weights", str(trained), "--out", str(tmp_path / "x.npz"),
                          "--block", "0"])
    assert exc.value.code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith(
        "--block must be positive, got 0")
