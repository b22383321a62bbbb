"""The design file: TOML in, frozen dataclasses out, SI units inside.

The file is read once, at the edge, by :func:`excavator_sizing.load_design`
(:func:`excavator_sizing.validation.load_design`): this module parses it (:func:`parse_design`),
converts to SI and checks every key on its own and against the others; the checks that need the
arm's kinematics or the soil model (joint ranges, linkage closure, dead points, the wedge force)
are one layer up, in :mod:`excavator_sizing.validation`, so the imports run one way
(design <- kinematics, soil <- validation).  Every key carries its unit in its name
(``length_mm``, ``pressure_mpa``).  Any problem raises one :class:`DesignError` whose message
names the dotted key and says what would fix it.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from .resources import data_path

REFERENCE_DESIGN = data_path("designs", "jkuat-backhoe.toml")
JOINTS = ("boom", "arm", "bucket")
HP_W = 745.699872


class DesignError(ValueError):
    """A design file that cannot be used; the message names the key and the fix."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}" if key else message)


# ----------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class Link:
    """A rigid link (thesis Tables 6.1-6.3)."""

    length_m: float
    com_from_distal_pin_m: float
    com_angle_rad: float
    mass_kg: float
    inertia_kg_m2: float


@dataclass(frozen=True)
class Links:
    boom: Link
    arm: Link
    bucket: Link

    def __iter__(self):
        return iter((self.boom, self.arm, self.bucket))


@dataclass(frozen=True)
class Pin:
    """A pin in the frame of the body it sits on (``linkage`` pins carry no coordinates)."""

    body: str
    x_m: float = 0.0
    y_m: float = 0.0


@dataclass(frozen=True)
class Cylinder:
    """A single-rod double-acting cylinder (thesis Table 4.1) and its two pins."""

    name: str
    bore_m: float
    rod_m: float
    barrel_length_m: float
    rod_length_m: float
    stroke_m: float
    piston_length_m: float
    end_cap_head_m: float
    end_cap_rod_m: float
    bracket_head_m: float
    bracket_rod_m: float
    piston_rod_mass_kg: float
    radial_clearance_m: float
    head_dead_volume_m3: float
    rod_dead_volume_m3: float
    barrel_pin: Pin
    rod_pin: Pin
    #: counterbalance (load-holding) valve setting [Pa] on the port that meters an overrunning load; 0: none
    counterbalance_setting_pa: float = 0.0
    #: cylinders working in parallel on this function (``cylinders.<j>.count``; read by ``specs``)
    count: int = 1

    @property
    def closed_length_m(self) -> float:
        """Pin-to-pin length fully retracted [m] (brackets + end caps + barrel)."""
        return (self.bracket_head_m + self.end_cap_head_m + self.barrel_length_m
                + self.end_cap_rod_m + self.bracket_rod_m)

    @property
    def extended_length_m(self) -> float:
        """Pin-to-pin length fully extended [m]."""
        return self.closed_length_m + self.stroke_m

    @property
    def piston_area_m2(self) -> float:
        return math.pi * self.bore_m ** 2 / 4.0

    @property
    def annulus_area_m2(self) -> float:
        return math.pi * (self.bore_m ** 2 - self.rod_m ** 2) / 4.0


@dataclass(frozen=True)
class Cylinders:
    boom: Cylinder
    arm: Cylinder
    bucket: Cylinder

    def __iter__(self):
        return iter((self.boom, self.arm, self.bucket))


@dataclass(frozen=True)
class Linkage:
    """Bucket four-bar D-L-K-G: L fixed on the arm, G fixed on the bucket."""

    arm_pin_m: tuple[float, float]
    bucket_pin_m: tuple[float, float]
    side_link_m: float
    coupler_m: float


@dataclass(frozen=True)
class Joints:
    """Joint-range rule: a nominal pose per joint, optional explicit ranges [rad]."""

    min_transmission_angle_rad: float
    nominal_rad: tuple[float, float, float]
    explicit_ranges_rad: tuple  # per joint: (min, max) or None


@dataclass(frozen=True)
class Pump:
    supply_pressure_pa: float
    max_pressure_pa: float
    max_flow_m3_s: float
    max_speed_rpm: float
    efficiency: float


@dataclass(frozen=True)
class Valves:
    discharge_coefficient: float
    port_radius_m: float
    max_flow_m3_s: float
    max_pressure_pa: float
    dead_band_m: float


@dataclass(frozen=True)
class Fluid:
    bulk_modulus_pa: float
    density_kg_m3: float
    dynamic_viscosity_pa_s: float
    vapour_pressure_pa: float


@dataclass(frozen=True)
class Engine:
    rated_power_w: float


@dataclass(frozen=True)
class Soil:
    model: str
    critical_force_n: float
    soil_tool_friction_rad: float
    rake_angle_rad: float
    internal_friction_rad: float
    cutting_angle_rad: float | None
    cohesion_pa: float
    bulk_density_kg_m3: float
    bucket_width_m: float
    cut_depth_m: float
    swept_volume_m3: float
    edge_angle_rad: float
    direction: str = "against-travel"
    engagement_speed_m_s: float = 5.0e-3
    #: the soils-table entry the four soil properties came from (``soil.name``), or None
    name: str | None = None


@dataclass(frozen=True)
class Duty:
    cycle_time_s: float
    initial_cycle_time_s: float
    samples: int
    profile: str
    digging_cases: tuple[str, ...]


@dataclass(frozen=True)
class Sizing:
    bore_catalogue: str
    port_catalogue: str
    pressure_area_rule: str
    valve_flow_margin: float
    buckling_safety_factor: float
    rod_elastic_modulus_pa: float
    power_basis: str
    mechanical_power_convention: str = "positive"
    port_model: str = "two-edge"
    holding_speed_m_s: float = 1.0e-5
    counterbalance_ratio: float = 1.3


# ---- spec-sheet keys (issue 9): [machine], [relief], [pins], cylinders.<j>.count


@dataclass(frozen=True)
class Machine:
    """The carrier: boom foot height above level ground; optional mass and centre of gravity for tipping."""

    boom_foot_height_m: float
    mass_kg: float | None = None         # carrier without boom, arm and bucket
    cog_x_m: float | None = None         # its centre of gravity, horizontal from A (base frame x)
    tipping_line_x_m: float | None = None  # the tipping line (wheels or stabilisers on the bucket side), from A


@dataclass(frozen=True)
class Relief:
    """Relief settings: working (main relief) and holding (port relief) pressure [Pa]."""

    working_pressure_pa: float
    holding_pressure_pa: float


@dataclass(frozen=True)
class Pins:
    """Pin sizing rule: allowable shear stress [Pa] and shear planes per pin."""

    allowable_shear_stress_pa: float
    shear_planes: int


@dataclass(frozen=True)
class Design:
    """A whole machine, in SI units."""

    name: str
    title: str
    assumptions: tuple[str, ...]
    gravity_m_s2: float
    links: Links
    joints: Joints
    linkage: Linkage | None
    cylinders: Cylinders
    pump: Pump
    valves: Valves
    fluid: Fluid
    engine: Engine
    soil: Soil
    duty: Duty
    sizing: Sizing
    source: str = ""
    sha256: str = ""
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    #: joint ranges [rad], (3, 2) as nested tuples, computed once at load time (kinematics.joint_ranges)
    ranges_rad: tuple = field(default=(), repr=False, compare=False)
    #: the design declares itself the thesis's machine (``design.thesis_reference``): only then is it
    #: compared with the thesis's printed results
    thesis_reference: bool = False
    machine: Machine | None = None
    relief: Relief | None = None
    pins: Pins | None = None
    #: dotted keys the file lets go beyond their plausible range (design.allow_out_of_range)
    allow_out_of_range: tuple[str, ...] = ()


# ----------------------------------------------------------------------------- schema

REQUIRED = object()


#: Work bound of duty.samples, from the measured cost of ``excavator-size size`` (benchmarks/bench_samples.py,
#: 2-core shared machine): about 11.6 kB of peak memory and 0.05 ms per sample over the sized cases (8 free-space
#: and the digging cases at both bores sets, ~50 columns of float64 each). 100 000 samples: ~1.2 GB, ~5 s.
SAMPLE_BYTES = 11.6e3
SAMPLE_SECONDS = 5.0e-5
MAX_SAMPLES = 100_000
#: above this many samples a command says what the run will cost before it starts
ANNOUNCE_SAMPLES = 20_000


@dataclass(frozen=True)
class F:
    """One key of the schema: kind, factor to SI, validity bounds, plausible range, default.

    ``gt``/``ge``/``lt``/``le`` are hard validity bounds in the file's unit (outside them the key has
    no meaning). ``range`` is the plausible span ``(low, high)`` in the file's unit for a
    backhoe-class machine (mini to mid-size backhoes and excavators), with ``why`` its reason; it is
    checked after conversion to SI. ``overridable``: a real machine could go beyond the range, so
    the key may be listed in ``design.allow_out_of_range``. ``slips``: likely unit slips as
    ``(factor, what)`` pairs: when ``value * factor`` lies in the range, the message suggests it.
    """

    kind: str = "float"  # float | int | str | name | pin | point | strlist | cases | keylist
    scale: float = 1.0
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    default: Any = REQUIRED
    choices: tuple[str, ...] = ()
    hint: str = ""
    range: tuple[float, float] | None = None
    why: str = ""
    unit: str = ""
    overridable: bool = False
    slips: tuple[tuple[float, str], ...] = ()


def _spec(base: F, lo: float, hi: float, why: str, overridable: bool = False, **kw) -> F:
    """``base`` with the plausible range ``[lo, hi]`` (file unit) and its reason."""
    return dataclasses.replace(base, range=(lo, hi), why=why, overridable=overridable, **kw)


MM = 1e-3
DEG = math.pi / 180.0
M_AS_MM = ((1e3, "the value looks like metres"),)
POS_MM = F(scale=MM, gt=0.0, hint="a positive length in millimetres", unit="mm", slips=M_AS_MM)
NONNEG_MM = F(scale=MM, ge=0.0, hint="a length in millimetres, 0 or more", unit="mm", slips=M_AS_MM)
ANGLE = F(scale=DEG, ge=-360.0, le=360.0, hint="an angle in degrees", unit="deg")
MPA_SLIPS = ((0.1, "the value looks like bar"), (1e-6, "the value looks like pascals"))
LMIN_SLIPS = ((6e4, "the value looks like m3/s"),)

LINK = {
    "length_mm": _spec(POS_MM, 100.0, 10000.0, "a 0.1 m micro-excavator bucket to a 10 m mid-size boom", True),
    "com_from_distal_pin_mm": _spec(NONNEG_MM, 0.0, 10000.0, "within the longest link", True),
    "com_angle_deg": _spec(ANGLE, -180.0, 180.0, "an angle about the pin: one turn"),
    "mass_kg": F(gt=0.0, hint="a positive mass in kg", unit="kg", range=(1.0, 20000.0),
                 why="a 1 kg micro bucket to a 20 t mid-size boom", overridable=True,
                 slips=((1e3, "the value looks like tonnes"),)),
    "inertia_kg_m2": F(gt=0.0, hint="a positive centroidal inertia in kg m2", unit="kg m2", range=(1e-3, 2e5),
                       why="m L^2 / 12 of the lightest and heaviest links above", overridable=True),
}
DEAD_VOLUME_WHY = ("a port drilling alone to 50 L of hose and pipe (below 1 cm3 the chamber is so stiff that the "
                   "coupled simulation cannot step)")
CYLINDER = {
    "bore_mm": _spec(POS_MM, 10.0, 400.0, "the smallest to the largest bore of mini to mid-size excavator cylinders", True),
    "rod_mm": _spec(POS_MM, 5.0, 300.0, "rods of the bores above", True),
    "barrel_length_mm": _spec(POS_MM, 20.0, 6000.0, "barrels of the cylinders above", True),
    "rod_length_mm": _spec(POS_MM, 20.0, 6000.0, "rods of the cylinders above", True),
    "stroke_mm": _spec(POS_MM, 10.0, 6000.0, "strokes of the cylinders above", True),
    "piston_length_mm": _spec(POS_MM, 5.0, 500.0, "pistons of the bores above", True),
    "end_cap_head_mm": _spec(NONNEG_MM, 0.0, 1000.0, "end caps of the cylinders above", True),
    "end_cap_rod_mm": _spec(NONNEG_MM, 0.0, 1000.0, "end caps of the cylinders above", True),
    "bracket_head_mm": _spec(NONNEG_MM, 0.0, 1000.0, "clevis and eye brackets of the cylinders above", True),
    "bracket_rod_mm": _spec(NONNEG_MM, 0.0, 1000.0, "clevis and eye brackets of the cylinders above", True),
    "piston_rod_mass_kg": F(gt=0.0, hint="a positive mass in kg", unit="kg", range=(0.05, 5000.0),
                            why="steel piston and rod of the smallest and largest cylinders above", overridable=True),
    "radial_clearance_um": F(scale=1e-6, gt=0.0, le=1000.0, hint="a clearance in micrometres", unit="um",
                             range=(0.5, 500.0), why="a lapped fit to a worn, leaking piston",
                             slips=((1e3, "the value looks like millimetres"), (1e6, "the value looks like metres"))),
    "head_dead_volume_cm3": F(scale=1e-6, gt=0.0, hint="a positive volume in cm3 (a real chamber is never empty)",
                              unit="cm3", range=(1.0, 50000.0), why=DEAD_VOLUME_WHY, overridable=True,
                              slips=((1e6, "the value looks like m3"),)),
    "rod_dead_volume_cm3": F(scale=1e-6, gt=0.0, hint="a positive volume in cm3", unit="cm3", range=(1.0, 50000.0),
                             why=DEAD_VOLUME_WHY, overridable=True, slips=((1e6, "the value looks like m3"),)),
    "counterbalance_setting_mpa": F(scale=1e6, ge=0.0, le=100.0, default=0.0, unit="MPa", range=(0.0, 50.0),
                                    why="0 (no valve) to above the highest load pressure of mobile hydraulics",
                                    overridable=True, slips=MPA_SLIPS,
                                    hint="a pressure in MPa (0: no counterbalance valve on this cylinder)"),
    "barrel_pin": F(kind="pin"),
    "rod_pin": F(kind="pin"),
    "count": F(kind="int", ge=1, le=4, default=1, hint="a whole number of cylinders in parallel, 1 to 4", unit="",
               range=(1, 4), why="one cylinder per function, or a pair (booms of larger machines)"),
}
JOINT_RANGE = {
    "nominal_deg": F(scale=DEG, ge=-360.0, le=360.0, unit="deg", range=(-360.0, 360.0), why="one turn either way",
                     hint="an angle in degrees of a pose inside the joint's working range (it selects the assembly branch)"),
    "min_deg": F(scale=DEG, ge=-360.0, le=360.0, default=None, hint="an angle in degrees", unit="deg",
                 range=(-360.0, 360.0), why="one turn either way"),
    "max_deg": F(scale=DEG, ge=-360.0, le=360.0, default=None, hint="an angle in degrees", unit="deg",
                 range=(-360.0, 360.0), why="one turn either way"),
}
#: pin and linkage-point coordinates [mm]: within the reach of a mid-size machine
COORD = F(scale=MM, hint="a coordinate in millimetres", unit="mm", range=(-10000.0, 10000.0),
          why="within 10 m of the body's origin (the longest link)", overridable=True)
SCHEMA: dict[str, Any] = {
    "design": {
        "name": F(kind="name", hint="a short name used for the report folder"),
        "title": F(kind="str", default=""),
        "assumptions": F(kind="strlist", default=()),
        "thesis_reference": F(kind="bool", default=False),
        "allow_out_of_range": F(kind="keylist", default=()),
    },
    "environment": {"gravity_m_s2": F(gt=0.0, default=9.81, hint="gravity in m/s2, e.g. 9.81", unit="m/s2",
                                      range=(9.76, 9.84), why="the Earth's surface, pole to equator and altitude")},
    "links": {j: LINK for j in JOINTS},
    "joints": {
        "min_transmission_angle_deg": F(scale=DEG, gt=0.0, lt=90.0, default=40.0, unit="deg", range=(5.0, 85.0),
                                        why="below 5 deg the force grows without bound; 90 deg leaves no range",
                                        hint="an angle between 0 and 90 degrees"),
        **{j: JOINT_RANGE for j in JOINTS},
    },
    "linkage": ("optional", {
        "arm_pin": F(kind="point"),
        "bucket_pin": F(kind="point"),
        "side_link_mm": _spec(POS_MM, 10.0, 3000.0, "four-bar links of micro to mid-size buckets", True),
        "coupler_mm": _spec(POS_MM, 10.0, 3000.0, "four-bar links of micro to mid-size buckets", True),
    }),
    "cylinders": {j: CYLINDER for j in JOINTS},
    "pump": {
        "supply_pressure_mpa": F(scale=1e6, gt=0.0, le=100.0, hint="a pressure in MPa, e.g. 14.5", unit="MPa",
                                 range=(1.0, 45.0), why="mobile hydraulics run from a few MPa to 35-42 MPa",
                                 overridable=True, slips=MPA_SLIPS),
        "max_pressure_mpa": F(scale=1e6, gt=0.0, le=100.0, hint="a pressure in MPa", unit="MPa", range=(1.0, 50.0),
                              why="pump ratings of mobile hydraulics", overridable=True, slips=MPA_SLIPS),
        "max_flow_l_min": F(scale=1e-3 / 60.0, gt=0.0, hint="a flow in L/min", unit="L/min", range=(1.0, 1500.0),
                            why="a micro-excavator's gear pump to the twin pumps of a mid-size machine",
                            overridable=True, slips=LMIN_SLIPS),
        "max_speed_rpm": F(gt=0.0, hint="a speed in rpm", unit="rpm", range=(300.0, 6000.0),
                           why="engine-driven pumps, idle to the fastest gear pumps", overridable=True),
        "efficiency": F(gt=0.0, le=1.0, default=0.85, hint="a fraction in (0, 1]", unit="-", range=(0.3, 1.0),
                        why="a worn gear pump to an ideal one", slips=((0.01, "the value looks like a percentage"),)),
    },
    "valves": {
        "discharge_coefficient": F(gt=0.0, le=1.0, hint="a discharge coefficient with 0 < C_d <= 1, e.g. 0.61",
                                   unit="-", range=(0.4, 1.0), why="sharp-edged to well-rounded orifices"),
        "port_diameter_mm": _spec(POS_MM, 0.5, 100.0, "pilot orifices to the main spools of a mid-size machine", True),
        "max_flow_l_min": F(scale=1e-3 / 60.0, gt=0.0, hint="a flow in L/min", unit="L/min", range=(1.0, 1500.0),
                            why="as the pump flow", overridable=True, slips=LMIN_SLIPS),
        "max_pressure_mpa": F(scale=1e6, gt=0.0, hint="a pressure in MPa", unit="MPa", range=(1.0, 70.0),
                              why="ratings of mobile directional valves", overridable=True, slips=MPA_SLIPS),
        "dead_band_mm": _spec(dataclasses.replace(NONNEG_MM, default=0.0, hint="a length in mm, 0 or more"),
                              0.0, 20.0, "spool overlap of mobile valves"),
    },
    "fluid": {
        "bulk_modulus_mpa": F(scale=1e6, gt=0.0, hint="a bulk modulus in MPa, e.g. 1600", unit="MPa", range=(100.0, 4000.0),
                              why="aerated mineral oil to water-glycol fluids",
                              slips=((1e3, "the value looks like GPa"), (1e-6, "the value looks like pascals"))),
        "density_kg_m3": F(gt=0.0, hint="a density in kg/m3, e.g. 850", unit="kg/m3", range=(600.0, 1400.0),
                           why="light mineral oils to phosphate esters", slips=((1e3, "the value looks like g/cm3"),)),
        "dynamic_viscosity_pa_s": F(gt=0.0, lt=10.0, hint="a dynamic viscosity in Pa s", unit="Pa s", range=(1e-4, 2.0),
                                    why="hot thin oil to cold-start oil", slips=((1e-3, "the value looks like mPa s (cP)"),)),
        "vapour_pressure_kpa": F(scale=1e3, ge=-101.325, le=0.0, default=-100.0, unit="kPa", range=(-101.325, 0.0),
                                 why="gauge: absolute vacuum to atmospheric",
                                 hint="a gauge pressure in kPa between -101.325 and 0"),
    },
    "engine": {"rated_power_hp": F(scale=HP_W, gt=0.0, hint="a power in hp, e.g. 6.5", unit="hp", range=(0.5, 500.0),
                                   why="a walk-behind power pack to a mid-size excavator's engine", overridable=True,
                                   slips=((1e-3 / HP_W, "the value looks like watts"),))},
    "soil": {
        "name": F(kind="str", default=None),
        "model": F(kind="str", choices=("critical-force", "wedge"), default="critical-force"),
        "critical_force_kn": F(scale=1e3, ge=0.0, default=0.0, hint="a force in kN, 0 or more", unit="kN",
                               range=(0.0, 500.0), why="breakout forces of micro to mid-size buckets", overridable=True,
                               slips=((1e-3, "the value looks like newtons"),)),
        "soil_tool_friction_deg": F(scale=DEG, ge=0.0, lt=90.0, hint="an angle in [0, 90) degrees", unit="deg",
                                    range=(0.0, 50.0), why="steel on soil: smooth clay to rough gravel"),
        "rake_angle_deg": F(scale=DEG, ge=0.0, lt=180.0, hint="an angle in [0, 180) degrees", unit="deg",
                            range=(0.0, 179.0), why="below the pole of Eqs 3.35-3.37"),
        "internal_friction_deg": F(scale=DEG, ge=0.0, lt=90.0, hint="an angle in [0, 90) degrees", unit="deg",
                                   range=(0.0, 60.0), why="soft clay to dense angular gravel"),
        "cutting_angle_deg": F(scale=DEG, gt=-90.0, lt=90.0, default=None, hint="an angle in (-90, 90) degrees",
                               unit="deg", range=(-89.0, 89.0), why="inside the validity bounds"),
        "cohesion_kpa": F(scale=1e3, ge=0.0, hint="a cohesion in kPa, 0 or more", unit="kPa", range=(0.0, 1000.0),
                          why="dry sand to hard clay", slips=((1e-3, "the value looks like pascals"),)),
        "bulk_density_kg_m3": F(gt=0.0, hint="a density in kg/m3", unit="kg/m3", range=(300.0, 3000.0),
                                why="peat to broken rock", slips=((1e3, "the value looks like t/m3"),)),
        "bucket_width_mm": _spec(POS_MM, 100.0, 3000.0, "micro-excavator to wide ditching buckets", True),
        "cut_depth_mm": _spec(POS_MM, 1.0, 3000.0, "a skim to a bucket-deep cut", True),
        "swept_volume_m3": F(ge=0.0, default=0.0, hint="a volume in m3, 0 or more", unit="m3", range=(0.0, 10.0),
                             why="up to several heaped buckets of a mid-size machine", overridable=True,
                             slips=((1e-3, "the value looks like litres"),)),
        "edge_angle_deg": F(scale=DEG, ge=-180.0, le=180.0, default=0.0, hint="an angle in degrees", unit="deg",
                            range=(-180.0, 180.0), why="one turn"),
        "direction": F(kind="str", choices=("against-travel", "bucket-fixed"), default="against-travel"),
        "engagement_speed_mm_s": F(scale=MM, gt=0.0, le=1000.0, default=5.0, unit="mm/s", range=(0.1, 500.0),
                                   why="a creeping tip to a fast cut",
                                   hint="a tip speed in mm/s above which the full digging force acts, e.g. 5"),
    },
    "duty": {
        "cycle_time_s": F(ge=0.01, le=3600.0, hint="a time in seconds from 1 to 600, e.g. 10", unit="s",
                          range=(1.0, 600.0), why="a fast 1 s swing to a 10 min careful cycle", overridable=True),
        "initial_cycle_time_s": F(ge=0.01, le=3600.0, default=None, hint="a time in seconds from 1 to 600", unit="s",
                                  range=(1.0, 600.0), why="as duty.cycle_time_s", overridable=True),
        "samples": F(kind="int", ge=11, le=MAX_SAMPLES, default=1001, unit="samples", range=(11, MAX_SAMPLES),
                     why=f"memory and time: about {SAMPLE_BYTES / 1e3:.0f} kB and {SAMPLE_SECONDS * 1e6:.0f} us per sample "
                         f"over the sized cases, so {MAX_SAMPLES} samples hold about "
                         f"{MAX_SAMPLES * SAMPLE_BYTES / 1e9:.1f} GB",
                     hint=f"a whole number from 11 to {MAX_SAMPLES} (the bound holds about "
                          f"{MAX_SAMPLES * SAMPLE_BYTES / 1e9:.0f} GB while sizing)"),
        "profile": F(kind="str", choices=("quintic", "cubic", "trapezoidal"), default="quintic"),
        "digging_cases": F(kind="cases", default=("EEE",)),
    },
    "sizing": {
        "bore_catalogue": F(kind="str", choices=("imperial", "iso3320"), default="imperial"),
        "port_catalogue": F(kind="str", choices=("imperial", "metric"), default="imperial"),
        "pressure_area_rule": F(kind="str", choices=("working", "full"), default="working"),
        "valve_flow_margin": F(ge=0.0, lt=1.0, default=0.10, hint="a fraction in [0, 1)", unit="-", range=(0.0, 0.9),
                               why="above 0.9 the valve must be ten times its demand",
                               slips=((0.01, "the value looks like a percentage"),)),
        "buckling_safety_factor": F(ge=1.0, default=3.5, hint="a factor of 1 or more", unit="-", range=(1.0, 20.0),
                                    why="usual design factors are 2 to 5", overridable=True),
        "rod_elastic_modulus_gpa": F(scale=1e9, gt=0.0, default=210.0, hint="a modulus in GPa", unit="GPa",
                                     range=(40.0, 250.0), why="magnesium and aluminium alloys to steels",
                                     slips=((1e-3, "the value looks like MPa"), (1e-9, "the value looks like pascals"))),
        "power_basis": F(kind="str", choices=("hydraulic", "mechanical"), default="hydraulic"),
        "mechanical_power_convention": F(kind="str", choices=("positive", "absolute"), default="positive"),
        "port_model": F(kind="str", choices=("two-edge", "single-orifice"), default="two-edge"),
        "holding_speed_mm_s": F(scale=MM, gt=0.0, le=100.0, default=0.01, unit="mm/s", range=(1e-4, 100.0),
                                why="a piston creeping on leakage to a slow working speed of 0.1 m/s",
                                hint="a piston speed in mm/s below which a cylinder counts as holding, e.g. 0.01"),
        "counterbalance_ratio": F(ge=1.0, le=3.0, default=1.3, unit="-", range=(1.0, 3.0),
                                  why="valve makers' 1.1 to 2, with margin",
                                  hint="counterbalance setting over the peak load-induced pressure, e.g. 1.3"),
    },
    # ---- spec-sheet keys (issue 9, excavator-size specs)
    "machine": ("optional", {
        "boom_foot_height_mm": F(scale=MM, gt=0.0, le=10000.0, unit="mm", range=(100.0, 5000.0), overridable=True,
                                 why="a low tractor backhoe to a mid-size excavator's upper structure", slips=M_AS_MM,
                                 hint="the boom foot pin's height above ground in mm, e.g. 1100"),
        "mass_kg": F(gt=0.0, le=100000.0, default=None, unit="kg", range=(50.0, 50000.0), overridable=True,
                     why="a micro-excavator's carrier to a mid-size excavator's",
                     slips=((1e3, "the value looks like tonnes"),),
                     hint="the carrier's mass in kg without boom, arm and bucket"),
        "cog_x_mm": F(scale=MM, ge=-20000.0, le=20000.0, default=None, unit="mm", range=(-10000.0, 10000.0),
                      why="within the footprint of a mid-size carrier", overridable=True, slips=M_AS_MM,
                      hint="the carrier's centre of gravity in mm, horizontal from the boom foot pin (base x)"),
        "tipping_line_x_mm": F(scale=MM, ge=-20000.0, le=20000.0, default=None, unit="mm", range=(-10000.0, 10000.0),
                               why="within the footprint of a mid-size carrier", overridable=True, slips=M_AS_MM,
                               hint="the tipping line in mm, horizontal from the boom foot pin (base x)"),
    }),
    "relief": ("optional", {
        "working_pressure_mpa": F(scale=1e6, gt=0.0, le=100.0, default=None, hint="a pressure in MPa, e.g. 14.5",
                                  unit="MPa", range=(1.0, 45.0), why="as pump.supply_pressure_mpa", overridable=True,
                                  slips=MPA_SLIPS),
        "holding_pressure_mpa": F(scale=1e6, gt=0.0, le=100.0, default=None, hint="a pressure in MPa, e.g. 17",
                                  unit="MPa", range=(1.0, 70.0), why="as valves.max_pressure_mpa", overridable=True,
                                  slips=MPA_SLIPS),
    }),
    "pins": ("optional", {
        "allowable_shear_stress_mpa": F(scale=1e6, gt=0.0, le=2000.0, hint="a stress in MPa, e.g. 100", unit="MPa",
                                        range=(10.0, 1000.0), why="mild steel with a large factor to hardened pin steel",
                                        slips=((1e-6, "the value looks like pascals"),)),
        "shear_planes": F(kind="int", ge=1, le=2, default=2, hint="1 (single shear) or 2 (double shear, a clevis)",
                          unit="", range=(1, 2), why="single or double shear"),
    }),
}

BODIES = ("base", "boom", "arm", "bucket", "linkage")
NAME_RE = re.compile(r"[A-Za-z0-9._-]{1,100}")
CYLINDER_BODIES = {"boom": ("base", "boom"), "arm": ("boom", "arm"), "bucket": ("arm", "bucket")}


# ----------------------------------------------------------------------------- parsing


def _suggest(key: str, options) -> str:
    close = difflib.get_close_matches(key, list(options), n=1, cutoff=0.5)
    return f"; did you mean '{close[0]}'?" if close else f"; valid keys: {', '.join(sorted(options))}"


def show(value: Any) -> str:
    """A short, safe text of a file value for a one-line message (huge integers, long texts abbreviated)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        if abs(value) >= 10 ** 18:
            return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        text = repr(value)
        return text if len(text) <= 60 else text[:56] + "...'"
    if isinstance(value, list):
        return f"a list of {len(value)} items"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _slip(v: float, spec: F) -> str:
    """'; did you mean ...?' when a likely unit slip of ``v`` lands inside the plausible range, else ''."""
    if spec.range is None:
        return ""
    lo, hi = spec.range
    unit = f" {spec.unit}" if spec.unit and spec.unit != "-" else ""
    for factor, what in spec.slips:
        guess = v * factor
        if lo <= guess <= hi and guess != v:
            return f"; did you mean {guess:.6g}{unit}? ({what})"
    return ""


def number(value: Any, key: str, spec: F, allowed=frozenset()) -> float:
    """Check one numeric file value against its spec and return it in SI units.

    Validity bounds (``gt``/``ge``/``lt``/``le``) are checked in the file's unit and again after
    conversion to SI (a subnormal that rounds to 0, a huge value that overflows to inf); then the
    plausible ``range`` unless ``key`` is in ``allowed`` (``design.allow_out_of_range``).
    """
    hint = spec.hint or "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(key, f"expected a number, got {type(value).__name__} {show(value)}; give {hint}")
    try:
        v = float(value)
    except OverflowError:
        raise DesignError(key, f"got {show(value)}, beyond the range of a floating-point number; give {hint}") from None
    if not math.isfinite(v):
        raise DesignError(key, f"must be finite, got {show(value)}; give {hint}")
    unit = f" {spec.unit}" if spec.unit and spec.unit != "-" else ""
    for bound, ok, word in ((spec.gt, lambda b: v > b, ">"), (spec.ge, lambda b: v >= b, ">="),
                            (spec.lt, lambda b: v < b, "<"), (spec.le, lambda b: v <= b, "<=")):
        if bound is not None and not ok(bound):
            raise DesignError(key, f"must be {word} {bound:g}, got {show(value)}; give {hint}{_slip(v, spec)}")
    si = v * spec.scale
    if not math.isfinite(si) or (spec.gt is not None and not si > spec.gt * spec.scale):
        raise DesignError(key, f"{show(value)}{unit} is not representable in SI units (it {'overflows' if abs(v) > 1 else 'rounds to 0'}); "
                               f"give {hint}")
    if spec.range is not None and key not in allowed:
        lo, hi = spec.range
        if not lo * spec.scale <= si <= hi * spec.scale:
            message = (f"{show(value)}{unit} is outside the plausible range {lo:g} to {hi:g}{unit} for a backhoe-class "
                       f"machine ({spec.why})")
            message += _slip(v, spec)
            if spec.overridable:
                message += f"; if the machine really is beyond it, list \"{key}\" in design.allow_out_of_range"
            raise DesignError(key, message)
    return si


def _point(value: Any, key: str, allowed=frozenset()) -> tuple[float, float]:
    if not isinstance(value, dict):
        raise DesignError(key, "expected a table { x_mm = ..., y_mm = ... }")
    _reject_unknown(value, ("x_mm", "y_mm"), key)
    out = []
    for c in ("x_mm", "y_mm"):
        if c not in value:
            raise DesignError(f"{key}.{c}", "missing; give the coordinate in millimetres")
        out.append(number(value[c], f"{key}.{c}", COORD, allowed))
    return out[0], out[1]


def _pin(value: Any, key: str, allowed=frozenset()) -> Pin:
    if not isinstance(value, dict):
        raise DesignError(key, "expected a table { body = \"boom\", x_mm = ..., y_mm = ... }")
    _reject_unknown(value, ("body", "x_mm", "y_mm"), key)
    body = value.get("body")
    if not isinstance(body, str) or body not in BODIES:
        raise DesignError(f"{key}.body", f"must be one of {', '.join(BODIES)}, got {show(body)}")
    if body == "linkage":
        if "x_mm" in value or "y_mm" in value:
            raise DesignError(key, "a linkage pin is the joint K of the four-bar and takes no coordinates; remove x_mm and y_mm")
        return Pin(body="linkage")
    x, y = _point({k: v for k, v in value.items() if k != "body"}, key, allowed)
    return Pin(body=body, x_m=x, y_m=y)


def spec_of(dotted: str) -> F | None:
    """The :class:`F` spec of a dotted numeric key (pin and point coordinates included), or None."""
    node: Any = SCHEMA
    parts = dotted.split(".")
    for i, p in enumerate(parts):
        if isinstance(node, tuple):
            node = node[1]
        if isinstance(node, F):
            rest = parts[i:]
            if node.kind in ("pin", "point") and len(rest) == 1 and rest[0] in ("x_mm", "y_mm"):
                return COORD
            return None
        if not isinstance(node, dict) or p not in node:
            return None
        node = node[p]
    if isinstance(node, tuple):
        node = node[1]
    return node if isinstance(node, F) else None


def _allowed_out_of_range(raw: Any) -> frozenset:
    """Parse ``design.allow_out_of_range``: dotted keys whose plausible range a real machine may exceed."""
    key = "design.allow_out_of_range"
    table = raw.get("design") if isinstance(raw, dict) else None
    value = table.get("allow_out_of_range", []) if isinstance(table, dict) else []
    if not isinstance(value, list) or not all(isinstance(k, str) for k in value):
        raise DesignError(key, "expected a list of dotted keys, e.g. [\"engine.rated_power_hp\"]")
    for k in value:
        spec = spec_of(k)
        if spec is None or spec.range is None:
            raise DesignError(key, f"{show(k)} is not a numeric design key; give dotted keys such as \"cylinders.boom.bore_mm\"")
        if not spec.overridable:
            raise DesignError(key, f"{k} cannot go beyond its range {spec.range[0]:g} to {spec.range[1]:g} {spec.unit} "
                                   f"({spec.why}); remove it from the list")
    return frozenset(value)


MAX_DEPTH = 12


def check_depth(obj: Any, what: str, key: str = "") -> None:
    """Refuse tables or lists nested deeper than :data:`MAX_DEPTH` (no key of a design is deeper than 5)."""
    stack = [(obj, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise DesignError(key, f"{what} nests tables or lists more than {MAX_DEPTH} levels deep; "
                                   "no design or scenario key is deeper than 5")
        if isinstance(node, dict):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, depth + 1) for v in node)


def _reject_unknown(table: Mapping, valid, prefix: str) -> None:
    for k in table:
        if k not in valid:
            where = f"{prefix}.{k}" if prefix else k
            raise DesignError(where, "unknown key" + _suggest(k, valid))


def _parse(table: Any, schema: Mapping, prefix: str, allowed=frozenset()) -> dict:
    if not isinstance(table, dict):
        raise DesignError(prefix, f"expected a table, got {type(table).__name__}")
    _reject_unknown(table, schema, prefix)
    out = {}
    for k, spec in schema.items():
        key = f"{prefix}.{k}" if prefix else k
        optional = isinstance(spec, tuple) and spec[0] == "optional"
        sub = spec[1] if optional else spec
        if isinstance(sub, dict):
            if k not in table:
                if optional:
                    out[k] = None
                    continue
                raise DesignError(key, "missing table; add a [" + key + "] section (see the reference design: excavator-size init)")
            out[k] = _parse(table[k], sub, key, allowed)
            continue
        if k not in table:
            if sub.default is REQUIRED:
                raise DesignError(key, f"missing; give {sub.hint or 'a value'} (see the reference design: excavator-size init)")
            # a numeric default is given in the key's own unit, like a value in the file: to SI
            scaled = sub.kind == "float" and isinstance(sub.default, (int, float)) and not isinstance(sub.default, bool)
            out[k] = sub.default * sub.scale if scaled else sub.default
            continue
        v = table[k]
        if sub.kind in ("float",):
            out[k] = number(v, key, sub, allowed)
        elif sub.kind == "int":
            if isinstance(v, bool) or not isinstance(v, int):
                raise DesignError(key, f"expected a whole number, got {show(v)}; give {sub.hint}")
            out[k] = int(number(v, key, sub, allowed))
        elif sub.kind == "str":
            if not isinstance(v, str) or not v.strip():
                raise DesignError(key, f"expected a non-empty text, got {show(v)}")
            if sub.choices and v not in sub.choices:
                raise DesignError(key, f"must be one of {', '.join(sub.choices)}, got {show(v)}")
            out[k] = v
        elif sub.kind == "bool":
            if not isinstance(v, bool):
                raise DesignError(key, f"expected true or false, got {v!r}")
            out[k] = v
        elif sub.kind == "keylist":
            out[k] = tuple(sorted(allowed))
        elif sub.kind == "name":
            if not isinstance(v, str) or not NAME_RE.fullmatch(v) or v in (".", ".."):
                raise DesignError(key, f"must be a short name of letters, digits, '.', '_' or '-' (it names the report folder), got {show(v)}")
            out[k] = v
        elif sub.kind == "strlist":
            if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
                raise DesignError(key, "expected a list of texts")
            out[k] = tuple(v)
        elif sub.kind == "cases":
            if (not isinstance(v, list) or not v or not all(isinstance(c, str) and len(c) == 3 and set(c.upper()) <= {"E", "R"} for c in v)):
                raise DesignError(key, "expected a list of motion cases such as [\"EEE\", \"ERR\"] (E or R for boom, arm, bucket)")
            out[k] = tuple(c.upper() for c in v)
        elif sub.kind == "pin":
            out[k] = _pin(v, key, allowed)
        elif sub.kind == "point":
            out[k] = _point(v, key, allowed)
    return out


# ----------------------------------------------------------------------------- overrides


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE`` (VALUE in TOML syntax; bare words are taken as text)."""
    if "=" not in text:
        raise DesignError(text, "an override must read KEY=VALUE, e.g. cylinders.boom.bore_mm=57.15")
    key, value = text.split("=", 1)
    key, value = key.strip(), value.strip()
    if not key:
        raise DesignError(text, "an override must read KEY=VALUE")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    except RecursionError:
        raise DesignError(key, f"the value nests lists or tables more than {MAX_DEPTH} levels deep; give a number or a text") from None
    except ValueError:  # an integer of more than 4300 digits (int_max_str_digits)
        raise DesignError(key, "the value is an integer of more than 4300 digits; give a number in range") from None
    check_depth(parsed, "the value", key)
    return key, parsed


def apply_overrides(raw: dict, overrides) -> dict:
    """Return a copy of the raw TOML mapping with dotted-key overrides applied."""
    check_depth(raw, "the design")
    out = copy.deepcopy(raw)
    for item in overrides or ():
        key, value = parse_override(item) if isinstance(item, str) else item
        parts = key.split(".")
        node, schema, path = out, SCHEMA, []
        for p in parts[:-1]:
            path.append(p)
            sub = schema.get(p) if isinstance(schema, dict) else None
            if isinstance(sub, tuple):
                sub = sub[1]
            if isinstance(sub, F) and sub.kind in ("pin", "point"):
                sub = {"x_mm": F(), "y_mm": F(), **({"body": F(kind="str")} if sub.kind == "pin" else {})}
            if isinstance(sub, F):
                raise DesignError(".".join(path), "is a value, not a table; set it directly, e.g. --set " + ".".join(path) + "=VALUE")
            if not isinstance(sub, dict):
                raise DesignError(".".join(path), "unknown table" + _suggest(p, schema if isinstance(schema, dict) else {}))
            schema = sub
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise DesignError(".".join(path), "is a value in the design file, not a table; fix the file or set the key itself")
        last = parts[-1]
        if not isinstance(schema, dict) or last not in schema:
            raise DesignError(key, "unknown key" + _suggest(last, schema if isinstance(schema, dict) else {}))
        check_depth(value, "the value", key)
        node[last] = value
    return out


# ----------------------------------------------------------------------------- study keys and [uncertainty]

DISTRIBUTIONS = {"normal": ("mean", "sd"), "uniform": ("low", "high"), "triangular": ("low", "mode", "high")}
#: design keys a study must not vary: text and lists (vary their listed values instead where they have choices)
NOT_VARIABLE = {"design.name", "design.title", "design.assumptions", "duty.digging_cases"}


def key_spec(key: str) -> F:
    """The schema entry of a dotted design key (pins and points by coordinate: ``...barrel_pin.x_mm``)."""
    node: Any = SCHEMA
    parts = key.split(".")
    for i, p in enumerate(parts):
        if isinstance(node, tuple):
            node = node[1]
        if isinstance(node, F) and node.kind in ("pin", "point"):
            node = {"x_mm": F(scale=1e-3, hint="a coordinate in millimetres"),
                    "y_mm": F(scale=1e-3, hint="a coordinate in millimetres")}
        if not isinstance(node, dict) or p not in node:
            options = list(node) if isinstance(node, dict) else []
            close = difflib.get_close_matches(p, options, n=1, cutoff=0.5)
            hint = f"; did you mean '{'.'.join(parts[:i] + [close[0]])}'?" if close else ""
            raise DesignError(key, "unknown design key" + hint)
        node = node[p]
    if isinstance(node, tuple):
        node = node[1]
    if isinstance(node, dict) or (isinstance(node, F) and node.kind in ("pin", "point")):
        raise DesignError(key, "is a table, not a value; vary one of its keys, e.g. " + key + ".x_mm" if isinstance(node, F)
                          else "is a table, not a value; vary one of its keys")
    return node




@dataclass(frozen=True)
class Distribution:
    """An uncertain input: ``normal`` (mean, sd), ``uniform`` (low, high) or ``triangular`` (low, mode, high)."""

    key: str
    kind: str
    params: tuple

    def sample(self, rng) -> float:
        """One draw from ``rng`` (a numpy.random.Generator)."""
        if self.kind == "normal":
            return float(rng.normal(*self.params))
        if self.kind == "uniform":
            return float(rng.uniform(*self.params))
        lo, mode, hi = self.params
        return float(rng.triangular(lo, mode, hi))

    def describe(self) -> str:
        names = DISTRIBUTIONS[self.kind]
        return f"{self.kind}(" + ", ".join(f"{n}={v:g}" for n, v in zip(names, self.params)) + ")"


def parse_distribution(key: str, entry: Any, where: str = "uncertain") -> Distribution:
    spec = key_spec(key)
    if key in NOT_VARIABLE or spec.kind != "float":
        raise DesignError(f"{where}.{key}", f"is not a continuous numeric key ({spec.kind}); a distribution needs one")
    if not isinstance(entry, dict) or "dist" not in entry:
        raise DesignError(f"{where}.{key}", "give a table such as { dist = \"normal\", mean = 4.5, sd = 0.5 }")
    kind = entry["dist"]
    if kind not in DISTRIBUTIONS:
        raise DesignError(f"{where}.{key}.dist", f"must be one of {', '.join(DISTRIBUTIONS)}, got {kind!r}")
    names = DISTRIBUTIONS[kind]
    extra = set(entry) - set(names) - {"dist"}
    if extra:
        raise DesignError(f"{where}.{key}.{sorted(extra)[0]}", f"unknown parameter for {kind}; give {', '.join(names)}")
    params = []
    for n in names:
        if n not in entry:
            raise DesignError(f"{where}.{key}.{n}", f"missing; a {kind} distribution needs {', '.join(names)}")
        v = entry[n]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DesignError(f"{where}.{key}.{n}", f"must be a finite number, got {v!r}")
        params.append(float(v))
    if kind == "normal" and not params[1] > 0:
        raise DesignError(f"{where}.{key}.sd", f"must be > 0, got {params[1]:g}")
    if kind == "uniform" and not params[0] < params[1]:
        raise DesignError(f"{where}.{key}.high", f"must be greater than low ({params[0]:g}), got {params[1]:g}")
    if kind == "triangular" and not (params[0] <= params[1] <= params[2] and params[0] < params[2]):
        raise DesignError(f"{where}.{key}.mode", f"need low <= mode <= high with low < high, got {params[0]:g}, {params[1]:g}, {params[2]:g}")
    return Distribution(key, kind, tuple(params))


def _check_uncertainty(raw: Mapping) -> None:
    """The design file's optional ``[uncertainty]`` table (Monte Carlo inputs of ``explore``; not part
    of the machine): every entry a continuous key with a valid distribution."""
    table = raw.get("uncertainty")
    if table is None:
        return
    if not isinstance(table, dict):
        raise DesignError("uncertainty", "must be a table of KEY = { dist = ..., ... } (see README: study files)")
    for key, entry in table.items():
        parse_distribution(key, entry, "uncertainty")


# ----------------------------------------------------------------------------- build


SOILS_CSV = data_path("soils.csv")
#: the four soil keys ``soil.name`` fills from ``data/soils.csv`` (the CSV's columns carry the same names)
SOIL_TABLE_KEYS = ("cohesion_kpa", "bulk_density_kg_m3", "internal_friction_deg", "soil_tool_friction_deg")


def soil_table() -> dict[str, dict]:
    """The soils table ``data/soils.csv``: name -> {cohesion_kpa, bulk_density_kg_m3, ..., source}."""
    global _SOILS
    if _SOILS is None:
        import csv

        with open(SOILS_CSV, newline="", encoding="utf-8") as fh:
            _SOILS = {row["name"]: {**{k: float(row[k]) for k in SOIL_TABLE_KEYS}, "source": row["source"]}
                      for row in csv.DictReader(fh)}
    return _SOILS


_SOILS: dict | None = None


def _named_soil(raw: dict) -> dict:
    """Fill the four soil properties from ``soil.name``; a key also given explicitly must agree with the table."""
    soil = raw.get("soil")
    if not isinstance(soil, dict) or "name" not in soil:
        return raw
    name, table = soil["name"], soil_table()
    if not isinstance(name, str) or name not in table:
        raise DesignError("soil.name", f"unknown soil {name!r}; give one of {', '.join(sorted(table))} (data/soils.csv)")
    entry = table[name]
    for k in SOIL_TABLE_KEYS:
        if k in soil and (isinstance(soil[k], bool) or not isinstance(soil[k], (int, float)) or float(soil[k]) != entry[k]):
            raise DesignError(f"soil.{k}", f"{soil[k]!r} conflicts with soil.name = {name!r} ({entry[k]:g} in data/soils.csv); "
                                           f"remove soil.{k} or soil.name")
    raw = dict(raw)
    raw["soil"] = {**soil, **{k: entry[k] for k in SOIL_TABLE_KEYS}}
    return raw


def _build(raw: dict, source: str, digest: str) -> Design:
    check_depth(raw, "the design")
    raw = _named_soil(raw)
    _check_uncertainty(raw)  # [uncertainty]: Monte Carlo inputs of explore, kept in Design.raw, not parsed as the machine
    p = _parse({k: v for k, v in raw.items() if k != "uncertainty"}, SCHEMA, "", _allowed_out_of_range(raw))
    links = Links(*(Link(**{
        "length_m": p["links"][j]["length_mm"],
        "com_from_distal_pin_m": p["links"][j]["com_from_distal_pin_mm"],
        "com_angle_rad": p["links"][j]["com_angle_deg"],
        "mass_kg": p["links"][j]["mass_kg"],
        "inertia_kg_m2": p["links"][j]["inertia_kg_m2"],
    }) for j in JOINTS))
    cyls = []
    for j in JOINTS:
        c = p["cylinders"][j]
        key = f"cylinders.{j}"
        if c["rod_mm"] >= c["bore_mm"]:
            raise DesignError(f"{key}.rod_mm", f"the rod ({c['rod_mm']*1e3:g} mm) must be thinner than the bore ({c['bore_mm']*1e3:g} mm)")
        if c["stroke_mm"] + c["piston_length_mm"] > c["barrel_length_mm"] + 1e-12:
            raise DesignError(f"{key}.stroke_mm", "stroke + piston length must not exceed the barrel length; shorten the stroke or lengthen the barrel")
        if c["rod_length_mm"] < c["stroke_mm"]:
            raise DesignError(f"{key}.rod_length_mm", "the rod must be at least as long as the stroke")
        allowed = CYLINDER_BODIES[j]
        bodies = {c["barrel_pin"].body, c["rod_pin"].body}
        ok = bodies == set(allowed) or (j == "bucket" and bodies == {"arm", "linkage"})
        if not ok:
            extra = " or arm and linkage" if j == "bucket" else ""
            valid = set(allowed) | ({"linkage"} if j == "bucket" else set())
            wrong = "barrel_pin" if c["barrel_pin"].body not in valid else "rod_pin"
            raise DesignError(f"{key}.{wrong}.body", f"the {j} cylinder must join {allowed[0]} and {allowed[1]}{extra}; got {sorted(bodies)}")
        cyls.append(Cylinder(
            name=j, bore_m=c["bore_mm"], rod_m=c["rod_mm"], barrel_length_m=c["barrel_length_mm"],
            rod_length_m=c["rod_length_mm"], stroke_m=c["stroke_mm"], piston_length_m=c["piston_length_mm"],
            end_cap_head_m=c["end_cap_head_mm"], end_cap_rod_m=c["end_cap_rod_mm"],
            bracket_head_m=c["bracket_head_mm"], bracket_rod_m=c["bracket_rod_mm"],
            piston_rod_mass_kg=c["piston_rod_mass_kg"], radial_clearance_m=c["radial_clearance_um"],
            head_dead_volume_m3=c["head_dead_volume_cm3"], rod_dead_volume_m3=c["rod_dead_volume_cm3"],
            barrel_pin=c["barrel_pin"], rod_pin=c["rod_pin"],
            counterbalance_setting_pa=c["counterbalance_setting_mpa"], count=c["count"]))
    linkage = None
    if p["linkage"] is not None:
        lk = p["linkage"]
        linkage = Linkage(arm_pin_m=lk["arm_pin"], bucket_pin_m=lk["bucket_pin"],
                          side_link_m=lk["side_link_mm"], coupler_m=lk["coupler_mm"])
    if any(c.rod_pin.body == "linkage" or c.barrel_pin.body == "linkage" for c in cyls) and linkage is None:
        raise DesignError("linkage", "the bucket cylinder drives a linkage but there is no [linkage] table; add one (see excavator-size init)")
    ranges = []
    for j in JOINTS:
        r = p["joints"][j]
        if (r["min_deg"] is None) != (r["max_deg"] is None):
            missing = "max_deg" if r["max_deg"] is None else "min_deg"
            raise DesignError(f"joints.{j}.{missing}", "give both min_deg and max_deg, or neither (then the range is derived)")
        if r["min_deg"] is None:
            ranges.append(None)
        else:
            if r["min_deg"] >= r["max_deg"]:
                raise DesignError(f"joints.{j}.max_deg", "must be greater than min_deg")
            if not r["min_deg"] <= r["nominal_deg"] <= r["max_deg"]:
                raise DesignError(f"joints.{j}.nominal_deg", "must lie between min_deg and max_deg")
            ranges.append((r["min_deg"], r["max_deg"]))
    pump, val, fl, so, du, si = (p[k] for k in ("pump", "valves", "fluid", "soil", "duty", "sizing"))
    if pump["supply_pressure_mpa"] > pump["max_pressure_mpa"]:
        raise DesignError("pump.supply_pressure_mpa", "exceeds pump.max_pressure_mpa; lower the supply pressure or raise the pump rating")
    if so["rake_angle_deg"] + so["soil_tool_friction_deg"] + so["internal_friction_deg"] >= math.radians(179.0):
        raise DesignError("soil.rake_angle_deg", "rake + soil-tool friction + internal friction must stay below 179 deg "
                          "(Eqs 3.35-3.37 have a pole there); lower the rake angle")
    if so["model"] == "critical-force" and so["critical_force_kn"] <= 0.0:
        raise DesignError("soil.critical_force_kn", "must be > 0 with soil.model = \"critical-force\"; give the digging force in kN or use model = \"wedge\"")
    initial = du["initial_cycle_time_s"] if du["initial_cycle_time_s"] is not None else du["cycle_time_s"]
    design = Design(
        name=p["design"]["name"], title=p["design"]["title"] or p["design"]["name"],
        assumptions=p["design"]["assumptions"], gravity_m_s2=p["environment"]["gravity_m_s2"],
        links=links,
        joints=Joints(min_transmission_angle_rad=p["joints"]["min_transmission_angle_deg"],
                      nominal_rad=tuple(p["joints"][j]["nominal_deg"] for j in JOINTS),
                      explicit_ranges_rad=tuple(ranges)),
        linkage=linkage, cylinders=Cylinders(*cyls),
        pump=Pump(supply_pressure_pa=pump["supply_pressure_mpa"], max_pressure_pa=pump["max_pressure_mpa"],
                  max_flow_m3_s=pump["max_flow_l_min"], max_speed_rpm=pump["max_speed_rpm"],
                  efficiency=pump["efficiency"]),
        valves=Valves(discharge_coefficient=val["discharge_coefficient"], port_radius_m=val["port_diameter_mm"] / 2.0,
                      max_flow_m3_s=val["max_flow_l_min"], max_pressure_pa=val["max_pressure_mpa"],
                      dead_band_m=val["dead_band_mm"]),
        fluid=Fluid(bulk_modulus_pa=fl["bulk_modulus_mpa"], density_kg_m3=fl["density_kg_m3"],
                    dynamic_viscosity_pa_s=fl["dynamic_viscosity_pa_s"], vapour_pressure_pa=fl["vapour_pressure_kpa"]),
        engine=Engine(rated_power_w=p["engine"]["rated_power_hp"]),
        soil=Soil(model=so["model"], critical_force_n=so["critical_force_kn"],
                  soil_tool_friction_rad=so["soil_tool_friction_deg"], rake_angle_rad=so["rake_angle_deg"],
                  internal_friction_rad=so["internal_friction_deg"], cutting_angle_rad=so["cutting_angle_deg"],
                  cohesion_pa=so["cohesion_kpa"], bulk_density_kg_m3=so["bulk_density_kg_m3"],
                  bucket_width_m=so["bucket_width_mm"], cut_depth_m=so["cut_depth_mm"],
                  swept_volume_m3=so["swept_volume_m3"], edge_angle_rad=so["edge_angle_deg"],
                  direction=so["direction"], engagement_speed_m_s=so["engagement_speed_mm_s"], name=so["name"]),
        duty=Duty(cycle_time_s=du["cycle_time_s"], initial_cycle_time_s=initial, samples=du["samples"],
                  profile=du["profile"], digging_cases=du["digging_cases"]),
        sizing=Sizing(bore_catalogue=si["bore_catalogue"], port_catalogue=si["port_catalogue"],
                      pressure_area_rule=si["pressure_area_rule"], valve_flow_margin=si["valve_flow_margin"],
                      buckling_safety_factor=si["buckling_safety_factor"],
                      rod_elastic_modulus_pa=si["rod_elastic_modulus_gpa"], power_basis=si["power_basis"],
                      mechanical_power_convention=si["mechanical_power_convention"], port_model=si["port_model"],
                      holding_speed_m_s=si["holding_speed_mm_s"], counterbalance_ratio=si["counterbalance_ratio"]),
        source=source, sha256=digest, raw=raw, thesis_reference=p["design"]["thesis_reference"],
        allow_out_of_range=p["design"]["allow_out_of_range"],
        **_spec_keys(p),
    )
    return design


def _spec_keys(p: dict) -> dict:
    """[machine], [relief] and [pins] (issue 9): cross-checks and defaults."""
    out: dict = {}
    m = p["machine"]
    if m is not None:
        tip = {k: m[k] for k in ("mass_kg", "cog_x_mm", "tipping_line_x_mm")}
        given = [k for k, v in tip.items() if v is not None]
        if given and len(given) < 3:
            missing = next(k for k, v in tip.items() if v is None)
            raise DesignError(f"machine.{missing}", "tipping needs machine.mass_kg, machine.cog_x_mm and "
                              "machine.tipping_line_x_mm together; give all three or none (hydraulic limit only)")
        if given and tip["tipping_line_x_mm"] <= tip["cog_x_mm"]:
            raise DesignError("machine.tipping_line_x_mm",
                              f"the tipping line ({tip['tipping_line_x_mm']*1e3:g} mm) must lie on the bucket side of the "
                              f"carrier's centre of gravity ({tip['cog_x_mm']*1e3:g} mm), or the carrier tips unloaded")
        out["machine"] = Machine(boom_foot_height_m=m["boom_foot_height_mm"], mass_kg=tip["mass_kg"],
                                 cog_x_m=tip["cog_x_mm"], tipping_line_x_m=tip["tipping_line_x_mm"])
    r = p["relief"] or {"working_pressure_mpa": None, "holding_pressure_mpa": None}
    working = r["working_pressure_mpa"] if r["working_pressure_mpa"] is not None else p["pump"]["supply_pressure_mpa"]
    # the port relief defaults to the valve's rated pressure (the relief the simulation uses)
    holding = r["holding_pressure_mpa"] if r["holding_pressure_mpa"] is not None else p["valves"]["max_pressure_mpa"]
    if working > p["pump"]["max_pressure_mpa"]:
        raise DesignError("relief.working_pressure_mpa", f"{working/1e6:g} MPa exceeds pump.max_pressure_mpa = "
                          f"{p['pump']['max_pressure_mpa']/1e6:g} MPa; lower the relief setting or raise the pump rating")
    if holding < working:
        raise DesignError("relief.holding_pressure_mpa", f"{holding/1e6:g} MPa is below the working pressure "
                          f"{working/1e6:g} MPa; a port relief is set at or above the main relief")
    if holding > p["valves"]["max_pressure_mpa"]:
        raise DesignError("relief.holding_pressure_mpa", f"{holding/1e6:g} MPa exceeds valves.max_pressure_mpa = "
                          f"{p['valves']['max_pressure_mpa']/1e6:g} MPa; lower it or use valves rated higher")
    out["relief"] = Relief(working_pressure_pa=working, holding_pressure_pa=holding)
    if p["pins"] is not None:
        out["pins"] = Pins(allowable_shear_stress_pa=p["pins"]["allowable_shear_stress_mpa"],
                           shear_planes=p["pins"]["shear_planes"])
    return out


def parse_design(path: str | Path | None = None, overrides=None) -> Design:
    """Read, convert and check a design file, without the checks that need kinematics.

    Use :func:`excavator_sizing.load_design` (:func:`excavator_sizing.validation.load_design`): it
    adds the geometry checks and stores the joint ranges.

    Parameters
    ----------
    path : str or Path, optional
        The TOML design file; None loads the bundled reference design (the thesis machine).
    overrides : iterable of str or (key, value), optional
        Dotted-key overrides such as ``"cylinders.boom.bore_mm=57.15"`` applied before validation.

    Returns
    -------
    Design
        Frozen dataclasses in SI units (``ranges_rad`` not yet filled in).

    Raises
    ------
    DesignError
        With a one-line message naming the dotted key and the fix.
    """
    p = Path(path) if path is not None else REFERENCE_DESIGN
    raw, data = read_toml(p, "design file", f"give an existing file or run 'excavator-size init {p}'")
    digest = hashlib.sha256(data).hexdigest()
    raw = apply_overrides(raw, overrides)
    return _build(raw, str(p), digest)


def read_toml(path: Path, what: str, fix_missing: str) -> tuple[dict, bytes]:
    """Read a TOML file with ``tomllib``; any failure is one DesignError line saying what to fix.

    Returns the parsed mapping and the file's bytes (for its hash).
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise DesignError("", f"{what} {path} not found; {fix_missing}") from None
    except (IsADirectoryError, PermissionError) as exc:
        raise DesignError("", f"cannot read {what} {path}: {exc.strerror}") from None
    try:
        parsed = tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise DesignError("", f"{what} {path} is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise DesignError("", f"{what} {path} is not valid TOML: {exc}") from None
    except RecursionError:
        raise DesignError("", f"{what} {path} nests lists or tables too deeply to read; no key is deeper than 5") from None
    except ValueError:  # an integer of more than 4300 digits (int_max_str_digits)
        raise DesignError("", f"{what} {path} holds an integer of more than 4300 digits; give numbers in range") from None
    check_depth(parsed, f"{what} {path}")
    return parsed, data


def parse_design_mapping(raw: Mapping[str, Any], source: str = "<mapping>") -> Design:
    """Build a design from an already-parsed TOML mapping, without the checks that need kinematics
    (see :func:`parse_design`; the validated form is :func:`excavator_sizing.validation.design_from_mapping`)."""
    check_depth(raw, "the design")
    return _build(copy.deepcopy(dict(raw)), source, "")


#: Names kept here for their callers; they live one layer up, in :mod:`excavator_sizing.validation`.
_VALIDATED = ("load_design", "design_from_mapping")


def __getattr__(name: str):
    """``design.load_design`` and ``design.design_from_mapping`` for existing callers: the validated
    loaders of :mod:`excavator_sizing.validation`, resolved at first use (PEP 562), so that importing
    this module never imports kinematics."""
    if name in _VALIDATED:
        from . import validation

        return getattr(validation, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
