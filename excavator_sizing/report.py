"""The report folder: CSV tables, PNG plots, ``summary.json`` and ``summary.md``.

This module only formats and draws: every number comes from :mod:`excavator_sizing.sizing`
(and, when present, :mod:`excavator_sizing.simulation`). matplotlib is imported lazily, inside
the drawing code, so that importing this module stays cheap; pandas is never needed here.

The folder is a contract (spreadsheets and scripts read it)::

    <report>/
      .excavator-size-report         marker: this folder is a report of this tool (JSON)
      summary.json                   verdict, sizes, margins, flags, assumptions, tool version, design hash
      summary.md                     human index with the plots embedded and the thesis comparison
      sweep.csv                      one row per motion case and load: peak |torque| per joint, peak powers, critical
      sizing.csv                     one row per cylinder: peak forces, optimal and catalogue bores (mm, in), ports, buckling
      power.csv                      one row per power basis: peaks, engine rating, margin, minimum cycle time
      limits.csv                     one row per limit of the CI gate (excavator-size check), with its margin
      flags.csv                      one row per flag raised by the sizing
      thesis_comparison.csv          quantity, unit, thesis, tool, relative_difference, reason
      soil.csv                       N-factors against the slip angle
      timeseries/<load>-<CASE>.csv   one row per time sample (columns: TIMESERIES_COLUMNS, then extras)
      plots/*.png                    one figure per thesis figure (PLOTS), and the arm in several poses

CSV files are UTF-8, comma separated, with a header row and no index column; numbers are written
with ``repr`` (the shortest text that reads back to the same double), booleans as true/false,
missing values as empty cells. Time series are at the catalogue bores the sizing chose.

Writing is atomic: everything goes into a temporary folder beside the target (``.tmp-<name>-*``),
which is renamed into place only when complete. An interrupted run removes its temporary folder and
leaves the previous report as it was; an existing folder without the marker is never touched.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .design import JOINTS, REFERENCE_DESIGN

MARKER = ".excavator-size-report"
TOOL = "excavator-size"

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

DEPARTURES = (
    ("Exact four-bar linkage",
     "The bucket cylinder drives the four-bar D-L-K-G, solved exactly at every bucket angle; the thesis holds its "
     "linkage angles epsilon2 and epsilon3 constant (Eqs 5.17-5.23), which they are not (notes, item 6)."),
    ("Annulus area on retraction",
     "When a cylinder pulls, the pressurised area is the annulus A_p - A_r, and a retracting cylinder is filled "
     "through its rod chamber; the thesis divides every force by the full piston area (notes, item 10). The "
     "thesis's rule is kept as sizing.pressure_area_rule = \"full\" and its bores are reported beside ours."),
    ("Dead volumes",
     "Every cylinder chamber keeps a dead volume (ports and hoses, design keys head_dead_volume_cm3 and "
     "rod_dead_volume_cm3), so chamber stiffness stays finite at the end of stroke; the thesis's V_A = A_p x "
     "(Eq 4.18) is singular at x = 0 (notes, item 9)."),
    ("Hydraulic power basis",
     "A pressure-compensated pump delivering Q at the supply pressure p_s draws p_s Q / eta from the engine "
     "whatever the load, so the engine check gates on that hydraulic basis; the thesis compares the summed joint "
     "power (Eq 6.22) with the engine rating, which is reported too as the mechanical basis (notes, item 11)."),
    ("Soil cutting angle",
     "The N-factors are computed from the design's angles as given (Eqs 3.35-3.38). With alpha = alpha_c the "
     "thesis's N_w = 0.6875 cannot be reproduced; the comparison table names the alpha that does (notes, item 3)."),
)


class ReportError(Exception):
    """A report folder that cannot be written; ``key`` names the option to change."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}" if key else message)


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


def _write_text(path: Path, text: str) -> None:
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(text)


# ----------------------------------------------------------------------------- target folder


def _is_report(folder: Path) -> bool:
    return (folder / MARKER).is_file()


def check_target(target) -> Path:
    """Refuse a target that is a file or a non-empty folder that is not a report of this tool."""
    target = Path(target)
    if target.is_symlink() or (target.exists() and not target.is_dir()):
        raise ReportError("--out", f"{target} exists and is not a folder; choose another --out")
    if target.is_dir() and not _is_report(target) and any(target.iterdir()):
        raise ReportError("--out", f"{target} exists and is not an {TOOL} report (no {MARKER} marker); "
                                   "choose another --out or remove the folder yourself")
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _swap_into_place(tmp: Path, target: Path) -> None:
    """Rename the finished temporary folder onto ``target`` (the previous report, if any, is removed last)."""
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".tmp-{target.name}-old-", dir=target.parent))
        os.rmdir(old)
        os.rename(target, old)
    try:
        os.rename(tmp, target)
    except BaseException:
        if old is not None and not target.exists():
            os.rename(old, target)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


@contextmanager
def atomic_folder(target: Path, kind: str, design_name: str):
    """Yield a temporary folder beside ``target`` (with the marker file); rename it onto ``target``
    when the block completes, remove it when the block raises (KeyboardInterrupt included)."""
    target = check_target(Path(target))
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".tmp-{target.name}-", dir=target.parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        _write_text(tmp / MARKER, json.dumps({"tool": TOOL, "version": __version__, "kind": kind,
                                              "design": design_name}) + "\n")
        yield tmp
        _swap_into_place(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


# ----------------------------------------------------------------------------- data for the report


FREE_CASE = "ERR"  # the thesis's analysis case (section 6.5)


@dataclass
class ReportData:
    """Everything drawn or tabulated, gathered from the sizing before any file is written."""

    design: object
    result: object
    check: object
    series: dict  # (load, case) -> columns, at the catalogue bores and the design cycle time
    initial: dict  # (load, case) -> columns at the initial cycle time
    design_bores: dict  # (load, case) -> columns at the design's own bores
    thesis: list
    free_case: str
    dig_case: str
    catalogue_bores_m: np.ndarray
    simulation: object = None
    simulation_note: str = ""
    overrides: tuple = ()


def collect(design, result, check=None, simulation=None, overrides=(), simulation_note="") -> ReportData:
    """Gather the report's data from the sizing library (no equations here)."""
    from . import sizing

    cases = sizing.MOTION_CASES
    free_case = FREE_CASE if FREE_CASE in cases else result.critical.get("free", cases[0])
    digging_cases = getattr(design.duty, "digging_cases", None) or (result.critical.get("digging", cases[0]),)
    dig_case = digging_cases[0]
    bores = np.array([row["catalogue_bore_mm"] * 1e-3 for row in result.cylinders])
    t_init = result.initial_cycle_time_s
    initial = {(load, c): sizing.case_timeseries(design, c, load, cycle_time_s=t_init, bores_m=bores)
               for load in sizing.LOADS for c in cases}
    own = {("digging", c): sizing.case_timeseries(design, c, "digging", bores_m=None) for c in cases}
    if check is None:
        check = sizing.check_design(design)
    thesis = list(getattr(result, "thesis_comparison", None) or [])
    if not thesis:
        from .simulation import arm_cylinder_response_time_s

        thesis = sizing.thesis_comparison(design, result, response_time_s=arm_cylinder_response_time_s(design))
    return ReportData(design=design, result=result, check=check, series=result.timeseries, initial=initial,
                      design_bores=own, thesis=_rows(thesis), free_case=free_case, dig_case=dig_case,
                      catalogue_bores_m=bores, simulation=simulation, simulation_note=simulation_note,
                      overrides=tuple(overrides))


# ----------------------------------------------------------------------------- plots


RC = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 8, "axes.grid": True,
      "grid.alpha": 0.3, "savefig.dpi": 100, "figure.dpi": 100}


def _mpl():
    """A figure factory, imported on first use (never at module import): matplotlib's object API
    on the Agg canvas (no pyplot, no global figure state, no display needed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def new_figure(figsize):
        fig = Figure(figsize=figsize)
        FigureCanvasAgg(fig)
        return fig

    return new_figure


def _figure(width_in: float, height_in: float, nrows: int = 1, sharex: bool = False, title_lines: int = 1):
    """A figure with fixed margins in inches (cheaper than a layout engine: one draw per save)."""
    fig = _mpl()((width_in, height_in))
    top = 0.28 + 0.18 * title_lines
    gap = 0.12 if sharex else 0.55
    fig.subplots_adjust(left=0.85 / width_in, right=1 - 0.2 / width_in, bottom=0.5 / height_in,
                        top=1 - top / height_in, hspace=gap * nrows / max(height_in - top - 0.5, 1e-3))
    axes = fig.subplots(nrows, 1, sharex=sharex)
    return fig, axes


def _save(fig, path: Path) -> None:
    fig.savefig(path, format="png", metadata={"Software": None})


SCALE = {  # column suffix -> (factor, unit label)
    "angle_rad": (180 / math.pi, "deg"), "rate_rad_s": (180 / math.pi, "deg/s"), "accel_rad_s2": (180 / math.pi, "deg/s²"),
    "torque_Nm": (1e-3, "kN m"), "power_W": (1e-3, "kW"), "cylinder_force_N": (1e-3, "kN"),
    "pressure_drop_Pa": (1e-6, "MPa"), "valve_drop_Pa": (1e-6, "MPa"), "flow_m3_s": (6e4, "L/min"),
}


def _scale(column: str):
    for suffix, s in SCALE.items():
        if column.endswith(suffix):
            return s
    return 1.0, ""


def _case_panels(path, series: dict, load: str, featured: str, quantity: str, label: str, title: str,
                 extra_panel=None, hlines=None):
    """One panel per joint (and an optional fourth): every case thin, the featured case bold."""
    n = 3 + (1 if extra_panel else 0)
    fig, axes = _figure(7.5, 1.9 * n + 1.0, n, sharex=True)
    panels = [(f"{j}_{quantity}", f"{j} {label}") for j in JOINTS]
    if extra_panel:
        panels.append(extra_panel[:2])
    for k, (ax, (col, ylabel)) in enumerate(zip(axes, panels)):
        factor, unit = _scale(col)
        for (ld, case), cols in series.items():
            if ld != load or case == featured:
                continue
            ax.plot(cols["time_s"], np.asarray(cols[col]) * factor, lw=0.7, color="0.7", zorder=1)
        cols = series[(load, featured)]
        ax.plot(cols["time_s"], np.asarray(cols[col]) * factor, lw=1.8, color="C0", zorder=3, label=f"case {featured}")
        if extra_panel and k == n - 1 and len(extra_panel) > 2:
            for extra_col, extra_label, colour in extra_panel[2]:
                f2, _ = _scale(extra_col)
                ax.plot(cols["time_s"], np.asarray(cols[extra_col]) * f2, lw=1.4, color=colour, zorder=3, label=extra_label)
        for line in (hlines or {}).get(k, ()):
            value, text, colour = line
            ax.axhline(value, color=colour, lw=1.0, ls="--", zorder=2, label=text)
        ax.set_ylabel(f"{ylabel} [{unit}]")
    axes[0].plot([], [], lw=0.7, color="0.7", label="other cases")
    axes[0].legend(loc="best")
    if extra_panel:
        axes[-1].legend(loc="best")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    _save(fig, path)


def plot_soil(data: ReportData, path: Path):
    """N_w (and N_c, N_q) against the slip angle (thesis Fig 3.9)."""
    curve = data.result.soil_curve
    soil = data.result.soil
    beta = np.degrees(curve["beta_rad"])
    fig, ax = _figure(7.0, 4.4)
    ax.plot(beta, curve["N_w"], lw=1.8, label="N_w (Eq 3.35)")
    ax.plot(beta, curve["N_c"], lw=1.0, ls="--", label="N_c (Eq 3.36)")
    ax.plot(beta, curve["N_q"], lw=1.0, ls=":", label="N_q (Eq 3.37)")
    ax.axvline(np.degrees(soil["beta_rad"]), color="k", lw=0.8, ls="--",
               label=f"slip angle beta = {np.degrees(soil['beta_rad']):.1f} deg")
    ax.axhline(0.0, color="0.4", lw=0.6)
    ax.set_ylim(-3.0, 6.0)
    ax.set_xlabel("slip angle beta [deg]")
    ax.set_ylabel("N-factor [-]")
    ax.set_title(f"N-factors against slip angle, cutting angle alpha = {np.degrees(soil['alpha_rad']):.2f} deg "
                 "(thesis Fig 3.9)")
    ax.legend(loc="upper right")
    _save(fig, path)


def plot_angles(data, path):
    _case_panels(path, data.series, "free", data.free_case, "angle_rad", "angle theta",
                 f"Joint angle trajectories, {data.design.duty.profile} profile, "
                 f"{data.result.cycle_time_s:g} s cycle (thesis Fig 6.4)")


def plot_rates(data, path):
    _case_panels(path, data.series, "free", data.free_case, "rate_rad_s", "rate",
                 "Joint angular velocities (thesis Fig 6.5)")


def plot_accelerations(data, path):
    _case_panels(path, data.series, "free", data.free_case, "accel_rad_s2", "acceleration",
                 "Joint angular accelerations (thesis Fig 6.6)")


def plot_torques_free_ree(data, path):
    _featured_torques(data, path, "free", "REE", "Joint torques in free space, case REE (thesis Fig 6.9)")


def plot_torques_free_err(data, path):
    _featured_torques(data, path, "free", "ERR", "Joint torques in free space, case ERR (thesis Fig 6.10)")


def plot_torques_digging(data, path):
    _featured_torques(data, path, "digging", data.dig_case,
                      f"Joint torques digging ({data.result.soil['force_N']/1e3:.2f} kN at the tip), "
                      f"case {data.dig_case} (thesis Fig 6.11)")


def _featured_torques(data, path, load, case, title):
    if (load, case) not in data.series:
        case = data.free_case
    _case_panels(path, data.series, load, case, "torque_Nm", "torque", title)


def _power_figure(data, path, series, load, case, cycle_time, title):
    rated = data.design.engine.rated_power_w * 1e-3
    _case_panels(path, series, load, case, "power_W", "power", title,
                 extra_panel=("total_power_W", "total power", [("pump_power_W", "pump shaft power p_s Q / eta", "C3")]),
                 hlines={3: [(rated, f"engine rating {rated:.2f} kW", "k")]})


def plot_power_free_initial(data, path):
    t = data.result.initial_cycle_time_s
    _power_figure(data, path, data.initial, "free", data.free_case, t,
                  f"Joint powers in free space at the initial {t:g} s cycle (thesis Fig 6.12)")


def plot_power_digging_initial(data, path):
    t = data.result.initial_cycle_time_s
    _power_figure(data, path, data.initial, "digging", data.dig_case, t,
                  f"Joint powers digging at the initial {t:g} s cycle (thesis Fig 6.13)")


def plot_power_digging_final(data, path):
    t = data.result.cycle_time_s
    _power_figure(data, path, data.series, "digging", data.dig_case, t,
                  f"Joint powers digging at the {t:g} s cycle (thesis Fig 6.14)")


def plot_forces_free(data, path):
    _case_panels(path, data.series, "free", data.free_case, "cylinder_force_N", "cylinder force",
                 "Cylinder forces in free space, positive pushing (thesis Fig 6.15)")


def plot_forces_digging(data, path):
    _case_panels(path, data.series, "digging", data.dig_case, "cylinder_force_N", "cylinder force",
                 "Cylinder forces digging, positive pushing (thesis Fig 6.16)")


def _supply_lines(data):
    ps = data.design.pump.supply_pressure_pa * 1e-6
    return {k: [(ps, f"supply pressure {ps:g} MPa", "C3"), (-ps, None, "C3")] for k in range(3)}


def plot_dp_design_bores(data, path):
    bores = ", ".join(f"{c.bore_m*1e3:.1f}" for c in data.design.cylinders)
    _case_panels(path, data.design_bores, "digging", data.dig_case, "pressure_drop_Pa", "cylinder dp",
                 f"Cylinder pressure drops digging, design bores {bores} mm (thesis Fig 6.17)", hlines=_supply_lines(data))


def plot_valve_dp_design_bores(data, path):
    bores = ", ".join(f"{c.bore_m*1e3:.1f}" for c in data.design.cylinders)
    _case_panels(path, data.design_bores, "digging", data.dig_case, "valve_drop_Pa", "valve dp",
                 f"Valve pressure drops digging, design bores {bores} mm (thesis Fig 6.18)",
                 hlines={k: [(0.0, "no pressure left", "C3")] for k in range(3)})


def plot_dp_sized_bores(data, path):
    bores = ", ".join(f"{b*1e3:.1f}" for b in data.catalogue_bores_m)
    _case_panels(path, data.series, "digging", data.dig_case, "pressure_drop_Pa", "cylinder dp",
                 f"Cylinder pressure drops digging, catalogue bores {bores} mm (thesis Fig 6.20)", hlines=_supply_lines(data))


def plot_valve_dp_sized_bores(data, path):
    bores = ", ".join(f"{b*1e3:.1f}" for b in data.catalogue_bores_m)
    _case_panels(path, data.series, "digging", data.dig_case, "valve_drop_Pa", "valve dp",
                 f"Valve pressure drops digging, catalogue bores {bores} mm (thesis Fig 6.21)",
                 hlines={k: [(0.0, "no pressure left", "C3")] for k in range(3)})


def plot_bore_curves(data, path):
    """Peak required pressure against bore, one panel per cylinder (thesis Fig 6.19)."""
    fig, axes = _figure(7.5, 7.6, 3)
    ps = data.design.pump.supply_pressure_pa * 1e-6
    for ax, j, row in zip(axes, JOINTS, data.result.cylinders):
        c = data.result.bore_curves[j]
        d = np.asarray(c["bore_m"]) * 1e3
        ax.plot(d, np.asarray(c["peak_pressure_pa"]) * 1e-6, lw=1.8, label=f"{data.result.area_rule} area rule")
        if "peak_pressure_full_area_pa" in c:
            ax.plot(d, np.asarray(c["peak_pressure_full_area_pa"]) * 1e-6, lw=1.0, ls="--", label="full piston area (thesis)")
        ax.axhline(ps, color="C3", lw=1.0, ls="--", label=f"supply pressure {ps:g} MPa")
        if row.get("optimal_bore_mm") is not None and math.isfinite(row["optimal_bore_mm"]):
            ax.axvline(row["optimal_bore_mm"], color="k", lw=0.8, ls=":", label=f"optimal {row['optimal_bore_mm']:.1f} mm")
        ax.axvline(row["catalogue_bore_mm"], color="C2", lw=1.0, label=f"catalogue {row['catalogue_bore_mm']:.2f} mm")
        ax.set_ylim(0, 3 * ps)
        ax.set_xlabel(f"{j} bore [mm]")
        ax.set_ylabel("peak |dp| [MPa]")
        ax.legend(loc="upper right")
    fig.suptitle("Peak cylinder pressure against bore over the sizing envelope (thesis Fig 6.19)")
    _save(fig, path)


def plot_flows(data, path):
    """Total and per-cylinder flows (thesis Fig 6.22)."""
    max_flow = data.design.pump.max_flow_m3_s * 6e4
    valve_flow = data.design.valves.max_flow_m3_s * 6e4
    _case_panels(path, data.series, "digging", data.dig_case, "flow_m3_s", "flow",
                 f"Flows to the cylinders digging, case {data.dig_case} (thesis Fig 6.22)",
                 extra_panel=("total_flow_m3_s", "total pump flow"),
                 hlines={3: [(max_flow, f"pump rating {max_flow:g} L/min", "C3")],
                         **{k: [(valve_flow, f"valve rating {valve_flow:g} L/min", "C1"),
                                (-valve_flow, None, "C1")] for k in range(3)}})


def _valve_figure(data, path, load, which, title):
    fig, axes = _figure(7.5, 8.0, 3)
    margin = data.design.sizing.valve_flow_margin
    for ax, j, row in zip(axes, JOINTS, data.result.cylinders):
        vc = data.result.valve_curves[j]
        dp_axis = np.asarray(vc["characteristic_drop_pa"]) * 1e-6
        for (ld, case), cols in data.series.items():
            if ld != load:
                continue
            bold = case == (data.free_case if load == "free" else data.dig_case)
            ax.plot(np.abs(cols[f"{j}_flow_m3_s"]) * 6e4, np.asarray(cols[f"{j}_valve_drop_Pa"]) * 1e-6,
                    lw=1.6 if bold else 0.6, color="C0" if bold else "0.65", zorder=3 if bold else 1,
                    label=f"demand, case {case}" if bold else None)
        if which == "design":
            curve = vc["characteristic_design_m3_s"]
            label = f"full-open characteristic, design port r = {data.design.valves.port_radius_m*1e3:.2f} mm"
        else:
            curve = vc["characteristic_catalogue_m3_s"]
            label = f"full-open characteristic, catalogue port {row['catalogue_port_diameter_in']:.4g} in"
            ax.plot(np.asarray(vc["characteristic_optimal_m3_s"]) * 6e4, dp_axis, color="C2", lw=1.0, ls=":",
                    label=f"optimal port r = {row['optimal_port_radius_mm']:.2f} mm")
        curve = np.asarray(curve) * 6e4
        ax.plot(curve, dp_axis, color="C3", lw=1.4, label=label)
        ax.plot(curve * (1 - margin), dp_axis, color="C3", lw=0.8, ls="--", label=f"{margin*100:g} % margin")
        demand = max(float(np.max(np.abs(c[f"{j}_flow_m3_s"]))) for (ld, _), c in data.series.items() if ld == load)
        ax.set_xlim(0, max(1e-9, 1.6 * demand * 6e4))
        ax.set_ylim(min(0.0, *(float(np.min(c[f"{j}_valve_drop_Pa"])) * 1e-6 for (ld, _), c in data.series.items() if ld == load)),
                    data.design.pump.supply_pressure_pa * 1.05e-6)
        ax.set_xlabel(f"{j} valve flow |Q| [L/min]")
        ax.set_ylabel("valve dp [MPa]")
        ax.legend(loc="lower right")
    fig.suptitle(title)
    _save(fig, path)


def plot_valve_free_design(data, path):
    _valve_figure(data, path, "free", "design", "Valve dp against flow in free space, design ports (thesis Fig 6.23)")


def plot_valve_digging_design(data, path):
    _valve_figure(data, path, "digging", "design", "Valve dp against flow digging, design ports (thesis Fig 6.24)")


def plot_valve_free_sized(data, path):
    _valve_figure(data, path, "free", "sized", "Valve dp against flow in free space, sized ports (thesis Fig 6.25)")


def plot_valve_digging_sized(data, path):
    _valve_figure(data, path, "digging", "sized", "Valve dp against flow digging, sized ports (thesis Fig 6.26)")


PIN_LABELS = {"boom_barrel": "E", "boom_rod": "B", "arm_barrel": "I", "arm_rod": "F", "bucket_barrel": "J"}


def _arm_bodies(design):
    """Pin names of each body in drawing order (first two: the link line)."""
    bodies = {"boom": ["A", "C"], "arm": ["C", "D"], "bucket": ["D", "N"]}
    if design.linkage is not None:
        bodies["arm"].append("L")
        bodies["bucket"].append("G")
    for j in JOINTS:
        cyl = getattr(design.cylinders, j)
        for end, pin in (("barrel", cyl.barrel_pin), ("rod", cyl.rod_pin)):
            if pin.body in bodies:
                bodies[pin.body].append(f"{j}_{end}")
    return bodies


def _draw_pose(ax, design, pts, k, bodies, colours):
    """One pose: bodies as outlined plates, link lines, the four-bar, cylinders (barrel and rod), pins."""
    for body, names in bodies.items():
        poly = np.array([pts[n][k] for n in names])
        colour = colours[body]
        if len(poly) >= 3:
            centre = poly.mean(axis=0)
            order = np.argsort(np.arctan2(poly[:, 1] - centre[1], poly[:, 0] - centre[0]))
            ax.fill(poly[order, 0], poly[order, 1], color=colour, alpha=0.18, lw=0)
            ax.plot(np.r_[poly[order, 0], poly[order[0], 0]], np.r_[poly[order, 1], poly[order[0], 1]],
                    color=colour, lw=0.8)
        a, b = pts[names[0]][k], pts[names[1]][k]
        ax.plot([a[0], b[0]], [a[1], b[1]], color=colour, lw=2.8, solid_capstyle="round")
    if design.linkage is not None:
        for a, b in (("L", "K"), ("K", "G")):
            ax.plot([pts[a][k][0], pts[b][k][0]], [pts[a][k][1], pts[b][k][1]], color="0.35", lw=1.8)
    base = [n for n in ("A", "boom_barrel") if n in pts]
    ax.plot([pts[n][k][0] for n in base], [pts[n][k][1] for n in base], color="k", lw=3.0)
    for j in JOINTS:
        cyl = getattr(design.cylinders, j)
        p0, p1 = pts[f"{j}_barrel"][k], pts[f"{j}_rod"][k]
        length = float(np.hypot(*(p1 - p0)))
        u = (p1 - p0) / length
        barrel_end = p0 + u * min(length, cyl.closed_length_m - cyl.bracket_rod_m)
        ax.plot([p0[0], barrel_end[0]], [p0[1], barrel_end[1]], color="C3", lw=5.5, solid_capstyle="butt", alpha=0.85)
        ax.plot([barrel_end[0], p1[0]], [barrel_end[1], p1[1]], color="0.15", lw=1.8)
    names = sorted({n for ns in bodies.values() for n in ns} | ({"K"} if design.linkage is not None else set()))
    xy = np.array([pts[n][k] for n in names])
    ax.plot(xy[:, 0], xy[:, 1], "o", ms=4, mfc="white", mec="k", mew=0.9, zorder=5)
    for n in names:
        label = PIN_LABELS.get(n, n if len(n) <= 2 else None)
        if label:
            ax.annotate(label, pts[n][k], textcoords="offset points", xytext=(4, 3), fontsize=7, zorder=6)


def plot_arm(data, path):
    """The machine analysed: links, pins and cylinders in four poses across the digging case."""
    from .kinematics import link_points

    design = data.design
    cols = data.series[("digging", data.dig_case)]
    t = np.asarray(cols["time_s"])
    q_all = np.stack([cols[f"{j}_angle_rad"] for j in JOINTS], axis=1)
    idx = np.round(np.linspace(0, len(t) - 1, 4)).astype(int)
    pts = link_points(design, q_all[idx])
    tip = link_points(design, q_all)["N"]
    bodies = _arm_bodies(design)
    colours = {"boom": "C0", "arm": "C2", "bucket": "C1"}
    every = np.concatenate([p for p in pts.values()] + [tip])
    lo, hi = every.min(axis=0), every.max(axis=0)
    pad = 0.06 * float(max(hi - lo))
    span = (hi - lo) + 2 * pad
    panel_w = 3.7
    panel_h = float(np.clip(panel_w * span[1] / span[0], 2.0, 6.0))
    width, height = 2 * panel_w + 1.3, 2 * panel_h + 2.0
    fig = _mpl()((width, height))
    fig.subplots_adjust(left=0.9 / width, right=1 - 0.25 / width, bottom=0.55 / height, top=1 - 1.15 / height,
                        wspace=0.15, hspace=0.3 / panel_h * 1.6)
    axes = fig.subplots(2, 2, sharex=True, sharey=True).ravel()
    for ax, k, i in zip(axes, range(len(idx)), idx):
        ax.plot(tip[:, 0], tip[:, 1], color="0.55", lw=0.9, ls="--", label="tip path")
        _draw_pose(ax, design, pts, k, bodies, colours)
        ax.set_title(f"t = {t[i]:.2f} s: theta = " + ", ".join(f"{np.degrees(v):.1f}" for v in q_all[i]) + " deg")
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    for ax in axes[2:]:
        ax.set_xlabel("x from the boom foot pin A [m]")
    for ax in axes[::2]:
        ax.set_ylabel("y [m]")
    handles = [axes[0].plot([], [], color=c, lw=2.8, label=b)[0] for b, c in colours.items()]
    handles.append(axes[0].plot([], [], color="C3", lw=5.5, label="cylinder barrel")[0])
    handles.append(axes[0].plot([], [], color="0.15", lw=1.8, label="cylinder rod")[0])
    handles.append(axes[0].plot([], [], color="0.55", lw=0.9, ls="--", label="tip path")[0])
    fig.legend(handles=handles, loc="upper center", ncol=6, bbox_to_anchor=(0.5, 1 - 0.62 / height), frameon=False)
    fig.suptitle(f"{design.title}\nthe arm, its pins and cylinders in four poses of digging case {data.dig_case} "
                 f"({data.result.cycle_time_s:g} s cycle)", y=1 - 0.08 / height, va="top")
    _save(fig, path)


def _sim_columns(data: ReportData) -> dict:
    """The simulation's flat table (``columns()``, the report contract of the simulation module)."""
    sim = data.simulation
    return sim.columns() if hasattr(sim, "columns") else dict(sim)


def _sim_grid(data, path, title, left, right=None):
    """Per cylinder one row; ``left``/``right``: (column suffix, label, factor, unit) per panel column."""
    cols = _sim_columns(data)
    t = np.asarray(cols["time_s"])
    ncols = 1 if right is None else 2
    width, height = 7.5 if ncols == 1 else 9.0, 7.2
    fig = _mpl()((width, height))
    fig.subplots_adjust(left=0.85 / width, right=1 - 0.2 / width, bottom=0.5 / height, top=1 - 0.46 / height,
                        hspace=0.12 * 3 / (height - 0.96), wspace=0.3)
    axes = np.asarray(fig.subplots(3, ncols, sharex=True)).reshape(3, ncols)
    for i, j in enumerate(JOINTS):
        for k, spec in enumerate((left, right)[:ncols]):
            ax = axes[i, k]
            for suffix, label, factor, unit in spec:
                name = f"{j}_{suffix}"
                if name in cols:
                    ax.plot(t, np.asarray(cols[name], float) * factor, lw=1.3, label=label)
            ax.set_ylabel(f"{j} [{spec[0][3]}]")
            if len(spec) > 1:
                ax.legend(loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(title)
    _save(fig, path)


def plot_sim_commands(data, path):
    """Valve commands of the coupled simulation (thesis Fig 7.4)."""
    cols = _sim_columns(data)
    fig, ax = _figure(7.0, 4.0)
    for j in JOINTS:
        ax.plot(cols["time_s"], cols[f"{j}_spool_opening"], lw=1.4, label=j)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("valve opening fraction [-]")
    ax.set_ylim(-1.1, 1.1)
    ax.legend(loc="best")
    ax.set_title(f"Valve commands, scenario {getattr(data.simulation, 'scenario_name', '')} (thesis Fig 7.4)")
    _save(fig, path)


def plot_sim_joints(data, path):
    deg = 180 / math.pi
    _sim_grid(data, path, "Simulated joint displacement and angular velocity (thesis Fig 7.5)",
              [("angle_rad", "angle", deg, "deg")], [("rate_rad_s", "rate", deg, "deg/s")])


def plot_sim_pistons(data, path):
    _sim_grid(data, path, "Simulated piston displacement and velocity (thesis Fig 7.6)",
              [("piston_position_m", "position", 1e3, "mm")], [("piston_velocity_m_s", "velocity", 1.0, "m/s")])


def plot_sim_flows(data, path):
    """Flows to the cylinders and the total supply flow (thesis Fig 7.7)."""
    cols = _sim_columns(data)
    fig, axes = _figure(7.5, 6.0, 2, sharex=True)
    for j in JOINTS:
        axes[0].plot(cols["time_s"], np.asarray(cols[f"{j}_flow_m3_s"]) * 6e4, lw=1.3, label=f"{j} (into the head side)")
    axes[0].set_ylabel("flow to cylinder [L/min]")
    axes[0].legend(loc="best")
    axes[1].plot(cols["time_s"], np.asarray(cols["supply_flow_m3_s"]) * 6e4, lw=1.6, color="k", label="supply")
    pump = data.design.pump.max_flow_m3_s * 6e4
    axes[1].axhline(pump, color="C3", lw=1.0, ls="--", label=f"pump rating {pump:g} L/min")
    axes[1].set_ylabel("total flow [L/min]")
    axes[1].set_xlabel("time [s]")
    axes[1].legend(loc="best")
    fig.suptitle("Simulated flows (thesis Fig 7.7)")
    _save(fig, path)


def plot_sim_pressures(data, path):
    _sim_grid(data, path, "Simulated head and rod side pressures (thesis Fig 7.8)",
              [("head_pressure_Pa", "head side p_A", 1e-6, "MPa"), ("rod_pressure_Pa", "rod side p_B", 1e-6, "MPa")])


#: (file name, caption, thesis figures, drawing function name); looked up by name at run time.
PLOTS = (
    ("fig3-09-soil-n-factors.png", "N-factors against slip angle", "3.9", "plot_soil"),
    ("fig6-04-joint-angles.png", "Joint angle trajectories", "6.4", "plot_angles"),
    ("fig6-05-joint-rates.png", "Joint angular velocities", "6.5", "plot_rates"),
    ("fig6-06-joint-accelerations.png", "Joint angular accelerations", "6.6", "plot_accelerations"),
    ("fig6-09-torques-free-REE.png", "Joint torques in free space, case REE", "6.9", "plot_torques_free_ree"),
    ("fig6-10-torques-free-ERR.png", "Joint torques in free space, case ERR", "6.10", "plot_torques_free_err"),
    ("fig6-11-torques-digging.png", "Joint torques digging", "6.11", "plot_torques_digging"),
    ("fig6-12-power-free-initial.png", "Joint powers in free space, initial cycle time", "6.12", "plot_power_free_initial"),
    ("fig6-13-power-digging-initial.png", "Joint powers digging, initial cycle time", "6.13", "plot_power_digging_initial"),
    ("fig6-14-power-digging.png", "Joint powers digging, design cycle time", "6.14", "plot_power_digging_final"),
    ("fig6-15-cylinder-forces-free.png", "Cylinder forces in free space", "6.15", "plot_forces_free"),
    ("fig6-16-cylinder-forces-digging.png", "Cylinder forces digging", "6.16", "plot_forces_digging"),
    ("fig6-17-cylinder-dp-design-bores.png", "Cylinder pressure drops, design bores", "6.17", "plot_dp_design_bores"),
    ("fig6-18-valve-dp-design-bores.png", "Valve pressure drops, design bores", "6.18", "plot_valve_dp_design_bores"),
    ("fig6-19-peak-pressure-vs-bore.png", "Peak pressure against bore", "6.19", "plot_bore_curves"),
    ("fig6-20-cylinder-dp-sized-bores.png", "Cylinder pressure drops, catalogue bores", "6.20", "plot_dp_sized_bores"),
    ("fig6-21-valve-dp-sized-bores.png", "Valve pressure drops, catalogue bores", "6.21", "plot_valve_dp_sized_bores"),
    ("fig6-22-flows.png", "Flows to the cylinders and total pump flow", "6.22", "plot_flows"),
    ("fig6-23-valve-free-design-ports.png", "Valve dp-Q demand against the characteristic, free space, design ports", "6.23", "plot_valve_free_design"),
    ("fig6-24-valve-digging-design-ports.png", "Valve dp-Q demand against the characteristic, digging, design ports", "6.24", "plot_valve_digging_design"),
    ("fig6-25-valve-free-sized-ports.png", "Valve dp-Q demand against the characteristic, free space, sized ports", "6.25", "plot_valve_free_sized"),
    ("fig6-26-valve-digging-sized-ports.png", "Valve dp-Q demand against the characteristic, digging, sized ports", "6.26", "plot_valve_digging_sized"),
    ("arm-poses.png", "The arm, its pins and cylinders in several poses", "3.1, 5.2-5.6", "plot_arm"),
)
SIMULATION_PLOTS = (
    ("fig7-04-sim-valve-commands.png", "Simulation: valve commands", "7.4", "plot_sim_commands"),
    ("fig7-05-sim-joints.png", "Simulation: joint displacements and angular velocities", "7.5", "plot_sim_joints"),
    ("fig7-06-sim-pistons.png", "Simulation: piston displacements and velocities", "7.6", "plot_sim_pistons"),
    ("fig7-07-sim-flows.png", "Simulation: flows to the cylinders and total flow", "7.7", "plot_sim_flows"),
    ("fig7-08-sim-pressures.png", "Simulation: head and rod side pressures", "7.8", "plot_sim_pressures"),
)


def plot_list(data: ReportData):
    return PLOTS + (SIMULATION_PLOTS if data.simulation is not None else ())


def draw(name: str, data: ReportData, path: Path) -> None:
    """Call a drawing function by name (so tests can replace one), with the report's style."""
    import matplotlib

    with matplotlib.rc_context(RC):
        globals()[name](data, path)


# ----------------------------------------------------------------------------- tables


def _md_table(rows: list[dict], columns, headers=None, fmt=None) -> str:
    headers = headers or columns
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        cells = []
        for c in columns:
            v = r.get(c)
            f = (fmt or {}).get(c)
            if v is None:
                cells.append("-")
            elif f is not None and isinstance(v, (int, float)) and not isinstance(v, bool):
                cells.append(f.format(v))
            elif isinstance(v, bool):
                cells.append("yes" if v else "no")
            elif isinstance(v, float):
                cells.append(f"{v:.4g}")
            else:
                cells.append(str(v).replace("|", "\\|"))
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def _source_label(design) -> str:
    src = design.source
    try:
        if Path(src).resolve() == REFERENCE_DESIGN.resolve():
            return f"bundled: data/designs/{REFERENCE_DESIGN.name}"
    except OSError:
        pass
    return src


def summary_dict(data: ReportData, files: list[str]) -> dict:
    """The machine-readable summary (summary.json)."""
    d, r, c = data.design, data.result, data.check
    limits = _rows(c.limits)
    return {
        "tool": {"name": TOOL, "version": __version__},
        "design": {"name": d.name, "title": d.title, "source": _source_label(d), "sha256": d.sha256,
                   "overrides": list(data.overrides)},
        "verdict": "pass" if c.passed else "fail",
        "basis": getattr(c, "basis", r.basis),
        "cycle_time_s": r.cycle_time_s,
        "initial_cycle_time_s": r.initial_cycle_time_s,
        "area_rule": r.area_rule,
        "critical_cases": _plain(r.critical),
        "featured_cases": {"free": data.free_case, "digging": data.dig_case},
        "margins": {row["name"]: row.get("margin") for row in limits},
        "limits": limits,
        "sizes": _rows(r.cylinders),
        "pump": _plain(r.pump),
        "power": _rows(r.power),
        "soil": _plain(r.soil),
        "flags": _rows(r.flags),
        "assumptions": list(d.assumptions),
        "thesis_comparison": data.thesis,
        "simulation": _simulation_summary(data),
        "files": files,
    }


def _simulation_summary(data: ReportData) -> dict:
    sim = data.simulation
    if sim is None:
        return {"included": False, "note": data.simulation_note or "not run"}
    out = {"included": True, "note": data.simulation_note,
           "scenario": getattr(sim, "scenario_name", None), "formulation": getattr(sim, "formulation", None),
           "supply_model": getattr(sim, "supply_model", None)}
    if hasattr(sim, "to_summary"):
        facts = _plain(sim.to_summary())
        facts.pop("run_time_s", None)  # wall time: not a result (keeps the committed summary stable)
        out["facts"] = facts
    return out


def summary_markdown(data: ReportData, plots) -> str:
    d, r, c = data.design, data.result, data.check
    limits = _rows(c.limits)
    failed = [row for row in limits if not row.get("passed")]
    verdict = "**PASS**: every limit is met" if c.passed else f"**FAIL**: {len(failed)} of {len(limits)} limits exceeded"
    lines = [
        f"# {d.title}",
        "",
        f"Report of `{TOOL}` {__version__} for the design `{d.name}` "
        f"({_source_label(d)}, sha256 `{d.sha256[:16]}...`)." + (
            f" Overrides: {', '.join(f'`{o}`' for o in data.overrides)}." if data.overrides else ""),
        "",
        f"Verdict ({getattr(c, 'basis', r.basis)} power basis, {r.cycle_time_s:g} s cycle): {verdict}.",
        "Regenerate with `excavator-size report` (see the files list at the end for the CSV contract).",
        "",
        "![The arm in several poses](plots/arm-poses.png)",
        "",
        "## Limits (the CI gate, `excavator-size check`)",
        "",
        _md_table([{**row, "state": "ok" if row.get("passed") else "FAIL"} for row in limits],
                  ["state", "name", "value", "limit", "unit", "margin"],
                  fmt={"margin": "{:+.1%}", "value": "{:.4g}", "limit": "{:.4g}"}),
        "",
        "## Cylinders",
        "",
        _md_table(_rows(r.cylinders), ["cylinder", "peak_push_force_N", "peak_pull_force_N", "optimal_bore_mm",
                                       "optimal_bore_full_area_mm", "catalogue_bore_mm", "catalogue_bore_in",
                                       "optimal_port_radius_mm", "catalogue_port_diameter_in", "buckling_factor"],
                  ["cylinder", "peak push [N]", "peak pull [N]", "optimal bore [mm]", "optimal bore, full area [mm]",
                   "catalogue bore [mm]", "catalogue bore [in]", "optimal port radius [mm]", "catalogue port [in]",
                   "rod buckling factor"],
                  fmt={"peak_push_force_N": "{:.0f}", "peak_pull_force_N": "{:.0f}", "optimal_bore_mm": "{:.2f}",
                       "optimal_bore_full_area_mm": "{:.2f}", "catalogue_bore_mm": "{:.2f}", "catalogue_bore_in": "{:.4g}",
                       "optimal_port_radius_mm": "{:.3f}", "catalogue_port_diameter_in": "{:.4g}", "buckling_factor": "{:.2f}"}),
        "",
        "## Power",
        "",
        _md_table(_rows(r.power), ["basis", "gated", "peak_power_W", "peak_power_initial_W", "engine_rated_W", "margin",
                                   "minimum_cycle_time_s", "peak_power_design_bores_W", "minimum_cycle_time_design_bores_s"],
                  ["basis", "gated", f"peak at {r.cycle_time_s:g} s [W]", f"peak at {r.initial_cycle_time_s:g} s [W]",
                   "engine [W]", "margin", "shortest cycle within rating [s]",
                   f"design's own bores: peak at {r.cycle_time_s:g} s [W]", "design's own bores: shortest cycle [s]"],
                  fmt={"peak_power_W": "{:.0f}", "peak_power_initial_W": "{:.0f}", "engine_rated_W": "{:.0f}",
                       "margin": "{:+.1%}", "minimum_cycle_time_s": "{:.2f}", "peak_power_design_bores_W": "{:.0f}",
                       "minimum_cycle_time_design_bores_s": "{:.2f}"}),
        "",
        "Peaks and margins are for the sized catalogue bores; the last two columns are for the bores the design "
        "file gives (what `excavator-size check` judges).",
        "",
        f"Pump: peak flow {r.pump['peak_flow_m3_s']*6e4:.2f} L/min against a rating of "
        f"{r.pump['pump_max_flow_m3_s']*6e4:.4g} L/min (case {r.pump.get('critical_case')}, {r.pump.get('critical_load')}).",
        "",
        "## Flags",
        "",
    ]
    flags = _rows(r.flags)
    lines += [f"- **{f.get('kind')}**: {f.get('message')}" for f in flags] or ["None."]
    lines += [
        "",
        "## Comparison with the thesis",
        "",
        _md_table(data.thesis, ["quantity", "unit", "thesis", "tool", "relative_difference", "reason"],
                  ["quantity", "unit", "thesis", "this tool", "relative difference", "reason"],
                  fmt={"thesis": "{:.4g}", "tool": "{:.4g}", "relative_difference": "{:+.1%}"}),
        "",
        "## Where this tool departs from the thesis on purpose",
        "",
    ]
    lines += [f"- **{title}.** {text}" for title, text in DEPARTURES]
    lines += ["", "## Coupled simulation (thesis Chapter 7)", ""]
    sim = _simulation_summary(data)
    if not sim["included"]:
        lines.append(f"Not included: {sim['note']}.")
    else:
        lines.append(f"Scenario `{sim.get('scenario')}`, {sim.get('formulation')} formulation, {sim.get('supply_model')} "
                     "supply; time histories in `simulation.csv`, plots below (thesis Figs 7.4-7.8).")
        per = (sim.get("facts") or {}).get("cylinders") or {}
        if isinstance(per, dict) and per:
            keys = [k for k in ("stroke_within_1mm_s", "peak_piston_velocity_m_s", "peak_flow_m3_s", "peak_head_pressure_Pa",
                                "min_pressure_Pa") if all(k in v for v in per.values())]
            if keys:
                lines += ["", _md_table([{"cylinder": j, **v} for j, v in per.items()], ["cylinder", *keys])]
    lines += ["", "## Plots", ""]
    for fname, caption, fig, _ in plots:
        lines += [f"### {caption} (thesis Fig {fig})", "", f"![{caption}](plots/{fname})", ""]
    lines += ["## Files", "",
              "All CSV files: UTF-8, comma separated, header row, no index column, full precision, SI units named "
              "in the column headers.", "",
              "- `sweep.csv`: one row per motion case and load: peak |torque| per joint, peak forces and pressures, "
              "peak total joint power, flow and pump power, `critical` (the case with the highest peak total power "
              "for its load), `sized` (in the sizing envelope).",
              "- `sizing.csv`: one row per cylinder: peak forces, optimal and catalogue bores (mm and inches), port "
              "radius and catalogue port, rod buckling load and factor.",
              "- `power.csv`: one row per power basis: peak power at the design and initial cycle times, engine "
              "rating, margin, shortest cycle time within the rating.",
              "- `limits.csv`: the CI gate's limits with value, limit, unit, margin and verdict.",
              "- `flags.csv`: warnings raised by the sizing.",
              "- `thesis_comparison.csv`: each headline number of the thesis beside this tool's.",
              "- `soil.csv`: N_w, N_c, N_q against the slip angle beta.",
              f"- `timeseries/<load>-<CASE>.csv` (load `free` or `digging`, CASE one of the eight): one row per time "
              f"sample at the catalogue bores; columns: {', '.join(f'`{c}`' for c in TIMESERIES_COLUMNS)}, then extras."]
    if data.simulation is not None:
        lines.append("- `simulation.csv`: the coupled simulation, one row per output sample (angles, rates, piston "
                     "positions and velocities, chamber pressures, flows, valve openings, supply flow and pressure).")
    lines += ["", "## Assumptions of the design file", ""]
    lines += [f"- {a}" for a in d.assumptions] or ["None recorded."]
    return "\n".join(lines) + "\n"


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


_CHILD_DATA: ReportData | None = None


def _worker_signals() -> None:
    """In a forked worker: ignore SIGINT and SIGTERM. The parent handles Ctrl-C and SIGTERM (also
    when they reach the whole process group) and then stops its workers itself: the drawing pool
    is shut down, the background simulation killed; a worker whose parent died reads EOF and exits."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _draw_child(func: str, path: str) -> str:
    """Worker side of the parallel drawing (forked: the data is inherited, not pickled)."""
    draw(func, _CHILD_DATA, Path(path))
    return path


def _jobs(n_plots: int) -> int:
    """Worker processes for drawing: EXCAVATOR_SIZE_JOBS, else up to 4 on a forking platform; 1 = in process."""
    import multiprocessing

    env = os.environ.get("EXCAVATOR_SIZE_JOBS", "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            raise ReportError("EXCAVATOR_SIZE_JOBS", f"must be a whole number, got {env!r}") from None
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return max(1, min(os.cpu_count() or 1, 4, n_plots))


def _draw_all(data: ReportData, plots, folder: Path, progress, first: int, total: int, side_work) -> list[str]:
    """Draw every plot into ``folder``; ``side_work()`` (the CSV writing) runs while the workers draw."""
    global _CHILD_DATA
    jobs = _jobs(len(plots))
    _mpl()  # import once in the parent so that forked workers inherit it
    if jobs == 1:
        side_work()
        for k, (fname, _, _, func) in enumerate(plots):
            progress(f"drawing {fname}", first + k, total)
            draw(func, data, folder / fname)
        return [fname for fname, *_ in plots]
    import multiprocessing
    from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait

    _CHILD_DATA = data
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_worker_signals) as pool:
            futures = [pool.submit(_draw_child, func, str(folder / fname)) for fname, _, _, func in plots]
            try:
                side_work()
                done_count = 0
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, timeout=0.1, return_when=FIRST_EXCEPTION)
                    for f in done:
                        f.result()  # re-raises a drawing error here
                    if done:
                        done_count += len(done)
                        progress(f"drawing plots ({done_count}/{len(plots)})", first + done_count, total)
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
    finally:
        _CHILD_DATA = None
    return [fname for fname, *_ in plots]


class Background:
    """Run ``fn(*args)`` in a forked process; :meth:`result` returns its value or re-raises its error.

    Used to run the (slow) coupled simulation while the sizing tables and plots are written.
    """

    def __init__(self, fn, *args):
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_background_main, args=(send, fn, args), daemon=True)
        self._proc.start()
        send.close()
        self._outcome = None

    def result(self):
        if self._outcome is None:
            try:
                self._outcome = self._recv.recv()
            except EOFError:
                self._outcome = (False, RuntimeError("the background process ended without a result"))
            finally:
                self._proc.join()
        ok, value = self._outcome
        if ok:
            return value
        raise value

    def cancel(self) -> None:
        if self._proc.is_alive():
            self._proc.kill()  # the worker ignores SIGTERM (see _worker_signals)
        self._proc.join()
        self._recv.close()


def _background_main(conn, fn, args):
    _worker_signals()
    try:
        value = (True, fn(*args))
    except BaseException as exc:  # noqa: BLE001 - sent back to the parent
        value = (False, exc)
    try:
        conn.send(value)
    except Exception as exc:  # noqa: BLE001 - an unpicklable result or error
        conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        conn.close()


def write_report(design, result, target, check=None, simulation=None, progress=None, overrides=(),
                 simulation_note: str = "") -> Path:
    """Write the report folder for a sized design, atomically. Returns the folder.

    Parameters
    ----------
    design : Design
    result : sizing.SizingResult
        From :func:`excavator_sizing.sizing.size_design`.
    target : path
        The report folder (created or replaced; an existing non-report folder is refused).
    check : sizing.CheckResult, optional
        The CI-gate verdict (computed when omitted).
    simulation : object, optional
        A coupled forward-dynamics result to draw (skipped when None), or a :class:`Background`
        whose result is ``(simulation, note)``, awaited after the sizing plots are drawn.
    progress : callable(description, completed, total), optional
        Called before each step.
    overrides : sequence of str
        The ``--set`` overrides applied to the design, recorded in the summary.
    simulation_note : str
        Why the simulation is missing (or a remark on it), recorded in the summaries.
    """
    target = check_target(Path(target))
    progress = progress or (lambda *a, **k: None)
    progress("collecting the results", 0, None)
    pending = simulation if isinstance(simulation, Background) else None
    data = collect(design, result, check, None if pending else simulation, overrides, simulation_note)
    plots = plot_list(data)
    total = 3 + len(plots) + (len(SIMULATION_PLOTS) if pending else 0)
    with atomic_folder(target, "report", design.name) as tmp:
        (tmp / "plots").mkdir()
        files: list[str] = []

        def tables():
            progress("writing the tables", 0, total)
            files.extend(_write_tables(data, tmp))
            progress("writing the time series", 1, total)
            files.extend(_write_timeseries(data, tmp))

        drawn = _draw_all(data, plots, tmp / "plots", progress, 2, total, tables)
        if pending is not None:
            progress("waiting for the simulation", 2 + len(plots), total)
            data.simulation, data.simulation_note = pending.result()
            if data.simulation is not None:
                _write_text(tmp / "simulation.csv", columns_to_csv(_sim_columns(data)))
                files.append("simulation.csv")
                drawn += _draw_all(data, SIMULATION_PLOTS, tmp / "plots", progress, 2 + len(plots), total, lambda: None)
            plots = plot_list(data)
        files += [f"plots/{f}" for f in drawn]
        progress("writing the summary", total - 1, total)
        files += ["summary.json", "summary.md"]
        _write_text(tmp / "summary.json", json.dumps(summary_dict(data, files), indent=2, allow_nan=False) + "\n")
        _write_text(tmp / "summary.md", summary_markdown(data, plots))
        progress("renaming into place", total, total)
    return target


# ----------------------------------------------------------------------------- the whole pipeline


def run_simulation(design, progress=None):
    """The coupled forward-dynamics run for the report: (result, note); (None, why) when unavailable.

    The simulation is optional for the report: a missing module or function, or a run that fails,
    gives a note (shown in the summaries and by the CLI) instead of stopping the sizing report.
    """
    try:
        from . import simulation as simulation_module
    except ImportError as exc:
        return None, f"the simulation module cannot be imported ({exc})"
    run = getattr(simulation_module, "simulate_excavator", None)
    if run is None:
        return None, "this version has no coupled simulation (simulation.simulate_excavator)"
    if progress is not None:
        progress("simulating the coupled machine", 0, None)
    try:
        return run(design), ""
    except Exception as exc:  # noqa: BLE001 - reported as a note; the sizing report is still written
        return None, f"the simulation failed: {type(exc).__name__}: {exc}"


def generate(design, target, overrides=(), progress=None, simulate=True):
    """Size, check, simulate (when available) and write the report folder: what ``excavator-size report`` does.

    With worker processes available (:func:`_jobs`), the simulation runs in a forked process while
    the sizing tables and plots are written. Returns (folder, sizing result, check result, simulation note).
    """
    from . import sizing

    target = check_target(Path(target))
    progress = progress or (lambda *a, **k: None)
    background = Background(run_simulation, design) if simulate and _jobs(2) > 1 else None
    try:
        progress("sizing the design", 0, None)
        result = sizing.size_design(design)
        progress("checking the limits", 0, None)
        check = sizing.check_design(design)
        if background is not None:
            simulation, note = background, ""
        elif simulate:
            simulation, note = run_simulation(design, progress)
        else:
            simulation, note = None, "not requested (--no-simulation)"
        folder = write_report(design, result, target, check=check, simulation=simulation, progress=progress,
                              overrides=overrides, simulation_note=note)
        if background is not None:
            note = background.result()[1]
    finally:
        if background is not None:
            background.cancel()
    return folder, result, check, note


def write_simulation(design, simulation, target, overrides=(), progress=None) -> Path:
    """Write one coupled simulation into a folder, atomically: ``simulation.csv``, ``summary.json``
    (the run's facts) and the thesis Chapter 7 plots (``plots/fig7-*.png``). Returns the folder."""
    progress = progress or (lambda *a, **k: None)
    data = ReportData(design=design, result=None, check=None, series={}, initial={}, design_bores={}, thesis=[],
                      free_case="", dig_case="", catalogue_bores_m=np.zeros(0), simulation=simulation,
                      overrides=tuple(overrides))
    total = 2 + len(SIMULATION_PLOTS)
    with atomic_folder(Path(target), "simulation", design.name) as tmp:
        (tmp / "plots").mkdir()
        files = ["simulation.csv"]

        def table():
            progress("writing simulation.csv", 0, total)
            _write_text(tmp / "simulation.csv", columns_to_csv(_sim_columns(data)))

        files += [f"plots/{f}" for f in _draw_all(data, SIMULATION_PLOTS, tmp / "plots", progress, 1, total, table)]
        files.append("summary.json")
        summary = {"tool": {"name": TOOL, "version": __version__},
                   "design": {"name": design.name, "title": design.title, "source": _source_label(design),
                              "sha256": design.sha256, "overrides": list(overrides)},
                   "simulation": _simulation_summary(data), "files": files}
        _write_text(tmp / "summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")
        progress("renaming into place", total, total)
    return Path(target)
