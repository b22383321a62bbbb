"""The report's CSV tables: cell formatting, the time-series column contract, and the writers of
``sweep.csv``, ``sizing.csv``, ``power.csv``, ``limits.csv``, ``flags.csv``, ``thesis_comparison.csv``,
``soil.csv``, ``simulation.csv`` and ``timeseries/<load>-<CASE>.csv``.

Only formatting: every number comes from the sizing library or the simulation.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..design import JOINTS
from .folder import ReportError, _write_text

if TYPE_CHECKING:  # pragma: no cover
    from .data import ReportData

TIMESERIES_COLUMNS = (
    ("time_s",)
    + tuple(f"{j}_angle_rad" for j in JOINTS)
    + tuple(f"{j}_rate_rad_s" for j in JOINTS)
    + tuple(f"{j}_accel_rad_s2" for j in JOINTS)
    + ("tip_force_x_N", "tip_force_y_N")
    + tuple(f"{j}_torque_Nm" for j in JOINTS)
    + tuple(f"{j}_power_W" for j in JOINTS)
    + ("total_power_W",)
    + tuple(f"{j}_cylinder_length_m" for j in JOINTS)
    + tuple(f"{j}_cylinder_jacobian_m_per_rad" for j in JOINTS)
    + tuple(f"{j}_piston_velocity_m_s" for j in JOINTS)
    + tuple(f"{j}_cylinder_force_N" for j in JOINTS)
    + tuple(f"{j}_pressure_drop_Pa" for j in JOINTS)
    + tuple(f"{j}_valve_drop_Pa" for j in JOINTS)
    + tuple(f"{j}_flow_m3_s" for j in JOINTS)
    + ("total_flow_m3_s", "pump_power_W")
)


# ----------------------------------------------------------------------------- plain values and rows


def _plain(value):
    """JSON-able Python values from numpy scalars/arrays, tuples and dicts (NaN/inf -> None)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _rows(rows) -> list[dict]:
    return [dict(_plain(r)) for r in (rows or ())]


def _cell(v) -> str:
    """One CSV cell: repr-exact floats, true/false, empty for missing."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return repr(v) if math.isfinite(v) else ""
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return str(v)


def _columns(rows: list[dict], first=()) -> list[str]:
    cols = [c for c in first if any(c in r for r in rows)]
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    return cols


def rows_to_csv(rows: list[dict], columns=None) -> str:
    """CSV text of a list of row dicts (header row, no index)."""
    columns = list(columns) if columns is not None else _columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in columns])
    return buf.getvalue()


def columns_to_csv(data: dict, columns=None) -> str:
    """CSV text of a dict of equal-length 1-D arrays (one column each); non-finite values as empty cells."""
    columns = list(columns) if columns is not None else list(data.keys())
    arrays = []
    for c in columns:
        raw = np.asarray(data[c])
        if raw.dtype.kind in "biu":  # flags and counts stay whole numbers
            arrays.append([str(int(v)) for v in raw.tolist()])
            continue
        if raw.dtype.kind in "USO":  # labels (a load class)
            arrays.append(["" if v is None else str(v) for v in raw.tolist()])
            continue
        a = raw.astype(float)
        if np.all(np.isfinite(a)):
            arrays.append(list(map(repr, a.tolist())))
        else:
            arrays.append([repr(v) if math.isfinite(v) else "" for v in a.tolist()])
    out = [",".join(columns)]
    out.extend(",".join(row) for row in zip(*arrays))
    return "\n".join(out) + "\n"


def timeseries_columns(data: dict) -> list[str]:
    """The contract's columns first (in order), then any extra columns the sizing gives."""
    missing = [c for c in TIMESERIES_COLUMNS if c not in data]
    if missing:
        raise ReportError("timeseries", f"the sizing did not provide the report columns {', '.join(missing)}")
    return list(TIMESERIES_COLUMNS) + [c for c in data if c not in TIMESERIES_COLUMNS]



def _sim_columns(data: ReportData) -> dict:
    """The simulation's flat table (``columns()``, the report contract of the simulation module)."""
    sim = data.simulation
    return sim.columns() if hasattr(sim, "columns") else dict(sim)



# ----------------------------------------------------------------------------- writing


def _write_tables(data: ReportData, folder: Path) -> list[str]:
    r = data.result
    files = []

    def put(name, text):
        _write_text(folder / name, text)
        files.append(name)

    put("sweep.csv", rows_to_csv(_rows(r.sweep), _columns(_rows(r.sweep), ("case", "load"))))
    put("sizing.csv", rows_to_csv(_rows(r.cylinders), _columns(_rows(r.cylinders), ("cylinder",))))
    put("power.csv", rows_to_csv(_rows(r.power), _columns(_rows(r.power), ("basis",))))
    put("limits.csv", rows_to_csv(_rows(data.check.limits), _columns(_rows(data.check.limits), ("name",))))
    flag_cols = ("kind", "cylinder", "case", "load", "time_s", "message")
    put("flags.csv", rows_to_csv(_rows(r.flags), _columns(_rows(r.flags), flag_cols) or list(flag_cols)))
    thesis_cols = ("quantity", "unit", "thesis", "tool", "relative_difference", "reason")
    put("thesis_comparison.csv", rows_to_csv(data.thesis, _columns(data.thesis, thesis_cols) or list(thesis_cols)))
    curve = r.soil_curve
    soil_cols = {"beta_rad": curve["beta_rad"], "beta_deg": np.degrees(curve["beta_rad"]),
                 **{k: v for k, v in curve.items() if k != "beta_rad"}}
    put("soil.csv", columns_to_csv(soil_cols))
    if getattr(data, "specs", None) is not None:
        from .specs_figures import write_specs_tables

        write_specs_tables(data, folder, put)
    if data.simulation is not None:
        put("simulation.csv", columns_to_csv(_sim_columns(data)))
    return files


def _write_timeseries(data: ReportData, folder: Path) -> list[str]:
    (folder / "timeseries").mkdir()
    files = []
    for (load, case), cols in data.series.items():
        name = f"timeseries/{load}-{case}.csv"
        _write_text(folder / name, columns_to_csv(cols, timeseries_columns(cols)))
        files.append(name)
    return files


