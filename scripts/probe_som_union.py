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
reads out so itself with ``som_readout="union"`` (hierarchical `best`): the probe is
``mirrorbot evaluate --set som_readout='"union"'`` on files from before, whose maps answer
one at a time.  NumPy only, no ROS.
"""
import sys

from mirrorbot_student.evaluate import main as evaluate_main
from mirrorbot_student.online import Readout


def _as_union(model, answer, *args):
    """``answer(*args)`` with ``som_readout="union"``, the model's own read-out after."""
    readout = Readout(model)
    readout.set("union")
    try:
        return answer(*args)
    finally:
        readout.set("model")


def perform(model, vision, language):
    """As :meth:`HierarchicalStudent.perform`, the SOM winner over every map."""
    return _as_union(model, model.perform, vision, language)


def recognise(model, vision, motor):
    """As :meth:`HierarchicalStudent.recognise`, the SOM winner over every map."""
    return _as_union(model, model.recognise, vision, motor)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    return evaluate_main([*argv, "--set", 'som_readout="union"'])


if __name__ == "__main__":
    sys.exit(main())
