"""Row files for ``fivelink step --in ROWS --out RESULTS``.

ROWS (``.csv`` or ``.npy``): one row per step to take, 12 numbers::

    controller, slope_deg, q1, q2, q3, q4, q5 (deg), qd1, qd2, qd3, qd4, qd5 (deg/s)

the pre-impact state in the paper's coordinates (docs/conventions.md). A CSV may start with one header
line (any line whose first field is not a number); blank lines and lines starting with ``#``
are skipped; fields are comma separated. A ``.npy`` holds a float (N, 12) array (or (12,) for
one row). Controllers must be integers, slopes finite; a state entry may be ``nan`` (the row
then gets the failure code ``invalid_state``, never a crash); a finite entry outside the
physical range (`model.coordinates.state_range_error`, e.g. q1 = 1e6 deg) is refused.

RESULTS (``.csv`` or ``.npy``, by extension), one row per input row, columns `RESULT_COLUMNS`::

    row, controller, slope_deg, code, failure,
    q1..q5 (deg), qd1..qd5 (deg/s)            next pre-impact state, nan if the step failed,
    end_q1..end_q5, end_qd1..end_qd5          the state where the step ended (== the above on
                                              success; the failing state otherwise),
    duration (s), length (m), peak_torque_1..4 (N m), max_friction_ratio, min_normal_force (N),
    impulse_ratio, liftoff_velocity (m/s), scuff_depth (m)

``code`` is the failure code (0 = ok; `records.FAILURE_NAMES`: 1 stance_knee, 2 swing_knee,
3 hip, 4 torso_top, 5 timeout, 6 non_finite, 7 invalid_state, then a model's failure set's) and
``failure`` its name; the diagnostics are `records.DIAG_NAMES`. The ``.npy`` form is a float array of the same columns without ``failure``.
Non-finite diagnostics (e.g. an infinite friction ratio) are written as ``inf``/``nan``.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..model.coordinates import state_range_error
from ..records import DIAG_FIELDS, DIAG_NAMES, FAILURE_NAMES

ROW_COLUMNS = ("controller", "slope_deg", "q1", "q2", "q3", "q4", "q5", "qd1", "qd2", "qd3", "qd4", "qd5")
STATE_COLUMNS = ROW_COLUMNS[2:]
RESULT_COLUMNS = (("row", "controller", "slope_deg", "code", "failure") + STATE_COLUMNS
                  + tuple(f"end_{c}" for c in STATE_COLUMNS) + DIAG_NAMES)
NUMERIC_RESULT_COLUMNS = tuple(c for c in RESULT_COLUMNS if c != "failure")
DEG = 180.0 / math.pi


def _parse_float(text, where):
    try:
        return float(text)
    except ValueError:
        raise UserError(f"{where}: {text!r} is not a number") from None


def _read_csv(path: Path) -> np.ndarray:
    rows = []
    with open(path, newline="") as f:
        for lineno, fields in enumerate(csv.reader(f), start=1):
            fields = [x.strip() for x in fields]
            if not fields or all(x == "" for x in fields) or fields[0].startswith("#"):
                continue
            _check_delimiter(fields, f"{path}:{lineno}")
            if not rows and lineno == _first_content_line(path):
                try:
                    float(fields[0])
                except ValueError:
                    continue  # header
            if len(fields) != len(ROW_COLUMNS):
                raise UserError(f"{path}:{lineno}: expected {len(ROW_COLUMNS)} fields "
                                 f"({', '.join(ROW_COLUMNS)}), got {len(fields)}")
            rows.append([_parse_float(x, f"{path}:{lineno}") for x in fields])
    return np.array(rows, dtype=float).reshape(-1, len(ROW_COLUMNS))


OTHER_DELIMITERS = {";": "semicolons", "\t": "tabs", "|": "bars"}


def _check_delimiter(fields: list, where: str):
    """A line that is one field holding another delimiter: a CSV written with ';' (a spreadsheet
    in a decimal-comma locale), tabs or bars; named here, not read as a header or 'no rows'."""
    if len(fields) == 1:
        for mark, name in OTHER_DELIMITERS.items():
            if mark in fields[0]:
                raise UserError(f"{where}: fields separated by {name}: the rows file must be comma-separated "
                                f"({', '.join(ROW_COLUMNS)}), with '.' as the decimal point")


def _first_content_line(path: Path) -> int:
    with open(path) as f:
        for lineno, line in enumerate(f, start=1):
            s = line.strip()
            if s and not s.startswith("#"):
                return lineno
    return 0


def read_rows(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X (N, 10) in rad and rad/s, controllers (N,) int, slopes_deg (N,)) from a ROWS file."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"rows file {str(path)!r} does not exist")
    ext = path.suffix.lower()
    if ext == ".csv":
        A = _read_csv(path)
    elif ext == ".npy":
        try:
            A = np.load(path, allow_pickle=False)
        except Exception as err:  # noqa: BLE001 - any unreadable file is a bad input
            raise UserError(f"{path}: not a readable .npy file ({err})") from None
        if A.dtype.kind not in "fiu":
            raise UserError(f"{path}: expected a numeric array, got dtype {A.dtype}")
        A = np.asarray(A, dtype=float)
        if A.ndim == 1 and A.shape[0] == len(ROW_COLUMNS):
            A = A[None]
        if A.ndim != 2 or A.shape[1] != len(ROW_COLUMNS):
            raise UserError(f"{path}: expected an (N, {len(ROW_COLUMNS)}) array "
                             f"({', '.join(ROW_COLUMNS)}), got shape {A.shape}")
    else:
        raise UserError(f"rows file {str(path)!r}: unsupported extension {ext!r} (use .csv or .npy)")
    if A.shape[0] == 0:
        raise UserError(f"{path}: no rows")
    c, s = A[:, 0], A[:, 1]
    bad = ~np.isfinite(c) | (c != np.round(c))
    if np.any(bad):
        raise UserError(f"{path}: controller must be an integer (rows {np.flatnonzero(bad)[:5].tolist()})")
    bad = ~np.isfinite(s)
    if np.any(bad):
        raise UserError(f"{path}: slope_deg must be finite (rows {np.flatnonzero(bad)[:5].tolist()})")
    X = np.deg2rad(A[:, 2:])
    for i, x in enumerate(X):
        problem = state_range_error(x)
        if problem:
            raise UserError(f"{path}: row {i}: {problem}")
    return X, c.astype(np.int64), s.copy()


def result_table(result) -> np.ndarray:
    """The numeric result columns (`NUMERIC_RESULT_COLUMNS`) of a `BatchResult` as (N, M)."""
    n = len(result.codes)
    diag = np.column_stack([getattr(result, f) for f in DIAG_FIELDS]).reshape(n, len(DIAG_NAMES))
    return np.column_stack([np.arange(n), result.controllers, result.slopes_deg, result.codes,
                            result.x_next * DEG, result.x_end * DEG, diag]).reshape(n, len(NUMERIC_RESULT_COLUMNS))


def write_results(path, result) -> None:
    """Write a `BatchResult` to ``.csv`` or ``.npy`` (module docstring)."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".csv", ".npy"):
        raise UserError(f"results file {str(path)!r}: unsupported extension {ext!r} (use .csv or .npy)")
    T = result_table(result)
    if ext == ".npy":
        np.save(path, T)
        return
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(RESULT_COLUMNS)
        for i, row in enumerate(T):
            vals = [repr(float(v)) for v in row]
            code = int(row[3])
            out = [str(int(row[0])), str(int(row[1])), vals[2], str(code), FAILURE_NAMES[code]] + vals[4:]
            w.writerow(out)
