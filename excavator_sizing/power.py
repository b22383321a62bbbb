"""Power: joint powers (thesis Eqs 6.19-6.22) and the pump shaft power a real pump draws.

Two bases are kept side by side. The thesis compares the summed joint power with the engine
rating (the *mechanical* basis). A pressure-compensated pump that delivers a flow Q at its
supply pressure p_s draws p_s Q / eta from the engine whatever the load (the *hydraulic*
basis): the difference is burnt across the valves (notes, item 11).
"""

from __future__ import annotations

import numpy as np

BASES = ("hydraulic", "mechanical")


def joint_powers_w(torque_nm, rate_rad_s):
    """Joint powers P = tau * thetadot [W], (N, 3) (Eqs 6.19-6.21).

    Parameters
    ----------
    torque_nm : array (N, 3)
        Joint torques [N m].
    rate_rad_s : array (N, 3)
        Joint rates [rad/s].
    """
    return np.asarray(torque_nm) * np.asarray(rate_rad_s)


def total_joint_power_w(joint_power_w):
    """Total power with no recovery, P = |P_bo| + |P_a| + |P_bu| [W], (N,) (Eq 6.22)."""
    return np.abs(np.asarray(joint_power_w)).sum(axis=-1)


def pump_shaft_power_w(supply_pressure_pa, total_flow_m3_s, efficiency):
    """Shaft power a pressure-compensated pump draws, p_s Q / eta [W].

    Parameters
    ----------
    supply_pressure_pa : float
        Supply (compensator) pressure [Pa].
    total_flow_m3_s : array
        Total delivered flow [m^3/s].
    efficiency : float
        Overall pump efficiency, 0 < eta <= 1.
    """
    return supply_pressure_pa * np.asarray(total_flow_m3_s) / efficiency


def engine_margin(peak_power_w, rated_power_w):
    """Fractional headroom of the engine, (rated - peak) / rated; negative when over the rating."""
    return (rated_power_w - peak_power_w) / rated_power_w
