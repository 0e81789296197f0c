"""scripts/probe_som_orders.py: the other SOM maps learned on the SOM stream in another order.

In the trainer's order and blocks the probe gives back the file's own maps bit for bit (so the
rotated and staggered maps differ from them only by the order); the HM area and the kept map
stay the file's; a file with one map is refused in one line.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_student.models import load_model
from mirrorbot_student.training import train_one

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_som_orders as po  # noqa: E402

#: maps learned on the same blocks, as the files the probe is for (best before som_stagger)
SMALL = {"som_grid": (6, 6), "som_sigma": (3.0, 0.1, 0.01), "grid_shape": (8, 8),
         "som_validation_episodes": 2, "som_stagger": 0.0}


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    out = tmp_path_factory.mktemp("orders") / "h3.npz"
    train_one("hierarchical", "best", 3000, 3, out, overrides=SMALL, progress=False)
    return out


def _in_draw_order(m):
    others = list(m.som_others_w_)
    k = m.som_map_choice()["draw"]
    return others[:k] + [m.w_som_] + others[k:]


def test_the_trainers_order_gives_back_the_files_maps(three, tmp_path):
    out = tmp_path / "same.npz"
    assert po.main(["--weights", str(three), "--out", str(out), "--order", "same"]) == 0
    src, probe = load_model(three), load_model(out)
    drawn = _in_draw_order(src)
    for k, w in enumerate(probe.som_others_w_, start=1):
        assert np.array_equal(w, drawn[k]), k
    for name in ("w_som_", "w_bu_", "w_td_", "hm_n_"):
        assert np.array_equal(getattr(probe, name), getattr(src, name)), name


def test_rotated_and_staggered_maps_differ_and_keep_the_rest(three, tmp_path):
    src = load_model(three)
    got = {}
    for order in ("rotated", "staggered"):
        out = tmp_path / f"{order}.npz"
        assert po.main(["--weights", str(three), "--out", str(out), "--order", order,
                        "--offset", "500"]) == 0
        got[order] = load_model(out)
        assert np.array_equal(got[order].w_som_, src.w_som_)
        assert np.array_equal(got[order].w_td_, src.w_td_)
        for w, old in zip(got[order].som_others_w_, _in_draw_order(src)[1:]):
            assert not np.allclose(w, old, atol=1e-3)
    assert not np.allclose(got["rotated"].som_others_w_, got["staggered"].som_others_w_,
                           atol=1e-3)
    Z = po.som_stream(src)
    np.testing.assert_array_equal(po.ordered(Z, "rotated", 500)[-500:], Z[:500])
    assert len(po.ordered(Z, "staggered", 1000)) == len(Z) - 1000


def test_one_map_a_bad_offset_or_staggered_maps_are_refused(three, tmp_path, capsys):
    shipped = ROOT / "bags" / "weights" / "hierarchical.npz"
    staggered = tmp_path / "staggered.npz"
    m = load_model(three)
    m.params["som_stagger"] = 0.2            # as best trains since the thirtieth session
    m.save(staggered)
    for args, expect in (
            (["--weights", str(shipped)], "a hierarchical model with som_maps > 1 is needed"),
            (["--weights", str(three), "--offset", "2000"], "within the SOM stream's"),
            (["--weights", str(staggered)], "its maps are staggered already")):
        with pytest.raises(SystemExit) as exc:
            po.main([*args, "--out", str(tmp_path / "x.npz"), "--order", "rotated"])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert expect in err[-1], err
        assert not (tmp_path / "x.npz").exists()
