"""Guided growth of a mesh past its point budget (`guide`), a mixin of `build.MeshBuilder`.

When the guard stops the growth, `_guide` expands the frontier where the probe questions'
chains use it (`guide.guided_selection`), where real walks leave the mesh (`_walks`) and where
the chains' lives snap farthest; `_round_plan` limits the repair rounds after the budget to
what probes trapped in a quasi-stationary cluster select; with ``guide_column_weight`` a new
point is stepped only on its selecting probes' columns (`_columns`) and the others borrow the
nearest stepped point's transition (`_borrow`); `_snap` assigns successors to their nearest
points with the frontier rules of `build` (``frontier_far``, ``frontier_self_fails``).
"""
from __future__ import annotations

import math
import sys

import numpy as np
from scipy.spatial import cKDTree

WALK_STREAM = 7  # the guided rounds' random stream: default_rng([seed, WALK_STREAM, round])
REPAIR_ROUNDS = 3  # guided rounds after the point budget that may undo quasi-stationary traps (`_round_plan`)


class GuidedGrowth:
    """The guided rounds of `build.MeshBuilder` (which provides ``config``, ``columns``,
    `_results`, `_transitions`, `_nominal_points`, `_z` and `_admit`)."""

    def _guide(self, P, stats, stepped):
        """New points where the probes' chains use frontier transitions, then (with
        ``guide_walk_lives``) where real walks leave the mesh, then (with ``guide_refine_points``)
        where the chains' lives snap farthest (`analysis.mesh.guide`): their states, (parent, column)
        origins (parent -2 for a walk's state), the worst guided probe's frontier transitions per
        life (from its nominal point or its quasi-stationary distribution), and what to step next:
        with ``guide_column_weight`` the new points' columns (bool (new, ncol), see `_columns`) and
        the borrowed transitions of existing points the selection asks to step (flat rows); else
        None (every column of the new points) and no rows."""
        from .guide import guided_selection, probes
        c = self.config
        res = self._results(stats, stepped, len(P), ("x_next", "codes"))  # not the diagnostics
        X = res["x_next"].reshape(-1, 10)
        M, d2, source = self._transitions(P, res)
        questions = probes(c.controllers, c.guide_mu_deg, c.guide_sigma_deg)
        rng = np.random.default_rng([c.seed, WALK_STREAM, len(stats)])
        sel = guided_selection(M, self.columns, self._nominal_points(), questions, d2, c.threshold,
                               c.guide_tolerance, c.guide_coverage,
                               c.guide_refine_points // len(questions), c.guide_refine_threshold,
                               qsd_draws=c.guide_walk_lives - c.guide_walk_lives // 2, rng=rng)
        ncol = len(self.columns)
        real = source.ravel() < 0  # transitions stepped (not borrowed): their successors are known
        limit, order, fine = self._round_plan(P, stats, sel)
        rows = self._admit(P, X, order[real[order]])
        new, origin = X[rows], origin_of(rows, ncol)
        if c.guide_walk_lives and len(P) < limit:
            S, k = self._walks(P, questions, sel, rng, len(stats))
            keep = self._admit(np.vstack([P, new]), S, np.arange(len(S)))
            new, origin = np.vstack([new, S[keep]]), np.vstack([origin, np.column_stack([np.full(len(keep), -2), k[keep]])])
            rows = np.r_[rows, np.full(len(keep), -1)]  # a walk's state comes from no transition
        if len(fine):
            more = self._admit(np.vstack([P, new]), X, fine[real[fine]], c.guide_refine_threshold)
            more = more[:c.guide_refine_points]
            new, origin, rows = np.vstack([new, X[more]]), np.vstack([origin, origin_of(more, ncol)]), np.r_[rows, more]
        room = len(P) < limit
        cap = max(0, limit - len(P)) if limit < math.inf else len(new)
        new, origin, rows = new[:cap], origin[:cap], rows[:cap]
        worst = float(np.maximum(sel.totals, sel.totals_qsd)[sel.guided].max()) if sel.guided.any() else 0.0
        if not c.guide_column_weight:
            return new, origin, worst, None, np.zeros(0, np.int64)
        borrowed = np.r_[order[~real[order]], fine[~real[fine]]] if room else np.zeros(0, np.int64)
        columns, expand = self._columns(sel, questions, rows, borrowed, source >= 0)
        return new, origin, worst, columns, expand

    def _round_plan(self, P, stats, sel):
        """(point limit, frontier transitions, in-mesh transitions) a guided round may admit, by
        priority. Nothing once no guided probe exceeds ``guide_tolerance`` (the growth has
        converged; refinement stops with it). Below ``guide_max_points`` every selected
        transition; from there on, with
        ``guide_repair_points``, up to REPAIR_ROUNDS *repair rounds* admit only what the
        `guide.trapped` probes select for their quasi-stationary lives (a trap the last capped
        round created has nothing else to undo it), up to ``guide_repair_points`` more points."""
        from .guide import trap_rows
        c = self.config
        none = np.zeros(0, np.int64)
        if not np.any(np.maximum(sel.totals, sel.totals_qsd)[sel.guided] > c.guide_tolerance):
            return len(P), none, none  # converged: no new point, no refinement either
        if not c.guide_max_points or len(P) < c.guide_max_points:
            return c.guide_max_points or math.inf, by_priority(sel.frontier), by_priority(sel.refine)
        repairs = sum(s["points"] >= c.guide_max_points for s in stats)  # this round included
        if not c.guide_repair_points or repairs > REPAIR_ROUNDS:
            return c.guide_max_points, none, none
        return c.guide_max_points + c.guide_repair_points, trap_rows(sel, c.guide_tolerance), none

    def _columns(self, sel, questions, rows, borrowed, unstepped):
        """With ``guide_column_weight`` w: the columns each new point is stepped on, and the rows
        of existing points to step. A transition selected by some probes asks for every column
        those probes weigh at least w (eq. 14; `guide.requested_columns`). A new point gets what
        the transition it comes from asks for (``rows``; -1, a walk's state: every column); a
        selected borrowed transition is stepped, with every column it asks for at its point that
        the point has not stepped."""
        from .guide import requested_columns
        from ..chain.markov import column_weights
        ncol = len(self.columns)
        masks = []
        for q in questions:  # a probe asks at least for its most likely columns
            w = column_weights(self.columns, *q)
            masks.append(w >= min(self.config.guide_column_weight, w.max()))
        want = requested_columns(sel.takes, masks, np.r_[rows, borrowed])
        columns = want[:len(rows)]
        columns[rows < 0] = True
        ask = want[len(rows):]
        ask[np.arange(len(borrowed)), borrowed % ncol] = True
        grid = np.zeros(unstepped.shape, bool)
        np.logical_or.at(grid, borrowed // ncol, ask)
        return columns, np.flatnonzero(grid & unstepped)

    def _walks(self, P, questions, sel, rng, round_):
        """`guide.walk_states` for the guided probes: ``guide_walk_lives`` walkers each, half from
        its nominal point, half from its quasi-stationary draws, on the real map."""
        from ..executors import step_rows
        from .guide import walk_states
        from ..chain.markov import column_weights, start_controller
        c = self.config
        starts, weights = [], []
        homes = self._nominal_points()
        for (ctrl, mu, sigma), guided, draws in zip(questions, sel.guided, sel.qsd_draws):
            if guided:
                home = homes[start_controller(ctrl, sorted(homes))]
                starts.append(np.r_[np.full(c.guide_walk_lives // 2, home), draws])
                weights.append(np.broadcast_to(column_weights(self.columns, ctrl, mu, sigma),
                                               (c.guide_walk_lives, len(self.columns))))
        if not starts:
            return np.zeros((0, 10)), np.zeros(0, np.int64)
        from tqdm import tqdm
        bar = tqdm(total=c.guide_walk_steps, unit="step", disable=not self.progress, file=sys.stderr,
                   desc=f"round {round_}: walks ({len(starts) * c.guide_walk_lives} walkers)")
        check = c.check_liftoff

        def step(X, cols, slopes):
            bar.update(1)
            return step_rows(X, cols, slopes, check, self.model, self.cset)
        out = walk_states(step, P[np.concatenate(starts)], np.concatenate(weights), self.columns, c.guide_walk_steps,
                          rng)
        bar.close()
        return out

    def _borrow(self, P, M, d2, source, stepped):
        """Fill the rows never stepped (in place): (point i, column k) takes the transition of the
        nearest point j (metric) that stepped column k — M[i, k] = M[j, k] — with d² =
        (|z_i − z_j| + d_jk)², the distance its successor may lie from the assigned point (the
        metric measures how far successors differ, `analysis.mesh.metric`), so a transition borrowed
        from far is a frontier transition that guided growth can select (and step). With
        ``frontier_self_fails`` a borrowed transition that lands on its own point from farther
        than the threshold goes to failure, as a stepped one does (`_snap`): lender j's successor
        on point i makes i its own successor, and a policy optimized on the chain parks there
        (on the 60,000-point family8 mesh, 99.6% of the optimal policy over eight controllers'
        discounted life was spent on such self-snaps, stepped or borrowed, from d² ≈ 280)."""
        z, n = self._z(P), len(P)
        for k in range(M.shape[1]):
            have, need = np.flatnonzero(stepped[:, k]), np.flatnonzero(~stepped[:, k])
            if not len(need) or not len(have):
                continue
            d, j = cKDTree(z[have]).query(z[need], workers=-1)
            j = have[j]
            source[need, k], M[need, k] = j, M[j, k]
            d2[need, k] = (d + np.sqrt(np.nan_to_num(d2[j, k], nan=0.0))) ** 2
            if self.config.frontier_self_fails:
                M[need[self_snapped(M[need, k], need, d2[need, k], self.config.threshold)], k] = n

    def _snap(self, P, X, ok):
        """M (n, ncol): each successor's nearest point (n for a failed step, and with
        ``frontier_far`` for a successor farther than that from every point: outside the mesh;
        with ``frontier_self_fails`` for one snapped back onto its own point from outside its
        cell), and its distance d²."""
        n = len(P)
        d2, j = np.full(ok.shape, np.nan), np.full(ok.shape, n, np.int64)
        d, j[ok] = cKDTree(self._z(P)).query(self._z(X[ok]))  # only the successful steps' successors
        d2[ok] = d ** 2
        inside = ok & ((np.nan_to_num(d2) <= self.config.frontier_far) if self.config.frontier_far else True)
        if self.config.frontier_self_fails:  # X is (points, columns, 10): row i's parent is point i
            inside &= ~self_snapped(j, np.arange(len(j))[:, None], d2, self.config.threshold)
        return np.where(inside, j, n), d2


def self_snapped(succ, own, d2, threshold: float) -> np.ndarray:
    """Where a successor is assigned its own point (``own``) from outside that point's cell
    (d² above the threshold; NaN, a failed step, is not): the ``frontier_self_fails`` rule, for
    stepped (`_snap`) and borrowed (`_borrow`) transitions alike."""
    return (succ == own) & (np.nan_to_num(d2) > threshold)


def origin_of(rows, ncol: int) -> np.ndarray:
    """(parent point, column) of flat row indices point · ncol + column."""
    return np.column_stack([rows // ncol, rows % ncol])


def by_priority(priority) -> np.ndarray:
    """Flat indices of the selected (priority > 0) transitions, highest priority first."""
    flat = priority.ravel()
    chosen = np.flatnonzero(flat)
    return chosen[np.argsort(-flat[chosen], kind="stable")]
