"""The report's data: everything drawn or tabulated, gathered from the sizing library once."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .tables import _rows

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
    specs: object = None  # specs.SpecResults (issue 9); None when the design has no [machine] table
    specs_note: str = ""


def collect(design, result, check=None, simulation=None, overrides=(), simulation_note="") -> ReportData:
    """Gather the report's data from the sizing library (no equations here)."""
    from .. import sizing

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
        from ..simulation import arm_cylinder_response_time_s

        thesis = sizing.thesis_comparison(design, result, response_time_s=arm_cylinder_response_time_s(design))
    specs_results, specs_note = _specs(design)
    return ReportData(design=design, result=result, check=check, series=result.timeseries, initial=initial,
                      design_bores=own, thesis=_rows(thesis), free_case=free_case, dig_case=dig_case,
                      catalogue_bores_m=bores, simulation=simulation, simulation_note=simulation_note,
                      overrides=tuple(overrides), specs=specs_results, specs_note=specs_note)


def _specs(design):
    """The spec-sheet section's results, or (None, why) for a design without [machine]."""
    if getattr(design, "machine", None) is None:
        return None, "no [machine] table (machine.boom_foot_height_mm) in the design"
    from .. import specs

    return specs.spec_results(design), ""

