"""`LifeProgress`: the progress bar of a Monte Carlo run of lives, counted in steps
(`montecarlo.simulate_lives`, `montecarlo.simulate_many`, `contact_lives.contact_lives`)."""
from __future__ import annotations

import sys

import numpy as np


class LifeProgress:
    """Progress of a Monte Carlo run, counted in steps (a life can take thousands): a tqdm bar on
    stderr when `show` (a string `show` is its label), the lives ended as a second figure
    (``lives 3/1000 ended``), and an ETA from an estimate of the total steps.

    The estimate: the steps taken plus the expected steps of the lives not ended, each
    min(m, max_steps - its age) with m the constant-hazard mean (steps of the ended lives plus
    the ages of the running ones, over the ended lives: `LifeTable`'s estimator for censored
    lives, which short lives ending first do not bias low). Until a life has ended there is no
    total and no ETA, only steps and steps/s. With `expected` (steps, e.g. the chain's prediction
    for lives of several questions, whose ended lives say nothing of each other's) the total is
    that, raised to the steps taken if they exceed it."""

    def __init__(self, lives: int, max_steps: int, show, expected=None):
        from tqdm import tqdm
        self.lives, self.cap, self.ended, self.ended_steps, self.steps = int(lives), int(max_steps), 0, 0, 0
        self.expected = expected
        self.bar = tqdm(total=None, unit=" step", unit_scale=True, disable=not show, file=sys.stderr, smoothing=0.05,
                        desc=show if isinstance(show, str) else "steps", postfix=self._postfix())

    def _postfix(self) -> str:
        return f"lives {self.ended:,}/{self.lives:,} ended"

    def update(self, steps: int, ended_lengths=(), ages=()):
        """`steps` more steps taken, the lives of lengths `ended_lengths` ended, `ages`: the
        steps taken so far by each running life (empty when unknown: chunks on an executor)."""
        self.steps += int(steps)
        ended_lengths = np.asarray(ended_lengths, dtype=float)
        self.ended += len(ended_lengths)
        self.ended_steps += float(ended_lengths.sum())
        if self.bar.disable:
            return
        if self.expected is not None:
            self.bar.total = int(max(self.steps, self.expected))
        elif self.ended:
            ages = np.asarray(ages, dtype=float)
            mean = (self.ended_steps + float(ages.sum())) / self.ended
            unstarted = self.lives - self.ended - len(ages)
            remaining = unstarted * min(mean, self.cap) + float(np.minimum(mean, self.cap - ages).clip(0).sum())
            self.bar.total = max(self.steps, int(round(self.steps + remaining)))
        self.bar.set_postfix_str(self._postfix(), refresh=False)
        self.bar.update(int(steps))

    def close(self):
        self.bar.close()
