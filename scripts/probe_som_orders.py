#!/usr/bin/env python3
"""Hierarchical `best`: the other SOM maps learned on the SOM stream in another order.

    python scripts/probe_som_orders.py --weights W.npz --out W2.npz
        --order {same,rotated,staggered} [--offset 100000] [--block 1000]

``som_maps=3`` learns its maps on the same blocks, and they mostly come out as one map: the
coarse phase's wide neighbourhood erases the initial weights, so two maps are often the same
map up to a mirror or rotation of the grid (docs/models.md).  This probe keeps the file's HM
area and its kept map, and learns each other map k (initial weights from ``default_rng(k)``,
as ``som_maps`` draws them) on the file's SOM stream (``mirrorbot train``'s for that seed):

* ``same``: in the same order (with the trainer's ``--block`` this is the file's own map k);
* ``rotated``: starting at step k ``--offset`` and wrapping round, every step once;
* ``staggered``: from step k ``--offset`` to the end, its schedule over those steps (what an
  online learner could do: map k starts later on the stream).

Since the thirtieth session `best` staggers its maps itself (``som_stagger``, map k from SOM
step k som_stagger som_total_steps, as ``staggered`` here); the probe takes files whose maps
learned on the same blocks (``som_stagger`` 0). The file it writes answers with the kept
map; ``scripts/probe_som_union.py`` reads it with the nearest unit over all maps.  The
choice record is left as it was.  NumPy only, no ROS.
"""
import argparse

import numpy as np

from mirrorbot_student.models import L, M, SOMArea, V, encode_demos, load_model
from mirrorbot_student.online import BLOCK
from mirrorbot_student.training import training_data

ORDERS = ("same", "rotated", "staggered")


def som_stream(model):
    """The file's SOM stream (T, 180): the first ``som_total_steps`` of its training stream."""
    Z, _ = encode_demos(training_data("hierarchical", model.total_steps, model.seed,
                                      recovery=model.params["recovery"],
                                      recovery_run=model.params["recovery_run"]))
    return Z[:min(len(Z), model.som_total_steps)]


def ordered(Z, order, start):
    """The stream a map starting at step ``start`` learns, in ``order``."""
    if order == "rotated":
        return np.roll(Z, -start, axis=0)
    if order == "staggered":
        return Z[start:]
    return Z


def learn_map(model, Z, seed, block=BLOCK):
    """A new SOM map (initial weights ``default_rng(seed)``) on the frozen HM area, over ``Z``."""
    area = SOMArea(model.params)
    area.init_weights(np.random.default_rng(seed), model.n_hidden)
    for s in range(0, len(Z), block):
        b = Z[s:s + block]
        r = model.hm_activation(b[:, V], b[:, M])
        area.learn(b[:, L], r, s, len(Z), model._kernels,
                   r_key=lambda steps, b=b: model.hm_activation(b[steps][:, V]))
    return area


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--weights", required=True, help="a trained hierarchical model (.npz)")
    ap.add_argument("--out", required=True, help="where to save the model with the new maps")
    ap.add_argument("--order", choices=ORDERS, required=True)
    ap.add_argument("--offset", type=int, default=100_000,
                    help="map k starts at step k * OFFSET of the SOM stream (default 100000)")
    ap.add_argument("--block", type=int, default=BLOCK,
                    help=f"steps per learned block (default {BLOCK}, as mirrorbot train)")
    a = ap.parse_args(argv)
    model = load_model(a.weights)
    if model.MODEL != "hierarchical" or not model.som_others_:
        ap.error(f"--weights: a hierarchical model with som_maps > 1 is needed, got "
                 f"{model.MODEL!r} with {1 + len(getattr(model, 'som_others_', []))} map(s)")
    if model.params["som_stagger"]:
        ap.error(f"--weights: its maps are staggered already (som_stagger="
                 f"{model.params['som_stagger']}); the probe is for maps learned on the same "
                 "blocks (som_stagger 0)")
    Z = som_stream(model)
    maps = range(1, 1 + len(model.som_others_))
    moved = a.order != "same"           # the offset matters only to another order
    if a.block <= 0 or moved and not 0 <= a.offset * maps[-1] < len(Z):
        ap.error(f"--block must be positive and --offset * {maps[-1]} within the SOM stream's "
                 f"{len(Z)} steps, got --block {a.block} --offset {a.offset}")
    model.som_others_ = [learn_map(model, ordered(Z, a.order, k * a.offset * moved), k, a.block)
                         for k in maps]
    model.save(a.out)
    print(f"saved {a.out}: maps {list(maps)} learned {a.order}, offset {a.offset}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
