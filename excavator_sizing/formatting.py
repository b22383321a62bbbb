"""How numbers are written: CSV cells at the precision they carry, one format per column in text
and markdown tables, margins in percent. Shared by the CLI's tables and the report; pure Python
and numpy (importing it stays cheap).

- CSV tables (one row per case, cylinder, limit, ...): 9 significant digits in the shortest form
  (``40.00000000000001`` -> ``40``), no negative zero. Sampled columns (time series, the
  simulation, curves): 6 significant digits, the precision the model's inputs support (the
  bundled design's dimensions, masses and forces carry 2-5 digits; 6 keep a guard digit, and sums
  of columns such as the total power agree to 1e-5), which keeps the full report under 10 MB. In
  both, in a column of samples a value below 1e-10 of the column's largest magnitude (round-off
  of a quantity that is zero, such as a rate at rest; 9 digits at the column's scale resolve only 1e-9 of
  it) is written as 0. 9 digits are more than any
  input of the model carries (dimensions in mm to 0.01, moduli and densities to 3-4 digits).
- Text and markdown: one format per column, chosen from the column's values (4 significant digits
  on the largest, the same decimals on every row, no thousands separators; scientific notation for
  columns beyond 1e6 or below 1e-3).
- Margins and relative differences: in percent, the header saying ``[%]`` (``margin_percent``
  in CSV and JSON).
"""

from __future__ import annotations

import math

import numpy as np

SIGNIFICANT_DIGITS = 9  # row tables
SAMPLE_DIGITS = 6  # sampled columns (time series, simulation, curves)
ZERO_FRACTION = 1e-10  # of a column's largest magnitude: below it a sample is round-off of zero
PERCENT_SUFFIX = "_percent"


def csv_number(value: float) -> str:
    """One finite float at 9 significant digits, shortest form, never ``-0``."""
    text = f"{float(value) + 0.0:.{SIGNIFICANT_DIGITS}g}"
    return "0" if text == "-0" else text


def csv_column(values, digits: int = SIGNIFICANT_DIGITS) -> list[str]:
    """The cells of a column of samples at ``digits`` significant digits (see the module docstring);
    non-finite values as empty cells."""
    a = np.asarray(values, dtype=float)
    finite = np.isfinite(a)
    scale = float(np.max(np.abs(a[finite]))) if finite.any() else 0.0
    a = np.where(np.abs(a) < ZERO_FRACTION * scale, 0.0, a) + 0.0
    cells = [f"{v:.{digits}g}" for v in a.tolist()]
    if not finite.all():
        cells = [c if ok else "" for c, ok in zip(cells, finite.tolist())]
    return ["0" if c == "-0" else c for c in cells]


def is_percent_column(name: str) -> bool:
    """Columns that hold a margin or a relative difference as a fraction."""
    return name == "margin" or name.endswith("_margin") or name == "relative_difference"


def percent_name(name: str) -> str:
    return name + PERCENT_SUFFIX


def to_percent(row: dict) -> dict:
    """A row with every fraction column (``margin``, ``*_margin``, ``relative_difference``) in percent,
    renamed ``<name>_percent``; the order of the columns is kept."""
    out = {}
    for k, v in row.items():
        if isinstance(k, str) and is_percent_column(k):
            out[percent_name(k)] = v * 100.0 if _is_number(v) else v
        else:
            out[k] = v
    return out


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def column_format(values, percent: bool = False):
    """A function number -> text that writes every number of one column the same way."""
    if percent:
        return lambda v: f"{v:+.1f}"
    nums = [float(v) for v in values if _is_number(v) and math.isfinite(float(v))]
    if nums and all(isinstance(v, (int, np.integer)) for v in values if _is_number(v)):
        return lambda v: f"{int(v):d}"
    big = max((abs(v) for v in nums), default=0.0)
    if big == 0.0:
        return lambda v: f"{v:.0f}"
    if big >= 1e6 or big < 1e-3:
        return lambda v: f"{v:.3e}"
    decimals = max(0, 3 - math.floor(math.log10(big)))
    return lambda v: f"{v:.{decimals}f}"


def format_column(values, percent: bool = False) -> list[str]:
    """Text cells of one column: numbers in one format, None/NaN as '-', booleans as yes/no, text as is."""
    fmt = column_format(values, percent)
    cells = []
    for v in values:
        if v is None or (_is_number(v) and not math.isfinite(float(v))):
            cells.append("-")
        elif isinstance(v, (bool, np.bool_)):
            cells.append("yes" if v else "no")
        elif _is_number(v):
            text = fmt(v)
            cells.append(text.replace("-", "", 1) if text.lstrip("-+").strip("0.") == "" and text.startswith("-")
                         else text)
        else:
            cells.append(str(v))
    return cells


# ----------------------------------------------------------------------------- headers with units

SUFFIX_UNITS = (  # column suffix -> (display unit, factor) for tables; CSV and JSON stay in SI
    ("_percent", "%", 1.0),
    ("_Nm", "N m", 1.0), ("_m3_s", "L/min", 6e4), ("_Pa", "MPa", 1e-6), ("_W", "kW", 1e-3), ("_N", "kN", 1e-3),
    ("_mm", "mm", 1.0), ("_in", "in", 1.0), ("_rad_s2", "rad/s²", 1.0), ("_rad_s", "rad/s", 1.0), ("_rad", "rad", 1.0),
    ("_m_s", "m/s", 1.0), ("_m_per_rad", "m/rad", 1.0), ("_m", "m", 1.0), ("_s", "s", 1.0),
)


def pretty_header(column: str) -> tuple[str, float]:
    """A table header with its unit, and the factor from the column's value to the shown unit:
    ``peak_flow_m3_s`` -> ("peak flow [L/min]", 6e4); a fraction column (``margin``) -> ("margin [%]", 100)."""
    if is_percent_column(column):
        return f"{column.replace('_', ' ')} [%]", 100.0
    for suffix, unit, factor in SUFFIX_UNITS:
        if column.endswith(suffix):
            return f"{column[: -len(suffix)].replace('_', ' ')} [{unit}]", factor
    return column.replace("_", " "), 1.0


def is_percent_header(column: str) -> bool:
    return is_percent_column(column) or column.endswith(PERCENT_SUFFIX)
