#!/usr/bin/env python3
"""Hierarchical `best`: answer with the nearest SOM unit over all its maps instead of the kept one?

    python scripts/probe_som_union.py --weights W.npz --episodes 200 --seed E [--out F.json]
        [mirrorbot evaluate options]

Runs ``mirrorbot evaluate`` with the hierarchical model's SOM winner taken over every map of
the file (``som_maps`` > 1), as single `best`'s ``candidate_readout="union"`` takes it over
its layers: the unit at the least distance to the SOM input answers (``SOMArea.distances``,
by which ``SOMArea.winner`` ranks the units: masked, and on the keys when performing with
``som_key``), a later map only where it is strictly nearer
(``models.nearest_of``), and its HM pattern (performing) or language part (recognising)
is read out.  The HM area and every map are the file's; the kept map's winner is the one
of a tie.  The hidden activation stays the kept map's.  Since the thirtieth session the model
reads out so itself with ``som_readout="union"`` (hierarchical `best`); the probe reads files
from before, whose maps answer one at a time.  NumPy only, no ROS.
"""
import sys

import numpy as np

from mirrorbot_student.evaluate import main as evaluate_main
from mirrorbot_student.models import LANGUAGE_SIZE, HierarchicalStudent, gather_of, nearest_of


def _maps(model):
    return [model.som_area_, *model.som_others_]


def union_winner(model, language, r_hm, present, keyed=False):
    """(map index (N,) in [kept, *others], unit (N,)) of the nearest unit over every map."""
    return nearest_of(area.distances(language, r_hm, present, keyed) for area in _maps(model))


def _gather(model, at, k, read):
    """``read(map, units)`` of each row's answering map (``models.gather_of``)."""
    return gather_of(at, k, [lambda units, a=a: read(a, units) for a in _maps(model)])


def perform(model, vision, language):
    """As :meth:`HierarchicalStudent.perform`, the SOM winner over every map."""
    model._check_fitted()
    r = model.hm_activation(vision)
    at, k = union_winner(model, np.asarray(language, np.float32), r, "both",
                         keyed=bool(model.params["som_key"]))
    return model.hm_area_.motor(_gather(model, at, k, lambda a, kk: a.hm_pattern(kk)))


def recognise(model, vision, motor):
    """As :meth:`HierarchicalStudent.recognise`, the SOM winner over every map."""
    model._check_fitted()
    r = model.hm_activation(vision, motor)
    at, k = union_winner(model, np.zeros((len(r), LANGUAGE_SIZE), np.float32), r, "hm")
    return _gather(model, at, k, lambda a, kk: a.language(kk))


def main(argv=None):
    HierarchicalStudent.perform = perform
    HierarchicalStudent.recognise = recognise
    return evaluate_main(argv)


if __name__ == "__main__":
    sys.exit(main())
