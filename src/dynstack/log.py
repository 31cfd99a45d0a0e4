"""The record of a run, one row per control cycle, saved as a compressed NPZ.

Columns (N cycles; ``<name>`` a contact, task or level name):

=========================  =============  ================================================
key                        shape          meaning
=========================  =============  ================================================
``t``                      (N,)           time, s
``q``, ``v``               (N, nq/nv)     state at the start of the cycle
``qdd``                    (N, nv)        commanded accelerations
``tau``                    (N, na)        commanded joint torques, N·m
``com``                    (N, 3)         centre of mass, m (world)
``zmp``                    (N, 3)         global ZMP on the ground, m (NaN without contact)
``force/<contact>``        (N, k, 3)      point forces on the robot, N (NaN when inactive);
                                          a surface contact's: k = 1, its resultant (at
                                          its CoP)
``wrench/<contact>``       (N, 6)         a surface contact's wrench (F, M) at its centre
``cop/<contact>``          (N, 3)         centre of pressure of the contact (NaN when inactive)
``error/<task>``           (N, m)         task error (reference − current)
``violation/<level>``      (N,)           ‖violation‖ of the level's rows by the command
``formulation_time``       (N,)           s, the paper's formulation cost (all but the solver)
``solver_time``            (N,)           s, the solver call
``time/<phase>``           (N,)           s, the parts of formulation_time (Timings.phases)
``iterations``             (N,)           solver iterations
``status``                 (N,)           solver status (str)
``phase``                  (N,)           scenario phase name (str)
=========================  =============  ================================================

``meta`` (a JSON string in the file) holds the scenario, robot, formulation, solver,
dt, mass, ``effort_limit`` (the actuated joints' effort limits, N·m, None where the URDF
gives none), the phase table, ``normals`` (the world normal of every contact that was
active, for the support-polygon and ZMP computations) and, for a formulation that drops
inequality rows (pinv), ``dropped_levels`` ({level: rows dropped}).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


_MISSING = object()
"""The cell of a column in a cycle that did not give it (NaN or '' in the frozen log)."""


class Log:
    """Columns of a run, filled cycle by cycle (:meth:`append`) then frozen (:meth:`finish`)."""

    def __init__(self, meta: dict | None = None):
        self.meta = dict(meta or {})
        self._rows: dict[str, list] = {}
        self.columns: dict[str, np.ndarray] = {}
        self._n = 0

    def append(self, **values) -> None:
        """Add one cycle. Columns missing from this cycle are filled with NaN later.
        Numbers, strings and arrays are kept as given (arrays are not copied, as before)
        and made arrays by :meth:`finish`: converting each in the loop cost the next
        control cycle time; lists and tuples are copied into arrays now."""
        n, rows = self._n, self._rows
        for key, value in values.items():
            column = rows.get(key)
            if column is None:
                column = rows[key] = [_MISSING] * n
            if type(value) in (list, tuple):
                value = np.array(value)
            column.append(value)
        self._n = n + 1
        if len(rows) > len(values):  # some columns were not given (keys are unique)
            for column in rows.values():
                if len(column) == n:
                    column.append(_MISSING)

    def finish(self) -> "Log":
        """Stack the rows into arrays (missing cells NaN for numbers, '' for strings)."""
        for key, column in self._rows.items():
            values = [None if value is _MISSING else np.asarray(value) for value in column]
            sample = next(value for value in values if value is not None)
            if sample.dtype.kind in "US":
                self.columns[key] = np.array(["" if value is None else str(value)
                                              for value in values])
            else:
                array = np.full((len(values),) + sample.shape, np.nan)
                for i, value in enumerate(values):
                    if value is not None:
                        array[i] = value
                self.columns[key] = array
        self._rows.clear()
        return self

    def __getitem__(self, key: str) -> np.ndarray:
        return self.columns[key]

    def __contains__(self, key: str) -> bool:
        return key in self.columns

    def keys(self, prefix: str = "") -> list[str]:
        return sorted(k for k in self.columns if k.startswith(prefix))

    def names(self, prefix: str) -> list[str]:
        """The names after ``prefix/`` of the columns ``prefix/<name>``."""
        return [k.split("/", 1)[1] for k in self.keys(prefix + "/")]

    def __len__(self) -> int:
        return len(self.columns.get("t", ()))

    def save(self, path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, __meta__=np.array(json.dumps(self.meta)), **self.columns)
        return path

    @classmethod
    def load(cls, path) -> "Log":
        with np.load(Path(path), allow_pickle=False) as data:
            log = cls(json.loads(str(data["__meta__"])))
            log.columns = {key: data[key] for key in data.files if key != "__meta__"}
        return log
