"""Forward dynamics of valve-controlled hydraulic cylinders (thesis Sections 4.1-4.3) and of the
coupled excavator (Chapters 5.3 and 7, section 8.2).

The building blocks are vectorised over a *bank* of cylinders that share one
supply node: :class:`CylinderBank` holds per-cylinder parameter arrays, and
:func:`bank_chamber_flows`, :func:`bank_pressure_rates` and
:func:`bank_piston_forces_n` give the valve/leakage/relief flows, the chamber
pressure rates and the piston forces for given piston positions and
velocities.  A mechanical model (the single-piston mass, or the boom-arm-bucket
chain of :func:`simulate_excavator`) supplies the positions and velocities.

The coupled model (second half of this file): :func:`simulate_excavator` runs a
scenario (:mod:`excavator_sizing.scenario`, default
``data/scenarios/thesis-chapter7.toml``) in the mass-matrix formulation
(M(q) qdd + h = tau with the pistons reflected through r19-r21) or the thesis's
pad elements, and returns an :class:`ExcavatorSimulation`.  Its own tolerances
are stated in :func:`simulate_excavator`.

Simulations use :func:`scipy.integrate.solve_ivp` with a stiff method
('Radau' by default), a finite-difference Jacobian with the circuit's sparsity
pattern, ``rtol`` (default 1e-6) and per-state absolute tolerances (defaults
1e-9 m, 1e-7 m/s, 1 Pa).

Sign conventions follow the thesis: x is measured from the fully retracted
end, Q_A is positive into the head chamber, Q_B positive out of the rod
chamber, the load force F_L opposes extension (Eq 4.25), and pressures are
gauge (tank = 0 Pa).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence, Union

import numpy as np
from scipy.integrate import Radau, solve_ivp
from scipy.linalg import get_lapack_funcs
from scipy.sparse import issparse, lil_matrix

from excavator_sizing import dynamics, kinematics
from excavator_sizing import hydraulics as hy
from excavator_sizing import soil as soil_model
from excavator_sizing.scenario import Scenario, ValveCommandSpec, load_scenario

#: A valve command: opening fraction in [-1, 1] (positive = extend) as a
#: constant or as a function of time [s].
ValveCommand = Union[float, Callable[[float], float]]


# ----------------------------------------------------------------------------
# Parameter records
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class CylinderSpec:
    """Geometry and moving mass of one double-acting cylinder.

    Attributes
    ----------
    bore_m, rod_m : float
        Piston and rod diameters D_p, D_r [m].
    stroke_m : float
        Stroke L_s = L_cy - L_p [m].
    piston_length_m : float
        Piston length L_p [m].
    piston_rod_mass_kg : float
        Moving mass M_p of piston and rod (plus any lumped load mass) [kg].
    radial_clearance_m : float
        Radial piston clearance c [m] (assumed 10 um).
    head_dead_volume_m3, rod_dead_volume_m3 : float
        Chamber dead volumes V_dA, V_dB [m^3] (assumed 40 cm^3 each).
    end_stop_stiffness_n_m, end_stop_damping_n_s_m : float
        End-stop contact parameters [N/m], [N s/m].
    """

    bore_m: float
    rod_m: float
    stroke_m: float
    piston_length_m: float
    piston_rod_mass_kg: float
    radial_clearance_m: float = 10.0e-6
    head_dead_volume_m3: float = 40.0e-6
    rod_dead_volume_m3: float = 40.0e-6
    end_stop_stiffness_n_m: float = hy.DEFAULT_END_STOP_STIFFNESS_N_M
    end_stop_damping_n_s_m: float = hy.DEFAULT_END_STOP_DAMPING_N_S_M


@dataclass(frozen=True)
class ValveSpec:
    """A matched, symmetric 4-way spool valve with port relief valves.

    Attributes
    ----------
    port_radius_m : float
        Port radius r [m] (Table 4.2: 9.525 mm diameter).
    discharge_coefficient : float
        C_d [-] (Table 4.2: 0.61).
    dead_band_m : float
        Spool dead band y_d [m] (assumed 0).
    relief_pressure_pa : float
        Cracking pressure of the chamber (port) relief valves to tank [Pa]
        (Table 4.2: valve maximum pressure 35 MPa).
    relief_gradient_m3_s_pa : float
        Relief pressure-flow gradient [m^3/(s Pa)].
    transition_pressure_pa : float
        Orifice-law regularisation pressure [Pa].
    """

    port_radius_m: float = 9.525e-3 / 2.0
    discharge_coefficient: float = 0.61
    dead_band_m: float = 0.0
    relief_pressure_pa: float = 35.0e6
    relief_gradient_m3_s_pa: float = hy.DEFAULT_RELIEF_GRADIENT_M3_S_PA
    transition_pressure_pa: float = hy.DEFAULT_TRANSITION_PRESSURE_PA


@dataclass(frozen=True)
class FluidSpec:
    """Hydraulic oil properties (Table 4.2).

    Attributes
    ----------
    density_kg_m3 : float
        rho [kg/m^3].
    bulk_modulus_pa : float
        beta [Pa].
    dynamic_viscosity_pa_s : float
        Dynamic viscosity mu [Pa s] (Table 4.2's 7.9e-4, unit corrected).
    vapour_pressure_pa : float
        Gauge vapour pressure [Pa].
    cavitation_band_pa : float
        Width of the cavitation clamp [Pa].
    tank_pressure_pa : float
        Tank pressure [Pa] (0 gauge).
    """

    density_kg_m3: float = 850.0
    bulk_modulus_pa: float = 1.6e9
    dynamic_viscosity_pa_s: float = 7.9e-4
    vapour_pressure_pa: float = hy.DEFAULT_VAPOUR_PRESSURE_PA
    cavitation_band_pa: float = hy.DEFAULT_CAVITATION_BAND_PA
    tank_pressure_pa: float = 0.0


@dataclass(frozen=True)
class ConstantPressureSupply:
    """Ideal effort source at a constant supply pressure (Section 4.1.1).

    Attributes
    ----------
    pressure_pa : float
        Supply pressure p_s [Pa] (Table 4.2: 14.5 MPa).
    """

    pressure_pa: float = 14.5e6


@dataclass(frozen=True)
class CompensatedPumpSupply:
    """Pressure-compensated pump with a flow limit feeding a compliant supply node.

    Attributes
    ----------
    set_pressure_pa : float
        Compensator setting [Pa] (default the thesis's 14.5 MPa supply).
    max_flow_m3_s : float
        Full-stroke flow [m^3/s] (Table 4.2: 65 L/min).
    compensator_band_pa : float
        Pressure band from full to zero stroke [Pa] (assumed 0.5 MPa).
    hose_volume_m3 : float
        Oil volume of the supply node (pump outlet and hoses) [m^3] (assumed 0.5 L).
    relief_pressure_pa : float
        Main relief cracking pressure [Pa] (Table 4.2: pump maximum 17 MPa).
    relief_gradient_m3_s_pa : float
        Main relief gradient [m^3/(s Pa)].
    initial_pressure_pa : float or None
        Supply pressure at t = 0 [Pa]; None means the setting.
    """

    set_pressure_pa: float = 14.5e6
    max_flow_m3_s: float = 65.0e-3 / 60.0
    compensator_band_pa: float = 0.5e6
    hose_volume_m3: float = 0.5e-3
    relief_pressure_pa: float = 17.0e6
    relief_gradient_m3_s_pa: float = hy.DEFAULT_RELIEF_GRADIENT_M3_S_PA
    initial_pressure_pa: float | None = None


Supply = Union[ConstantPressureSupply, CompensatedPumpSupply]


@dataclass(frozen=True)
class CylinderState:
    """Initial state of one cylinder.

    Attributes
    ----------
    position_m : float
        Piston position x [m] from the retracted end.
    velocity_m_s : float
        Piston velocity [m/s].
    head_pressure_pa, rod_pressure_pa : float
        Chamber pressures p_A, p_B [Pa].
    """

    position_m: float = 0.0
    velocity_m_s: float = 0.0
    head_pressure_pa: float = 0.0
    rod_pressure_pa: float = 0.0


def _cylinder(barrel_m: float, stroke_m: float, mass_kg: float) -> CylinderSpec:
    return CylinderSpec(bore_m=63.5e-3, rod_m=28.5e-3, stroke_m=stroke_m, piston_length_m=barrel_m - stroke_m,
                        piston_rod_mass_kg=mass_kg)


#: Table 4.1 boom cylinder (barrel 480 mm, stroke 430 mm), assumed 3.5 kg moving mass.
BOOM_CYLINDER = _cylinder(0.480, 0.430, 3.5)
#: Table 4.1 arm cylinder (barrel 320 mm, stroke 270 mm), assumed 2.7 kg moving mass.
ARM_CYLINDER = _cylinder(0.320, 0.270, 2.7)
#: Table 4.1 bucket cylinder (barrel 395 mm, stroke 345 mm), assumed 3.1 kg moving mass.
BUCKET_CYLINDER = _cylinder(0.395, 0.345, 3.1)


# ----------------------------------------------------------------------------
# Vectorised cylinder bank (reusable chamber/valve pieces)
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class CylinderBank:
    """Per-cylinder parameter arrays of shape (n, 1), broadcasting over time.

    Build it with :meth:`from_specs`; every state array passed to the bank
    functions has shape (n, m) (m = 1 inside the ODE right-hand side).
    """

    bore_m: np.ndarray
    rod_m: np.ndarray
    stroke_m: np.ndarray
    mass_kg: np.ndarray
    piston_area_m2: np.ndarray
    annulus_area_m2: np.ndarray
    head_dead_volume_m3: np.ndarray
    rod_dead_volume_m3: np.ndarray
    leakage_conductance_m3_s_pa: np.ndarray
    friction_coefficient_n_s_m: np.ndarray
    end_stop_stiffness_n_m: np.ndarray
    end_stop_damping_n_s_m: np.ndarray
    port_radius_m: np.ndarray
    discharge_coefficient: np.ndarray
    dead_band_m: np.ndarray
    relief_pressure_pa: np.ndarray
    relief_gradient_m3_s_pa: np.ndarray
    transition_pressure_pa: np.ndarray

    @property
    def size(self) -> int:
        """Number of cylinders in the bank."""
        return self.bore_m.shape[0]

    @classmethod
    def from_specs(
        cls, cylinders: Sequence[CylinderSpec], valves: Sequence[ValveSpec], fluid: FluidSpec
    ) -> "CylinderBank":
        """Collect cylinder and valve records into column arrays.

        Parameters
        ----------
        cylinders : sequence of CylinderSpec
            One record per cylinder.
        valves : sequence of ValveSpec
            One valve per cylinder (same length).
        fluid : FluidSpec
            Oil properties (for the leakage and friction coefficients, Eq 4.21, 4.23).

        Returns
        -------
        CylinderBank
        """
        if len(cylinders) != len(valves):
            raise ValueError("need one valve per cylinder")

        def column(values):
            return np.asarray(values, dtype=float).reshape(-1, 1)

        mu = fluid.dynamic_viscosity_pa_s
        return cls(
            bore_m=column([c.bore_m for c in cylinders]),
            rod_m=column([c.rod_m for c in cylinders]),
            stroke_m=column([c.stroke_m for c in cylinders]),
            mass_kg=column([c.piston_rod_mass_kg for c in cylinders]),
            piston_area_m2=column([hy.piston_area_m2(c.bore_m) for c in cylinders]),
            annulus_area_m2=column([hy.annulus_area_m2(c.bore_m, c.rod_m) for c in cylinders]),
            head_dead_volume_m3=column([c.head_dead_volume_m3 for c in cylinders]),
            rod_dead_volume_m3=column([c.rod_dead_volume_m3 for c in cylinders]),
            leakage_conductance_m3_s_pa=column(
                [hy.internal_leakage_conductance_m3_s_pa(c.bore_m, c.radial_clearance_m, c.piston_length_m, mu)
                 for c in cylinders]),
            friction_coefficient_n_s_m=column(
                [hy.viscous_friction_coefficient_n_s_m(c.bore_m, c.piston_length_m, c.radial_clearance_m, mu)
                 for c in cylinders]),
            end_stop_stiffness_n_m=column([c.end_stop_stiffness_n_m for c in cylinders]),
            end_stop_damping_n_s_m=column([c.end_stop_damping_n_s_m for c in cylinders]),
            port_radius_m=column([v.port_radius_m for v in valves]),
            discharge_coefficient=column([v.discharge_coefficient for v in valves]),
            dead_band_m=column([v.dead_band_m for v in valves]),
            relief_pressure_pa=column([v.relief_pressure_pa for v in valves]),
            relief_gradient_m3_s_pa=column([v.relief_gradient_m3_s_pa for v in valves]),
            transition_pressure_pa=column([v.transition_pressure_pa for v in valves]),
        )


class ChamberFlows(NamedTuple):
    """Flows of a cylinder bank [m^3/s], each of shape (n, m)."""

    head_valve_flow_m3_s: np.ndarray
    """Q_A, valve flow into the head chamber (Eq 4.8)."""
    rod_valve_flow_m3_s: np.ndarray
    """Q_B, valve flow out of the rod chamber (Eq 4.9)."""
    supply_flow_m3_s: np.ndarray
    """Flow drawn from the supply node through the P->A and P->B edges."""
    leakage_flow_m3_s: np.ndarray
    """Internal leakage head -> rod (Eq 4.20)."""
    head_relief_flow_m3_s: np.ndarray
    """Head-chamber port relief flow to tank."""
    rod_relief_flow_m3_s: np.ndarray
    """Rod-chamber port relief flow to tank."""


def bank_spool_displacements_m(bank: CylinderBank, opening_fractions) -> np.ndarray:
    """Spool displacements for valve commands (Eq 4.11 full opening at y_d + 2 r).

    Parameters
    ----------
    bank : CylinderBank
        Cylinder bank.
    opening_fractions : ndarray, shape (n, m)
        Valve commands in [-1, 1] [-].

    Returns
    -------
    ndarray, shape (n, m)
        Spool displacements y_v [m].
    """
    return hy.spool_displacement_from_fraction_m(opening_fractions, bank.port_radius_m, bank.dead_band_m)


def bank_chamber_flows(bank: CylinderBank, fluid: FluidSpec, head_pressure_pa, rod_pressure_pa,
                       supply_pressure_pa, spool_displacement_m) -> ChamberFlows:
    """Valve, leakage and relief flows of every cylinder.

    Implements Eq 4.2-4.9 (4-way valve, both directions), Eq 4.20 (leakage)
    and the port relief valves.

    Parameters
    ----------
    bank : CylinderBank
        Cylinder bank.
    fluid : FluidSpec
        Oil properties.
    head_pressure_pa, rod_pressure_pa : ndarray, shape (n, m)
        Chamber pressures p_A, p_B [Pa].
    supply_pressure_pa : float or ndarray, broadcastable to (n, m)
        Supply node pressure p_s [Pa].
    spool_displacement_m : ndarray, shape (n, m)
        Spool displacements y_v [m].

    Returns
    -------
    ChamberFlows
    """
    q_pa, q_bt, q_pb, q_at = hy.four_way_valve_port_flows_m3_s(
        spool_displacement_m, supply_pressure_pa, head_pressure_pa, rod_pressure_pa, fluid.tank_pressure_pa,
        bank.port_radius_m, bank.discharge_coefficient, fluid.density_kg_m3, bank.dead_band_m,
        bank.transition_pressure_pa)
    leakage = bank.leakage_conductance_m3_s_pa * (head_pressure_pa - rod_pressure_pa)

    def relief(pressure):
        return hy.relief_valve_flow_m3_s(pressure, bank.relief_pressure_pa, bank.relief_gradient_m3_s_pa,
                                         fluid.tank_pressure_pa)

    return ChamberFlows(q_pa - q_at, q_bt - q_pb, q_pa + q_pb, leakage, relief(head_pressure_pa),
                        relief(rod_pressure_pa))


def bank_chamber_volumes_m3(bank: CylinderBank, position_m):
    """Head and rod chamber volumes with dead volumes (Eq 4.18-4.19).

    Parameters
    ----------
    bank : CylinderBank
        Cylinder bank.
    position_m : ndarray, shape (n, m)
        Piston positions [m].

    Returns
    -------
    tuple of ndarray
        (V_A, V_B) [m^3].
    """
    head = bank.head_dead_volume_m3 + bank.piston_area_m2 * position_m
    rod = bank.rod_dead_volume_m3 + bank.annulus_area_m2 * (bank.stroke_m - position_m)
    return head, rod


def bank_pressure_rates(bank: CylinderBank, fluid: FluidSpec, position_m, velocity_m_s, head_pressure_pa,
                        rod_pressure_pa, flows: ChamberFlows):
    """Chamber pressure rates with the cavitation clamp.

    Implements Eq 4.15-4.19 with dead volumes: dp_A/dt = beta/V_A (Q_A - Q_il -
    Q_relA - A_p xdot), dp_B/dt = beta/V_B (-Q_B + Q_il - Q_relB + (A_p - A_r)
    xdot), each limited at the vapour pressure.

    Parameters
    ----------
    bank : CylinderBank
        Cylinder bank.
    fluid : FluidSpec
        Oil properties.
    position_m, velocity_m_s : ndarray, shape (n, m)
        Piston positions [m] and velocities [m/s].
    head_pressure_pa, rod_pressure_pa : ndarray, shape (n, m)
        Chamber pressures [Pa].
    flows : ChamberFlows
        From :func:`bank_chamber_flows`.

    Returns
    -------
    tuple of ndarray
        (dp_A/dt, dp_B/dt) [Pa/s].
    """
    head_volume, rod_volume = bank_chamber_volumes_m3(bank, position_m)
    head_net = flows.head_valve_flow_m3_s - flows.leakage_flow_m3_s - flows.head_relief_flow_m3_s
    rod_net = -flows.rod_valve_flow_m3_s + flows.leakage_flow_m3_s - flows.rod_relief_flow_m3_s
    head_rate = hy.chamber_pressure_rate_pa_s(head_volume, bank.piston_area_m2 * velocity_m_s, head_net,
                                              fluid.bulk_modulus_pa)
    rod_rate = hy.chamber_pressure_rate_pa_s(rod_volume, -bank.annulus_area_m2 * velocity_m_s, rod_net,
                                             fluid.bulk_modulus_pa)

    def clamp(pressure, rate):
        return hy.cavitation_limited_pressure_rate_pa_s(pressure, rate, fluid.vapour_pressure_pa,
                                                        fluid.cavitation_band_pa)

    return clamp(head_pressure_pa, head_rate), clamp(rod_pressure_pa, rod_rate)


def bank_piston_forces_n(bank: CylinderBank, position_m, velocity_m_s, head_pressure_pa, rod_pressure_pa):
    """Net cylinder force on the piston rod, excluding the external load.

    p_A A_p - p_B (A_p - A_r) - R_N xdot + end-stop force: the bracket of
    Eq 4.25 without F_L, with viscous friction Eq 4.22-4.23 and end stops.

    Parameters
    ----------
    bank : CylinderBank
        Cylinder bank.
    position_m, velocity_m_s : ndarray, shape (n, m)
        Piston positions [m] and velocities [m/s].
    head_pressure_pa, rod_pressure_pa : ndarray, shape (n, m)
        Chamber pressures [Pa].

    Returns
    -------
    ndarray, shape (n, m)
        Force [N], positive in the extension direction.
    """
    pressure_force = head_pressure_pa * bank.piston_area_m2 - rod_pressure_pa * bank.annulus_area_m2
    friction = bank.friction_coefficient_n_s_m * velocity_m_s
    stops = hy.end_stop_force_n(position_m, velocity_m_s, bank.stroke_m, bank.end_stop_stiffness_n_m,
                                bank.end_stop_damping_n_s_m)
    return pressure_force - friction + stops


def supply_node_pressure_rate_pa_s(supply: CompensatedPumpSupply, fluid: FluidSpec, supply_pressure_pa,
                                   total_valve_flow_m3_s):
    """Pressure rate of the compliant supply node fed by a compensated pump.

    dp_s/dt = beta / V_hose (Q_pump - sum Q_valves - Q_relief) (Eq 4.15
    applied to the supply hose), with the cavitation clamp.

    Parameters
    ----------
    supply : CompensatedPumpSupply
        Pump and supply-node parameters.
    fluid : FluidSpec
        Oil properties.
    supply_pressure_pa : float or ndarray
        Supply pressure p_s [Pa].
    total_valve_flow_m3_s : float or ndarray
        Flow drawn by all valves [m^3/s].

    Returns
    -------
    ndarray
        dp_s/dt [Pa/s].
    """
    pump = hy.pressure_compensated_pump_flow_m3_s(supply_pressure_pa, supply.set_pressure_pa,
                                                  supply.max_flow_m3_s, supply.compensator_band_pa)
    relief = hy.relief_valve_flow_m3_s(supply_pressure_pa, supply.relief_pressure_pa,
                                       supply.relief_gradient_m3_s_pa, fluid.tank_pressure_pa)
    rate = fluid.bulk_modulus_pa / supply.hose_volume_m3 * (pump - total_valve_flow_m3_s - relief)
    return hy.cavitation_limited_pressure_rate_pa_s(supply_pressure_pa, rate, fluid.vapour_pressure_pa,
                                                    fluid.cavitation_band_pa)


# ----------------------------------------------------------------------------
# Circuit of n cylinders on one supply
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class CircuitResult:
    """Time histories of n cylinders on one supply.

    Per-cylinder arrays have shape (n, len(time_s)); pump and supply arrays
    have shape (len(time_s),).

    Attributes
    ----------
    time_s : ndarray
        Output times [s].
    position_m, velocity_m_s : ndarray
        Piston positions [m] and velocities [m/s].
    head_pressure_pa, rod_pressure_pa : ndarray
        Chamber pressures p_A, p_B [Pa].
    supply_pressure_pa : ndarray
        Supply node pressure [Pa].
    head_flow_m3_s, rod_flow_m3_s : ndarray
        Valve flows Q_A (into the head side) and Q_B (out of the rod side) [m^3/s].
    valve_supply_flow_m3_s : ndarray
        Flow each valve draws from the supply node [m^3/s].
    pump_flow_m3_s : ndarray
        Pump delivery [m^3/s] (for a constant-pressure source, the total drawn).
    n_rhs_evaluations : int
        Right-hand-side evaluations used by the solver.
    """

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    head_pressure_pa: np.ndarray
    rod_pressure_pa: np.ndarray
    supply_pressure_pa: np.ndarray
    head_flow_m3_s: np.ndarray
    rod_flow_m3_s: np.ndarray
    valve_supply_flow_m3_s: np.ndarray
    pump_flow_m3_s: np.ndarray
    n_rhs_evaluations: int


def _as_command(command: ValveCommand) -> Callable[[float], float]:
    if callable(command):
        return command
    value = float(command)
    return lambda _t: value


def _jacobian_sparsity(n_cylinders: int, has_supply_state: bool):
    size = 4 * n_cylinders + int(has_supply_state)
    pattern = lil_matrix((size, size), dtype=int)
    for i in range(n_cylinders):
        x, v, pa, pb = 4 * i, 4 * i + 1, 4 * i + 2, 4 * i + 3
        pattern[x, v] = 1
        for row in (v, pa, pb):
            for col in (x, v, pa, pb):
                pattern[row, col] = 1
        if has_supply_state:
            s = size - 1
            pattern[pa, s] = pattern[pb, s] = 1
            pattern[s, pa] = pattern[s, pb] = 1
    if has_supply_state:
        pattern[size - 1, size - 1] = 1
    return pattern.tocsr()


def _default_atol(n_cylinders: int, has_supply_state: bool) -> np.ndarray:
    per_cylinder = np.tile([1.0e-9, 1.0e-7, 1.0, 1.0], n_cylinders)
    return np.concatenate([per_cylinder, [1.0]]) if has_supply_state else per_cylinder


def simulate_circuit(
    cylinders: Sequence[CylinderSpec],
    valve_commands: Sequence[ValveCommand],
    load_forces_n: Sequence[float],
    t_end_s: float,
    *,
    valves: ValveSpec | Sequence[ValveSpec] = ValveSpec(),
    fluid: FluidSpec = FluidSpec(),
    supply: Supply = ConstantPressureSupply(),
    initial_states: Sequence[CylinderState] | None = None,
    t_eval_s=None,
    method: str = "Radau",
    rtol: float = 1.0e-6,
    atol=None,
    max_step_s: float = np.inf,
) -> CircuitResult:
    """Simulate n valve-controlled cylinders on one supply (Sections 4.1-4.3).

    States per cylinder are x, xdot, p_A, p_B (Eq 4.28); with a
    :class:`CompensatedPumpSupply` the supply pressure is one more state.
    Each piston obeys M_p xddot = p_A A_p - p_B (A_p - A_r) - R_N xdot +
    F_stop - F_L (Eq 4.24-4.25 with end stops), and the chambers Eq 4.26-4.27
    generalised by :func:`bank_pressure_rates`.

    Parameters
    ----------
    cylinders : sequence of CylinderSpec
        The cylinders.
    valve_commands : sequence of float or callable
        Opening fraction in [-1, 1] for each valve (positive = extend), as a
        constant or a function of time [s].
    load_forces_n : sequence of float
        Constant external loads F_L opposing extension [N].
    t_end_s : float
        End time [s] (the run starts at 0).
    valves : ValveSpec or sequence of ValveSpec, optional
        One valve for all cylinders, or one per cylinder.
    fluid : FluidSpec, optional
        Oil properties.
    supply : ConstantPressureSupply or CompensatedPumpSupply, optional
        Supply model.
    initial_states : sequence of CylinderState, optional
        Initial states (default: retracted, at rest, chambers at tank pressure).
    t_eval_s : array_like, optional
        Output times [s] (default: the solver's steps).
    method : str, optional
        solve_ivp method; a stiff one ('Radau', 'BDF', 'LSODA').
    rtol : float, optional
        Relative tolerance (default 1e-6).
    atol : float or array_like, optional
        Absolute tolerances (default 1e-9 m, 1e-7 m/s, 1 Pa for every pressure).
    max_step_s : float, optional
        Largest solver step [s] (use it to resolve abrupt valve commands).

    Returns
    -------
    CircuitResult
    """
    n = len(cylinders)
    valve_list = [valves] * n if isinstance(valves, ValveSpec) else list(valves)
    bank = CylinderBank.from_specs(cylinders, valve_list, fluid)
    commands = [_as_command(c) for c in valve_commands]
    loads = np.asarray(load_forces_n, dtype=float).reshape(-1, 1)
    if len(commands) != n or loads.shape[0] != n:
        raise ValueError("need one valve command and one load force per cylinder")
    states = list(initial_states) if initial_states is not None else [CylinderState()] * n
    pump = isinstance(supply, CompensatedPumpSupply)

    def spools(t_values):
        fractions = np.array([[c(t) for t in t_values] for c in commands], dtype=float)
        return bank_spool_displacements_m(bank, fractions)

    def unpack(y):
        cyl = y[: 4 * n].reshape(n, 4, -1)
        supply_p = y[4 * n] if pump else np.full(y.shape[1:], supply.pressure_pa)
        return cyl[:, 0], cyl[:, 1], cyl[:, 2], cyl[:, 3], supply_p

    def rhs(t, y):
        x, v, pa, pb, ps = unpack(y.reshape(-1, 1))
        flows = bank_chamber_flows(bank, fluid, pa, pb, ps, spools([t]))
        dpa, dpb = bank_pressure_rates(bank, fluid, x, v, pa, pb, flows)
        acc = (bank_piston_forces_n(bank, x, v, pa, pb) - loads) / bank.mass_kg
        dy = np.stack([v, acc, dpa, dpb], axis=1).ravel()
        if pump:
            total = flows.supply_flow_m3_s.sum(axis=0)
            dy = np.concatenate([dy, supply_node_pressure_rate_pa_s(supply, fluid, ps, total)])
        return dy

    y0 = [[s.position_m, s.velocity_m_s, s.head_pressure_pa, s.rod_pressure_pa] for s in states]
    y0 = np.asarray(y0, dtype=float).ravel()
    if pump:
        start = supply.set_pressure_pa if supply.initial_pressure_pa is None else supply.initial_pressure_pa
        y0 = np.append(y0, start)
    options = {"jac_sparsity": _jacobian_sparsity(n, pump)} if method in ("Radau", "BDF") else {}
    solution = solve_ivp(
        rhs, (0.0, t_end_s), y0, method=method, t_eval=t_eval_s, rtol=rtol,
        atol=_default_atol(n, pump) if atol is None else atol, max_step=max_step_s, **options)
    if not solution.success:
        raise RuntimeError(f"solve_ivp failed: {solution.message}")

    x, v, pa, pb, ps = unpack(solution.y)
    flows = bank_chamber_flows(bank, fluid, pa, pb, ps, spools(solution.t))
    drawn = flows.supply_flow_m3_s
    if pump:
        pump_flow = hy.pressure_compensated_pump_flow_m3_s(ps, supply.set_pressure_pa, supply.max_flow_m3_s,
                                                           supply.compensator_band_pa)
    else:
        pump_flow = drawn.sum(axis=0)
    return CircuitResult(solution.t, x, v, pa, pb, np.asarray(ps, dtype=float), flows.head_valve_flow_m3_s,
                         flows.rod_valve_flow_m3_s, drawn, pump_flow, solution.nfev)


# ----------------------------------------------------------------------------
# Single cylinder and two cylinders on one pump
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class SingleCylinderResult:
    """Time histories of one valve-controlled cylinder (all shape (len(time_s),)).

    Attributes
    ----------
    time_s : ndarray
        Output times [s].
    position_m, velocity_m_s : ndarray
        Piston position [m] and velocity [m/s].
    head_pressure_pa, rod_pressure_pa : ndarray
        Chamber pressures p_A, p_B [Pa].
    supply_pressure_pa : ndarray
        Supply pressure [Pa].
    head_flow_m3_s, rod_flow_m3_s : ndarray
        Q_A into the head side, Q_B out of the rod side [m^3/s].
    pump_flow_m3_s : ndarray
        Flow delivered by the supply [m^3/s].
    n_rhs_evaluations : int
        Right-hand-side evaluations used by the solver.
    """

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    head_pressure_pa: np.ndarray
    rod_pressure_pa: np.ndarray
    supply_pressure_pa: np.ndarray
    head_flow_m3_s: np.ndarray
    rod_flow_m3_s: np.ndarray
    pump_flow_m3_s: np.ndarray
    n_rhs_evaluations: int


def simulate_single_cylinder(
    *,
    valve_command: ValveCommand,
    t_end_s: float,
    bore_m: float = 63.5e-3,
    rod_m: float = 28.5e-3,
    stroke_m: float = 0.270,
    piston_length_m: float = 0.050,
    piston_rod_mass_kg: float = 2.7,
    radial_clearance_m: float = 10.0e-6,
    head_dead_volume_m3: float = 40.0e-6,
    rod_dead_volume_m3: float = 40.0e-6,
    supply_pressure_pa: float = 14.5e6,
    port_radius_m: float = 9.525e-3 / 2.0,
    discharge_coefficient: float = 0.61,
    dead_band_m: float = 0.0,
    density_kg_m3: float = 850.0,
    bulk_modulus_pa: float = 1.6e9,
    dynamic_viscosity_pa_s: float = 7.9e-4,
    vapour_pressure_pa: float = hy.DEFAULT_VAPOUR_PRESSURE_PA,
    relief_pressure_pa: float = 35.0e6,
    relief_gradient_m3_s_pa: float = hy.DEFAULT_RELIEF_GRADIENT_M3_S_PA,
    transition_pressure_pa: float = hy.DEFAULT_TRANSITION_PRESSURE_PA,
    load_force_n: float = 0.0,
    pump_max_flow_m3_s: float | None = None,
    compensator_band_pa: float = 0.5e6,
    hose_volume_m3: float = 0.5e-3,
    pump_relief_pressure_pa: float = 17.0e6,
    initial_position_m: float = 0.0,
    initial_velocity_m_s: float = 0.0,
    initial_head_pressure_pa: float = 0.0,
    initial_rod_pressure_pa: float = 0.0,
    t_eval_s=None,
    method: str = "Radau",
    rtol: float = 1.0e-6,
    atol=None,
    max_step_s: float = np.inf,
) -> SingleCylinderResult:
    """Simulate one valve-controlled cylinder (Sections 4.1-4.2, Eq 4.24-4.28).

    Defaults are the thesis's arm cylinder (Tables 4.1, 4.2) with the assumed
    2.7 kg moving mass, 10 um clearance and 40 cm^3 dead volumes.  With
    ``pump_max_flow_m3_s=None`` the supply is an ideal source at
    ``supply_pressure_pa`` (Section 4.1.1); otherwise a pressure-compensated
    pump set to ``supply_pressure_pa`` with that flow limit feeds a supply
    node of volume ``hose_volume_m3`` (Section 8.2), protected by a main relief
    at ``pump_relief_pressure_pa``.  ``relief_pressure_pa`` is the chamber
    (port) relief setting.  Tolerances: ``rtol`` (1e-6) and per-state ``atol``
    (1e-9 m, 1e-7 m/s, 1 Pa).

    Parameters
    ----------
    valve_command : float or callable
        Opening fraction in [-1, 1] (positive = extend), constant or f(t [s]).
    t_end_s : float
        End time [s].
    bore_m, rod_m, stroke_m, piston_length_m : float
        Cylinder geometry [m].
    piston_rod_mass_kg : float
        Moving mass [kg].
    radial_clearance_m : float
        Piston clearance [m].
    head_dead_volume_m3, rod_dead_volume_m3 : float
        Dead volumes [m^3].
    supply_pressure_pa : float
        Supply pressure or compensator setting [Pa].
    port_radius_m, discharge_coefficient, dead_band_m : float
        Valve port radius [m], C_d [-], dead band [m].
    density_kg_m3, bulk_modulus_pa, dynamic_viscosity_pa_s, vapour_pressure_pa : float
        Oil properties [kg/m^3], [Pa], [Pa s], [Pa].
    relief_pressure_pa, relief_gradient_m3_s_pa : float
        Port relief setting [Pa] and gradient [m^3/(s Pa)].
    transition_pressure_pa : float
        Orifice regularisation pressure [Pa].
    load_force_n : float
        Constant load F_L opposing extension [N].
    pump_max_flow_m3_s : float or None
        Pump flow limit [m^3/s]; None for the ideal constant-pressure source.
    compensator_band_pa, hose_volume_m3, pump_relief_pressure_pa : float
        Pump compensator band [Pa], supply node volume [m^3], main relief [Pa].
    initial_position_m, initial_velocity_m_s, initial_head_pressure_pa, initial_rod_pressure_pa : float
        Initial state [m], [m/s], [Pa], [Pa].
    t_eval_s, method, rtol, atol, max_step_s
        Passed to :func:`simulate_circuit`.

    Returns
    -------
    SingleCylinderResult
    """
    cylinder = CylinderSpec(bore_m, rod_m, stroke_m, piston_length_m, piston_rod_mass_kg, radial_clearance_m,
                            head_dead_volume_m3, rod_dead_volume_m3)
    valve = ValveSpec(port_radius_m, discharge_coefficient, dead_band_m, relief_pressure_pa,
                      relief_gradient_m3_s_pa, transition_pressure_pa)
    fluid = FluidSpec(density_kg_m3, bulk_modulus_pa, dynamic_viscosity_pa_s, vapour_pressure_pa)
    if pump_max_flow_m3_s is None:
        supply: Supply = ConstantPressureSupply(supply_pressure_pa)
    else:
        supply = CompensatedPumpSupply(supply_pressure_pa, pump_max_flow_m3_s, compensator_band_pa, hose_volume_m3,
                                       pump_relief_pressure_pa)
    state = CylinderState(initial_position_m, initial_velocity_m_s, initial_head_pressure_pa,
                          initial_rod_pressure_pa)
    result = simulate_circuit([cylinder], [valve_command], [load_force_n], t_end_s, valves=valve, fluid=fluid,
                              supply=supply, initial_states=[state], t_eval_s=t_eval_s, method=method, rtol=rtol,
                              atol=atol, max_step_s=max_step_s)
    return SingleCylinderResult(result.time_s, result.position_m[0], result.velocity_m_s[0],
                                result.head_pressure_pa[0], result.rod_pressure_pa[0], result.supply_pressure_pa,
                                result.head_flow_m3_s[0], result.rod_flow_m3_s[0], result.pump_flow_m3_s,
                                result.n_rhs_evaluations)


def simulate_two_cylinders(
    *,
    valve_command_1: ValveCommand,
    valve_command_2: ValveCommand,
    t_end_s: float,
    cylinder_1: CylinderSpec = BOOM_CYLINDER,
    cylinder_2: CylinderSpec = ARM_CYLINDER,
    load_force_1_n: float = 0.0,
    load_force_2_n: float = 0.0,
    valve: ValveSpec = ValveSpec(),
    fluid: FluidSpec = FluidSpec(),
    supply: Supply = ConstantPressureSupply(),
    initial_state_1: CylinderState = CylinderState(),
    initial_state_2: CylinderState = CylinderState(),
    t_eval_s=None,
    method: str = "Radau",
    rtol: float = 1.0e-6,
    atol=None,
    max_step_s: float = np.inf,
) -> CircuitResult:
    """Simulate two cylinders on one pump (Section 4.3, Figures 4.17-4.18).

    Both valves draw from one supply node: the thesis's constant-pressure
    source (which decouples the cylinders completely) or a compensated pump
    with a flow limit (which makes them compete for flow).  Defaults: cylinder
    1 the boom, cylinder 2 the arm (Table 4.1), identical valves.

    Parameters
    ----------
    valve_command_1, valve_command_2 : float or callable
        Opening fractions in [-1, 1], constant or f(t [s]).
    t_end_s : float
        End time [s].
    cylinder_1, cylinder_2 : CylinderSpec, optional
        The cylinders.
    load_force_1_n, load_force_2_n : float, optional
        Constant loads opposing extension [N].
    valve : ValveSpec, optional
        Valve used for both cylinders.
    fluid : FluidSpec, optional
        Oil properties.
    supply : ConstantPressureSupply or CompensatedPumpSupply, optional
        Shared supply.
    initial_state_1, initial_state_2 : CylinderState, optional
        Initial states.
    t_eval_s, method, rtol, atol, max_step_s
        Passed to :func:`simulate_circuit`.

    Returns
    -------
    CircuitResult
        Index 0 is cylinder 1, index 1 cylinder 2.
    """
    return simulate_circuit([cylinder_1, cylinder_2], [valve_command_1, valve_command_2],
                            [load_force_1_n, load_force_2_n], t_end_s, valves=valve, fluid=fluid, supply=supply,
                            initial_states=[initial_state_1, initial_state_2], t_eval_s=t_eval_s, method=method,
                            rtol=rtol, atol=atol, max_step_s=max_step_s)


# ============================================================================
# Coupled excavator: three valve-controlled cylinders on the boom-arm-bucket
# chain (thesis Chapters 5.3 and 7, section 8.2)
# ============================================================================
JOINT_NAMES = ("boom", "arm", "bucket")
FORMULATIONS = ("mass-matrix", "pads")

#: Frequency of the pad elements of the "pads" formulation [Hz] (thesis section 5.3).
PAD_FREQUENCY_HZ = 200.0
#: Damping ratio of each pad element [-] (not given by the thesis; chosen so a pad mode
#: dies out within about two periods without adding a slow mode).
PAD_DAMPING_RATIO = 0.5


def _pin_pair_constants(fixed, moving, pivot):
    """(a, b, c0) of L^2 = c0 + 2 (a cos(theta) + b sin(theta)) for a cylinder across one joint."""
    wx, wy = pivot[0] - fixed[0], pivot[1] - fixed[1]
    sx, sy = moving
    return wx * sx + wy * sy, wy * sx - wx * sy, wx * wx + wy * wy + sx * sx + sy * sy


class ExcavatorModel:
    """Fast single-state (scalar math) kinematics and rigid-body dynamics of a design.

    Everything here is a plain-float re-statement of :mod:`excavator_sizing.kinematics` and
    :mod:`excavator_sizing.dynamics` for one state at a time (the ODE right-hand side), tested
    against them: :meth:`mass_bias` gives M(q) and h(q, qd) of M qdd + h = tau (Eqs 6.16-6.18)
    as sums over the links carried by each joint,

        M_kl = sum_(i >= max(k, l)) [J_i + m_i (G_i - O_k).(G_i - O_l)],
        h_k  = sum_(i >= k) (G_i - O_k) x m_i (a_Gi(qdd = 0) + g y) - (N - O_k) x F_tip,

    and :meth:`cylinder` gives each cylinder's pin-to-pin length L_j(q_j), its Jacobian
    r_j = dL_j/dq_j (r19-r21, Eqs 5.8, 5.14, 5.23) and dr_j/dq_j, all analytic (the bucket's through
    the exact four-bar velocity and acceleration analysis).

    Parameters
    ----------
    design : Design
        The machine.
    """

    def __init__(self, design):
        lengths, com_distal, com_angle, masses, inertias = dynamics.link_parameters(design)
        self.design = design
        self.lengths = tuple(float(v) for v in lengths)
        self.com_x = tuple(float(v) for v in lengths - com_distal * np.cos(com_angle))
        self.com_y = tuple(float(v) for v in com_distal * np.sin(com_angle))
        self.masses = tuple(float(v) for v in masses)
        self.inertias = tuple(float(v) for v in inertias)
        self.gravity = float(design.gravity_m_s2)
        cylinders = tuple(design.cylinders)
        self.closed_m = tuple(c.closed_length_m for c in cylinders)
        self.stroke_m = tuple(c.stroke_m for c in cylinders)
        self.piston_mass_kg = tuple(c.piston_rod_mass_kg for c in cylinders)
        self._kind = []
        self._pins = []  # per cylinder: (proximal body, fixed pin, distal body, moving pin) in body frames
        for j, name in enumerate(JOINT_NAMES):
            cyl = cylinders[j]
            prox = kinematics.PROXIMAL[name]
            if "linkage" in (cyl.barrel_pin.body, cyl.rod_pin.body):
                arm_pin = cyl.barrel_pin if cyl.barrel_pin.body == "arm" else cyl.rod_pin
                lk = design.linkage
                self._fourbar = (float(design.links.arm.length_m), lk.arm_pin_m, lk.bucket_pin_m, lk.side_link_m,
                                 lk.coupler_m, kinematics.fourbar_branch(design), (arm_pin.x_m, arm_pin.y_m))
                self._kind.append(("fourbar", None))
                self._pins.append(None)
                continue
            fixed, moving = (cyl.barrel_pin, cyl.rod_pin) if cyl.barrel_pin.body == prox else (cyl.rod_pin,
                                                                                                 cyl.barrel_pin)
            pivot = kinematics.pivot_in_proximal(design, name)
            self._kind.append(("pair", _pin_pair_constants((fixed.x_m, fixed.y_m), (moving.x_m, moving.y_m), pivot)))
            self._pins.append((fixed.body, (fixed.x_m, fixed.y_m), moving.body, (moving.x_m, moving.y_m)))
        force = float(soil_model.soil_factors(design)["force_N"])
        sigma, theta_b = design.soil.soil_tool_friction_rad, design.soil.edge_angle_rad
        tangential, normal = force * math.sin(sigma), force * math.cos(sigma)
        # Eq 3.41: the soil reaction in the bucket frame; rotated by phi4 into the base frame (3.43-3.44)
        self.tip_force_bucket_frame_n = (-tangential * math.cos(theta_b) + normal * math.sin(theta_b),
                                         -tangential * math.sin(theta_b) - normal * math.cos(theta_b))

    # ------------------------------------------------------------------ kinematics
    #: tip speed [m/s] into the soil over which the soil reaction builds up from 0 to its full value
    SOIL_ENGAGEMENT_SPEED_M_S = 5.0e-3

    def tip_force(self, phi4, tip_vx, tip_vy):
        """Soil force on the bucket tip in the base frame [N] (Eqs 3.41-3.44), made resistive.

        The thesis's reaction has a fixed direction in the bucket frame. In a forward simulation it
        must never drive the machine: it acts only while the tip moves against it, building up
        smoothly (smoothstep) over :attr:`SOIL_ENGAGEMENT_SPEED_M_S` of tip speed into the soil,
        like a rigid-plastic soil; at rest or moving away it is zero. So its power F . v is never
        positive.
        """
        fx4, fy4 = self.tip_force_bucket_frame_n
        c, s = math.cos(phi4), math.sin(phi4)
        fx, fy = c * fx4 - s * fy4, s * fx4 + c * fy4
        magnitude = math.hypot(fx, fy)
        if magnitude == 0.0:
            return 0.0, 0.0
        into = -(fx * tip_vx + fy * tip_vy) / (magnitude * self.SOIL_ENGAGEMENT_SPEED_M_S)
        gate = 0.0 if into <= 0.0 else 1.0 if into >= 1.0 else into * into * (3.0 - 2.0 * into)
        return gate * fx, gate * fy

    def tip_velocity(self, q0, q1, q2, w0, w1, w2):
        """Bucket tip velocity [m/s] in the base frame (Eqs 3.46-3.47: r13-r18 times the joint rates)."""
        p2, p3 = q0 + q1, q0 + q1 + q2
        o1, o2, o3 = w0, w0 + w1, w0 + w1 + w2
        l0, l1, l2 = self.lengths
        vx = -(l0 * o1 * math.sin(q0) + l1 * o2 * math.sin(p2) + l2 * o3 * math.sin(p3))
        vy = l0 * o1 * math.cos(q0) + l1 * o2 * math.cos(p2) + l2 * o3 * math.cos(p3)
        return vx, vy

    def cylinder(self, j, theta):
        """(L_j [m], r_j = dL_j/dtheta [m/rad], dr_j/dtheta [m/rad^2]) of cylinder j at joint angle theta."""
        kind, const = self._kind[j]
        if kind == "pair":
            a, b, c0 = const
            c, s = math.cos(theta), math.sin(theta)
            acbs = a * c + b * s
            length = math.sqrt(c0 + 2.0 * acbs)
            r = (b * c - a * s) / length
            return length, r, (-acbs - r * r) / length
        return self._fourbar_cylinder(theta)

    def _fourbar_cylinder(self, theta):
        arm_length, (lx, ly), (gx, gy), side_link, coupler, side, (jx, jy) = self._fourbar
        c, s = math.cos(theta), math.sin(theta)
        rgx, rgy = c * gx - s * gy, s * gx + c * gy          # D -> G, arm frame
        gpx, gpy = arm_length + rgx, rgy                     # G
        ex, ey = gpx - lx, gpy - ly                          # L -> G
        dist = math.hypot(ex, ey)
        along = (side_link * side_link - coupler * coupler + dist * dist) / (2.0 * dist)
        half = math.sqrt(max(side_link * side_link - along * along, 0.0))
        ux, uy = ex / dist, ey / dist
        kx = lx + along * ux - side * half * uy               # K (Eqs 5.15-5.19, solved exactly)
        ky = ly + along * uy + side * half * ux
        klx, kly = kx - lx, ky - ly
        kgx, kgy = kx - gpx, ky - gpy
        num = rgx * kgy - rgy * kgx
        den = klx * kgy - kly * kgx
        omega = num / den                                    # angular rate of L-K per unit theta
        dkx, dky = -omega * kly, omega * klx                 # dK/dtheta
        # d/dtheta of num and den: dG = perp(rg), d(K - G) = dK - perp(rg), d(K - L) = dK
        dkgx, dkgy = dkx + rgy, dky - rgx
        dnum = (-rgy) * kgy - rgx * kgx + (rgx * dkgy - rgy * dkgx)
        dden = (dkx * kgy - dky * kgx) + (klx * dkgy - kly * dkgx)
        domega = (dnum * den - num * dden) / (den * den)
        ddkx = -domega * kly - omega * omega * klx           # d2K/dtheta2
        ddky = domega * klx - omega * omega * kly
        cx, cy = kx - jx, ky - jy                            # J -> K: the bucket cylinder
        length = math.hypot(cx, cy)
        r = (cx * dkx + cy * dky) / length
        dr = (dkx * dkx + dky * dky + cx * ddkx + cy * ddky - r * r) / length
        return length, r, dr

    # ------------------------------------------------------------------ dynamics
    def mass_bias(self, q0, q1, q2, w0, w1, w2, tip=None):
        """Mass matrix and bias torques at one state.

        Parameters
        ----------
        q0, q1, q2 : float
            theta2, theta3, theta4 [rad].
        w0, w1, w2 : float
            Joint rates [rad/s].
        tip : (float, float) or None
            Soil force on the bucket tip, base frame [N].

        Returns
        -------
        tuple of 9 floats
            M00, M01, M02, M11, M12, M22 [kg m^2] and h0, h1, h2 [N m].
        """
        l0, l1, l2 = self.lengths
        gx0, gx1, gx2 = self.com_x
        gy0, gy1, gy2 = self.com_y
        m2, m3, m4 = self.masses
        j2, j3, j4 = self.inertias
        g = self.gravity
        p3 = q0 + q1
        p4 = p3 + q2
        c2, s2, c3, s3, c4, s4 = math.cos(q0), math.sin(q0), math.cos(p3), math.sin(p3), math.cos(p4), math.sin(p4)
        cx, cy = l0 * c2, l0 * s2                                        # C (O2)
        dcx, dcy = l1 * c3, l1 * s3                                      # C -> D
        ndx, ndy = l2 * c4, l2 * s4                                      # D -> N
        g2x, g2y = gx0 * c2 - gy0 * s2, gx0 * s2 + gy0 * c2              # A -> G2
        h3x, h3y = gx1 * c3 - gy1 * s3, gx1 * s3 + gy1 * c3              # C -> G3
        h4x, h4y = gx2 * c4 - gy2 * s4, gx2 * s4 + gy2 * c4              # D -> G4
        g3x, g3y = cx + h3x, cy + h3y                                    # A -> G3
        e4x, e4y = dcx + h4x, dcy + h4y                                  # C -> G4
        g4x, g4y = cx + e4x, cy + e4y                                    # A -> G4
        m00 = j2 + j3 + j4 + m2 * (g2x * g2x + g2y * g2y) + m3 * (g3x * g3x + g3y * g3y) + m4 * (g4x * g4x + g4y * g4y)
        m01 = j3 + j4 + m3 * (g3x * h3x + g3y * h3y) + m4 * (g4x * e4x + g4y * e4y)
        m02 = j4 + m4 * (g4x * h4x + g4y * h4y)
        m11 = j3 + j4 + m3 * (h3x * h3x + h3y * h3y) + m4 * (e4x * e4x + e4y * e4y)
        m12 = j4 + m4 * (e4x * h4x + e4y * h4y)
        m22 = j4 + m4 * (h4x * h4x + h4y * h4y)
        # centre-of-mass accelerations with qdd = 0 (centripetal only), plus gravity
        o2 = w0 * w0
        o3 = (w0 + w1) ** 2
        o4 = (w0 + w1 + w2) ** 2
        acx, acy = -o2 * cx, -o2 * cy
        adx, ady = acx - o3 * dcx, acy - o3 * dcy
        f2x, f2y = m2 * (-o2 * g2x), m2 * (-o2 * g2y + g)
        f3x, f3y = m3 * (acx - o3 * h3x), m3 * (acy - o3 * h3y + g)
        f4x, f4y = m4 * (adx - o4 * h4x), m4 * (ady - o4 * h4y + g)
        t4 = h4x * f4y - h4y * f4x
        t3 = h3x * f3y - h3y * f3x + e4x * f4y - e4y * f4x
        t2 = g2x * f2y - g2y * f2x + g3x * f3y - g3y * f3x + g4x * f4y - g4y * f4x
        if tip is not None:
            fx, fy = tip
            nx, ny = dcx + ndx, dcy + ndy                                  # C -> N
            t4 -= ndx * fy - ndy * fx
            t3 -= nx * fy - ny * fx
            t2 -= (cx + nx) * fy - (cy + ny) * fx
        return m00, m01, m02, m11, m12, m22, t2, t3, t4

    def potential_energy_j(self, q0, q1, q2):
        """Gravitational potential energy of the links [J] (datum y = 0 at the boom foot pin)."""
        l0, l1, _ = self.lengths
        p3, p4 = q0 + q1, q0 + q1 + q2
        y2 = self.com_x[0] * math.sin(q0) + self.com_y[0] * math.cos(q0)
        y3 = l0 * math.sin(q0) + self.com_x[1] * math.sin(p3) + self.com_y[1] * math.cos(p3)
        y4 = l0 * math.sin(q0) + l1 * math.sin(p3) + self.com_x[2] * math.sin(p4) + self.com_y[2] * math.cos(p4)
        m2, m3, m4 = self.masses
        return self.gravity * (m2 * y2 + m3 * y3 + m4 * y4)


def _solve_sym3(m00, m01, m02, m11, m12, m22, b0, b1, b2):
    """Solve the symmetric 3x3 system M x = b by cofactors; also return the inverse's six entries."""
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    c11 = m00 * m22 - m02 * m02
    c12 = m01 * m02 - m00 * m12
    c22 = m00 * m11 - m01 * m01
    inv_det = 1.0 / (m00 * c00 + m01 * c01 + m02 * c02)
    i00, i01, i02, i11, i12, i22 = (c * inv_det for c in (c00, c01, c02, c11, c12, c22))
    return ((i00 * b0 + i01 * b1 + i02 * b2, i01 * b0 + i11 * b1 + i12 * b2, i02 * b0 + i12 * b1 + i22 * b2),
            (i00, i01, i02, i11, i12, i22))


# ----------------------------------------------------------------------------
# Hydraulic side of the coupled model (the colleague's bank components)
# ----------------------------------------------------------------------------
def excavator_hydraulics(design, *, friction: bool = True, leakage: bool = True):
    """Cylinder bank and oil of a design: the three cylinders with their valves (Chapter 4).

    Valves: the design's port radius, C_d, dead band; port relief at the valve's maximum operating
    pressure (Table 4.2: 35 MPa).  Oil: the design's density, bulk modulus, dynamic viscosity and
    vapour pressure (the cavitation floor).

    Parameters
    ----------
    design : Design
        The machine.
    friction, leakage : bool, optional
        Keep the viscous piston friction (Eq 4.22-4.23) and the laminar internal leakage
        (Eq 4.20-4.21); False zeroes them (used by the energy-conservation check).

    Returns
    -------
    tuple
        (CylinderBank, FluidSpec).
    """
    cylinders = [CylinderSpec(bore_m=c.bore_m, rod_m=c.rod_m, stroke_m=c.stroke_m, piston_length_m=c.piston_length_m,
                              piston_rod_mass_kg=c.piston_rod_mass_kg, radial_clearance_m=c.radial_clearance_m,
                              head_dead_volume_m3=c.head_dead_volume_m3, rod_dead_volume_m3=c.rod_dead_volume_m3)
                 for c in design.cylinders]
    v = design.valves
    valve = ValveSpec(port_radius_m=v.port_radius_m, discharge_coefficient=v.discharge_coefficient,
                      dead_band_m=v.dead_band_m, relief_pressure_pa=v.max_pressure_pa)
    f = design.fluid
    fluid = FluidSpec(density_kg_m3=f.density_kg_m3, bulk_modulus_pa=f.bulk_modulus_pa,
                      dynamic_viscosity_pa_s=f.dynamic_viscosity_pa_s, vapour_pressure_pa=f.vapour_pressure_pa)
    bank = CylinderBank.from_specs(cylinders, [valve] * 3, fluid)
    if not friction:
        bank = dataclasses.replace(bank, friction_coefficient_n_s_m=np.zeros((3, 1)))
    if not leakage:
        bank = dataclasses.replace(bank, leakage_conductance_m3_s_pa=np.zeros((3, 1)))
    return bank, fluid


def excavator_supply(design, model: str = "constant", compensator_band_pa: float = 0.5e6,
                     hose_volume_m3: float = 0.5e-3) -> Supply:
    """Supply of a design: an ideal source at the pump's supply pressure (thesis 4.1.1), or a
    pressure-compensated pump set there with the pump's maximum flow and a main relief at the pump's
    maximum pressure (section 8.2).

    Parameters
    ----------
    design : Design
        The machine.
    model : str
        "constant" or "compensated".
    compensator_band_pa, hose_volume_m3 : float
        Compensator band [Pa] and supply node volume [m^3] of the compensated pump.

    Returns
    -------
    ConstantPressureSupply or CompensatedPumpSupply
    """
    if model == "constant":
        return ConstantPressureSupply(design.pump.supply_pressure_pa)
    if model == "compensated":
        return CompensatedPumpSupply(set_pressure_pa=design.pump.supply_pressure_pa,
                                     max_flow_m3_s=design.pump.max_flow_m3_s, compensator_band_pa=compensator_band_pa,
                                     hose_volume_m3=hose_volume_m3, relief_pressure_pa=design.pump.max_pressure_pa)
    raise ValueError(f"supply model must be 'constant' or 'compensated', got {model!r}")


class _DenseRadau(Radau):
    """scipy's Radau IIA (order 5) with the dense LU done by LAPACK getrf/getrs directly.

    Identical arithmetic to :class:`scipy.integrate.Radau` with a dense Jacobian; only the Python
    wrapper around ``lu_factor``/``lu_solve`` (a sizeable part of a step for 12 states) is skipped.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if issparse(getattr(self, "J", None)) or not hasattr(self, "solve_lu"):
            return  # sparse Jacobian, or a scipy whose Radau no longer has these hooks: keep its own
        real = get_lapack_funcs(("getrf", "getrs"), (np.zeros(1),))
        cplx = get_lapack_funcs(("getrf", "getrs"), (np.zeros(1, dtype=complex),))

        def lu(a):
            self.nlu += 1
            getrf = cplx[0] if np.iscomplexobj(a) else real[0]
            factor, piv, info = getrf(a, overwrite_a=True)
            if info < 0:
                raise ValueError(f"getrf: illegal argument {-info}")
            return factor, piv

        def solve_lu(lu_piv, b):
            factor, piv = lu_piv
            getrs = cplx[1] if np.iscomplexobj(factor) else real[1]
            x, info = getrs(factor, piv, b, overwrite_b=True)
            return x

        self.lu = lu
        self.solve_lu = solve_lu


class _Hydraulics:
    """Per-state evaluation of the three cylinders' valves and chambers on one supply."""

    def __init__(self, bank: CylinderBank, fluid: FluidSpec, supply: Supply):
        self.bank, self.fluid, self.supply = bank, fluid, supply
        self.pump = isinstance(supply, CompensatedPumpSupply)
        self.fixed_supply_pa = None if self.pump else float(supply.pressure_pa)
        col = lambda a: tuple(float(v) for v in np.asarray(a).ravel())  # noqa: E731
        self._c = tuple(zip(
            col(bank.port_radius_m), col(bank.dead_band_m),
            col(bank.discharge_coefficient * np.sqrt(2.0 / fluid.density_kg_m3)), col(bank.transition_pressure_pa),
            col(bank.leakage_conductance_m3_s_pa), col(bank.relief_pressure_pa), col(bank.relief_gradient_m3_s_pa),
            col(bank.piston_area_m2), col(bank.annulus_area_m2), col(bank.head_dead_volume_m3),
            col(bank.rod_dead_volume_m3), col(bank.stroke_m), col(bank.friction_coefficient_n_s_m),
            col(bank.end_stop_stiffness_n_m), col(bank.end_stop_damping_n_s_m)))
        self._area_cache = {}

    def _areas(self, j, fraction):
        """Forward and reverse orifice areas of valve j (Eq 4.10-4.11), cached per command value."""
        key = (j, fraction)
        hit = self._area_cache.get(key)
        if hit is None:
            radius, dead_band = self._c[j][0], self._c[j][1]
            y = min(max(fraction, -1.0), 1.0) * (dead_band + 2.0 * radius)

            def area(disp):
                u = min(max(disp - dead_band, 0.0), 2.0 * radius)
                a = 2.0 * math.acos(min(max((radius - u) / radius, -1.0), 1.0))
                return 0.5 * radius * radius * (a - math.sin(a))
            hit = (area(y), area(-y))
            if len(self._area_cache) > 4096:
                self._area_cache.clear()
            self._area_cache[key] = hit
        return hit

    def scalar(self, x, v, pa, pb, ps, fractions):
        """Plain-float evaluation for one state: the bank functions' equations fused for speed.

        Same equations as :func:`bank_chamber_flows`, :func:`bank_pressure_rates` and
        :func:`bank_piston_forces_n` (tested equal to round-off): Eq 4.2-4.9 with the regularised
        root, leakage 4.20, port reliefs, chambers 4.15-4.19 with dead volumes and the cavitation
        clamp, friction 4.22 and the end stops.

        Returns
        -------
        tuple
            (dp_A/dt list, dp_B/dt list, piston force list, total flow drawn from the supply).
        """
        beta = self.fluid.bulk_modulus_pa
        p_tank = self.fluid.tank_pressure_pa
        p_vap, band = self.fluid.vapour_pressure_pa, self.fluid.cavitation_band_pa
        ramp = hy.DEFAULT_END_STOP_DAMPING_RAMP_M
        dpa, dpb, force = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        drawn = 0.0
        for j in range(3):
            (_, _, gain, dpt, leak_c, relief_p, relief_g, area_a, area_b, dead_a, dead_b, stroke, friction,
             k_stop, c_stop) = self._c[j]
            xj, vj, paj, pbj = x[j], v[j], pa[j], pb[j]
            fwd, rev = self._areas(j, fractions[j])
            dpt2 = dpt * dpt
            q_pa = q_bt = q_pb = q_at = 0.0
            if fwd > 0.0:
                d1 = ps - paj
                q_pa = gain * fwd * d1 / (d1 * d1 + dpt2) ** 0.25
                d2 = pbj - p_tank
                q_bt = gain * fwd * d2 / (d2 * d2 + dpt2) ** 0.25
            if rev > 0.0:
                d3 = ps - pbj
                q_pb = gain * rev * d3 / (d3 * d3 + dpt2) ** 0.25
                d4 = paj - p_tank
                q_at = gain * rev * d4 / (d4 * d4 + dpt2) ** 0.25
            drawn += q_pa + q_pb
            leak = leak_c * (paj - pbj)
            crack = max(relief_p, p_tank)
            rel_a = relief_g * (paj - crack) if paj > crack else 0.0
            rel_b = relief_g * (pbj - crack) if pbj > crack else 0.0
            rate_a = beta / (dead_a + area_a * xj) * ((q_pa - q_at) - leak - rel_a - area_a * vj)
            rate_b = beta / (dead_b + area_b * (stroke - xj)) * (-(q_bt - q_pb) + leak - rel_b + area_b * vj)
            if rate_a < 0.0:
                sa = min(max((paj - p_vap) / band, 0.0), 1.0)
                rate_a *= sa * sa * (3.0 - 2.0 * sa)
            if rate_b < 0.0:
                sb = min(max((pbj - p_vap) / band, 0.0), 1.0)
                rate_b *= sb * sb * (3.0 - 2.0 * sb)
            dpa[j], dpb[j] = rate_a, rate_b
            stop = 0.0
            if xj < 0.0:
                pen = -xj
                stop = max(k_stop * pen + c_stop * min(pen / ramp, 1.0) * (-vj), 0.0)
            elif xj > stroke:
                pen = xj - stroke
                stop = -max(k_stop * pen + c_stop * min(pen / ramp, 1.0) * vj, 0.0)
            force[j] = paj * area_a - pbj * area_b - friction * vj + stop
        return dpa, dpb, force, drawn

    def scalar_pressure_partials(self, x, v, pa, pb, ps, fractions):
        """Analytic partial derivatives of :meth:`scalar` with respect to the pressures.

        Returns
        -------
        tuple
            Per cylinder (d dpA/d pA, d dpA/d pB, d dpA/d ps, d dpB/d pA, d dpB/d pB, d dpB/d ps,
            d drawn/d pA, d drawn/d pB, d drawn/d ps), using ds/d(dp) of the regularised root
            (:func:`hydraulics.regularised_signed_sqrt_derivative`), the relief gradients and the
            derivative of the smoothstep cavitation clamp.
        """
        beta = self.fluid.bulk_modulus_pa
        p_tank = self.fluid.tank_pressure_pa
        p_vap, band = self.fluid.vapour_pressure_pa, self.fluid.cavitation_band_pa
        out = []
        for j in range(3):
            (_, _, gain, dpt, leak_c, relief_p, relief_g, area_a, area_b, dead_a, dead_b, stroke, _, _,
             _) = self._c[j]
            xj, vj, paj, pbj = x[j], v[j], pa[j], pb[j]
            fwd, rev = self._areas(j, fractions[j])
            dpt2 = dpt * dpt
            q_pa = q_bt = q_pb = q_at = 0.0
            s1 = s2 = s3 = s4 = 0.0
            if fwd > 0.0:
                d1, d2 = ps - paj, pbj - p_tank
                e1, e2 = d1 * d1 + dpt2, d2 * d2 + dpt2
                q_pa = gain * fwd * d1 / e1 ** 0.25
                q_bt = gain * fwd * d2 / e2 ** 0.25
                s1 = gain * fwd * (0.5 * d1 * d1 + dpt2) / e1 ** 1.25
                s2 = gain * fwd * (0.5 * d2 * d2 + dpt2) / e2 ** 1.25
            if rev > 0.0:
                d3, d4 = ps - pbj, paj - p_tank
                e3, e4 = d3 * d3 + dpt2, d4 * d4 + dpt2
                q_pb = gain * rev * d3 / e3 ** 0.25
                q_at = gain * rev * d4 / e4 ** 0.25
                s3 = gain * rev * (0.5 * d3 * d3 + dpt2) / e3 ** 1.25
                s4 = gain * rev * (0.5 * d4 * d4 + dpt2) / e4 ** 1.25
            leak = leak_c * (paj - pbj)
            crack = max(relief_p, p_tank)
            rel_a = relief_g * (paj - crack) if paj > crack else 0.0
            rel_b = relief_g * (pbj - crack) if pbj > crack else 0.0
            ka = beta / (dead_a + area_a * xj)
            kb = beta / (dead_b + area_b * (stroke - xj))
            raw_a = ka * ((q_pa - q_at) - leak - rel_a - area_a * vj)
            raw_b = kb * (-(q_bt - q_pb) + leak - rel_b + area_b * vj)
            a_pa = ka * (-s1 - s4 - leak_c - (relief_g if paj > crack else 0.0))
            a_pb = ka * leak_c
            a_ps = ka * s1
            b_pa = kb * leak_c
            b_pb = kb * (-s2 - s3 - leak_c - (relief_g if pbj > crack else 0.0))
            b_ps = kb * s3
            if raw_a < 0.0:
                z = min(max((paj - p_vap) / band, 0.0), 1.0)
                smooth, slope = z * z * (3.0 - 2.0 * z), (6.0 * z * (1.0 - z) / band if 0.0 < z < 1.0 else 0.0)
                a_pa, a_pb, a_ps = a_pa * smooth + raw_a * slope, a_pb * smooth, a_ps * smooth
            if raw_b < 0.0:
                z = min(max((pbj - p_vap) / band, 0.0), 1.0)
                smooth, slope = z * z * (3.0 - 2.0 * z), (6.0 * z * (1.0 - z) / band if 0.0 < z < 1.0 else 0.0)
                b_pa, b_pb, b_ps = b_pa * smooth, b_pb * smooth + raw_b * slope, b_ps * smooth
            out.append((a_pa, a_pb, a_ps, b_pa, b_pb, b_ps, -s1, -s3, s1 + s3))
        return out

    def scalar_supply_partial(self, ps, drawn, d_drawn_d_ps):
        """(d rate/d ps at fixed drawn flow + chain through drawn, d rate / d drawn) of the supply node."""
        s, f = self.supply, self.fluid
        k = f.bulk_modulus_pa / s.hose_volume_m3
        u = (s.set_pressure_pa - ps) / s.compensator_band_pa
        stroke = min(max(u, 0.0), 1.0)
        d_stroke = -1.0 / s.compensator_band_pa if 0.0 < u < 1.0 else 0.0
        crack = max(s.relief_pressure_pa, f.tank_pressure_pa)
        relief = s.relief_gradient_m3_s_pa * (ps - crack) if ps > crack else 0.0
        d_relief = s.relief_gradient_m3_s_pa if ps > crack else 0.0
        raw = k * (s.max_flow_m3_s * stroke - drawn - relief)
        d_ps = k * (s.max_flow_m3_s * d_stroke - d_drawn_d_ps - d_relief)
        d_drawn = -k
        if raw < 0.0:
            z = min(max((ps - f.vapour_pressure_pa) / f.cavitation_band_pa, 0.0), 1.0)
            smooth = z * z * (3.0 - 2.0 * z)
            slope = 6.0 * z * (1.0 - z) / f.cavitation_band_pa if 0.0 < z < 1.0 else 0.0
            d_ps, d_drawn = d_ps * smooth + raw * slope, d_drawn * smooth
        return d_ps, d_drawn

    def scalar_supply_rate(self, ps, drawn):
        """dp_s/dt of the compensated pump's supply node (as :func:`supply_node_pressure_rate_pa_s`)."""
        s, f = self.supply, self.fluid
        stroke = min(max((s.set_pressure_pa - ps) / s.compensator_band_pa, 0.0), 1.0)
        crack = max(s.relief_pressure_pa, f.tank_pressure_pa)
        relief = s.relief_gradient_m3_s_pa * (ps - crack) if ps > crack else 0.0
        rate = f.bulk_modulus_pa / s.hose_volume_m3 * (s.max_flow_m3_s * stroke - drawn - relief)
        if rate < 0.0:
            z = min(max((ps - f.vapour_pressure_pa) / f.cavitation_band_pa, 0.0), 1.0)
            rate *= z * z * (3.0 - 2.0 * z)
        return rate

    def evaluate(self, x, v, pa, pb, ps, fractions):
        """Flows, pressure rates and piston forces; every argument an array of shape (3, m) (ps: (m,) or float)."""
        bank, fluid = self.bank, self.fluid
        spool = bank_spool_displacements_m(bank, fractions)
        flows = bank_chamber_flows(bank, fluid, pa, pb, ps, spool)
        dpa, dpb = bank_pressure_rates(bank, fluid, x, v, pa, pb, flows)
        force = bank_piston_forces_n(bank, x, v, pa, pb)
        return flows, dpa, dpb, force

    def supply_rate(self, ps, total_flow):
        return supply_node_pressure_rate_pa_s(self.supply, self.fluid, ps, total_flow)

    def pump_flow(self, ps, drawn_total):
        if not self.pump:
            return drawn_total
        s = self.supply
        return hy.pressure_compensated_pump_flow_m3_s(ps, s.set_pressure_pa, s.max_flow_m3_s, s.compensator_band_pa)


# ----------------------------------------------------------------------------
# Formulation 1: joint coordinates, M(q) qdd + h(q, qd) = tau
# ----------------------------------------------------------------------------
class _MassMatrixSystem:
    """States [q (3), qd (3), p_A (3), p_B (3), (p_s)]; piston masses reflected through r_j."""

    name = "mass-matrix"

    def __init__(self, model: ExcavatorModel, hyd: _Hydraulics, soil: bool):
        self.model, self.hyd, self.soil = model, hyd, soil
        self.n = 12 + int(hyd.pump)

    def initial_state(self, q, qd, pa, pb, ps):
        y = np.concatenate([q, qd, pa, pb])
        return np.append(y, ps) if self.hyd.pump else y

    def atol(self):
        return np.array([1e-8] * 3 + [1e-5] * 3 + [100.0] * 6 + [100.0] * int(self.hyd.pump))

    def sparsity(self):
        n = self.n
        pattern = lil_matrix((n, n), dtype=int)
        for j in range(3):
            pattern[j, 3 + j] = 1
            for col in range(12):
                pattern[3 + j, col] = 1
            for row in (6 + j, 9 + j):
                for col in (j, 3 + j, 6 + j, 9 + j):
                    pattern[row, col] = 1
                if self.hyd.pump:
                    pattern[row, 12] = pattern[12, row] = 1
        if self.hyd.pump:
            pattern[12, 12] = 1
        return pattern.tocsr()

    def rhs(self, y, fractions):
        return self._evaluate(y, fractions)[0]

    def jacobian(self, y, fractions, f0=None):
        """Dense Jacobian: forward differences in the 6 mechanical columns (q, qd), analytic in the
        pressure columns (the pressures enter qdd linearly through tau_j = r_j (p_A A_p - p_B A_a),
        and the chamber and supply rates through :meth:`_Hydraulics.scalar_pressure_partials`)."""
        f0, minv, r, x, v = self._evaluate(y, fractions)
        n = self.n
        jac = np.zeros((n, n))
        yp = y.copy()
        for k in range(6):
            h = 1.49e-8 * max(abs(y[k]), 1e-2)
            yp[k] = y[k] + h
            jac[:, k] = (self._evaluate(yp, fractions)[0] - f0) / h
            yp[k] = y[k]
        vals = y.tolist()
        ps = vals[12] if self.hyd.pump else self.hyd.fixed_supply_pa
        parts = self.hyd.scalar_pressure_partials(x, v, vals[6:9], vals[9:12], ps, fractions)
        bank = self.hyd._c
        inv = ((minv[0], minv[1], minv[2]), (minv[1], minv[3], minv[4]), (minv[2], minv[4], minv[5]))
        d_drawn_ps = 0.0
        for j in range(3):
            a_pa, a_pb, a_ps, b_pa, b_pb, b_ps, dr_pa, dr_pb, dr_ps = parts[j]
            area_a, area_b = bank[j][7], bank[j][8]
            for i in range(3):
                jac[3 + i, 6 + j] = inv[i][j] * r[j] * area_a
                jac[3 + i, 9 + j] = -inv[i][j] * r[j] * area_b
            jac[6 + j, 6 + j], jac[6 + j, 9 + j] = a_pa, a_pb
            jac[9 + j, 6 + j], jac[9 + j, 9 + j] = b_pa, b_pb
            if self.hyd.pump:
                jac[6 + j, 12], jac[9 + j, 12] = a_ps, b_ps
                d_drawn_ps += dr_ps
        if self.hyd.pump:
            drawn = self._evaluate(y, fractions, drawn_only=True)
            d_ps, d_drawn = self.hyd.scalar_supply_partial(ps, drawn, d_drawn_ps)
            jac[12, 12] = d_ps
            for j in range(3):
                jac[12, 6 + j] = d_drawn * parts[j][6]
                jac[12, 9 + j] = d_drawn * parts[j][7]
        return jac

    def _evaluate(self, y, fractions, drawn_only=False):
        model = self.model
        vals = y.tolist()
        q0, q1, q2, w0, w1, w2 = vals[:6]
        l0, r0, d0 = model.cylinder(0, q0)
        l1, r1, d1 = model.cylinder(1, q1)
        l2, r2, d2 = model.cylinder(2, q2)
        c = model.closed_m
        x = (l0 - c[0], l1 - c[1], l2 - c[2])
        v = (r0 * w0, r1 * w1, r2 * w2)
        ps = vals[12] if self.hyd.pump else self.hyd.fixed_supply_pa
        dpa, dpb, (f0, f1, f2), drawn = self.hyd.scalar(x, v, vals[6:9], vals[9:12], ps, fractions)
        if drawn_only:
            return drawn
        tip = model.tip_force(q0 + q1 + q2, *model.tip_velocity(q0, q1, q2, w0, w1, w2)) if self.soil else None
        m00, m01, m02, m11, m12, m22, h0, h1, h2 = model.mass_bias(q0, q1, q2, w0, w1, w2, tip)
        mp0, mp1, mp2 = model.piston_mass_kg
        # piston-and-rod masses reflected through the Jacobians: kinetic energy m_p (r_j qd_j)^2 / 2
        # adds m_p r_j^2 to M_jj and m_p r_j (dr_j/dq_j) qd_j^2 to h_j (Lagrange's equations).
        m00 += mp0 * r0 * r0
        m11 += mp1 * r1 * r1
        m22 += mp2 * r2 * r2
        h0 += mp0 * r0 * d0 * w0 * w0
        h1 += mp1 * r1 * d1 * w1 * w1
        h2 += mp2 * r2 * d2 * w2 * w2
        qdd, minv = _solve_sym3(m00, m01, m02, m11, m12, m22, r0 * f0 - h0, r1 * f1 - h1, r2 * f2 - h2)
        dy = np.empty(self.n)
        dy[0:3] = vals[3:6]
        dy[3:6] = qdd
        dy[6:9] = dpa
        dy[9:12] = dpb
        if self.hyd.pump:
            dy[12] = self.hyd.scalar_supply_rate(ps, drawn)
        return dy, minv, (r0, r1, r2), x, v

    def piston_position(self, j, y):
        return self.model.cylinder(j, y[j])[0] - self.model.closed_m[j]

    def unpack(self, design, Y):
        """Sampled states (n, m) -> dict of (m, 3) arrays (and (m,) supply pressure)."""
        q, qd = Y[0:3].T, Y[3:6].T
        lengths = kinematics.cylinder_lengths(design, q)
        jac = kinematics.cylinder_jacobians(design, q)
        ps = Y[12] if self.hyd.pump else np.full(Y.shape[1], self.hyd.fixed_supply_pa)
        return {"q": q, "qd": qd, "x": lengths - np.array(self.model.closed_m), "v": jac * qd, "jac": jac,
                "pa": Y[6:9].T, "pb": Y[9:12].T, "ps": ps, "link_force": None}


# ----------------------------------------------------------------------------
# Formulation 2: free links tied by pad elements (thesis section 5.3)
# ----------------------------------------------------------------------------
class _PadSystem:
    """Karnopp-Margolis pads: every link and every piston is a free body tied by stiff spring-dampers.

    States [X, Y, phi per link (9), U, V, omega per link (9), piston x_p (3), v_p (3), p_A (3), p_B (3),
    (p_s)]: X, Y the link's centre of mass in the base frame, phi its absolute angle (theta2,
    theta2 + theta3, theta2 + theta3 + theta4), U, V, omega their rates (the translational momenta
    are m U, m V).  Each pad is tuned so that the mass riding on it oscillates at f =
    ``pad_frequency_hz``: k = m (2 pi f)^2, damper c = 2 zeta sqrt(k m).

    * At each pin (A, C, D) a spring-damper on the gap between the two bodies' pin points, m the
      mass of the distal link (14.66, 13.92, 15.37 kg: k = 2.2-2.4e7 N/m at 200 Hz).
    * Between each piston (a mass on the cylinder axis, position x_p) and its linkage, on
      x_p - (L_j - L_closed), m the link inertia the piston carries,
      :func:`reflected_link_inertia_kg` (1300-1900 kg: k = 2-3e9 N/m).  Not the piston's own 3 kg:
      the piston sits on the far stiffer oil and end stop, so k = m_p (2 pi f)^2 (4-6e6 N/m) would
      leave the link swinging on the pad at about 7.5 Hz, inside the band the thesis cares about
      (measured: a persistent 7.5 Hz oscillation and 0.011 rad from the mass-matrix result).

    The pad force acts on both pins of the cylinder, equal and opposite along its axis (the piston
    is a one-dimensional mass in the cylinder, as in the mass-matrix formulation, where it adds
    m_p r_j^2 to M_jj only); the bucket cylinder, driving the massless four-bar, acts as the
    torque pair +-r21 F between arm and bucket with L(theta4) of the exact four-bar (theta4 from
    the two bodies' angles).  The pads start pre-loaded by the static pin and cylinder forces.
    """

    name = "pads"

    def __init__(self, model: ExcavatorModel, hyd: _Hydraulics, soil: bool, frequency_hz: float,
                 damping_ratio: float, piston_pad_mass_kg=None):
        self.model, self.hyd, self.soil = model, hyd, soil
        self.n = 30 + int(hyd.pump)
        w2 = (2.0 * math.pi * frequency_hz) ** 2
        self.pin_k = tuple(m * w2 for m in model.masses)
        self.pin_c = tuple(2.0 * damping_ratio * math.sqrt(k * m) for k, m in zip(self.pin_k, model.masses))
        # piston pads: the mass riding on the pad is the link's reflected inertia (the piston itself
        # sits on the much stiffer oil and end stop), see :func:`reflected_link_inertia_kg`
        pad_mass = model.piston_mass_kg if piston_pad_mass_kg is None else tuple(float(m) for m in piston_pad_mass_kg)
        self.piston_k = tuple(m * w2 for m in pad_mass)
        self.piston_c = tuple(2.0 * damping_ratio * math.sqrt(k * m) for k, m in zip(self.piston_k, pad_mass))
        bodies = {"base": -1, "boom": 0, "arm": 1, "bucket": 2}
        self.cyl_pins = []
        for pins in model._pins:
            if pins is None:
                self.cyl_pins.append(None)
            else:
                fb, fp, mb, mp = pins
                self.cyl_pins.append((bodies[fb], fp, bodies[mb], mp))

    # --------------------------------------------------------------- helpers
    def _point(self, b, s, xs):
        """Position and velocity of link-frame point s of body b (b = -1: the base)."""
        if b < 0:
            return s[0], s[1], 0.0, 0.0, 0.0, 0.0
        m = self.model
        X, Y, P = xs[3 * b], xs[3 * b + 1], xs[3 * b + 2]
        U, V, W = xs[9 + 3 * b], xs[10 + 3 * b], xs[11 + 3 * b]
        c, sn = math.cos(P), math.sin(P)
        lx, ly = s[0] - m.com_x[b], s[1] - m.com_y[b]
        rx, ry = c * lx - sn * ly, sn * lx + c * ly
        return X + rx, Y + ry, U - W * ry, V + W * rx, rx, ry

    def linkage_lengths(self, xs):
        """Cylinder lengths minus closed lengths ell_j, their rates, unit axes (or None) and r21 (bucket)."""
        out = []
        for j, pins in enumerate(self.cyl_pins):
            if pins is None:
                theta = xs[8] - xs[5]
                length, r, _ = self.model.cylinder(j, theta)
                out.append((length - self.model.closed_m[j], r * (xs[17] - xs[14]), None, r))
                continue
            fb, fp, mb, mp = pins
            fx, fy, fu, fv, _, _ = self._point(fb, fp, xs)
            mx, my, mu, mv, _, _ = self._point(mb, mp, xs)
            dx, dy = mx - fx, my - fy
            length = math.hypot(dx, dy)
            ex, ey = dx / length, dy / length
            out.append((length - self.model.closed_m[j], ex * (mu - fu) + ey * (mv - fv), (ex, ey), None))
        return out

    # --------------------------------------------------------------- interface
    def rigid_state(self, q, qd):
        """Body positions/velocities (18) of the rigid chain at joint angles q and rates qd."""
        m = self.model
        phis = (q[0], q[0] + q[1], q[0] + q[1] + q[2])
        rates = (qd[0], qd[0] + qd[1], qd[0] + qd[1] + qd[2])
        ox, oy, ovx, ovy = 0.0, 0.0, 0.0, 0.0
        pos, vel = [], []
        for b in range(3):
            c, s = math.cos(phis[b]), math.sin(phis[b])
            gx, gy = c * m.com_x[b] - s * m.com_y[b], s * m.com_x[b] + c * m.com_y[b]
            pos += [ox + gx, oy + gy, phis[b]]
            vel += [ovx - rates[b] * gy, ovy + rates[b] * gx, rates[b]]
            lx, ly = c * m.lengths[b], s * m.lengths[b]
            ox, oy, ovx, ovy = ox + lx, oy + ly, ovx - rates[b] * ly, ovy + rates[b] * lx
        return pos + vel

    def initial_state(self, q, qd, pa, pb, ps):
        """Rigid pose at q, qd with the pads pre-loaded by the static pin and cylinder forces."""
        bank = self.hyd.bank
        xs = self.rigid_state(q, qd)
        force = (np.asarray(pa) * bank.piston_area_m2[:, 0] - np.asarray(pb) * bank.annulus_area_m2[:, 0]).tolist()
        ext = self._external_forces(xs, force)
        # static pad forces on the distal body of pins D, C, A, from the tip inwards
        f_d = (-ext[2][0], -ext[2][1])
        f_c = (-(ext[1][0] - f_d[0]), -(ext[1][1] - f_d[1]))
        f_a = (-(ext[0][0] - f_c[0]), -(ext[0][1] - f_c[1]))
        shift_x = shift_y = 0.0
        for b, f in enumerate((f_a, f_c, f_d)):
            shift_x -= f[0] / self.pin_k[b]
            shift_y -= f[1] / self.pin_k[b]
            xs[3 * b] += shift_x
            xs[3 * b + 1] += shift_y
        links = self.linkage_lengths(xs)
        xp = [links[j][0] + force[j] / self.piston_k[j] for j in range(3)]
        vp = [links[j][1] for j in range(3)]
        y = np.array(xs + xp + vp + list(pa) + list(pb), dtype=float)
        return np.append(y, ps) if self.hyd.pump else y

    def _external_forces(self, xs, cyl_force):
        """Net force (x, y) on each body from gravity, soil and the cylinders (no pads), static use."""
        m = self.model
        out = [[0.0, -m.masses[b] * m.gravity] for b in range(3)]
        if self.soil:  # static use: at rest the resistive soil reaction is zero
            fx, fy = m.tip_force(xs[8], 0.0, 0.0)
            out[2][0] += fx
            out[2][1] += fy
        links = self.linkage_lengths(xs)
        for j, pins in enumerate(self.cyl_pins):
            if pins is None:
                continue
            fb, _, mb, _ = pins
            ex, ey = links[j][2]
            out[mb][0] += cyl_force[j] * ex
            out[mb][1] += cyl_force[j] * ey
            if fb >= 0:
                out[fb][0] -= cyl_force[j] * ex
                out[fb][1] -= cyl_force[j] * ey
        return out

    def atol(self):
        return np.array([1e-9, 1e-9, 1e-8] * 3 + [1e-5, 1e-5, 1e-5] * 3 + [1e-9] * 3 + [1e-5] * 3 + [100.0] * 6
                        + [100.0] * int(self.hyd.pump))

    def sparsity(self):
        n = self.n
        pattern = lil_matrix((n, n), dtype=int)
        cyl_bodies = []
        for j, pins in enumerate(self.cyl_pins):
            cyl_bodies.append({1, 2} if pins is None else {b for b in (pins[0], pins[2]) if b >= 0})

        def body_cols(b):
            return [3 * b, 3 * b + 1, 3 * b + 2, 9 + 3 * b, 10 + 3 * b, 11 + 3 * b]

        for b in range(3):
            for k in range(3):
                pattern[3 * b + k, 9 + 3 * b + k] = 1
            near = {bb for bb in (b - 1, b, b + 1) if 0 <= bb < 3}
            cols = set()
            for j in range(3):
                if b in cyl_bodies[j]:
                    near |= cyl_bodies[j]
                    cols |= {18 + j, 21 + j}
            for bb in near:
                cols |= set(body_cols(bb))
            for k in range(3):
                for col in cols:
                    pattern[9 + 3 * b + k, col] = 1
        for j in range(3):
            pattern[18 + j, 21 + j] = 1
            cols = {18 + j, 21 + j, 24 + j, 27 + j}
            for b in cyl_bodies[j]:
                cols |= set(body_cols(b))
            for col in cols:
                pattern[21 + j, col] = 1
            for row in (24 + j, 27 + j):
                for col in (18 + j, 21 + j, 24 + j, 27 + j):
                    pattern[row, col] = 1
                if self.hyd.pump:
                    pattern[row, 30] = pattern[30, row] = 1
        if self.hyd.pump:
            pattern[30, 30] = 1
        return pattern.tocsr()

    def rhs(self, y, fractions):
        m = self.model
        vals = y.tolist()
        xs = vals[:18]
        xp, vp = vals[18:21], vals[21:24]
        ps = vals[30] if self.hyd.pump else self.hyd.fixed_supply_pa
        dpa, dpb, fcyl, drawn = self.hyd.scalar(xp, vp, vals[24:27], vals[27:30], ps, fractions)
        fx = [0.0, 0.0, 0.0]
        fy = [-m.masses[0] * m.gravity, -m.masses[1] * m.gravity, -m.masses[2] * m.gravity]
        tq = [0.0, 0.0, 0.0]

        def apply(b, rx, ry, gx, gy):
            fx[b] += gx
            fy[b] += gy
            tq[b] += rx * gy - ry * gx

        # pads at the pins A (base-boom), C (boom-arm), D (arm-bucket)
        for b in range(3):
            if b == 0:
                px, py, pu, pv = 0.0, 0.0, 0.0, 0.0
            else:
                px, py, pu, pv, prx, pry = self._point(b - 1, (m.lengths[b - 1], 0.0), xs)
            dx, dy, du, dv, drx, dry = self._point(b, (0.0, 0.0), xs)
            k, c = self.pin_k[b], self.pin_c[b]
            gx = -k * (dx - px) - c * (du - pu)
            gy = -k * (dy - py) - c * (dv - pv)
            apply(b, drx, dry, gx, gy)
            if b > 0:
                apply(b - 1, prx, pry, -gx, -gy)
        if self.soil:
            _, _, tvx, tvy, rx, ry = self._point(2, (m.lengths[2], 0.0), xs)
            tx, ty = m.tip_force(xs[8], tvx, tvy)
            apply(2, rx, ry, tx, ty)
        # cylinders: piston pads and the force they pass to the linkage
        dy_out = np.empty(self.n)
        links = self.linkage_lengths(xs)
        for j, pins in enumerate(self.cyl_pins):
            ell, ell_rate, axis, r = links[j]
            pad = self.piston_k[j] * (xp[j] - ell) + self.piston_c[j] * (vp[j] - ell_rate)
            dy_out[18 + j] = vp[j]
            dy_out[21 + j] = (fcyl[j] - pad) / m.piston_mass_kg[j]
            if pins is None:
                tq[2] += r * pad
                tq[1] -= r * pad
                continue
            fb, fp, mb, mp = pins
            ex, ey = axis
            _, _, _, _, rx, ry = self._point(mb, mp, xs)
            apply(mb, rx, ry, pad * ex, pad * ey)
            if fb >= 0:
                _, _, _, _, rx, ry = self._point(fb, fp, xs)
                apply(fb, rx, ry, -pad * ex, -pad * ey)
        dy_out[0:9] = vals[9:18]
        for b in range(3):
            dy_out[9 + 3 * b] = fx[b] / m.masses[b]
            dy_out[10 + 3 * b] = fy[b] / m.masses[b]
            dy_out[11 + 3 * b] = tq[b] / m.inertias[b]
        dy_out[24:27] = dpa
        dy_out[27:30] = dpb
        if self.hyd.pump:
            dy_out[30] = self.hyd.scalar_supply_rate(ps, drawn)
        return dy_out

    def piston_position(self, j, y):
        return y[18 + j]

    def unpack(self, design, Y):
        phi, rate = Y[[2, 5, 8]].T, Y[[11, 14, 17]].T
        q = np.column_stack([phi[:, 0], phi[:, 1] - phi[:, 0], phi[:, 2] - phi[:, 1]])
        qd = np.column_stack([rate[:, 0], rate[:, 1] - rate[:, 0], rate[:, 2] - rate[:, 1]])
        link_force = np.empty((Y.shape[1], 3))
        for i in range(Y.shape[1]):
            xs = Y[:18, i].tolist()
            links = self.linkage_lengths(xs)
            for j in range(3):
                ell, ell_rate = links[j][0], links[j][1]
                link_force[i, j] = (self.piston_k[j] * (Y[18 + j, i] - ell)
                                    + self.piston_c[j] * (Y[21 + j, i] - ell_rate))
        ps = Y[30] if self.hyd.pump else np.full(Y.shape[1], self.hyd.fixed_supply_pa)
        return {"q": q, "qd": qd, "x": Y[18:21].T, "v": Y[21:24].T, "jac": kinematics.cylinder_jacobians(design, q),
                "pa": Y[24:27].T, "pb": Y[27:30].T, "ps": ps, "link_force": link_force}


# ----------------------------------------------------------------------------
# Result
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class ExcavatorSimulation:
    """Sampled time histories of the coupled excavator (thesis Figs 7.4-7.8).

    Per-cylinder arrays have shape (len(time_s), 3), columns boom, arm, bucket; supply arrays
    (len(time_s),).  :meth:`columns` gives the report-style flat table, :meth:`to_summary` the
    run's facts.

    Attributes
    ----------
    time_s : ndarray
        Uniform output grid [s].
    q, qd : ndarray
        Joint angles theta2, theta3, theta4 [rad] and rates [rad/s].
    piston_position_m, piston_velocity_m_s : ndarray
        x_j from the retracted end [m] and its rate [m/s].
    head_pressure_pa, rod_pressure_pa : ndarray
        Chamber pressures p_A, p_B [Pa] (gauge).
    flow_m3_s : ndarray
        Q_A, valve flow into the head chamber [m^3/s] (the thesis's "flow rate to the cylinder").
    rod_flow_m3_s : ndarray
        Q_B, valve flow out of the rod chamber [m^3/s].
    spool_opening : ndarray
        Valve command, opening fraction in [-1, 1].
    cylinder_force_n : ndarray
        Net cylinder force on the linkage, extension positive [N] (pressures, friction, end stop;
        in the pads formulation the piston pad force).
    joint_torque_nm : ndarray
        r_j F_j [N m] (Eq 5.2).
    end_stop : ndarray of bool
        Piston in contact with an end stop (x <= 0 or x >= stroke).
    supply_flow_m3_s, supply_pressure_pa : ndarray
        Pump delivery (for the ideal source: the total drawn) [m^3/s] and supply pressure [Pa].
    formulation, supply_model : str
        "mass-matrix" or "pads"; "constant" or "compensated".
    design_name, scenario_name : str
    soil : bool
        Soil force applied at the tip.
    tolerances : dict
        Solver method, rtol and the absolute tolerances per state kind.
    run_time_s : float
        Wall time of the integration [s].
    n_rhs_evaluations : int
        Right-hand-side evaluations, including those of the finite-difference Jacobians.
    n_jacobian_evaluations, n_lu_decompositions : int
        From the solver.
    events : dict
        Per cylinder, the first time [s] its piston reached the extended (x = stroke) and the
        retracted (x = 0) end stop (None: never), from solve_ivp's event location.
    stroke_m : tuple of float
        Strokes of the cylinders [m].
    left_joint_range_s : dict
        Per joint, the first time [s] its angle left the design's joint range by more than 1e-3 rad
        (None: never).  The bucket's range is clipped at a 30 deg transmission angle inside its
        cylinder's stroke; beyond it a bucket valve held open drives the four-bar towards its toggle
        (L_max = 830 mm at theta4 near -160 deg, short of the 880 mm full stroke), a pose the design
        does not allow: results past this time are outside the design's assumptions.
    """

    time_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    piston_position_m: np.ndarray
    piston_velocity_m_s: np.ndarray
    head_pressure_pa: np.ndarray
    rod_pressure_pa: np.ndarray
    flow_m3_s: np.ndarray
    rod_flow_m3_s: np.ndarray
    spool_opening: np.ndarray
    cylinder_force_n: np.ndarray
    joint_torque_nm: np.ndarray
    end_stop: np.ndarray
    supply_flow_m3_s: np.ndarray
    supply_pressure_pa: np.ndarray
    formulation: str
    supply_model: str
    design_name: str
    scenario_name: str
    soil: bool
    tolerances: dict
    run_time_s: float
    n_rhs_evaluations: int
    n_jacobian_evaluations: int
    n_lu_decompositions: int
    events: dict
    stroke_m: tuple
    left_joint_range_s: dict = dataclasses.field(default_factory=dict)

    def columns(self) -> dict:
        """Flat table of the issue's contract: ``time_s``; per cylinder j in boom, arm, bucket
        ``<j>_angle_rad``, ``<j>_rate_rad_s``, ``<j>_piston_position_m``, ``<j>_piston_velocity_m_s``,
        ``<j>_head_pressure_Pa``, ``<j>_rod_pressure_Pa``, ``<j>_flow_m3_s``, ``<j>_spool_opening``;
        then ``supply_flow_m3_s``, ``supply_pressure_Pa``; then extras ``<j>_rod_flow_m3_s``,
        ``<j>_force_N``, ``<j>_torque_Nm``, ``<j>_end_stop`` (0/1)."""
        out = {"time_s": self.time_s}
        for i, j in enumerate(JOINT_NAMES):
            out[f"{j}_angle_rad"] = self.q[:, i]
            out[f"{j}_rate_rad_s"] = self.qd[:, i]
            out[f"{j}_piston_position_m"] = self.piston_position_m[:, i]
            out[f"{j}_piston_velocity_m_s"] = self.piston_velocity_m_s[:, i]
            out[f"{j}_head_pressure_Pa"] = self.head_pressure_pa[:, i]
            out[f"{j}_rod_pressure_Pa"] = self.rod_pressure_pa[:, i]
            out[f"{j}_flow_m3_s"] = self.flow_m3_s[:, i]
            out[f"{j}_spool_opening"] = self.spool_opening[:, i]
        out["supply_flow_m3_s"] = self.supply_flow_m3_s
        out["supply_pressure_Pa"] = self.supply_pressure_pa
        for i, j in enumerate(JOINT_NAMES):
            out[f"{j}_rod_flow_m3_s"] = self.rod_flow_m3_s[:, i]
            out[f"{j}_force_N"] = self.cylinder_force_n[:, i]
            out[f"{j}_torque_Nm"] = self.joint_torque_nm[:, i]
            out[f"{j}_end_stop"] = self.end_stop[:, i].astype(int)
        return out

    def write_csv(self, path) -> None:
        """Write :meth:`columns` as ``simulation.csv``-style text (header line, one row per sample)."""
        cols = self.columns()
        data = np.column_stack([np.asarray(v, dtype=float) for v in cols.values()])
        np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")

    def stroke_completion_times_s(self, tolerance_m: float = 1.0e-3) -> dict:
        """First time each piston came within ``tolerance_m`` of full stroke (None: never) [s]."""
        out = {}
        for i, j in enumerate(JOINT_NAMES):
            hit = np.flatnonzero(self.piston_position_m[:, i] >= self.stroke_m[i] - tolerance_m)
            out[j] = float(self.time_s[hit[0]]) if hit.size else None
        return out

    def to_summary(self) -> dict:
        """JSON-ready facts of the run: tolerances, run time, RHS evaluations, events and the
        response metrics the tests use (stroke completion, stall pressure, flows, supply sag)."""
        t = self.time_s
        ps = self.supply_pressure_pa
        per = {}
        completion = self.stroke_completion_times_s()
        for i, j in enumerate(JOINT_NAMES):
            moving = np.abs(self.piston_velocity_m_s[:, i]) > 1e-3
            per[j] = {
                "extended_end_stop_s": self.events[j]["extended"],
                "retracted_end_stop_s": self.events[j]["retracted"],
                "stroke_within_1mm_s": completion[j],
                "initial_angle_rad": float(self.q[0, i]),
                "final_angle_rad": float(self.q[-1, i]),
                "final_piston_position_m": float(self.piston_position_m[-1, i]),
                "stroke_m": float(self.stroke_m[i]),
                "final_piston_velocity_m_s": float(self.piston_velocity_m_s[-1, i]),
                "peak_piston_velocity_m_s": float(np.max(np.abs(self.piston_velocity_m_s[:, i]))),
                "peak_flow_m3_s": float(np.max(self.flow_m3_s[:, i])),
                "flow_at_1s_m3_s": float(np.interp(1.0, t, self.flow_m3_s[:, i])) if t[-1] >= 1.0 else None,
                "last_moving_s": float(t[np.flatnonzero(moving)[-1]]) if moving.any() else None,
                "final_head_pressure_Pa": float(self.head_pressure_pa[-1, i]),
                "final_head_to_supply_ratio": float(self.head_pressure_pa[-1, i] / ps[-1]),
                "peak_head_pressure_Pa": float(self.head_pressure_pa[:, i].max()),
                "peak_rod_pressure_Pa": float(self.rod_pressure_pa[:, i].max()),
                "min_pressure_Pa": float(min(self.head_pressure_pa[:, i].min(), self.rod_pressure_pa[:, i].min())),
                "left_joint_range_s": self.left_joint_range_s[j],
            }
        return {
            "design": self.design_name,
            "scenario": self.scenario_name,
            "formulation": self.formulation,
            "supply": self.supply_model,
            "soil": self.soil,
            "t_end_s": float(t[-1]),
            "samples": int(t.size),
            "output_step_s": float(t[1] - t[0]) if t.size > 1 else None,
            "tolerances": self.tolerances,
            "run_time_s": self.run_time_s,
            "n_rhs_evaluations": self.n_rhs_evaluations,
            "n_jacobian_evaluations": self.n_jacobian_evaluations,
            "n_lu_decompositions": self.n_lu_decompositions,
            "events": self.events,
            "cylinders": per,
            "peak_supply_flow_m3_s": float(self.supply_flow_m3_s.max()),
            "min_supply_pressure_Pa": float(ps.min()),
            "final_supply_pressure_Pa": float(ps[-1]),
        }


# ----------------------------------------------------------------------------
# Driver
# ----------------------------------------------------------------------------
def retracted_start_pose(design, nudge_m: float = 1.0e-3) -> np.ndarray:
    """Start pose of thesis Chapter 7: each joint at the end of its range where its cylinder is most
    retracted (the lower end where r_j > 0, the upper where r_j < 0), moved inside so that the
    cylinder is ``nudge_m`` longer (closed-form inverse kinematics).

    Returns
    -------
    ndarray, shape (3,)
        Joint angles [rad].
    """
    ranges = kinematics.joint_ranges(design)
    mid = ranges.mean(axis=1)
    sign = np.sign(kinematics.cylinder_jacobians(design, mid)[0])
    end = np.where(sign > 0, ranges[:, 0], ranges[:, 1])
    lengths = kinematics.cylinder_lengths(design, end)[0] + nudge_m
    q = kinematics.joint_angles_from_lengths(design, lengths)[0]
    if np.any(np.isnan(q)):
        raise ValueError("the nudged start pose is outside the joint ranges; use a smaller nudge")
    return q


def reflected_link_inertia_kg(design) -> np.ndarray:
    """Largest link inertia each piston carries, M_jj / r_j^2 + m_p [kg], shape (3,).

    M_jj at the design's nominal pose, r_j the smaller of its magnitudes at the two ends of the
    joint's range (where the reflected inertia is largest).
    """
    ranges = kinematics.joint_ranges(design)
    nominal = np.array(design.joints.nominal_rad)
    mass = dynamics.mass_matrix(design, nominal)[0]
    out = np.empty(3)
    for j, cyl in enumerate(design.cylinders):
        ends = np.tile(nominal, (2, 1))
        ends[:, j] = ranges[j]
        r = np.min(np.abs(kinematics.cylinder_jacobians(design, ends)[:, j]))
        out[j] = mass[j, j] / r**2 + cyl.piston_rod_mass_kg
    return out


def critical_end_stop_damping(design, stiffness_n_m) -> np.ndarray:
    """End-stop damping [N s/m] critical for the link inertia each piston carries.

    The colleague's default (1e5 N s/m) is critical for the bare piston (about 2.5 kg on 1e9 N/m);
    coupled to its link, a piston carries the reflected inertia M_eff = M_jj / r_j^2 + m_p
    (:func:`reflected_link_inertia_kg`, 1300-1900 kg here), on which that damping rings at about
    100-300 Hz with a damping ratio below 0.1 and makes the link bounce.  An end cushion stops the
    link without bouncing: c_j = 2 sqrt(k_j M_eff,j).
    """
    k = np.broadcast_to(np.asarray(stiffness_n_m, float), (3,))
    return 2.0 * np.sqrt(k * reflected_link_inertia_kg(design))


def static_holding_pressures(design, q, soil: bool = False):
    """Chamber pressures that hold pose q at rest: the lower one at tank pressure (0 gauge).

    The cylinder force F_j = h_j(q, 0) / r_j balances gravity (and the soil force); F_j > 0 is
    carried by the head side, F_j < 0 by the rod side.

    Returns
    -------
    tuple of ndarray
        (p_A, p_B) [Pa], each shape (3,).
    """
    model = ExcavatorModel(design)
    tip = model.tip_force(float(np.sum(q)), 0.0, 0.0) if soil else None  # at rest the soil does not push
    h = np.array(model.mass_bias(*[float(v) for v in q], 0.0, 0.0, 0.0, tip)[6:])
    r = kinematics.cylinder_jacobians(design, q)[0]
    force = h / r
    area_a = np.array([c.piston_area_m2 for c in design.cylinders])
    area_b = np.array([c.annulus_area_m2 for c in design.cylinders])
    return np.where(force > 0, force / area_a, 0.0), np.where(force < 0, -force / area_b, 0.0)


def _commands_for(scenario, commands):
    if commands is None:
        return list(scenario.commands)
    if len(commands) != 3:
        raise ValueError("need three valve commands: boom, arm, bucket")
    return [c if isinstance(c, ValveCommandSpec) else _as_command(c) for c in commands]


def simulate_excavator(
    design,
    scenario: Scenario | str | None = None,
    formulation: str | None = None,
    t_end_s: float | None = None,
    *,
    supply: str | Supply | None = None,
    soil: bool | None = None,
    commands=None,
    initial_q=None,
    initial_qd=None,
    initial_pressures_pa=None,
    output_step_s: float | None = None,
    method: str | None = None,
    rtol: float | None = None,
    atol=None,
    max_step_s: float = np.inf,
    friction: bool = True,
    leakage: bool = True,
    pad_frequency_hz: float = PAD_FREQUENCY_HZ,
    pad_damping_ratio: float = PAD_DAMPING_RATIO,
) -> ExcavatorSimulation:
    """Coupled hydraulic-mechanical simulation of the excavator (thesis Chapters 5.3, 7; section 8.2).

    Three valve-controlled cylinders (the colleague's bank: 4-way valves with the signed,
    regularised square root, laminar leakage, viscous friction, chambers with dead volumes, the
    cavitation floor at the vapour pressure, port relief at the valve's maximum pressure, end stops
    at x = 0 and x = stroke) drive the boom, arm and bucket.  Piston position x_j = L_j(q) - L_closed,
    piston velocity r_j(q) qd_j (r19-r21, Eq 5.3); cylinder force F_j = p_A A_p - p_B A_a - R_N xdot
    + F_stop; joint torque tau_j = r_j F_j (Eq 5.2).

    Formulations
    ------------
    "mass-matrix" (default): states q, qd, p_A, p_B (+ p_s); M(q) qdd + h(q, qd) = tau with the
    piston-and-rod masses reflected through the Jacobians (m_p r_j^2 on the diagonal of M and
    m_p r_j (dr_j/dq_j) qd_j^2 in h, dr/dq analytic), which removes the derivative causality of the
    thesis's bond graph exactly (section 8.2).
    "pads": the thesis's Karnopp-Margolis fix (section 5.3): free links and pistons tied by stiff
    spring-dampers tuned to ``pad_frequency_hz`` (200 Hz) with damping ratio ``pad_damping_ratio``
    (0.5), see :class:`_PadSystem`.  End stops: the colleague's 1e9 N/m contact with the damping
    made critical for the link inertia the piston carries (:func:`critical_end_stop_damping`).

    Solver and tolerances
    ---------------------
    ``scipy.integrate.solve_ivp``, Radau by default (the scenario's ``solver.method``);
    ``rtol`` = 1e-6 (the scenario's) and absolute tolerances 1e-8 rad (angles), 1e-5 rad/s (rates),
    100 Pa (pressures, 7e-6 of the supply); in the pads formulation 1e-9 m (link centres and
    pistons), 1e-8 rad, 1e-5 m/s and rad/s, 100 Pa.  On the default scenario this reproduces a
    run at rtol 1e-8 (1e-10 rad, 1e-8 rad/s, 0.01 Pa) to 3e-7 rad in the joint angles, 1e-5 m/s in
    the piston velocities and 8e-4 MPa in the pressures.  The mass-matrix formulation passes a
    dense Jacobian: forward differences in q, qd and analytic pressure columns
    (:meth:`_MassMatrixSystem.jacobian`); the pads formulation gives ``jac_sparsity``.  The run is
    integrated piecewise between the command breakpoints (ramp ends, valve closures), so no step
    straddles a kink or the sudden closure; the output is the solver's dense solution sampled on
    the uniform grid of ``output_step_s`` (2 ms).  End-stop events are located by solve_ivp.

    Parameters
    ----------
    design : Design
        The machine (:func:`excavator_sizing.design.load_design`).
    scenario : Scenario, path or None
        The run; None loads ``data/scenarios/thesis-chapter7.toml`` (thesis Chapter 7: ramp to the
        held opening over 1 s, all three cylinders extending, the bucket valve shut at 3 s).
    formulation : str, optional
        "mass-matrix" or "pads"; None takes the scenario's (default "mass-matrix").
    t_end_s : float, optional
        End time [s]; None takes the scenario's.
    supply : str or supply record, optional
        "constant" (ideal source at the design's supply pressure), "compensated" (pump with the
        design's max flow, section 8.2), or a :class:`ConstantPressureSupply` /
        :class:`CompensatedPumpSupply`; None takes the scenario's.
    soil : bool, optional
        Apply the design's digging force at the bucket tip (:func:`soil.design_tip_force`); None
        takes the scenario's.
    commands : sequence of 3, optional
        Valve commands replacing the scenario's: :class:`ValveCommandSpec`, constants or f(t)
        (only :class:`ValveCommandSpec` tells the integrator its breakpoints; for a callable with
        kinks or jumps give ``max_step_s``).
    initial_q, initial_qd : array_like (3,), optional
        Start pose [rad] and rates [rad/s]; default :func:`retracted_start_pose` at rest.
    initial_pressures_pa : (p_A (3,), p_B (3,)), optional
        Initial chamber pressures [Pa]; default :func:`static_holding_pressures` (no initial jerk).
    output_step_s : float, optional
        Output grid step [s]; None takes the scenario's.
    method, rtol, atol : optional
        Solver method, relative and absolute tolerances (see above).
    max_step_s : float, optional
        Largest solver step [s] (default unbounded: the breakpoints do the job).
    friction, leakage : bool, optional
        False zeroes the piston friction / internal leakage (energy checks).
    pad_frequency_hz, pad_damping_ratio : float, optional
        Pad tuning of the "pads" formulation.

    Returns
    -------
    ExcavatorSimulation
    """
    if scenario is None or isinstance(scenario, (str, bytes)) or hasattr(scenario, "__fspath__"):
        scenario = load_scenario(scenario)
    formulation = scenario.formulation if formulation is None else formulation
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {', '.join(FORMULATIONS)}, got {formulation!r}")
    t_end = float(scenario.t_end_s if t_end_s is None else t_end_s)
    soil = scenario.soil if soil is None else bool(soil)
    step = float(scenario.output_step_s if output_step_s is None else output_step_s)
    method = scenario.method if method is None else method
    rtol = scenario.rtol if rtol is None else float(rtol)
    supply = scenario.supply if supply is None else supply
    if isinstance(supply, str):
        supply_name = supply
        supply = excavator_supply(design, supply, scenario.compensator_band_pa, scenario.hose_volume_m3)
    else:
        supply_name = "compensated" if isinstance(supply, CompensatedPumpSupply) else "constant"
    cmds = _commands_for(scenario, commands)

    model = ExcavatorModel(design)
    bank, fluid = excavator_hydraulics(design, friction=friction, leakage=leakage)
    bank = dataclasses.replace(bank, end_stop_damping_n_s_m=critical_end_stop_damping(
        design, bank.end_stop_stiffness_n_m[:, 0]).reshape(3, 1))
    hyd = _Hydraulics(bank, fluid, supply)
    if formulation == "mass-matrix":
        system = _MassMatrixSystem(model, hyd, soil)
    else:
        system = _PadSystem(model, hyd, soil, pad_frequency_hz, pad_damping_ratio,
                            reflected_link_inertia_kg(design))

    q0 = retracted_start_pose(design, scenario.nudge_m) if initial_q is None else np.asarray(initial_q, float)
    qd0 = np.zeros(3) if initial_qd is None else np.asarray(initial_qd, float)
    if initial_pressures_pa is None:
        pa0, pb0 = static_holding_pressures(design, q0, soil)
    else:
        pa0, pb0 = (np.asarray(p, float) for p in initial_pressures_pa)
    ps0 = supply.set_pressure_pa if hyd.pump else 0.0
    if hyd.pump and supply.initial_pressure_pa is not None:
        ps0 = supply.initial_pressure_pa
    y0 = system.initial_state(q0, qd0, pa0, pb0, ps0)

    # piecewise integration between command breakpoints
    breaks = {p for c in cmds if isinstance(c, ValveCommandSpec) for p in c.breakpoints() if 0.0 < p < t_end}
    edges = [0.0] + sorted(breaks) + [t_end]
    n_out = int(math.floor(t_end / step + 1e-9)) + 1
    grid = np.minimum(np.arange(n_out) * step, t_end)
    atol_used = system.atol() if atol is None else atol
    use_jac = method in ("Radau", "BDF", "LSODA")
    sparsity = system.sparsity() if use_jac and not hasattr(system, "jacobian") else None
    counter = [0]
    samples_t, samples_y = [], []
    events = {j: {"extended": None, "retracted": None} for j in JOINT_NAMES}
    n_jac = n_lu = 0
    start = time.perf_counter()
    for k, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
        eps = 1e-12 * max(1.0, abs(b))
        lo, hi = a + eps, b - eps

        def fractions_at(t, lo=lo, hi=hi):
            te = min(max(t, lo), hi)
            return [float(c(te)) for c in cmds]

        def rhs(t, y, fractions_at=fractions_at):
            counter[0] += 1
            return system.rhs(y, fractions_at(t))

        def jac(t, y, fractions_at=fractions_at):
            counter[0] += 6  # the forward differences of the mechanical columns
            return system.jacobian(y, fractions_at(t))

        options = {}
        if use_jac:
            options = {"jac": jac} if sparsity is None else {"jac_sparsity": sparsity}

        def make_event(j, full):
            stroke = model.stroke_m[j]

            def event(t, y):
                x = system.piston_position(j, y)
                return x - stroke if full else x
            event.direction = 1.0 if full else -1.0
            return event

        event_funcs = [make_event(j, full) for j in range(3) for full in (True, False)]
        last = k == len(edges) - 2
        inside = grid[(grid >= a) & ((grid < b) | last)]
        t_eval = np.unique(np.concatenate([inside, [b]]))
        solver = _DenseRadau if method == "Radau" and sparsity is None else method
        sol = solve_ivp(rhs, (a, b), y0, method=solver, t_eval=t_eval, rtol=rtol, atol=atol_used, max_step=max_step_s,
                        events=event_funcs, **options)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed on [{a:g}, {b:g}] s: {sol.message}")
        n_jac += sol.njev
        n_lu += sol.nlu
        for idx, t_events in enumerate(sol.t_events):
            j, kind = JOINT_NAMES[idx // 2], ("extended", "retracted")[idx % 2]
            if t_events.size and events[j][kind] is None:
                events[j][kind] = float(t_events[0])
        keep = np.isin(sol.t, inside)
        samples_t.append(sol.t[keep])
        samples_y.append(sol.y[:, keep])
        y0 = sol.y[:, -1]
    run_time = time.perf_counter() - start

    t_out = np.concatenate(samples_t)
    Y = np.concatenate(samples_y, axis=1)
    st = system.unpack(design, Y)
    # commands as applied: on a breakpoint, the value of the segment that starts there
    seg = np.clip(np.searchsorted(edges, t_out, side="right") - 1, 0, len(edges) - 2)
    frac = np.empty((3, t_out.size))
    for i, t in enumerate(t_out):
        a, b = edges[seg[i]], edges[seg[i] + 1]
        eps = 1e-12 * max(1.0, abs(b))
        te = min(max(t, a + eps), b - eps)
        frac[:, i] = [c(te) for c in cmds]
    x, v, pa, pb, ps = st["x"].T, st["v"].T, st["pa"].T, st["pb"].T, st["ps"]
    flows, _, _, force = hyd.evaluate(x, v, pa, pb, ps, frac)
    link_force = force.T if st["link_force"] is None else st["link_force"]
    drawn = flows.supply_flow_m3_s.sum(axis=0)
    stroke = np.array(model.stroke_m)
    tolerances = {"method": method, "rtol": rtol,
                  "atol": np.asarray(atol_used, float).tolist() if np.ndim(atol_used) else float(atol_used),
                  "atol_states": ("q [rad] x3, qd [rad/s] x3, p_A [Pa] x3, p_B [Pa] x3" if formulation == "mass-matrix"
                                  else "X, Y [m], phi [rad] x3 links; U, V [m/s], omega [rad/s] x3; x_p [m] x3; "
                                       "v_p [m/s] x3; p_A x3, p_B x3 [Pa]") + (", p_s [Pa]" if hyd.pump else ""),
                  "piecewise_segments_s": edges}
    if formulation == "pads":
        tolerances["pad_frequency_hz"] = pad_frequency_hz
        tolerances["pad_damping_ratio"] = pad_damping_ratio
    return ExcavatorSimulation(
        time_s=t_out, q=st["q"], qd=st["qd"], piston_position_m=st["x"], piston_velocity_m_s=st["v"],
        head_pressure_pa=st["pa"], rod_pressure_pa=st["pb"], flow_m3_s=flows.head_valve_flow_m3_s.T,
        rod_flow_m3_s=flows.rod_valve_flow_m3_s.T, spool_opening=frac.T, cylinder_force_n=link_force,
        joint_torque_nm=st["jac"] * link_force, end_stop=(st["x"] <= 0.0) | (st["x"] >= stroke),
        supply_flow_m3_s=np.asarray(hyd.pump_flow(ps, drawn), float), supply_pressure_pa=np.asarray(ps, float),
        formulation=formulation, supply_model=supply_name, design_name=design.name, scenario_name=scenario.name,
        soil=soil, tolerances=tolerances, run_time_s=run_time, n_rhs_evaluations=counter[0],
        n_jacobian_evaluations=n_jac, n_lu_decompositions=n_lu, events=events, stroke_m=tuple(model.stroke_m),
        left_joint_range_s=_left_range(design, t_out, st["q"]))


def _left_range(design, t, q, tolerance_rad: float = 1e-3) -> dict:
    ranges = kinematics.joint_ranges(design)
    out = {}
    for i, j in enumerate(JOINT_NAMES):
        outside = np.flatnonzero((q[:, i] < ranges[i, 0] - tolerance_rad) | (q[:, i] > ranges[i, 1] + tolerance_rad))
        out[j] = float(t[outside[0]]) if outside.size else None
    return out


def arm_cylinder_response_time_s(design, t_end_s: float = 0.02, band: float = 0.05) -> float:
    """Response time [s] of the unloaded arm cylinder with its valve fully open (thesis Figs 4.15-4.16).

    The design's arm cylinder, valve, fluid and supply; chambers start at tank pressure. The
    response time is when the piston velocity enters, for good, a band of +- ``band`` around its
    final value (the thesis quotes about 0.002 s for "the cylinder states", undefined further).
    """
    cyl, val, fl = design.cylinders.arm, design.valves, design.fluid
    t_eval = np.linspace(0.0, t_end_s, 4001)
    run = simulate_single_cylinder(
        valve_command=1.0, t_end_s=t_end_s, t_eval_s=t_eval, bore_m=cyl.bore_m, rod_m=cyl.rod_m,
        stroke_m=cyl.stroke_m, piston_length_m=cyl.piston_length_m, piston_rod_mass_kg=cyl.piston_rod_mass_kg,
        radial_clearance_m=cyl.radial_clearance_m, head_dead_volume_m3=cyl.head_dead_volume_m3,
        rod_dead_volume_m3=cyl.rod_dead_volume_m3, supply_pressure_pa=design.pump.supply_pressure_pa,
        port_radius_m=val.port_radius_m, discharge_coefficient=val.discharge_coefficient, dead_band_m=val.dead_band_m,
        density_kg_m3=fl.density_kg_m3, bulk_modulus_pa=fl.bulk_modulus_pa,
        dynamic_viscosity_pa_s=fl.dynamic_viscosity_pa_s, vapour_pressure_pa=fl.vapour_pressure_pa,
        relief_pressure_pa=val.max_pressure_pa)
    v_final = run.velocity_m_s[-1]
    outside = np.nonzero(np.abs(run.velocity_m_s - v_final) > band * abs(v_final))[0]
    return float(run.time_s[outside[-1] + 1]) if outside.size else 0.0
