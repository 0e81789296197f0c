"""scripts/probe_som_union.py: the hierarchical SOM winner over every map of a file.

With the kept map alone the probe's read-outs are the model's own; with a second map it
answers where that map's unit is strictly nearer, by the distance the model ranks its own
winner with; a copy of the kept map changes nothing (the kept map wins ties).
"""
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import probe_som_union as pu  # noqa: E402
from mirrorbot_student import models as Mo  # noqa: E402
from mirrorbot_student.models import load_model  # noqa: E402

SHIPPED = ROOT / "bags" / "weights" / "hierarchical.npz"


def _states(n=300, seed=3):
    from mirrorbot_teacher.sequencer import demonstrations
    Z, _ = Mo.encode_demos(demonstrations(n, seed=seed))
    return Z


def _model_with(other_maps):
    m = load_model(SHIPPED)
    m.som_others_ = [f(m.som_area_) for f in other_maps]
    return m


def _copy(area, order=None, noise=0.0):
    """A map with ``area``'s weights and keys (its units' HM parts in ``order``, plus noise)."""
    order = slice(None) if order is None else order
    other = Mo.SOMArea(area.params)
    w = area.w_som_.copy()
    w[:, Mo.LANGUAGE_SIZE:] = w[order, Mo.LANGUAGE_SIZE:]
    w += np.random.default_rng(1).normal(0.0, noise, w.shape).astype(w.dtype)
    other.w_som_ = np.maximum(w, 0.0)
    other.key_sum_, other.key_count_ = area.key_sum_[order].copy(), area.key_count_[order].copy()
    return other


def _moved(area):
    return _copy(area, slice(None, None, -1), noise=0.01)


def test_one_map_and_a_copy_of_it_read_out_as_the_model():
    Z = _states()
    for maps in ([], [_copy]):
        m = _model_with(maps)
        np.testing.assert_array_equal(pu.perform(m, Z[:, Mo.V], Z[:, Mo.L]),
                                      m.perform(Z[:, Mo.V], Z[:, Mo.L]))
        np.testing.assert_array_equal(pu.recognise(m, Z[:, Mo.V], Z[:, Mo.M]),
                                      m.recognise(Z[:, Mo.V], Z[:, Mo.M]))


def test_a_second_map_answers_where_its_unit_is_nearer():
    Z = _states()
    m = _model_with([_moved])
    alone = [load_model(SHIPPED), load_model(SHIPPED)]
    alone[1].som_area_ = m.som_others_[0]
    keyed = bool(m.params["som_key"])
    r = m.hm_activation(Z[:, Mo.V])
    d = np.stack([a.som_area_.distances(Z[:, Mo.L], r, "both", keyed).min(axis=1)
                  for a in alone])
    which = np.argmin(d, axis=0)
    assert 0 < which.mean() < 1                       # each map answers somewhere
    outs = np.stack([a.perform(Z[:, Mo.V], Z[:, Mo.L]) for a in alone])
    np.testing.assert_array_equal(pu.perform(m, Z[:, Mo.V], Z[:, Mo.L]),
                                  outs[which, np.arange(len(Z))])
    # the distances rank units as the model's own winner does
    for a in alone:
        k = a._som_winner(Z[:, Mo.L], r, "both", motor_omitted=True)
        np.testing.assert_array_equal(
            np.argmin(a.som_area_.distances(Z[:, Mo.L], r, "both", keyed), axis=1), k)
