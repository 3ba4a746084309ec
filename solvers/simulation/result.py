"""One run's result: the summary metrics and the sampled series, as JSON and as CSV.

The CSV has one column per scalar component, named by series, component and unit
(:data:`CSV_COLUMNS`): ``t_s``, ``dq_joint1_rad_s``, ``twist_vx_m_s``.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from .scenario import Scenario


@dataclass(frozen=True)
class SimulationResult:
    """One run: the summary metrics (:mod:`.metrics`) and the sampled series.

    ``series`` maps names to numpy arrays with one row per sample: ``t`` (s), ``q``, ``dq``, ``ddq``
    (measured: rad, rad/s, rad/s^2), ``dq_cmd`` (the resolver's command, rad/s), ``tau`` (motor) and
    ``friction`` (N m), ``bristle`` (LuGre z, rad),
    ``ee_position`` (m), ``ee_orientation`` and ``base_orientation`` (quaternions xyzw),
    ``base_position`` (m), ``base_velocity`` ([v; omega] in the base frame), ``base_acceleration``,
    ``status`` (str), ``optimised`` (bool: inside [t1, t2]), ``task_residual``,
    ``tracking_error_position`` (m), ``tracking_error_orientation`` (rad), ``solve_time_us``,
    ``limited`` (bool per joint: a joint limit changed that joint's command), ``limit_scale``
    (the safety layer's factor, 1 when it did not act), ``forced_in_band`` (joints no task
    solution within the speed limits keeps out of the band at that state), and what each command
    was computed from, so that any step can be replayed (:mod:`solvers.stepping`): ``twist`` (the
    commanded twist handed to the resolver, [v; omega] in the inertial frame, m/s and rad/s; its
    3 linear rows for a position task), ``dq_now`` (theta_dot_now handed to it, rad/s) and
    ``window_weight`` (the window weight of the step, in [0, 1]).
    """

    resolver: str
    scenario: Scenario
    summary: dict[str, Any]
    series: dict[str, np.ndarray]
    joint_names: tuple[str, ...] = ()
    #: 'revolute' or 'prismatic' per joint: a prismatic joint's q, dq, peak_dq and v_s are in m, m/s
    joint_types: tuple[str, ...] = ()

    @property
    def joint_units(self) -> tuple[str, ...]:
        """The unit of each joint's velocity quantities (dq, dq_cmd, peak_dq, v_s): 'rad/s', or
        'm/s' for a prismatic joint (:data:`JOINT_VELOCITY_UNITS`)."""
        return tuple(JOINT_VELOCITY_UNITS[kind] for kind in self.joint_types)

    def decimate(self, max_points: int) -> "SimulationResult":
        """A copy whose series keep about ``max_points`` evenly strided samples, always the last one.

        The summary is unchanged (it was computed from the full series).
        """
        samples = len(self.series["t"])
        if max_points < 2:
            raise ValueError("max_points: must be >= 2")
        if samples <= max_points:
            return self
        stride = int(np.ceil((samples - 1) / (max_points - 1)))
        index = np.arange(0, samples, stride)
        if index[-1] != samples - 1:
            index = np.append(index, samples - 1)
        return replace(self, series={k: v[index] for k, v in self.series.items()})

    def to_json_dict(self, max_points: int | None = None) -> dict[str, Any]:
        """Resolver, scenario, summary and series as JSON-able lists (optionally decimated)."""
        result = self.decimate(max_points) if max_points else self
        return {
            "resolver": self.resolver,
            "scenario": self.scenario.to_dict(),
            "joint_names": list(self.joint_names),
            "joint_types": list(self.joint_types),
            "joint_units": list(self.joint_units),
            "summary": self.summary,
            "series": {k: v.tolist() for k, v in result.series.items()},
        }

    def csv_columns(self) -> tuple[list[str], np.ndarray]:
        """Header and rows (object array) of the CSV export: one column per scalar component.

        Column names say what and in which unit: ``t_s``, ``dq_joint1_rad_s`` (series, joint
        name, unit; ``dq_finger_m_s`` for a prismatic joint), ``ee_position_x_m``,
        ``base_velocity_wz_rad_s`` (:data:`CSV_COLUMNS`).
        """
        header, columns = [], []
        for name, values in self.series.items():
            header.extend(csv_names(name, values.shape[1] if values.ndim > 1 else None, self.joint_names,
                                    self.joint_types))
            if values.ndim == 1:
                columns.append(values.astype(object))
            else:
                columns.extend(values[:, i].astype(object) for i in range(values.shape[1]))
        return header, np.column_stack(columns)

    def to_csv(self, file) -> None:
        """Write the series as CSV to a path or a text file object."""
        header, rows = self.csv_columns()
        if isinstance(file, io.TextIOBase) or hasattr(file, "write"):
            _write_csv(file, header, rows)
        else:
            with open(file, "w", newline="") as fh:
                _write_csv(fh, header, rows)


_XYZ = ("x", "y", "z")
_QUATERNION = ("qx", "qy", "qz", "qw")
_TWIST = ("vx_m_s", "vy_m_s", "vz_m_s", "wx_rad_s", "wy_rad_s", "wz_rad_s")
#: CSV naming of each series: (components, unit). Components "joints" are the robot's joint names,
#: a tuple names the components of a vector, None is a scalar; the unit ends the column name
#: ("rad_s" is rad/s, "rad_s2" rad/s^2, "N_m" N m; "" for no unit or one already in the name).
CSV_COLUMNS = {
    "t": (None, "s"),
    "q": ("joints", "rad"),
    "dq": ("joints", "rad_s"),
    "dq_cmd": ("joints", "rad_s"),
    "ddq": ("joints", "rad_s2"),
    "tau": ("joints", "N_m"),
    "friction": ("joints", "N_m"),
    "bristle": ("joints", "rad"),
    "ee_position": (_XYZ, "m"),
    "ee_orientation": (_QUATERNION, ""),
    "base_position": (_XYZ, "m"),
    "base_orientation": (_QUATERNION, ""),
    "base_velocity": (_TWIST, ""),
    "base_acceleration": (("vx_m_s2", "vy_m_s2", "vz_m_s2", "wx_rad_s2", "wy_rad_s2", "wz_rad_s2"), ""),
    "twist": (_TWIST, ""),
    "dq_now": ("joints", "rad_s"),
    "window_weight": (None, ""),
    "tracking_error_position": (None, "m"),
    "tracking_error_orientation": (None, "rad"),
}
#: Unit of a joint's velocity quantities by joint type (the wire's ``joint_units``).
JOINT_VELOCITY_UNITS = {"revolute": "rad/s", "prismatic": "m/s"}
#: The CSV unit of a per-joint series for a prismatic joint: lengths for angles, forces for torques.
PRISMATIC_CSV_UNITS = {"rad": "m", "rad_s": "m_s", "rad_s2": "m_s2", "N_m": "N"}


def csv_names(name: str, width: int | None, joint_names: tuple[str, ...] = (),
              joint_types: tuple[str, ...] = ()) -> list[str]:
    """The CSV column names of series ``name`` with ``width`` components (None: a scalar).

    A series not in :data:`CSV_COLUMNS` is named by its joints when it has one column per joint,
    else by component index. A per-joint column of a prismatic joint (``joint_types``) carries its
    linear unit (:data:`PRISMATIC_CSV_UNITS`): ``dq_finger_m_s``, ``tau_finger_N``.
    """
    components, unit = CSV_COLUMNS.get(name, (None, ""))
    suffix = f"_{unit}" if unit else ""
    if width is None:
        return [f"{name}{suffix}"]
    joints = joint_names if len(joint_names) == width else tuple(f"joint{i + 1}" for i in range(width))
    if components == "joints" and len(joint_types) == width:
        return [f"{name}_{joint}_{PRISMATIC_CSV_UNITS.get(unit, unit) if kind == 'prismatic' else unit}"
                for joint, kind in zip(joints, joint_types)]
    if components == "joints" or (components is None and name not in CSV_COLUMNS and width == len(joint_names)):
        components = joints
    if isinstance(components, tuple) and len(components) > width:  # a position task's twist: [v] only
        components = components[:width]
    if not isinstance(components, tuple) or len(components) != width:
        components = tuple(str(i) for i in range(width))
    return [f"{name}_{component}{suffix}" for component in components]


def _write_csv(fh, header, rows) -> None:
    writer = csv.writer(fh)
    writer.writerow(header)
    writer.writerows(rows.tolist())
