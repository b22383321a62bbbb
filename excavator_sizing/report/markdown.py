"""The report's summaries: ``summary.json`` (machine-readable) and ``summary.md`` (the human index
with the tables, the thesis comparison, the departures from the thesis and the plots embedded)."""

from __future__ import annotations

from pathlib import Path

from .. import __version__
from ..design import REFERENCE_DESIGN
from .data import ReportData
from .folder import TOOL
from .tables import TIMESERIES_COLUMNS, _plain, _rows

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
        "specs": (_plain(data.specs.sheet) if getattr(data, "specs", None) is not None
                  else {"included": False, "note": getattr(data, "specs_note", "")}),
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


def _specs_markdown(data: ReportData) -> list[str]:
    """The spec-sheet section (issue 9): headline figures; the tables are in the CSVs."""
    res = getattr(data, "specs", None)
    lines = ["## Spec sheet (ISO 6015 digging forces, ISO 7135 working range, ISO 10567 lift capacity)", ""]
    if res is None:
        return lines + [f"Not included: {getattr(data, 'specs_note', '') or 'no spec-sheet data'}.", ""]
    s = res.sheet
    rows = [
        {"figure": "working pressure (acting cylinder)", "value": f"{s['working_pressure_Pa'] / 1e6:g} MPa"},
        {"figure": "holding pressure (the other cylinders)", "value": f"{s['holding_pressure_Pa'] / 1e6:g} MPa"},
        {"figure": "bucket digging force", "value": f"{s['bucket_digging_force_N'] / 1e3:.2f} kN "
                                                   f"({s['bucket_digging']['limiting_cylinder']} cylinder limits)"},
        {"figure": "arm digging force", "value": f"{s['arm_digging_force_N'] / 1e3:.2f} kN "
                                                f"({s['arm_digging']['limiting_cylinder']} cylinder limits)"},
        {"figure": "maximum reach", "value": f"{s['max_reach_m']:.3f} m"},
        {"figure": "maximum reach at ground level",
         "value": "-" if s["max_reach_at_ground_m"] is None else f"{s['max_reach_at_ground_m']:.3f} m"},
        {"figure": "maximum digging depth", "value": f"{s['max_digging_depth_m']:.3f} m"},
        {"figure": "maximum cutting height", "value": f"{s['max_cutting_height_m']:.3f} m"},
        {"figure": "maximum dump height", "value": f"{s['max_dump_height_m']:.3f} m"},
        {"figure": "boom foot pin height", "value": f"{s['boom_foot_height_m']:.3f} m"},
    ]
    pins = [{"pin": r["pin"], "peak": f"{r['peak_force_N'] / 1e3:.2f} kN", "direction": f"{r['direction_deg']:.1f} deg",
             "case": r["case"], "min_d": "-" if r["min_diameter_m"] is None else f"{r['min_diameter_m'] * 1e3:.1f} mm"}
            for r in s["pin_loads"]]
    return lines + [
        f"Design bores; {s['convention']}. Forces on the design's own cylinders "
        f"(counts: {', '.join(f'{k} {v}' for k, v in s['cylinder_count'].items())}).", "",
        _md_table(rows, ["figure", "value"]), "",
        "![Working range](plots/specs-working-range.png)", "",
        f"Lift capacity: {len(s['lift_capacity'])} bucket-pin positions on a {s['lift_grid_spacing_m']:g} m grid in "
        "`lift_capacity.csv` (rated = 87 % of the hydraulic limit; 75 % of the tipping load where the design gives the "
        "machine's mass and centre of gravity).", "",
        "Peak pin loads over the motion cases, the ISO 6015 curves and the lift grid (`pin_loads.csv`):", "",
        _md_table(pins, ["pin", "peak", "direction", "case", "min_d"],
                  ["pin", "peak force", "direction (from base x)", "load case", "minimum diameter (shear)"]), "",
    ]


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
    lines += ["", *_specs_markdown(data), "## Plots", ""]
    for fname, caption, fig, _ in plots:
        lines += [f"### {caption}" + (f" (thesis Fig {fig})" if fig != "-" else ""), "", f"![{caption}](plots/{fname})", ""]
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
    if getattr(data, "specs", None) is not None:
        lines += ["- `lift_capacity.csv`: ISO 10567 lift capacity, one row per bucket-pin position (`reach_m` from A, "
                  "`height_m` above ground, `rated_capacity_N`, `hydraulic_capacity_N`, `boom_limit_N`, `arm_limit_N`, "
                  "`tipping_load_N`, `limiting`, joint angles in rad).",
                  "- `pin_loads.csv`: one row per pin: peak force, its direction (deg from base x, counter-clockwise), the "
                  "load case, time or pose where it occurs, minimum diameter in shear.",
                  "- `digging_force_curves.csv`: ISO 6015 bucket and arm digging force over the joint ranges: pose, tool "
                  "force, tip radius, limiting cylinder, each cylinder's pressure, force and own limit."]
    if data.simulation is not None:
        lines.append("- `simulation.csv`: the coupled simulation, one row per output sample (angles, rates, piston "
                     "positions and velocities, chamber pressures, flows, valve openings, supply flow and pressure).")
    lines += ["", "## Assumptions of the design file", ""]
    lines += [f"- {a}" for a in d.assumptions] or ["None recorded."]
    return "\n".join(lines) + "\n"


