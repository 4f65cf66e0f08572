"""The mesh build's checkpoint (``OUT.ckpt/``), a mixin of `build.MeshBuilder`.

Files: ``meta.json`` (config and model hashes: a resume with another config or model is
refused), ``seeds.npz``, ``metric.npz`` (the metric's map L), ``state.npz`` (points,
per-iteration statistics, the flat rows point · ncol + column stepped so far and the rows the
current iteration steps, as at its start) and one ``itKKK_bBBBBB.npz`` per finished batch, each
written atomically (temp file + rename), so a run killed at any moment resumes with
``resume=True`` without redoing finished batches.
"""
from __future__ import annotations

import json
import math

import numpy as np

from .artifact import ArtifactError, atomic_savez, atomic_write_text, load_npz
from ..executors import RESULT_FIELDS


class Checkpoints:
    """Reading and writing ``self.ckpt`` for `build.MeshBuilder` (which sets ``ckpt``, ``meta``,
    ``config``, ``columns``, ``resume``, ``seed_fn``, ``model``, ``cset`` and ``_cache``)."""

    def _open_checkpoint(self):
        meta_path = self.ckpt / "meta.json"
        if self.ckpt.exists() and not self.resume:
            raise ArtifactError(f"a checkpoint {self.ckpt} exists from an unfinished run: "
                                "pass --resume to continue it, or delete it to start over")
        if self.resume and meta_path.exists():
            try:
                old = json.loads(meta_path.read_text())
            except (OSError, json.JSONDecodeError):
                raise ArtifactError(f"checkpoint {self.ckpt}: meta.json is corrupt") from None
            for key, what in (("config_digest", "mesh config"), ("model_hash", "model/controllers")):
                if old.get(key) != self.meta[key]:
                    raise ArtifactError(f"checkpoint {self.ckpt} was made with another {what} "
                                        f"({old.get(key)} != {self.meta[key]}); refusing to mix them")
            return
        self.ckpt.mkdir(parents=True, exist_ok=True)
        atomic_write_text(meta_path, json.dumps(self.meta, sort_keys=True))

    def _seeds(self) -> np.ndarray:
        path = self.ckpt / "seeds.npz"
        if path.exists():
            return load_npz(path, "checkpoint seeds")["seeds"]
        seeds = np.asarray(self.seed_fn(self.config), dtype=float)
        if seeds.shape != (self.config.seed_count, 10) or not np.all(np.isfinite(seeds)):
            raise RuntimeError(f"seed states have shape {seeds.shape}, expected ({self.config.seed_count}, 10)")
        atomic_savez(path, seeds=seeds)
        return seeds

    def _metric(self) -> np.ndarray:
        """L / radius_scale of `analysis.mesh.metric`, computed once and kept in the checkpoint."""
        from ..executors import step_rows
        from .metric import metric_map
        path = self.ckpt / "metric.npz"
        if path.exists():
            return load_npz(path, "checkpoint metric")["L"]
        check = self.config.check_liftoff
        L = metric_map(self.config, self._seeds(), lambda X, c, s: step_rows(X, c, s, check, self.model, self.cset))
        L = L / self.config.radius_scale
        atomic_savez(path, L=L)
        return L

    def _state(self):
        """(P, origin, stats, stepped, pending): the points, their (parent, column) origins, the
        finished iterations' statistics, the flat (point · ncol + column) rows stepped so far in
        iteration order, and the rows the next iteration steps."""
        path = self.ckpt / "state.npz"
        if path.exists():
            s = load_npz(path, "checkpoint state")
            stats = [dict(zip(s["stat_keys"], row)) for row in s["stats"].tolist()]
            return s["P"], s["origin"], stats, s["stepped"], s["pending"]
        seeds = self._seeds()
        none = np.zeros(0, np.int64)
        return seeds, np.full((len(seeds), 2), -1, np.int64), [], none, self._all_rows(0, len(seeds))

    def _save_state(self, P, origin, stats, stepped, pending):
        keys = ["iteration", "points", "parents", "rows", "added", "failures", "wall_s", "frontier", "guide_worst"]
        atomic_savez(self.ckpt / "state.npz", P=P, origin=origin, stat_keys=np.array(keys),
                     stats=np.array([[s[k] for k in keys] for s in stats], dtype=float).reshape(-1, len(keys)),
                     stepped=stepped, pending=pending)

    def _all_rows(self, first: int, last: int) -> np.ndarray:
        """The flat rows of every column of points first..last-1."""
        return np.arange(first * len(self.columns), last * len(self.columns), dtype=np.int64)

    def _batch_path(self, it, b):
        return self.ckpt / f"it{it:03d}_b{b:06d}.npz"

    def _batch_ok(self, it, b) -> bool:
        path = self._batch_path(it, b)
        if not path.exists():
            return False
        try:
            load_npz(path)
            return True
        except ArtifactError:
            path.unlink()
            return False

    def _results(self, stats, stepped, n: int, fields=RESULT_FIELDS) -> dict:
        """Every finished iteration's step results (``fields``) as (n, ncol, ...) arrays: the
        row ``stepped[j]`` = point · ncol + column holds its step; a row never stepped has code
        -1 and NaN elsewhere."""
        ncol = len(self.columns)
        parts = []
        for st in stats:
            it, rows = int(st["iteration"]), int(st["rows"])
            key = (it, rows)
            if key not in self._cache:
                nb = math.ceil(rows / self.config.batch_rows)
                chunks = [load_npz(self._batch_path(it, b), "checkpoint batch") for b in range(nb)]
                self._cache[key] = {f: np.concatenate([r[f] for r in chunks]) for f in RESULT_FIELDS}
            parts.append(self._cache[key])
        in_order = len(stepped) == n * ncol and np.array_equal(stepped, np.arange(n * ncol))
        out = {}
        for f in fields:
            values = [p[f] for p in parts]
            if in_order:
                out[f] = np.concatenate(values)  # every row, in order: no scatter
            else:
                like = values[0] if values else np.zeros(0)
                fill = -1 if f == "codes" else np.nan
                out[f] = np.full((n * ncol, *like.shape[1:]), fill, like.dtype)
                if values:
                    out[f][stepped] = np.concatenate(values)
        return {f: v.reshape(n, ncol, *v.shape[1:]) for f, v in out.items()}
