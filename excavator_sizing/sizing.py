"""Hydraulic sizing from inverse dynamics (thesis Chapter 6, sections 6.5-6.8).

The pipeline: the eight motion cases of Table 6.4 under two loads (free space and digging) ->
joint torques -> cylinder forces F = tau / r (Eq 5.2) -> pressure drops over the area that is
actually pressurised (Eqs 6.23-6.25: the full piston area when the cylinder pushes, the annulus
when it pulls; the thesis's full-area rule is kept as ``area_rule="full"``) -> valve drops
(Eqs 6.26-6.28) -> bores by root finding on the peak pressure (Eq 6.29) -> flows (Eqs 6.30-6.32)
-> valve ports under the full-open characteristic (Eq 6.33) -> pump flow and engine power on two
bases -> the shortest cycle time within engine power.

Forces do not depend on the bores (piston masses are not in the inverse dynamics, as in the
thesis), so each case is integrated once and every optimisation works on stored arrays.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from . import power as pw
from .design import DATA_DIR, JOINTS, Design, DesignError
from .dynamics import joint_torques
from .kinematics import cylinder_jacobians, cylinder_lengths, joint_ranges
from . import hydraulics as hy
from .soil import design_tip_force, n_factor_curve, n_factors, soil_factors
from .trajectory import plan

MOTION_CASES = ("EEE", "EER", "ERE", "REE", "ERR", "RER", "RRE", "RRR")
LOADS = ("free", "digging")
AREA_RULES = ("working", "full")
INCH_M = 0.0254


class SizingError(DesignError):
    """A design that runs but cannot be sized (no catalogue part holds the load)."""


# ----------------------------------------------------------------------------- catalogues


@lru_cache(maxsize=None)
def _read_catalogue(name: str) -> tuple[tuple[str, float, float], ...]:
    with open(DATA_DIR / "catalogues" / name, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    size_key = "bore_mm" if name == "bores.csv" else "diameter_mm"
    inch_key = "bore_in" if name == "bores.csv" else "diameter_in"
    return tuple((r["series"], float(r[size_key]) * 1e-3, float(r[inch_key])) for r in rows)


def catalogue(name: str, series: str) -> np.ndarray:
    """Sizes [m] of one series of ``bores.csv`` or ``ports.csv`` (data/catalogues), ascending."""
    sizes = sorted(size for s, size, _ in _read_catalogue(name) if s == series)
    if not sizes:
        raise DesignError("sizing.bore_catalogue" if name == "bores.csv" else "sizing.port_catalogue",
                          f"no {series!r} series in data/catalogues/{name}")
    return np.array(sizes)


def inches(name: str, series: str, size_m: float) -> float:
    """The catalogue's own inch value of a size (avoids mm / 25.4 round-off such as 3.0000000000000004)."""
    for s, size, inch in _read_catalogue(name):
        if s == series and size == size_m:
            return inch
    return size_m / INCH_M


def round_up(value_m: float, sizes_m: np.ndarray, above_m: float = 0.0):
    """Smallest catalogue size >= value (and > above); None when the catalogue has none."""
    ok = sizes_m[(sizes_m >= value_m) & (sizes_m > above_m)]
    return float(ok[0]) if ok.size else None


# ----------------------------------------------------------------------------- motion cases


def cylinder_directions(design: Design) -> np.ndarray:
    """Sign of dL/dtheta per joint (+1: extending the cylinder increases the joint angle).

    Taken from the Jacobian at the middle of each joint's range, where it keeps one sign
    (ranges never cross a dead point: validated at load time). Never assumed.
    """
    r = joint_ranges(design)
    return np.sign(cylinder_jacobians(design, r.mean(axis=1)[None, :])[0])


def case_endpoints(design: Design, case: str):
    """Start and end joint angles [rad] of a motion case such as "ERR" (Table 6.4).

    Every joint travels its whole range; 'E' means its cylinder extends, 'R' retracts.
    """
    case = case.upper()
    if len(case) != 3 or set(case) - {"E", "R"}:
        raise ValueError(f"a motion case is three letters E or R (boom, arm, bucket), e.g. ERR; got {case!r}")
    r = joint_ranges(design)
    sign = cylinder_directions(design)
    extend = np.array([c == "E" for c in case])
    rising = extend == (sign > 0)
    start = np.where(rising, r[:, 0], r[:, 1])
    end = np.where(rising, r[:, 1], r[:, 0])
    return start, end


# ----------------------------------------------------------------------------- force -> pressure -> flow


def cylinder_forces_n(torque_nm, jacobian_m_per_rad):
    """Cylinder forces F = tau / r [N], positive pushing (Eq 5.2 with the diagonal r19-r21)."""
    return np.asarray(torque_nm) / np.asarray(jacobian_m_per_rad)


def working_areas_m2(force_n, bore_m, rod_m, area_rule="working"):
    """Pressurised area [m^2]: piston when pushing, annulus when pulling (``"full"``: piston always)."""
    ap = hy.piston_area_m2(np.asarray(bore_m))
    if area_rule == "full":
        return np.broadcast_to(ap, np.shape(force_n))
    return np.where(np.asarray(force_n) >= 0.0, ap, hy.annulus_area_m2(np.asarray(bore_m), np.asarray(rod_m)))


def pressure_drops_pa(force_n, bore_m, rod_m, area_rule="working"):
    """Pressure drop across each cylinder [Pa], signed like the force (Eqs 6.23-6.25)."""
    return np.asarray(force_n) / working_areas_m2(force_n, bore_m, rod_m, area_rule)


def valve_drops_pa(supply_pressure_pa, pressure_drop_pa):
    """Pressure left across each valve, p_s - |dp| [Pa] (Eqs 6.26-6.28); negative: undersized."""
    return supply_pressure_pa - np.abs(pressure_drop_pa)


def cylinder_flows_m3_s(piston_velocity_m_s, bore_m, rod_m, area_rule="working"):
    """Flow the pump must deliver to each cylinder [m^3/s], signed like the piston velocity.

    Eqs 6.30-6.32: Q = A x_dot, with A the chamber being filled: the piston area when extending,
    the annulus when retracting (``"full"``: the piston area always, as the thesis).
    """
    v = np.asarray(piston_velocity_m_s)
    ap = hy.piston_area_m2(np.asarray(bore_m))
    if area_rule == "full":
        return ap * v
    return np.where(v >= 0.0, ap, hy.annulus_area_m2(np.asarray(bore_m), np.asarray(rod_m))) * v


def return_flows_m3_s(piston_velocity_m_s, bore_m, rod_m, area_rule="working"):
    """Flow each cylinder returns to tank through its valve [m^3/s], >= 0.

    The chamber being emptied: the annulus when extending, the full piston area when retracting
    (A_p |v|, more than the annulus inflow). ``"full"``: the thesis's single area A_p both ways.
    """
    v = np.asarray(piston_velocity_m_s)
    ap = hy.piston_area_m2(np.asarray(bore_m))
    if area_rule == "full":
        return ap * np.abs(v)
    return np.where(v >= 0.0, hy.annulus_area_m2(np.asarray(bore_m), np.asarray(rod_m)), ap) * np.abs(v)


def peak_pressure_pa(force_n, bore_m, rod_m, area_rule="working"):
    """Largest |pressure drop| [Pa] a force history needs at a given bore (Figure 6.19)."""
    f = np.asarray(force_n)
    push = float(np.max(np.maximum(f, 0.0), initial=0.0))
    pull = float(np.max(np.maximum(-f, 0.0), initial=0.0))
    ap = hy.piston_area_m2(bore_m)
    if area_rule == "full":
        return max(push, pull) / ap
    return max(push / ap, pull / hy.annulus_area_m2(bore_m, rod_m) if pull > 0 else 0.0)


def optimal_bore_m(force_n, rod_m, supply_pressure_pa, area_rule="working"):
    """Bore [m] at which the peak required pressure equals the supply pressure (Eq 6.29), by brentq.

    Returns NaN when every bore above the rod holds the load (no pulling force and a push the
    rod-sized piston already carries): the bore is then set by the rod, not the load.
    """
    f = lambda d: peak_pressure_pa(force_n, d, rod_m, area_rule) - supply_pressure_pa  # noqa: E731
    lo = rod_m * (1.0 + 1e-9) if area_rule == "working" else 1e-6
    if f(lo) <= 0.0:
        return float("nan")
    hi = max(2.0 * lo, 0.05)
    while f(hi) > 0.0:
        hi *= 2.0
        if hi > 100.0:
            raise SizingError("pump.supply_pressure_mpa", "no bore below 100 m holds the load; raise the supply pressure")
    return brentq(f, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps)


def euler_buckling_load_n(rod_m, length_m, elastic_modulus_pa, effective_length_factor=1.0):
    """Euler critical load of the rod [N], P = pi^2 E I / (K L)^2 with I = pi d^4 / 64."""
    inertia = math.pi * rod_m ** 4 / 64.0
    return math.pi ** 2 * elastic_modulus_pa * inertia / (effective_length_factor * length_m) ** 2


def valve_required_area_m2(flow_m3_s, valve_drop_pa, discharge_coefficient, density_kg_m3, margin=0.0):
    """Smallest full-open orifice area [m^2] that passes |Q| at drop dp_v with a margin (Eq 6.33).

    |Q| <= (1 - margin) C_d A sqrt(2 dp_v / rho) at every sample; infinite where dp_v <= 0 and
    the flow is not zero (no orifice can pass flow without a pressure drop).
    """
    q = np.abs(np.asarray(flow_m3_s))
    dp = np.asarray(valve_drop_pa)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = q / ((1.0 - margin) * discharge_coefficient * np.sqrt(2.0 * np.maximum(dp, 0.0) / density_kg_m3))
    need = np.where(q == 0.0, 0.0, need)
    return float(np.max(need, initial=0.0))


def valve_characteristic_m3_s(valve_drop_pa, port_radius_m, discharge_coefficient, density_kg_m3):
    """Full-open valve flow Q_v = C_d pi r^2 sqrt(2 dp_v / rho) [m^3/s] (Eq 6.33)."""
    dp = np.maximum(np.asarray(valve_drop_pa, float), 0.0)
    return discharge_coefficient * math.pi * port_radius_m ** 2 * np.sqrt(2.0 * dp / density_kg_m3)


# ----------------------------------------------------------------------------- one case


@dataclass(frozen=True)
class CaseMotion:
    """Bore-independent results of one case and load at one cycle time (SI arrays)."""

    case: str
    load: str
    cycle_time_s: float
    time_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tip_force_n: np.ndarray
    torque_nm: np.ndarray
    length_m: np.ndarray
    jacobian_m_per_rad: np.ndarray

    @property
    def piston_velocity_m_s(self):
        return self.jacobian_m_per_rad * self.qd  # Eq 5.3

    @property
    def force_n(self):
        return cylinder_forces_n(self.torque_nm, self.jacobian_m_per_rad)


def _tip_force(design: Design, q, load: str, force_n: float | None = None):
    if load == "free":
        return np.zeros((len(q), 2))
    if load != "digging":
        raise ValueError(f"load must be one of {', '.join(LOADS)}; got {load!r}")
    return design_tip_force(design, q, force_n)


def case_motion(design: Design, case: str, load: str, cycle_time_s: float | None = None,
                n: int | None = None, profile: str | None = None, soil_force_n: float | None = None) -> CaseMotion:
    """Trajectory, torques and cylinder kinematics of one motion case under one load."""
    t_cycle = design.duty.cycle_time_s if cycle_time_s is None else float(cycle_time_s)
    start, end = case_endpoints(design, case)
    time, q, qd, qdd = plan(start, end, t_cycle, n=design.duty.samples if n is None else n,
                            profile=design.duty.profile if profile is None else profile)
    tip = _tip_force(design, q, load, soil_force_n)
    tau = joint_torques(design, q, qd, qdd, tip)
    return CaseMotion(case.upper(), load, t_cycle, time, q, qd, qdd, tip, tau,
                      cylinder_lengths(design, q), cylinder_jacobians(design, q))


def design_bores(design: Design) -> np.ndarray:
    return np.array([c.bore_m for c in design.cylinders])


def design_rods(design: Design) -> np.ndarray:
    return np.array([c.rod_m for c in design.cylinders])


def timeseries(design: Design, motion: CaseMotion, bores_m=None, area_rule: str | None = None) -> dict:
    """The report's time-series columns for one case (issue 4 contract), SI units in the names."""
    bores = design_bores(design) if bores_m is None else np.asarray(bores_m, float)
    rods = design_rods(design)
    rule = design.sizing.pressure_area_rule if area_rule is None else area_rule
    ps = design.pump.supply_pressure_pa
    force = motion.force_n
    dp = pressure_drops_pa(force, bores, rods, rule)
    dp_full = pressure_drops_pa(force, bores, rods, "full")
    jp = pw.joint_powers_w(motion.torque_nm, motion.qd)
    vel = motion.piston_velocity_m_s
    flow = cylinder_flows_m3_s(vel, bores, rods, rule)
    total_flow = np.abs(flow).sum(axis=1)
    cols: dict[str, np.ndarray] = {"time_s": motion.time_s}

    def per_joint(fmt, arr):
        for i, j in enumerate(JOINTS):
            cols[fmt.format(j=j)] = arr[:, i]

    per_joint("{j}_angle_rad", motion.q)
    per_joint("{j}_rate_rad_s", motion.qd)
    per_joint("{j}_accel_rad_s2", motion.qdd)
    cols["tip_force_x_N"] = motion.tip_force_n[:, 0]
    cols["tip_force_y_N"] = motion.tip_force_n[:, 1]
    per_joint("{j}_torque_Nm", motion.torque_nm)
    per_joint("{j}_power_W", jp)
    cols["total_power_W"] = pw.total_joint_power_w(jp)
    per_joint("{j}_cylinder_length_m", motion.length_m)
    per_joint("{j}_cylinder_jacobian_m_per_rad", motion.jacobian_m_per_rad)
    per_joint("{j}_piston_velocity_m_s", vel)
    per_joint("{j}_cylinder_force_N", force)
    per_joint("{j}_pressure_drop_Pa", dp)
    per_joint("{j}_valve_drop_Pa", valve_drops_pa(ps, dp))
    per_joint("{j}_flow_m3_s", flow)
    per_joint("{j}_return_flow_m3_s", return_flows_m3_s(vel, bores, rods, rule))
    cols["total_flow_m3_s"] = total_flow
    cols["pump_power_W"] = pw.pump_shaft_power_w(ps, total_flow, design.pump.efficiency)
    per_joint("{j}_pressure_drop_full_area_Pa", dp_full)
    return cols


def case_timeseries(design: Design, case: str, load: str, cycle_time_s=None, bores_m=None, area_rule=None) -> dict:
    """:func:`case_motion` then :func:`timeseries`: every report column for one case and load."""
    return timeseries(design, case_motion(design, case, load, cycle_time_s), bores_m, area_rule)


# ----------------------------------------------------------------------------- envelope


def sized_cases(design: Design):
    """(load, case) pairs the sizing envelope covers: all eight in free space, the design's digging cases."""
    return [("free", c) for c in MOTION_CASES] + [("digging", c) for c in design.duty.digging_cases]


def _motions(design: Design, cycle_time_s=None):
    force = soil_factors(design)["force_N"]
    return {(load, case): case_motion(design, case, load, cycle_time_s, soil_force_n=force)
            for load in LOADS for case in MOTION_CASES}


@dataclass(frozen=True)
class PowerModel:
    """Peak power as an exact function of the cycle time for fixed bores.

    For a time-scaled profile q(t) = q0 + D s(t/T): qd = qd1 / T, qdd = qdd1 / T^2 and the
    torques split exactly into tau(T) = tau_static + tau_dyn / T^2 (Eqs 6.16-6.18 are linear in
    qdd and quadratic in qd). Flows scale as 1 / T.
    """

    tau_static: np.ndarray  # (cases, N, 3)
    tau_dyn: np.ndarray
    qd1: np.ndarray
    flow1: np.ndarray  # (cases, N) total pump flow at T = 1 s
    supply_pressure_pa: float
    efficiency: float

    def peak_w(self, cycle_time_s: float, basis: str) -> float:
        t = float(cycle_time_s)
        if basis == "mechanical":
            p = np.abs((self.tau_static + self.tau_dyn / t ** 2) * (self.qd1 / t)).sum(axis=2)
        else:
            p = pw.pump_shaft_power_w(self.supply_pressure_pa, self.flow1 / t, self.efficiency)
        return float(p.max())


def power_model(design: Design, bores_m, area_rule: str) -> PowerModel:
    """Build the :class:`PowerModel` of the sizing envelope at T = 1 s."""
    force = soil_factors(design)["force_N"]
    rods = design_rods(design)
    st, dy, qd1, fl = [], [], [], []
    for load, case in sized_cases(design):
        start, end = case_endpoints(design, case)
        _, q, qd, qdd = plan(start, end, 1.0, n=design.duty.samples, profile=design.duty.profile)
        tip = _tip_force(design, q, load, force)
        tau_s = joint_torques(design, q, np.zeros_like(q), np.zeros_like(q), tip)
        tau_1 = joint_torques(design, q, qd, qdd, tip)
        vel = cylinder_jacobians(design, q) * qd
        st.append(tau_s)
        dy.append(tau_1 - tau_s)
        qd1.append(qd)
        fl.append(np.abs(cylinder_flows_m3_s(vel, bores_m, rods, area_rule)).sum(axis=1))
    return PowerModel(np.array(st), np.array(dy), np.array(qd1), np.array(fl),
                      design.pump.supply_pressure_pa, design.pump.efficiency)


def minimum_cycle_time_s(model: PowerModel, rated_power_w: float, basis: str, bounds=(0.05, 3600.0)) -> float:
    """Shortest cycle time [s] with peak power on the engine rating, by brentq (thesis 6.6: 10 s).

    Returns the lower bound when even the fastest cycle is within the rating, and infinity when
    not even the slowest one is.
    """
    f = lambda t: model.peak_w(t, basis) - rated_power_w  # noqa: E731
    lo, hi = bounds
    if f(lo) <= 0.0:
        return lo
    if f(hi) > 0.0:
        return float("inf")  # not even the slowest cycle fits: a verdict, flagged by the caller
    return brentq(f, lo, hi, xtol=1e-12, rtol=4 * np.finfo(float).eps)


# ----------------------------------------------------------------------------- results


def json_safe(obj):
    """Replace non-finite floats (NaN: not applicable; inf: unbounded) by None, recursively, for strict JSON."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def _flag(kind, message, cylinder="", case="", load="", time_s=None):
    return {"kind": kind, "cylinder": cylinder, "case": case, "load": load,
            "time_s": None if time_s is None else float(time_s), "message": message}


def _peaks(design: Design, motions: dict, bores_m, area_rule: str):
    rows, series = [], {}
    for (load, case), m in motions.items():
        cols = timeseries(design, m, bores_m, area_rule)
        series[(load, case)] = cols
        row = {"case": case, "load": load, "sized": (load, case) in set(sized_cases(design))}
        for j in JOINTS:
            row[f"{j}_peak_torque_Nm"] = float(np.max(np.abs(cols[f"{j}_torque_Nm"])))
        for j in JOINTS:
            row[f"{j}_peak_force_N"] = float(np.max(np.abs(cols[f"{j}_cylinder_force_N"])))
        for j in JOINTS:
            row[f"{j}_peak_pressure_Pa"] = float(np.max(np.abs(cols[f"{j}_pressure_drop_Pa"])))
        row["peak_total_power_W"] = float(np.max(cols["total_power_W"]))
        row["peak_total_flow_m3_s"] = float(np.max(cols["total_flow_m3_s"]))
        row["peak_pump_power_W"] = float(np.max(cols["pump_power_W"]))
        rows.append(row)
    return rows, series


@dataclass
class SizingResult:
    """Everything :func:`size_design` finds; ``to_dict()`` is JSON-able."""

    design_name: str
    cycle_time_s: float
    initial_cycle_time_s: float
    area_rule: str
    basis: str
    supply_pressure_pa: float
    sweep: list
    cylinders: list
    power: list
    pump: dict
    flags: list
    soil: dict
    critical: dict
    bore_curves: dict = field(repr=False)
    valve_curves: dict = field(repr=False)
    soil_curve: dict = field(repr=False)
    timeseries: dict = field(repr=False)
    thesis_comparison: list = field(default_factory=list)

    @property
    def power_by_basis(self) -> dict:
        return {row["basis"]: row for row in self.power}

    def to_dict(self) -> dict:
        """JSON-able (strict: NaN and infinity become None)."""
        return json_safe({
            "design": self.design_name, "cycle_time_s": self.cycle_time_s,
            "initial_cycle_time_s": self.initial_cycle_time_s, "area_rule": self.area_rule,
            "basis": self.basis, "supply_pressure_Pa": self.supply_pressure_pa,
            "sweep": self.sweep, "cylinders": self.cylinders, "power": self.power, "pump": self.pump,
            "critical": self.critical, "soil": self.soil, "flags": self.flags,
            "thesis_comparison": self.thesis_comparison,
        })


def _critical(rows, key):
    best = max(rows, key=lambda r: r[key])
    return best["case"], best["load"]


def _sweep_rows(design: Design, motions: dict, bores_m, area_rule: str):
    rows, series = _peaks(design, motions, bores_m, area_rule)
    for load in LOADS:
        of_load = [r for r in rows if r["load"] == load]
        case, _ = _critical(of_load, "peak_total_power_W")
        for r in of_load:
            r["critical"] = r["case"] == case
    return rows, series


def sweep(design: Design, cycle_time_s: float | None = None, bores_m=None, area_rule: str | None = None) -> list:
    """The eight motion cases of Table 6.4 under both loads: one row of peaks per case and load.

    Peak |torque| per joint, peak cylinder forces and pressures (with ``bores_m``, default the
    design's own), peak total joint power (Eq 6.22), flow and pump power; ``critical`` marks the
    case with the highest peak joint power for its load. Needs no sizing.
    """
    rule = design.sizing.pressure_area_rule if area_rule is None else area_rule
    return _sweep_rows(design, _motions(design, cycle_time_s), bores_m, rule)[0]


def size_design(design: Design, cycle_time_s: float | None = None, area_rule: str | None = None,
                basis: str | None = None) -> SizingResult:
    """Size bores, ports and pump and check the engine for a design (thesis sections 6.5-6.8).

    Parameters
    ----------
    design : Design
    cycle_time_s : float, optional
        Cycle time [s]; default ``design.duty.cycle_time_s``.
    area_rule : {"working", "full"}, optional
        Pressurised area rule; default ``design.sizing.pressure_area_rule``.
    basis : {"hydraulic", "mechanical"}, optional
        Power basis the verdict and the minimum cycle time gate on; default ``design.sizing.power_basis``.

    Raises
    ------
    SizingError
        When no catalogue bore or port holds the load.
    """
    t_cycle = design.duty.cycle_time_s if cycle_time_s is None else float(cycle_time_s)
    rule = design.sizing.pressure_area_rule if area_rule is None else area_rule
    gate = design.sizing.power_basis if basis is None else basis
    if rule not in AREA_RULES:
        raise DesignError("sizing.pressure_area_rule", f"must be one of {', '.join(AREA_RULES)}, got {rule!r}")
    if gate not in pw.BASES:
        raise DesignError("sizing.power_basis", f"must be one of {', '.join(pw.BASES)}, got {gate!r}")
    ps = design.pump.supply_pressure_pa
    flags = []
    motions = _motions(design, t_cycle)
    envelope = sized_cases(design)

    # ---- bores (Eq 6.29) on the envelope's force histories
    bores_cat = catalogue("bores.csv", design.sizing.bore_catalogue)
    cyl_rows, bore_curves, cat_bores = [], {}, []
    for i, j in enumerate(JOINTS):
        cyl = getattr(design.cylinders, j)
        forces = {k: motions[k].force_n[:, i] for k in envelope}
        allf = np.concatenate(list(forces.values()))
        d_opt = optimal_bore_m(allf, cyl.rod_m, ps, rule)
        d_full = optimal_bore_m(allf, cyl.rod_m, ps, "full")
        if math.isnan(d_opt):
            flags.append(_flag("rod-limited", f"the {j} bore is set by its rod, not by the load", j))
            d_need = cyl.rod_m
        else:
            d_need = d_opt
        d_cat = round_up(d_need, bores_cat, above_m=cyl.rod_m)
        if d_cat is None:
            raise SizingError("pump.supply_pressure_mpa",
                              f"the {j} cylinder needs a {d_need*1e3:.1f} mm bore, larger than any "
                              f"{design.sizing.bore_catalogue} catalogue bore ({bores_cat[-1]*1e3:.1f} mm); "
                              "raise the supply pressure or choose another sizing.bore_catalogue")
        cat_bores.append(d_cat)
        k_crit = max(forces, key=lambda k: peak_pressure_pa(forces[k], d_need, cyl.rod_m, rule))
        push = float(np.max(np.maximum(allf, 0.0), initial=0.0))
        pull = float(np.max(np.maximum(-allf, 0.0), initial=0.0))
        p_cr = euler_buckling_load_n(cyl.rod_m, cyl.extended_length_m, design.sizing.rod_elastic_modulus_pa)
        buckling = p_cr / push if push > 0 else float("inf")
        if buckling < design.sizing.buckling_safety_factor:
            flags.append(_flag("buckling", f"the {j} rod's Euler buckling factor is {buckling:.2f}, below the "
                               f"safety factor {design.sizing.buckling_safety_factor:g}; use a thicker rod", j))
        grid = np.linspace(max(0.5 * d_need, cyl.rod_m * 1.02), 1.6 * d_need, 200)
        bore_curves[j] = {"bore_m": grid,
                          "peak_pressure_pa": np.array([peak_pressure_pa(allf, d, cyl.rod_m, rule) for d in grid]),
                          "peak_pressure_full_area_pa": np.array([peak_pressure_pa(allf, d, cyl.rod_m, "full") for d in grid])}
        cyl_rows.append({
            "cylinder": j, "rod_mm": cyl.rod_m * 1e3, "design_bore_mm": cyl.bore_m * 1e3,
            "peak_push_force_N": push, "peak_pull_force_N": pull, "peak_force_N": max(push, pull),
            "critical_case": k_crit[1], "critical_load": k_crit[0],
            "optimal_bore_mm": d_opt * 1e3, "optimal_bore_full_area_mm": d_full * 1e3,
            "catalogue_bore_mm": d_cat * 1e3, "catalogue_bore_in": inches("bores.csv", design.sizing.bore_catalogue, d_cat),
            "bore_catalogue": design.sizing.bore_catalogue,
            "peak_pressure_at_catalogue_bore_Pa": peak_pressure_pa(allf, d_cat, cyl.rod_m, rule),
            "buckling_load_N": p_cr, "buckling_factor": buckling,
        })
    cat_bores = np.array(cat_bores)

    # ---- all cases with the catalogue bores: sweep rows, flows, valve drops
    sweep, series = _sweep_rows(design, motions, cat_bores, rule)
    in_env = [r for r in sweep if r["sized"]]

    # ---- valve ports (Eq 6.33 with Eqs 6.26-6.28, 6.30-6.32)
    cd, rho, margin = design.valves.discharge_coefficient, design.fluid.density_kg_m3, design.sizing.valve_flow_margin
    ports_cat = catalogue("ports.csv", design.sizing.port_catalogue)
    valve_curves = {}
    for i, j in enumerate(JOINTS):
        q = np.concatenate([series[k][f"{j}_flow_m3_s"] for k in envelope])
        dpv = np.concatenate([series[k][f"{j}_valve_drop_Pa"] for k in envelope])
        area = valve_required_area_m2(q, dpv, cd, rho, margin)
        if not math.isfinite(area):
            raise SizingError("pump.supply_pressure_mpa", f"the {j} valve has no pressure left to pass its flow; raise the supply pressure")
        r_opt = math.sqrt(area / math.pi)
        d_port = round_up(2 * r_opt, ports_cat)
        if d_port is None:
            raise SizingError("sizing.port_catalogue", f"the {j} valve needs a {2*r_opt*1e3:.2f} mm port, larger than any "
                              f"{design.sizing.port_catalogue} catalogue port; choose another catalogue")
        q_ret = np.concatenate([series[k][f"{j}_return_flow_m3_s"] for k in envelope])
        cyl_rows[i].update({"optimal_port_radius_mm": r_opt * 1e3, "catalogue_port_diameter_mm": d_port * 1e3,
                            "catalogue_port_diameter_in": inches("ports.csv", design.sizing.port_catalogue, d_port),
                            "peak_flow_m3_s": float(np.max(np.abs(q))),
                            "peak_valve_path_flow_m3_s": float(max(np.max(np.abs(q)), np.max(q_ret)))})
        dp_axis = np.linspace(0.0, ps, 200)
        valve_curves[j] = {"flow_m3_s": np.abs(q), "valve_drop_pa": dpv, "characteristic_drop_pa": dp_axis,
                           "characteristic_optimal_m3_s": valve_characteristic_m3_s(dp_axis, r_opt, cd, rho),
                           "characteristic_catalogue_m3_s": valve_characteristic_m3_s(dp_axis, d_port / 2, cd, rho),
                           "characteristic_design_m3_s": valve_characteristic_m3_s(dp_axis, design.valves.port_radius_m, cd, rho)}
        neg = [(k, series[k]["time_s"][np.argmax(series[k][f"{j}_valve_drop_Pa"] < 0)]) for k in envelope
               if np.any(series[k][f"{j}_valve_drop_Pa"] < 0)]
        for (load, case), t in neg:
            flags.append(_flag("undersized", f"the {j} cylinder needs more than the supply pressure", j, case, load, t))

    # ---- pump and valve flows
    peak_flow = max(r["peak_total_flow_m3_s"] for r in in_env)
    flow_case = max(in_env, key=lambda r: r["peak_total_flow_m3_s"])
    pump = {"peak_flow_m3_s": peak_flow, "pump_max_flow_m3_s": design.pump.max_flow_m3_s,
            "pump_flow_margin": 1.0 - peak_flow / design.pump.max_flow_m3_s,
            "valve_max_flow_m3_s": design.valves.max_flow_m3_s,
            "peak_valve_flow_m3_s": max(c["peak_valve_path_flow_m3_s"] for c in cyl_rows),
            "critical_case": flow_case["case"], "critical_load": flow_case["load"]}
    if peak_flow > design.pump.max_flow_m3_s:
        flags.append(_flag("pump-flow", f"peak flow {peak_flow*6e4:.1f} L/min exceeds the pump's {design.pump.max_flow_m3_s*6e4:.1f} L/min",
                           case=flow_case["case"], load=flow_case["load"]))
    for c in cyl_rows:
        if c["peak_valve_path_flow_m3_s"] > design.valves.max_flow_m3_s:
            flags.append(_flag("valve-flow", f"the {c['cylinder']} valve passes {c['peak_valve_path_flow_m3_s']*6e4:.1f} L/min "
                               "(supply or return path), above its rating", c["cylinder"]))

    # ---- power on both bases, minimum cycle time
    model = power_model(design, cat_bores, rule)
    model_given = power_model(design, design_bores(design), rule)
    rated = design.engine.rated_power_w
    t_init = design.duty.initial_cycle_time_s
    power_rows = []
    for basis_name in pw.BASES:
        peak = model.peak_w(t_cycle, basis_name)
        t_min = minimum_cycle_time_s(model, rated, basis_name)
        row = {"basis": basis_name, "gated": basis_name == gate, "cycle_time_s": t_cycle,
               "peak_power_W": peak, "initial_cycle_time_s": t_init, "peak_power_initial_W": model.peak_w(t_init, basis_name),
               "engine_rated_W": rated, "margin": pw.engine_margin(peak, rated), "minimum_cycle_time_s": t_min,
               "peak_power_design_bores_W": model_given.peak_w(t_cycle, basis_name),
               "minimum_cycle_time_design_bores_s": minimum_cycle_time_s(model_given, rated, basis_name),
               "within_rating": peak <= rated}
        power_rows.append(row)
        if peak > rated:
            within = (f"the shortest cycle within the rating is {t_min:.2f} s" if math.isfinite(t_min)
                      else "no cycle up to an hour is within the rating")
            flags.append(_flag("engine-power", f"peak {basis_name} power {peak/1e3:.2f} kW with the catalogue bores exceeds "
                               f"the engine's {rated/1e3:.2f} kW at a {t_cycle:g} s cycle; {within}"))

    # ---- soil
    sf = soil_factors(design)
    soil_curve = n_factor_curve(design)
    crit = {load: next(r["case"] for r in sweep if r["load"] == load and r["critical"]) for load in LOADS}
    result = SizingResult(
        design_name=design.name, cycle_time_s=t_cycle, initial_cycle_time_s=t_init, area_rule=rule, basis=gate,
        supply_pressure_pa=ps, sweep=sweep, cylinders=cyl_rows, power=power_rows, pump=pump, flags=flags,
        soil={k: float(v) for k, v in sf.items()}, critical=crit, bore_curves=bore_curves,
        valve_curves=valve_curves, soil_curve=soil_curve, timeseries=series)
    return result


# ----------------------------------------------------------------------------- the CI gate


@dataclass
class CheckResult:
    """Verdict of :func:`check_design`: one row per limit."""

    design_name: str
    basis: str
    cycle_time_s: float
    limits: list

    @property
    def passed(self) -> bool:
        return all(row["passed"] for row in self.limits)

    @property
    def failed(self) -> list:
        return [row for row in self.limits if not row["passed"]]

    def to_dict(self) -> dict:
        """JSON-able (strict: NaN and infinity become None)."""
        return json_safe({"design": self.design_name, "basis": self.basis, "cycle_time_s": self.cycle_time_s,
                          "passed": self.passed, "limits": self.limits})


def _limit(limit_id, name, value, limit, unit, higher_is_worse=True, scale=1.0):
    if not math.isfinite(value):
        return {"id": limit_id, "name": name, "value": None, "limit": float(limit) * scale, "unit": unit, "margin": None,
                "passed": False, "message": f"{name}: no pressure is left across the valve to pass the flow "
                                            "(the cylinder needs more than the supply pressure)"}
    margin = (limit - value) / limit if higher_is_worse else (value - limit) / limit
    passed = value <= limit if higher_is_worse else value >= limit
    word = "<=" if higher_is_worse else ">="
    msg = (f"{name}: {value*scale:.4g} {unit} {'within' if passed else 'exceeds'} the limit {limit*scale:.4g} {unit} "
           f"(margin {margin*100:+.1f} %)") if higher_is_worse else (
           f"{name}: {value*scale:.4g} {unit} {'meets' if passed else 'falls short of'} the required {word} {limit*scale:.4g} {unit} "
           f"(margin {margin*100:+.1f} %)")
    return {"id": limit_id, "name": name, "value": float(value) * scale, "limit": float(limit) * scale, "unit": unit,
            "margin": float(margin), "passed": bool(passed), "message": msg}


def check_design(design: Design, basis: str | None = None, cycle_time_s: float | None = None) -> CheckResult:
    """Check the design AS GIVEN (its bores, ports, pump, engine, cycle time) against its limits.

    Limits: engine power on the chosen basis; pump flow; each valve's rated flow; each cylinder's
    peak pressure against the supply pressure (Eq 6.29; valve drop never negative, Eqs 6.26-6.28);
    each valve's full-open characteristic with the design's port (Eq 6.33) and margin; each rod's
    Euler buckling factor. The envelope is :func:`sized_cases`.
    """
    gate = design.sizing.power_basis if basis is None else basis
    if gate not in pw.BASES:
        raise DesignError("sizing.power_basis", f"must be one of {', '.join(pw.BASES)}, got {gate!r}")
    t_cycle = design.duty.cycle_time_s if cycle_time_s is None else float(cycle_time_s)
    rule = design.sizing.pressure_area_rule
    bores = design_bores(design)
    force = soil_factors(design)["force_N"]
    ps = design.pump.supply_pressure_pa
    series = [timeseries(design, case_motion(design, case, load, t_cycle, soil_force_n=force), bores, rule)
              for load, case in sized_cases(design)]
    peak_of = lambda col: max(float(np.max(np.abs(s[col]))) for s in series)  # noqa: E731
    limits = []
    peak_power = peak_of("pump_power_W" if gate == "hydraulic" else "total_power_W")
    limits.append(_limit("engine_power", f"engine power ({gate} basis)", peak_power, design.engine.rated_power_w, "kW", scale=1e-3))
    limits.append(_limit("pump_flow", "pump flow", peak_of("total_flow_m3_s"), design.pump.max_flow_m3_s, "L/min", scale=6e4))
    cd, rho, margin = design.valves.discharge_coefficient, design.fluid.density_kg_m3, design.sizing.valve_flow_margin
    port_area = math.pi * design.valves.port_radius_m ** 2
    for i, j in enumerate(JOINTS):
        path_flow = max(peak_of(f"{j}_flow_m3_s"), peak_of(f"{j}_return_flow_m3_s"))  # supply or return path
        limits.append(_limit(f"{j}_valve_flow", f"{j} valve flow", path_flow, design.valves.max_flow_m3_s, "L/min", scale=6e4))
        row = _limit(f"{j}_cylinder_pressure", f"{j} cylinder pressure", peak_of(f"{j}_pressure_drop_Pa"), ps, "MPa", scale=1e-6)
        for (load, case), s in zip(sized_cases(design), series):
            neg = s[f"{j}_valve_drop_Pa"] < 0.0
            if neg.any():  # Eqs 6.26-6.28: a negative valve drop means the cylinder is undersized
                row["message"] += (f"; undersized: the valve drop turns negative at t = {s['time_s'][np.argmax(neg)]:.3f} s "
                                   f"({load} {case}); a larger bore or a higher supply pressure fixes it")
                break
        limits.append(row)
        q = np.concatenate([s[f"{j}_flow_m3_s"] for s in series])
        dpv = np.concatenate([s[f"{j}_valve_drop_Pa"] for s in series])
        need = valve_required_area_m2(q, dpv, cd, rho, margin)
        limits.append(_limit(f"{j}_valve_port", f"{j} valve port area", need, port_area, "mm2", scale=1e6))
        cyl = getattr(design.cylinders, j)
        push = max(float(np.max(s[f"{j}_cylinder_force_N"])) for s in series)
        p_cr = euler_buckling_load_n(cyl.rod_m, cyl.extended_length_m, design.sizing.rod_elastic_modulus_pa)
        factor = p_cr / push if push > 0 else float("inf")
        if math.isfinite(factor):
            limits.append(_limit(f"{j}_rod_buckling", f"{j} rod buckling factor", factor, design.sizing.buckling_safety_factor, "",
                                 higher_is_worse=False))
    return CheckResult(design.name, gate, t_cycle, limits)


# ----------------------------------------------------------------------------- thesis comparison

THESIS = {
    "alpha_c_deg": 73.0, "beta_deg": 38.0, "N_w": 0.6875, "N_c": 1.8481, "N_q": 0.8860, "force_kN": 4.5,
    "peak_power_initial_kW": 5.0, "optimal_cycle_time_s": 10.0, "bores_mm": (52.2, 45.1, 40.9),
    "bores_in": (2.25, 2.0, 1.75), "pump_flow_m3_s": 4.7e-4, "port_radius_mm": 1.5, "port_in": 0.125,
    "response_time_s": 0.002,
}


def _row(quantity, unit, thesis, tool, reason):
    rel = (tool - thesis) / abs(thesis) if thesis not in (0, None) and tool is not None and math.isfinite(tool) else None
    return {"quantity": quantity, "unit": unit, "thesis": thesis, "tool": tool, "relative_difference": rel,
            "reason": reason if rel is None or abs(rel) > 1e-3 else "agrees"}


def thesis_comparison(design: Design, result: SizingResult, response_time_s: float | None = None) -> list:
    """Each headline number of the thesis beside this tool's value for the design, with the reason they differ."""
    sf = result.soil
    s = design.soil
    nw38, nc38, nq38 = (float(x) for x in n_factors(np.deg2rad(38.0), sf["alpha_rad"], s.internal_friction_rad,
                                                    s.rake_angle_rad, s.soil_tool_friction_rad))
    nw_t, _, nq_t = (float(x) for x in n_factors(np.deg2rad(38.0), sf["alpha_reproducing_thesis_rad"],
                                                 s.internal_friction_rad, s.rake_angle_rad, s.soil_tool_friction_rad))
    by = {r["case"] + r["load"]: r for r in result.sweep}
    err, ree = by["ERRfree"], by["REEfree"]
    ratio = max(abs(err[f"{j}_peak_torque_Nm"] / ree[f"{j}_peak_torque_Nm"] - 1.0) for j in JOINTS)
    mech = result.power_by_basis["mechanical"]
    hyd = result.power_by_basis["hydraulic"]
    alpha_used = math.degrees(sf["alpha_rad"])
    alpha_thesis = math.degrees(sf["alpha_reproducing_thesis_rad"])
    nw_min = float(n_factors(sf["beta_rad"], sf["alpha_rad"], s.internal_friction_rad, s.rake_angle_rad,
                             s.soil_tool_friction_rad)[0])
    beta_why = (f"with alpha = {alpha_used:.2f} deg N_w has no positive minimum (erratum 3); " if nw_min <= 0 else
                f"with alpha = {alpha_used:.2f} deg; ") + f"the thesis's beta follows alpha = {alpha_thesis:.2f} deg"
    nw_why = (f"Eq 3.35 with alpha = {alpha_used:.2f} deg gives " + ("a negative N_w (erratum 3)" if nw38 <= 0 else f"{nw38:.4f}")
              + f"; alpha = {alpha_thesis:.2f} deg gives {nw_t:.4f}")
    # the thesis's digging power: the digging cases alone, at the initial cycle time
    t_init = result.initial_cycle_time_s
    force = sf["force_N"]
    dig_peak = max(float(np.max(pw.total_joint_power_w(pw.joint_powers_w(m.torque_nm, m.qd))))
                   for m in (case_motion(design, c, "digging", t_init, soil_force_n=force) for c in design.duty.digging_cases))
    rows = [
        _row("critical cutting angle alpha_c (Eq 3.38)", "deg", THESIS["alpha_c_deg"], math.degrees(sf["alpha_c_rad"]), "rounding"),
        _row("slip angle beta minimising N_w", "deg", THESIS["beta_deg"], math.degrees(sf["beta_rad"]), beta_why),
        _row("N_w at beta = 38 deg", "-", THESIS["N_w"], nw38, nw_why),
        _row("N_c at beta = 38 deg", "-", THESIS["N_c"], nc38, "N_c does not depend on alpha"),
        _row("N_q at beta = 38 deg", "-", THESIS["N_q"], nq38,
             f"with alpha = {math.degrees(sf['alpha_reproducing_thesis_rad']):.2f} deg: {nq_t:.4f} (erratum 3)"),
        _row("digging force F", "kN", THESIS["force_kN"], sf["force_N"] / 1e3,
             "the design gives the critical force directly; Eq 3.34 without the unknown swept volume gives "
             f"{sf['wedge_force_N']/1e3:.2f} kN (erratum 4)"),
        _row("ERR vs REE peak |torque| relative difference", "-", 0.0, ratio, "time reverses of each other: equal peaks"),
        _row(f"peak total joint power, digging, initial cycle ({result.initial_cycle_time_s:g} s)", "kW",
             THESIS["peak_power_initial_kW"], dig_peak / 1e3,
             "the thesis's initial cycle time is in a lost figure; this design file assumes "
             f"{result.initial_cycle_time_s:g} s"),
        _row("shortest cycle time within engine power (mechanical basis, Eq 6.22)", "s",
             THESIS["optimal_cycle_time_s"], mech["minimum_cycle_time_s"],
             "exact linkage, and the assumed edge angle and joint ranges (lost figures); joint power does not depend on bores"),
        _row("shortest cycle time within engine power (hydraulic basis p_s Q / eta, catalogue bores)", "s",
             THESIS["optimal_cycle_time_s"], hyd["minimum_cycle_time_s"],
             "a pressure-compensated pump draws p_s Q whatever the load (erratum 11); the thesis used joint power"),
    ]
    for i, j in enumerate(JOINTS):
        c = result.cylinders[i]
        why = ("mostly the assumed bucket range and edge angle (lost figures): the peak force falls near the end of "
               "the range, where the linkage's lever is shortest" if j == "bucket" else
               "pin layout derived from the thesis's lengths; assumed joint ranges and edge angle (lost figures)")
        rows.append(_row(f"optimal {j} bore (full-area rule, thesis method)", "mm", THESIS["bores_mm"][i],
                         c["optimal_bore_full_area_mm"], why))
        same = abs(c["optimal_bore_mm"] - c["optimal_bore_full_area_mm"]) <= 1e-9 * c["optimal_bore_mm"]
        rows.append(_row(f"optimal {j} bore ({result.area_rule} area rule)", "mm", THESIS["bores_mm"][i], c["optimal_bore_mm"],
                         "as the full-area rule: the critical load pushes, so the full piston area works" if same else
                         "annulus area when the cylinder pulls (erratum 10), plus the reasons above"))
        rows.append(_row(f"catalogue {j} bore", "in", THESIS["bores_in"][i], c["catalogue_bore_in"],
                         "rounded up from this tool's optimum"))
    rows.append(_row("pump flow (peak total)", "m3/s", THESIS["pump_flow_m3_s"], result.pump["peak_flow_m3_s"],
                     "flow of the sized catalogue bores over the envelope; annulus on retraction"))
    r_opt = max(c["optimal_port_radius_mm"] for c in result.cylinders)
    rows.append(_row("valve port radius (largest of the three)", "mm", THESIS["port_radius_mm"], r_opt,
                     f"smallest radius with the demand {design.sizing.valve_flow_margin*100:g} % under Eq 6.33; the thesis tuned by eye"))
    rows.append(_row("valve port (catalogue, largest of the three)", "in", THESIS["port_in"],
                     max(c["catalogue_port_diameter_in"] for c in result.cylinders), "rounded up from this tool's radius"))
    if response_time_s is not None:
        rows.append(_row("unloaded arm cylinder response, valve fully open", "s", THESIS["response_time_s"], response_time_s,
                         "dead volumes and piston mass are assumptions; time after which the piston speed stays within 5 % of its final value (the thesis does not define its 0.002 s)"))
    return rows
