#!/usr/bin/env python3
"""Issue 16, Part 2: recovery runs inside some behaviours only (single `best`'s pick contacts).

    python scripts/probe_recovery_words.py --runs go=1,pick=3,lift=1 -- \
        train --model single --config best --seed 0 --out W.npz

Recovery runs of 3 steps (``--set recovery_run=3``) bring single `best`'s 'pick' wall contacts
under the issue's aim on every evaluation seed but cost 'go' (docs/models.md, "Twice the
training").  The contacts are a 'pick' matter, so this probe asks whether runs inside the
'pick' episodes alone keep the cure without the cost.  ``--runs WORD=RUN,...`` gives, per
behaviour, the mean run length of the teacher loop's recovery perturbations (``RUN`` >= 1, as
``recovery_run``; 0: no perturbation in that behaviour's episodes; a behaviour not named keeps
runs of 1); their probability per step stays the config's ``recovery``.  Everything after
``--`` is a ``mirrorbot`` command line, run in this process with the loop's perturbation rule
swapped for the per-behaviour one (:class:`WordedSequencer`).  One ``--seed`` per call:
``--seeds`` trains in spawned processes, which would not see the swap.  A probe, not a
``best`` option: the live teacher's rule (:class:`mirrorbot_teacher.sequencer.Perturbation`)
is not changed.  NumPy only, no ROS.
"""
import sys

from mirrorbot_teacher import sequencer
from mirrorbot_teacher.behaviours import WORDS


def parse_runs(spec):
    """``'go=1,pick=3'`` -> ``{'go': 1.0, 'pick': 3.0}``; a one-line ValueError if malformed."""
    runs = {}
    for item in filter(None, (s.strip() for s in str(spec).split(","))):
        word, sep, value = item.partition("=")
        try:
            run = float(value)
        except ValueError:
            run = None
        if not sep or word not in WORDS or run is None or not (run == 0.0 or run >= 1.0):
            raise ValueError(f"--runs: expected WORD=RUN with WORD one of {', '.join(WORDS)} "
                             f"and RUN 0 or >= 1, got {item!r}")
        runs[word] = run
    if not runs:
        raise ValueError(f"--runs: expected WORD=RUN,..., got {spec!r}")
    return runs


class WordedPerturbation(sequencer.Perturbation):
    """The loop's perturbation rule with a run length (0: none) per behaviour."""

    def __init__(self, p, runs, rng):
        super().__init__(p, 1.0, rng)
        self.runs, self.word = dict(runs), None

    def draw(self):
        """As :meth:`Perturbation.draw`, with the current behaviour's run length."""
        run = self.runs.get(self.word, 1.0)
        if run == 0.0:
            return None         # runs end with their episode: none can be left over here
        self.run = run
        return super().draw()


class WordedSequencer(sequencer.Sequencer):
    """:class:`~mirrorbot_teacher.sequencer.Sequencer` with :class:`WordedPerturbation`.

    ``RUNS`` (a class attribute, set by :func:`main`) holds the per-behaviour run lengths.
    """

    RUNS = {}

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._perturbation = WordedPerturbation(self._perturbation.p, self.RUNS, self.rng_)

    def _start_next_episode(self):
        """Start the next episode; its perturbations take that behaviour's run length."""
        super()._start_next_episode()
        self._perturbation.word = self._tracker.word


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 3 or argv[0] != "--runs" or argv[2] != "--":
        raise SystemExit("probe_recovery_words: usage: --runs WORD=RUN,... -- "
                         "train --model ... --seed S --out W.npz")
    try:
        WordedSequencer.RUNS = parse_runs(argv[1])
    except ValueError as exc:
        raise SystemExit(f"probe_recovery_words: {exc}") from None
    rest = argv[3:]
    if "--seeds" in rest:
        raise SystemExit("probe_recovery_words: --seeds trains in spawned processes that do "
                         "not see the per-behaviour rule; expected one --seed per call")
    sequencer.Sequencer = WordedSequencer   # demonstrations() builds its loop from this name
    from mirrorbot_ros.cli import main as mirrorbot
    return mirrorbot(rest)


if __name__ == "__main__":
    sys.exit(main())
