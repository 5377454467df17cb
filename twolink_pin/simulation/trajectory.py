"""The result of a simulation: one typed, sampled closed-loop trajectory.

A :class:`Trajectory` saves to CSV with the header

``t,q1..q<nq>,v1..v<nv>,tau1..tau<nv>,qref1..qref<nq>,ee_x,ee_y,ee_z``

(one row per output sample) and to NPZ (which also keeps the synthetic control
``v_cmd``, the joint names and the label). Both writes go through
:func:`twolink_pin.outputs.write_outputs`: the file appears whole or not at all,
and a file that was there before is kept if the write fails.
"""

from __future__ import annotations

import io
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..exceptions import OutputPathError, TrajectoryFileError
from ..input_paths import file_problem
from ..outputs import write_outputs

Array = NDArray[np.float64]
#: First bytes of a zip archive (an .npz file is one): a member, or an empty archive.
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A sampled closed-loop trajectory.

    Attributes:
        t: sample times [s], shape ``(N,)``, increasing.
        q: joint configurations [rad], shape ``(N, nq)``.
        v: joint velocities [rad/s], shape ``(N, nv)``.
        tau: applied joint torques [N m], shape ``(N, nv)``.
        v_cmd: synthetic control (commanded acceleration of Eq. 7) [rad/s^2],
            shape ``(N, nv)``; NaN where the controller has none.
        q_ref: reference configuration [rad], shape ``(N, nq)``.
        ee: end-effector position in the world frame [m], shape ``(N, 3)``;
            NaN when it was not recorded.
        error: tangent-space error ``q_ref (-) q`` [rad], shape ``(N, nv)``
            (``q_ref - q`` for ordinary joints; computed with the robot's
            ``difference`` for continuous joints).
        joint_names: names of the joints, one per velocity entry.
        label: a short name for plots and replays ("MPC", "LQ").
    """

    t: Array
    q: Array
    v: Array
    tau: Array
    v_cmd: Array
    q_ref: Array
    ee: Array
    error: Array = field(default=None)  # type: ignore[assignment]
    joint_names: tuple[str, ...] = ()
    label: str = ""

    def __post_init__(self) -> None:
        source = self.label or "<trajectory>"
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise TrajectoryFileError(source, f"t must be a non-empty vector, got shape {t.shape}")
        # Array methods, not np.all / np.any: their Python wrappers cost more than the
        # tests on a run's samples.
        if not np.isfinite(t).all():
            raise TrajectoryFileError(source, f"t holds NaN or inf (first at row {_first_bad(t)})")
        if t.size > 1 and not (t[1:] > t[:-1]).all():
            row = int(np.argmax(np.diff(t) <= 0)) + 1
            raise TrajectoryFileError(source, f"t is not strictly increasing (row {row})")
        n = t.size
        object.__setattr__(self, "t", t)
        for name in ("q", "v", "tau", "v_cmd", "q_ref", "ee"):
            object.__setattr__(self, name, _rows(source, name, getattr(self, name), n))
        nq, nv = self.q.shape[1], self.v.shape[1]
        expected = {"q_ref": nq, "tau": nv, "v_cmd": nv, "ee": 3}
        for name, cols in expected.items():
            got = getattr(self, name).shape[1]
            if got != cols:
                raise TrajectoryFileError(source, f"{name} has {got} columns, expected {cols}")
        for name in ("q", "v", "q_ref"):
            arr = getattr(self, name)
            if not np.isfinite(arr).all():
                raise TrajectoryFileError(
                    source, f"{name} holds NaN or inf (first at row {_first_bad(arr)})"
                )
        if self.error is None:
            if nq != nv:
                raise TrajectoryFileError(
                    source, "error must be given for continuous joints (nq != nv)"
                )
            object.__setattr__(self, "error", self.q_ref - self.q)
        else:
            error = _rows(source, "error", self.error, n)
            if error.shape[1] != nv:
                raise TrajectoryFileError(
                    source, f"error has {error.shape[1]} columns, expected {nv}"
                )
            object.__setattr__(self, "error", error)
        if not self.joint_names:
            names = tuple(f"joint{i + 1}" for i in range(nv))
            object.__setattr__(self, "joint_names", names)
        elif len(self.joint_names) != nv:
            raise TrajectoryFileError(
                source, f"{len(self.joint_names)} joint names for {nv} joints"
            )

    # ---------------------------------------------------------------- shape
    @property
    def nq(self) -> int:
        """Size of a configuration."""
        return self.q.shape[1]

    @property
    def nv(self) -> int:
        """Number of degrees of freedom."""
        return self.v.shape[1]

    @property
    def n_samples(self) -> int:
        """Number of output samples."""
        return self.t.shape[0]

    @property
    def duration(self) -> float:
        """Time span covered [s]."""
        return float(self.t[-1] - self.t[0]) if self.n_samples else 0.0

    def with_label(self, label: str) -> Trajectory:
        """The same trajectory under another label."""
        return Trajectory(**{**self._fields(), "label": label})

    def _fields(self) -> dict:
        return {
            "t": self.t,
            "q": self.q,
            "v": self.v,
            "tau": self.tau,
            "v_cmd": self.v_cmd,
            "q_ref": self.q_ref,
            "ee": self.ee,
            "error": self.error,
            "joint_names": self.joint_names,
            "label": self.label,
        }

    # ------------------------------------------------------------------ CSV
    def csv_header(self) -> list[str]:
        """Column names of the CSV form."""
        return (
            ["t"]
            + [f"q{i + 1}" for i in range(self.nq)]
            + [f"v{i + 1}" for i in range(self.nv)]
            + [f"tau{i + 1}" for i in range(self.nv)]
            + [f"qref{i + 1}" for i in range(self.nq)]
            + ["ee_x", "ee_y", "ee_z"]
        )

    def csv_bytes(self) -> bytes:
        """The CSV form (header and one row per sample, full precision)."""
        table = np.column_stack([self.t, self.q, self.v, self.tau, self.q_ref, self.ee])
        buffer = io.StringIO()
        buffer.write(",".join(self.csv_header()) + "\n")
        np.savetxt(buffer, table, delimiter=",", fmt="%.17g")
        return buffer.getvalue().encode()

    def npz_bytes(self) -> bytes:
        """The NPZ form: every field, the joint names and the label."""
        fields = self._fields()
        fields["joint_names"] = np.array(self.joint_names)
        fields["label"] = np.array(self.label)
        buffer = io.BytesIO()
        np.savez(buffer, **fields)
        return buffer.getvalue()

    def file_bytes(self, path: str | Path) -> bytes:
        """The CSV or NPZ form, chosen by the suffix of ``path``."""
        suffix = Path(path).suffix.lower()
        if suffix == ".csv":
            return self.csv_bytes()
        if suffix == ".npz":
            return self.npz_bytes()
        raise OutputPathError(path, f"unknown suffix '{suffix}': expected .csv or .npz")

    def to_csv(self, path: str | Path) -> Path:
        """Write the CSV form (all or nothing, :func:`~twolink_pin.outputs.write_outputs`)."""
        return write_outputs({Path(path): self.csv_bytes()})[0]

    def to_npz(self, path: str | Path) -> Path:
        """Write every field (NumPy ``.npz``), all or nothing, and return the path."""
        return write_outputs({Path(path): self.npz_bytes()})[0]

    def save(self, path: str | Path) -> Path:
        """Write CSV or NPZ according to the suffix."""
        return write_outputs({Path(path): self.file_bytes(path)})[0]

    @classmethod
    def from_csv(cls, path: str | Path, label: str | None = None) -> Trajectory:
        """Read the CSV form; the joint counts are deduced from the header.

        The error is recomputed as ``q_ref - q`` (exact for ordinary joints; for
        continuous joints use NPZ, which keeps the tangent-space error).
        """
        import csv  # only where a file is read (start-up of the CLI)

        path = Path(path)
        try:
            with path.open(newline="", encoding="utf-8-sig") as f:  # a UTF-8 BOM is skipped
                header = next(csv.reader(f), None)
            if not header:
                raise TrajectoryFileError(path, "the file is empty")
            if any("\x00" in h for h in header):
                raise TrajectoryFileError(path, "it is a binary file (NUL bytes), not a CSV table")
            header = [h.strip() for h in header]
            nq = _count(header, "q")
            nv = _count(header, "v")
            expected = (
                ["t"]
                + [f"q{i + 1}" for i in range(nq)]
                + [f"v{i + 1}" for i in range(nv)]
                + [f"tau{i + 1}" for i in range(nv)]
                + [f"qref{i + 1}" for i in range(nq)]
                + ["ee_x", "ee_y", "ee_z"]
            )
            if nq == 0 or nv == 0 or header != expected:
                raise TrajectoryFileError(
                    path,
                    "unexpected columns: expected t,q1..qn,v1..vn,tau1..taun,qref1..qrefn,"
                    f"ee_x,ee_y,ee_z; found {','.join(header)}",
                )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # "input contained no data"
                table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except TrajectoryFileError:
            raise
        except OSError as error:
            reason = f"cannot read it ({error.strerror or error})"
            raise TrajectoryFileError(path, reason) from error
        except UnicodeDecodeError as error:
            bad = error.object[error.start : error.start + 1].hex()
            reason = f"it is not a UTF-8 text file (byte 0x{bad}), expected a CSV table"
            raise TrajectoryFileError(path, reason) from None
        except ValueError as error:
            raise TrajectoryFileError(path, _csv_reason(error, len(expected))) from None
        if table.shape[0] == 0:
            raise TrajectoryFileError(path, "it has no data rows")
        if table.shape[1] != len(expected):
            raise TrajectoryFileError(
                path, f"rows have {table.shape[1]} values, expected {len(expected)}"
            )
        numeric = table[:, : 1 + 2 * nq + 2 * nv + nq]  # t, q, v, tau, qref
        if not np.all(np.isfinite(numeric)):
            row, col = np.argwhere(~np.isfinite(numeric))[0]
            raise TrajectoryFileError(
                path, f"data row {row + 1}, column {expected[col]} holds {numeric[row, col]}"
            )
        if np.any(np.diff(table[:, 0]) <= 0):
            raise TrajectoryFileError(path, "column t is not strictly increasing")
        c = np.cumsum([1, nq, nv, nv, nq])
        q, v, tau, q_ref = (
            table[:, 1 : c[1]],
            table[:, c[1] : c[2]],
            table[:, c[2] : c[3]],
            table[:, c[3] : c[4]],
        )
        error = q_ref - q if nq == nv else np.full((len(table), nv), np.nan)
        try:
            return cls(
                t=table[:, 0],
                q=q,
                v=v,
                tau=tau,
                v_cmd=np.full_like(v, np.nan),
                q_ref=q_ref,
                ee=table[:, c[4] :],
                error=error,
                label=path.stem if label is None else label,
            )
        except TrajectoryFileError as error:
            raise TrajectoryFileError(path, error.reason) from None

    @classmethod
    def from_npz(cls, path: str | Path) -> Trajectory:
        """Read the NPZ form written by :meth:`to_npz`."""
        import zipfile  # ~5 ms at start-up: only to read a file

        path = Path(path)
        try:
            with path.open("rb") as f:
                if f.read(4) not in _ZIP_MAGIC:
                    raise TrajectoryFileError(path, "not a valid .npz file (no zip archive)")
            with np.load(path, allow_pickle=False) as z:
                missing = {"t", "q", "v", "tau", "v_cmd", "q_ref", "ee", "error"} - set(z.files)
                if missing:
                    raise TrajectoryFileError(path, f"missing arrays {sorted(missing)}")
                kw = {k: z[k] for k in ("t", "q", "v", "tau", "v_cmd", "q_ref", "ee", "error")}
                names = tuple(str(n) for n in z["joint_names"]) if "joint_names" in z.files else ()
                label = str(z["label"]) if "label" in z.files else path.stem
        except TrajectoryFileError:
            raise
        except OSError as error:
            raise TrajectoryFileError(path, f"cannot read it ({error})") from error
        except (ValueError, EOFError, KeyError, zipfile.BadZipFile) as error:
            raise TrajectoryFileError(path, f"not a valid .npz file ({error})") from error
        try:
            return cls(**kw, joint_names=names, label=label)
        except TrajectoryFileError as error:
            raise TrajectoryFileError(path, error.reason) from None

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a CSV or NPZ trajectory according to its suffix."""
        path = Path(path)
        if (problem := file_problem(path)) is not None:  # a folder, a FIFO, /dev/null...
            raise TrajectoryFileError(path, problem)
        if path.suffix.lower() == ".npz":
            return cls.from_npz(path)
        return cls.from_csv(path)


def _csv_reason(error: Exception, n_columns: int) -> str:
    """numpy's loadtxt message in the project's words (without its advice)."""
    text = str(error)
    changed = re.search(r"columns changed from (\d+) to (\d+) at row (\d+)", text)
    if changed:
        row = int(changed.group(3))  # numpy counts data rows from 1 (after skiprows)
        return f"data row {row} has {changed.group(2)} values, expected {n_columns}"
    return f"not a numeric CSV table ({text.split(';')[0]})"


def _rows(source: str, name: str, value, n: int) -> Array:
    """``value`` as an ``(n, k)`` float array (a vector of length ``n`` is one column)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise TrajectoryFileError(source, f"{name} is not numeric ({error})") from None
    if arr.ndim == 1 and arr.size == n:
        arr = arr.reshape(n, 1)
    if arr.ndim != 2 or arr.shape[0] != n:
        raise TrajectoryFileError(source, f"{name} has shape {arr.shape}, expected ({n}, ...)")
    return arr


def _first_bad(arr: Array) -> int:
    """Index of the first row holding NaN or inf."""
    bad = ~np.isfinite(arr.reshape(len(arr), -1)).all(axis=1)
    return int(np.argmax(bad))


def _count(header: list[str], prefix: str) -> int:
    n = 0
    while f"{prefix}{n + 1}" in header:
        n += 1
    return n
