"""Forward-dynamics tests of excavator_sizing.simulation (thesis Sections 4.2-4.3).

Every test compares with an independent reference: Nguyen's state equations
written out below without the package's component functions, closed-form
steady velocities, an exact energy invariant, or the pump's flow limit.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from excavator_sizing import simulation as sim

# Thesis Tables 4.1, 4.2 and the stated assumptions, as literal numbers.
BORE, ROD, STROKE_ARM, PISTON_LENGTH = 0.0635, 0.0285, 0.270, 0.050
BARREL_ARM = 0.320  # L_cy; the chamber B length in Eq 4.27 is L_cy - L_p - y1
MASS_ARM, MASS_BOOM = 2.7, 3.5
CLEARANCE = 10e-6
SUPPLY = 14.5e6
PORT_RADIUS = 9.525e-3 / 2
CD, RHO, BETA, MU = 0.61, 850.0, 1.6e9, 7.9e-4
AP = math.pi * BORE**2 / 4
AA = AP - math.pi * ROD**2 / 4
FULL_PORT = math.pi * PORT_RADIUS**2
R_FULL = RHO / (2 * CD**2 * FULL_PORT**2)  # Eq 4.14 at full opening


def steady_extension_velocity(load_n=0.0, area=FULL_PORT):
    """Closed form: p_s A_p - F = R v^2 (A_p^3 + A_a^3) (Eq 4.8-4.9, 4.25 at steady state)."""
    resistance = RHO / (2 * CD**2 * area**2)
    return math.sqrt((SUPPLY * AP - load_n) / (resistance * (AP**3 + AA**3)))


def steady_retraction_speed():
    """Closed form: (p_s - R A_a^2 v^2) A_a = R A_p^3 v^2."""
    return math.sqrt(SUPPLY * AA / (R_FULL * (AA**3 + AP**3)))


def first_crossing_time(time, signal, level):
    """Linear interpolation of the first time signal >= level."""
    i = int(np.argmax(signal >= level))
    assert signal[i] >= level and i > 0
    return time[i - 1] + (level - signal[i - 1]) * (time[i] - time[i - 1]) / (signal[i] - signal[i - 1])


# --------------------------------------------------------------------------- Nguyen reference
def nguyen_reference(direction, y0, t_eval, dead_volume):
    """Nguyen's ODE model, Eq 4.24-4.27, written independently of the package.

    The only changes to the printed equations: the same small dead volume is
    added to both chambers (Eq 4.26 is singular at y1 = 0), the square roots
    are signed (the |Q| of Eq 4.12-4.13), and for retraction (direction -1)
    the valve edges swap: Q_A = -C_d A sqrt(2 y3/rho) to tank, Q_B =
    -C_d A sqrt(2 (p_s - y4)/rho) from supply.
    """
    c_ip = math.pi * BORE * CLEARANCE**3 / (12 * MU * PISTON_LENGTH)
    r_n = MU * math.pi * BORE * PISTON_LENGTH / CLEARANCE
    k = CD * FULL_PORT * math.sqrt(2 / RHO)

    def ssqrt(value):
        return math.copysign(math.sqrt(abs(value)), value)

    def rhs(_t, y):
        y1, y2, y3, y4 = y
        leak = c_ip * (y3 - y4)
        if direction > 0:
            q_a, q_b = k * ssqrt(SUPPLY - y3), k * ssqrt(y4)
        else:
            q_a, q_b = -k * ssqrt(y3), -k * ssqrt(SUPPLY - y4)
        return [
            y2,
            (y3 * AP - y4 * AA - r_n * y2) / MASS_ARM,
            BETA / (dead_volume + AP * y1) * (q_a - AP * y2 - leak),
            BETA / (dead_volume + AA * (BARREL_ARM - PISTON_LENGTH - y1)) * (-q_b + AA * y2 + leak),
        ]

    solution = solve_ivp(rhs, (t_eval[0], t_eval[-1]), y0, method="Radau", t_eval=t_eval, rtol=1e-9,
                         atol=[1e-12, 1e-9, 1e-3, 1e-3])
    assert solution.success
    return solution.y


@pytest.mark.parametrize("direction", [+1, -1])
def test_arm_cylinder_matches_nguyen_ode(direction):
    """Figs 4.15/4.16: unloaded arm cylinder, valve fully open, from rest with empty chambers.

    Start 1 mm from the end stop (x = 1 mm extending, x = stroke - 1 mm
    retracting) and compare until the piston is 5 mm from the far end, so
    neither end stop nor the singular zero volume is met.  Error metric: for
    each state, max |model - reference| <= 1 % of max |reference| over the run.
    """
    dead = 1e-7  # 0.1 cm^3, small, passed to both models
    x0 = 1e-3 if direction > 0 else STROKE_ARM - 1e-3
    travel_time = (STROKE_ARM - 6e-3) / (steady_extension_velocity() if direction > 0 else steady_retraction_speed())
    t_eval = np.linspace(0.0, travel_time, 4001)
    model = sim.simulate_single_cylinder(
        valve_command=float(direction), t_end_s=t_eval[-1], t_eval_s=t_eval, head_dead_volume_m3=dead,
        rod_dead_volume_m3=dead, initial_position_m=x0, rtol=1e-9,
        atol=[1e-12, 1e-9, 1e-3, 1e-3])
    reference = nguyen_reference(direction, [x0, 0.0, 0.0, 0.0], t_eval, dead)
    states = np.vstack([model.position_m, model.velocity_m_s, model.head_pressure_pa, model.rod_pressure_pa])
    errors = np.max(np.abs(states - reference), axis=1) / np.max(np.abs(reference), axis=1)
    print(f"\nNguyen comparison, direction {direction:+d}: max state errors / range (x, v, pA, pB) = "
          + ", ".join(f"{e:.1e}" for e in errors))
    assert np.all(errors < 0.01), errors
    # Both must be inside the stroke over the window.
    assert reference[0].min() > 0.0 and reference[0].max() < STROKE_ARM


def test_arm_cylinder_response_time_vs_thesis():
    """Response time of the unloaded arm cylinder, valve fully open (thesis: about 0.002 s).

    The thesis quotes "approximately 0.002 seconds for the cylinder states"
    read from its lost Figs 4.15-4.16, without stating a definition or the
    initial pressures.  Here the chambers start at tank pressure with the
    default 40 cm^3 dead volumes.  The velocity overshoots by about 30 % at a
    ~2 kHz oil-column frequency, so two numbers are reported:
      * rise time: the first time xdot reaches 95 % of its steady value;
      * response (settling) time: from then on xdot stays within 5 % of it,
        i.e. it has reached 95 % for good; this is what a plot shows as
        "the states have responded", and it is the value compared with the
        thesis's 0.002 s within an order of magnitude (0.0002-0.02 s).
    The steady velocity itself is checked against the closed form.
    """
    t_eval = np.linspace(0.0, 0.02, 20001)
    run = sim.simulate_single_cylinder(valve_command=1.0, t_end_s=t_eval[-1], t_eval_s=t_eval)
    v_steady = steady_extension_velocity()
    assert run.velocity_m_s[-1] == pytest.approx(v_steady, rel=1e-3)
    rise = first_crossing_time(run.time_s, run.velocity_m_s, 0.95 * v_steady)
    outside = np.nonzero(np.abs(run.velocity_m_s - v_steady) > 0.05 * v_steady)[0]
    settle = run.time_s[outside[-1] + 1]
    print(f"\narm cylinder, unloaded, full opening: steady velocity {v_steady:.3f} m/s; "
          f"95 % rise time {rise * 1e3:.3f} ms; 5 % settling (response) time {settle * 1e3:.3f} ms; "
          f"thesis about 2 ms")
    assert 2e-4 <= settle <= 2e-2
    assert rise < settle


# --------------------------------------------------------------------------- two cylinders, Section 4.3
T_EVAL_2 = np.linspace(0.0, 0.05, 5001)
STEADY = (T_EVAL_2 > 0.02) & (T_EVAL_2 < 0.05)


def two_cylinders(command_1, command_2, load_1=0.0, load_2=0.0, supply=sim.ConstantPressureSupply(), t_eval=T_EVAL_2):
    return sim.simulate_two_cylinders(valve_command_1=command_1, valve_command_2=command_2, t_end_s=t_eval[-1],
                                      load_force_1_n=load_1, load_force_2_n=load_2, supply=supply,
                                      t_eval_s=t_eval)


def test_case_1_lighter_piston_responds_faster():
    t_eval = np.linspace(0.0, 0.01, 10001)
    run = two_cylinders(1.0, 1.0, t_eval=t_eval)
    v_steady = steady_extension_velocity()
    np.testing.assert_allclose(run.velocity_m_s[:, -1], v_steady, rtol=1e-3)
    t63_boom = first_crossing_time(run.time_s, run.velocity_m_s[0], 0.63 * v_steady)
    t63_arm = first_crossing_time(run.time_s, run.velocity_m_s[1], 0.63 * v_steady)
    print(f"\ncase 1: time to 63 % velocity, boom (3.5 kg) {t63_boom * 1e6:.1f} us, "
          f"arm (2.7 kg) {t63_arm * 1e6:.1f} us")
    assert t63_arm < t63_boom


def test_case_2_closed_valve_cylinder_stays_put():
    run = two_cylinders(0.0, 1.0)
    assert np.max(np.abs(run.position_m[0])) < 1e-6
    assert np.max(np.abs(run.head_flow_m3_s[0])) == 0.0
    assert np.max(np.abs(run.rod_flow_m3_s[0])) == 0.0
    assert np.max(np.abs(run.valve_supply_flow_m3_s[0])) == 0.0
    # With a constant-pressure source the open cylinder behaves as if alone.
    alone = sim.simulate_single_cylinder(valve_command=1.0, t_end_s=T_EVAL_2[-1], t_eval_s=T_EVAL_2)
    assert np.max(np.abs(run.position_m[1] - alone.position_m)) < 1e-3 * np.max(alone.position_m)
    assert run.velocity_m_s[1, STEADY].mean() == pytest.approx(steady_extension_velocity(), rel=1e-3)


def test_case_3_wider_valve_gets_more_flow():
    run = two_cylinders(0.5, 1.0)
    q_half, q_full = run.head_flow_m3_s[:, STEADY].mean(axis=1)
    assert q_full > q_half
    # Half the spool stroke uncovers exactly half the port (Eq 4.10-4.11) and v ~ 1/sqrt(R) ~ A_O.
    assert q_full / q_half == pytest.approx(2.0, rel=5e-3)
    v_half, v_full = run.velocity_m_s[:, STEADY].mean(axis=1)
    assert v_half == pytest.approx(steady_extension_velocity(area=FULL_PORT / 2), rel=2e-3)
    assert v_full == pytest.approx(steady_extension_velocity(), rel=2e-3)


def test_case_4_heavier_load_gets_less_flow():
    load_1, load_2 = 10e3, 20e3  # cylinder 1 moves half the force of cylinder 2
    run = two_cylinders(1.0, 1.0, load_1, load_2)
    q_1, q_2 = run.head_flow_m3_s[:, STEADY].mean(axis=1)
    v_1, v_2 = run.velocity_m_s[:, STEADY].mean(axis=1)
    assert q_2 < q_1 and v_2 < v_1
    assert v_1 == pytest.approx(steady_extension_velocity(load_1), rel=2e-3)
    assert v_2 == pytest.approx(steady_extension_velocity(load_2), rel=2e-3)
    # The heavier load needs the larger head pressure.
    assert run.head_pressure_pa[1, STEADY].mean() > run.head_pressure_pa[0, STEADY].mean()


def test_compensated_pump_saturates_at_max_flow():
    pump = sim.CompensatedPumpSupply(set_pressure_pa=SUPPLY, max_flow_m3_s=65e-3 / 60, compensator_band_pa=0.5e6,
                                     hose_volume_m3=0.5e-3, relief_pressure_pa=17e6)
    t_eval = np.linspace(0.0, 0.5, 501)
    run = two_cylinders(1.0, 1.0, supply=pump, t_eval=t_eval)
    window = (t_eval > 0.1) & (t_eval < 0.5)
    demand_at_setting = 2 * AP * steady_extension_velocity()  # what the valves would take at 14.5 MPa
    assert demand_at_setting > 10 * pump.max_flow_m3_s
    assert np.all(run.supply_pressure_pa[window] < pump.set_pressure_pa - pump.compensator_band_pa)
    total = run.valve_supply_flow_m3_s[:, window].sum(axis=0)
    np.testing.assert_allclose(total, pump.max_flow_m3_s, rtol=0.02)
    # Equal cylinders, equal loads: the flow splits evenly, v = Q_max / (2 A_p).
    np.testing.assert_allclose(run.velocity_m_s[:, window], pump.max_flow_m3_s / (2 * AP), rtol=0.02)
    assert np.all(run.position_m[:, -1] < STROKE_ARM)


def test_compensated_pump_holds_setting_below_max_flow():
    # One slightly opened valve asks for less than Q_max: the compensator holds p_s within its band.
    pump = sim.CompensatedPumpSupply(max_flow_m3_s=65e-3 / 60)
    t_eval = np.linspace(0.0, 0.3, 301)
    run = two_cylinders(0.0, 0.1, supply=pump, t_eval=t_eval)
    window = t_eval > 0.1
    ps = run.supply_pressure_pa[window]
    assert np.all(ps < pump.set_pressure_pa) and np.all(ps > pump.set_pressure_pa - pump.compensator_band_pa)
    np.testing.assert_allclose(run.pump_flow_m3_s[window], run.valve_supply_flow_m3_s[:, window].sum(axis=0),
                               rtol=1e-3)


# --------------------------------------------------------------------------- energy conservation
def test_free_oscillation_conserves_exact_stored_energy():
    """Closed valve, no leakage (c = 0), no friction (mu = 0): a lossless oil spring.

    With dp/dt = -beta/V dV/dt a trapped oil mass follows V = V0 exp(-p/beta);
    the work -int p dV stored in it is U = V [beta (exp(p/beta) - 1) - p]
    (-> V p^2 / (2 beta) for p << beta).  Mechanical power (p_A A_p - p_B A_a)
    xdot = -(dU_A + dU_B)/dt, so E = M xdot^2/2 + F_L x + U_A + U_B is exact
    for the equations integrated.  The naive V p^2/(2 beta) is not: it
    drifts by ~1e-3 here.
    """
    mass, load = 5000.0, 2e3
    t_eval = np.linspace(0.0, 1.0, 20001)
    run = sim.simulate_single_cylinder(
        valve_command=0.0, t_end_s=1.0, t_eval_s=t_eval, piston_rod_mass_kg=mass, load_force_n=load,
        radial_clearance_m=0.0, dynamic_viscosity_pa_s=0.0, initial_position_m=0.135, initial_velocity_m_s=0.05,
        initial_head_pressure_pa=10e6, initial_rod_pressure_pa=10e6, method="LSODA", rtol=1e-10,
        atol=[1e-13, 1e-11, 1e-4, 1e-4])
    x, v = run.position_m, run.velocity_m_s
    v_a = 40e-6 + AP * x
    v_b = 40e-6 + AA * (STROKE_ARM - x)

    def stored(volume, p):
        return volume * (BETA * np.expm1(p / BETA) - p)

    kinetic = 0.5 * mass * v**2
    oil = stored(v_a, run.head_pressure_pa) + stored(v_b, run.rod_pressure_pa)
    energy = kinetic + load * x + oil
    # Relative to the stored energy (the load potential's datum is arbitrary).
    scale = kinetic[0] + oil[0]
    drift = np.max(np.abs(energy - energy[0])) / scale
    naive = kinetic + load * x + (v_a * run.head_pressure_pa**2 + v_b * run.rod_pressure_pa**2) / (2 * BETA)
    naive_drift = np.max(np.abs(naive - naive[0])) / scale
    print(f"\nfree oscillation: exact-invariant drift {drift:.2e}, naive V p^2/2beta drift {naive_drift:.2e}")
    assert drift < 1e-6
    assert naive_drift > 100 * drift
    # A real oscillation: kinetic energy swings through zero and back, no cavitation, no relief.
    assert kinetic.min() < 1e-3 * kinetic.max() and kinetic.max() > 0.1 * scale
    assert run.head_pressure_pa.min() > 1e6 and run.rod_pressure_pa.max() < 35e6


# --------------------------------------------------------------------------- pressure limits
def overrunning_command(t):
    """Open to 30 % extend over 10 ms, hold, close over 2 ms at 0.15 s."""
    if t < 0.01:
        return 0.3 * t / 0.01
    if t < 0.15:
        return 0.3
    if t < 0.152:
        return 0.3 * (0.152 - t) / 0.002
    return 0.0


def overrunning_run(relief_pa):
    """200 kg driven out by a 40 kN aiding load: the meter-in side cavitates, closing spikes the rod side."""
    t_eval = np.linspace(0.0, 0.3, 3001)
    return sim.simulate_single_cylinder(
        valve_command=overrunning_command, t_end_s=0.3, t_eval_s=t_eval, piston_rod_mass_kg=200.0,
        load_force_n=-40e3, relief_pressure_pa=relief_pa, initial_rod_pressure_pa=40e3 / AA, max_step_s=1e-3)


def test_cavitation_and_relief_limits():
    relief, gradient = 20e6, (65e-3 / 60) / 1e6
    vapour = -1e5
    limited = overrunning_run(relief)
    unlimited = overrunning_run(1e12)
    # Cavitation happens (head pressure reaches the vapour pressure) but never goes below it,
    # to within the solver's 1 Pa absolute pressure tolerance.
    assert limited.head_pressure_pa.min() < vapour + 1e3
    assert limited.head_pressure_pa.min() >= vapour - 1.0
    assert limited.rod_pressure_pa.min() >= vapour - 1.0
    # Without relief the closing spike far exceeds the setting; with it, the peak stays below the
    # relief's static characteristic at the largest rod-side flow: p_crack + A_a v_max / g.
    assert unlimited.rod_pressure_pa.max() > 1.5 * relief
    bound = relief + AA * limited.velocity_m_s.max() / gradient
    assert relief < limited.rod_pressure_pa.max() <= bound
    assert bound - relief < 0.15 * relief
