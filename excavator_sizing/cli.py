"""The ``excavator-size`` command line.

Every command loads a design (the bundled thesis machine unless ``--design FILE``), applies the
``--set KEY=VALUE`` overrides, and prints or writes its piece of the analysis. Exit codes:

    0  success (``check``: every limit is met; ``verify``: every check is within tolerance)
    1  ``check``: at least one limit fails (one line per failed limit, with its margin);
       ``verify``: a verification check is out of tolerance
    2  bad input: a design key, a file, an option; one line on stderr naming the key and the fix
    3  internal error (a bug): one line on stderr; EXCAVATOR_SIZE_DEBUG=1 shows the traceback

Imports are kept light on purpose: ``check`` must not load matplotlib or pandas (the report code
imports them lazily), and rich loads only when a table or a progress bar is drawn.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import click

from . import __version__
from .design import JOINTS, REFERENCE_DESIGN, DesignError

EXIT_OK, EXIT_FAIL, EXIT_INPUT, EXIT_INTERNAL = 0, 1, 2, 3
FORMATS = ("table", "csv", "json")

# ----------------------------------------------------------------------------- errors


class InputError(DesignError):
    """Bad command-line input that is not a design key (an existing file, an option value)."""


def _user_errors():
    errors = [DesignError]
    report = sys.modules.get("excavator_sizing.report")
    if report is not None:
        errors.append(report.ReportError)
    return tuple(errors)


def _fail(message: str, code: int = EXIT_INPUT):
    click.echo(f"excavator-size: error: {message}", err=True)
    sys.exit(code)


class _Group(click.Group):
    """A click group that turns bad input into one line on stderr and exit code 2 (no traceback)."""

    def invoke(self, ctx):
        try:
            with _finite().strict_numerics():
                return super().invoke(ctx)
        except click.exceptions.Exit:
            raise
        except click.UsageError as exc:  # an option or argument click rejected: one line too
            where = exc.ctx.command_path if exc.ctx is not None else "excavator-size"
            _fail(f"{exc.format_message()} (see '{where} --help')")
        except click.ClickException:
            raise
        except BrokenPipeError:  # the reader went away (e.g. `| head`): stop quietly, as Unix tools do on SIGPIPE
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            sys.exit(141)
        except KeyboardInterrupt:
            click.echo("excavator-size: interrupted (a previous report, if any, is left as it was)", err=True)
            sys.exit(130)
        except Exception as exc:  # noqa: BLE001 - only user errors are caught; the rest re-raise
            if isinstance(exc, _user_errors()):
                message = str(exc).replace("\n", " ")
                if getattr(exc, "what", None) is not None and not exc.key:  # a non-finite quantity, no key known
                    message += _suspects()
                _fail(message)
            if isinstance(exc, (ArithmeticError, Warning)) and not os.environ.get("EXCAVATOR_SIZE_DEBUG"):
                _fail(_finite().failure_message(exc) + _suspects())
            if isinstance(exc, OSError) and exc.filename is not None:
                _fail(f"{exc.filename}: {exc.strerror or exc}")
            if os.environ.get("EXCAVATOR_SIZE_DEBUG"):
                raise
            # not a user error: a bug. One line, and an exit code of its own so CI never reads it as a verdict.
            detail = str(exc).replace("\n", " ")
            _fail(f"internal error: {type(exc).__name__}: {detail} (set EXCAVATOR_SIZE_DEBUG=1 for the traceback)",
                  EXIT_INTERNAL)


_LOADED: list = []  # the design of the running command, for naming suspects of a numerical failure


def _suspects() -> str:
    """The inputs of the loaded design that are beyond their plausible range (design.allow_out_of_range)."""
    if not _LOADED:
        return ""
    design = _LOADED[-1]
    keys = list(getattr(design, "allow_out_of_range", ()) or ())
    if not keys:
        return "; every input is within its plausible range, so the combination is outside the model: " \
               "report it with the design file"
    return f"; inputs beyond their plausible range (design.allow_out_of_range): {', '.join(keys)}; bring them into range"


# ----------------------------------------------------------------------------- shared options


def _design_option(f):
    return click.option("--design", "-d", "design_path", metavar="FILE", default=None,
                        help="Design file (TOML). Default: the bundled thesis machine (jkuat-backhoe).")(f)


def _common_options(f):
    f = click.option("--quiet", "-q", is_flag=True, help="Print only the command's result and errors; no progress.")(f)
    f = click.option("--set", "-s", "sets", metavar="KEY=VALUE", multiple=True,
                     help="Override a design-file key by its dotted name, e.g. --set cylinders.boom.bore_mm=57.15 "
                          "(repeatable; VALUE in TOML syntax).")(f)
    return f


def _format_option(f):
    return click.option("--format", "-f", "fmt", type=click.Choice(FORMATS), default="table", show_default=True,
                        help="table: a rich table; csv or json: machine-readable on stdout.")(f)


def _load(design_path, sets, quiet: bool = True):
    from .design import ANNOUNCE_SAMPLES, SAMPLE_BYTES, SAMPLE_SECONDS, load_design

    design = load_design(design_path, list(sets))
    _LOADED.append(design)
    n = design.duty.samples
    if n > ANNOUNCE_SAMPLES and _interactive():  # on a terminal only: a piped exit-2 run prints one line, no more
        _info(quiet, f"note: duty.samples = {n}: sizing will hold about {n * SAMPLE_BYTES / 1e6:,.0f} MB and take about "
                     f"{n * SAMPLE_SECONDS:.0f} s per pass (measured {SAMPLE_BYTES / 1e3:.1f} kB and "
                     f"{SAMPLE_SECONDS * 1e3:.2f} ms per sample)")
    return design


def _interactive() -> bool:
    """stderr is a terminal (and progress is not switched off): notes that are not the result may be shown."""
    return sys.stderr.isatty() and not os.environ.get("EXCAVATOR_SIZE_NO_PROGRESS")


def _console(stderr: bool = False):
    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    no_color = bool(os.environ.get("NO_COLOR"))
    width = None
    if not stream.isatty():  # piped: wide enough not to fold the tables (COLUMNS wins)
        columns = os.environ.get("COLUMNS", "")
        width = int(columns) if columns.isdigit() and int(columns) > 20 else 200
    return Console(file=stream, no_color=no_color, width=width, highlight=False,
                   soft_wrap=False, emoji=False)


def _info(quiet: bool, message: str):
    if not quiet:
        click.echo(message, err=True)


class _Progress:
    """A rich progress bar on stderr when it is a terminal (and not --quiet); silent otherwise."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self._bar = None
        self._task = None

    def __enter__(self):
        if self.enabled:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._bar = Progress(TextColumn("{task.description:<34}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                                 TimeElapsedColumn(), console=_console(stderr=True), transient=True,
                                 auto_refresh=False)  # no refresh thread: the report forks its drawing workers
            self._bar.__enter__()
            self._task = self._bar.add_task("starting", total=1)
        return self

    def __call__(self, description: str, completed: int | None = None, total: int | None = None):
        """Report progress: ``description`` of the step now running, ``completed`` of ``total`` steps."""
        if self._bar is None:
            return
        kwargs = {"description": description}
        if total is not None:
            kwargs["total"] = total
        if completed is not None:
            kwargs["completed"] = completed
        self._bar.update(self._task, **kwargs)
        self._bar.refresh()

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.__exit__(*exc)
        return False


def _progress(quiet: bool) -> _Progress:
    return _Progress(enabled=(not quiet) and _interactive())


# ----------------------------------------------------------------------------- output helpers


def _plain(value):
    """A JSON/CSV-friendly Python value from numpy scalars, arrays and dataclasses."""
    import dataclasses

    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: _plain(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):
        return _plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _rows(rows) -> list[dict]:
    """Rows (dicts, dataclasses or named tuples) as a list of plain dicts."""
    out = []
    for r in rows or ():
        if isinstance(r, dict):
            out.append({k: _plain(v) for k, v in r.items()})
        elif hasattr(r, "_asdict"):
            out.append({k: _plain(v) for k, v in r._asdict().items()})
        else:
            out.append(_plain(r))
    return out


def _cell_csv(v) -> str:
    """One CSV cell, as the report writes it: 9 significant digits, no float noise (formatting.csv_number)."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        from .formatting import csv_number

        return csv_number(v) if math.isfinite(v) else ""
    return str(v)


def _write_csv(rows: list[dict], columns=None, stream=None):
    import csv

    stream = stream or sys.stdout
    columns = list(columns or (rows[0].keys() if rows else []))
    w = csv.writer(stream, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell_csv(r.get(c)) for c in columns])


def _pretty(column: str) -> tuple[str, float]:
    """A table header with its unit, and the factor from the SI column to the shown unit."""
    from .formatting import pretty_header

    return pretty_header(column)


def _column_cells(values, column: str) -> list[str]:
    """One column of a text table: the shown unit's values in one format (margins in percent)."""
    from .formatting import format_column, is_percent_header

    _, factor = _pretty(column)
    scaled = [v * factor if _is_number(v) else v for v in values]
    return format_column(scaled, percent=is_percent_header(column))


def _print_table(rows: list[dict], title: str, columns=None, note: str | None = None, transpose_by: str | None = None):
    """A rich table; ``transpose_by``: one column per row (named by that key), one row per quantity."""
    from rich.table import Table
    from rich.text import Text

    columns = list(columns or (rows[0].keys() if rows else []))
    table = Table(title=Text(title), title_justify="left", header_style="bold")
    if transpose_by:
        table.add_column("quantity")
        for r in rows:
            table.add_column(Text(str(r.get(transpose_by))), justify="right")
        for c in columns:
            if c == transpose_by:
                continue
            header, _ = _pretty(c)
            cells = _column_cells([r.get(c) for r in rows], c)
            table.add_row(Text(header), *(Text(x) for x in cells))
    else:
        cells = []
        for c in columns:
            header, _ = _pretty(c)
            numeric = any(_is_number(r.get(c)) for r in rows)
            table.add_column(Text(header), justify="right" if numeric else "left", overflow="fold")
            cells.append(_column_cells([r.get(c) for r in rows], c))
        for row in zip(*cells):
            table.add_row(*(Text(x) for x in row))
    console = _console()
    console.print(table)
    if note:
        console.print(Text(note))


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _emit(rows: list[dict], fmt: str, title: str, columns=None, note: str | None = None, json_obj=None):
    if fmt == "json":
        click.echo(json.dumps(_plain(json_obj if json_obj is not None else rows), indent=2, allow_nan=False))
    elif fmt == "csv":
        _write_csv(rows, columns)
    else:
        _print_table(rows, title, columns, note)


def _sizing():
    from . import sizing

    return sizing


def _finite():
    from . import finite

    return finite


def SIZE_NOT_APPLICABLE(column: str) -> bool:  # noqa: N802 - a predicate used like a constant set
    """Size-table columns whose NaN or inf is a documented "not applicable" (shown '-', JSON null): an
    optimal bore no load sets (``optimal_bore_*``: set by the rod, or no held load), a buckling factor with
    no compressive load, a shortest cycle time when no cycle fits the engine (a verdict)."""
    return column.startswith(("optimal_bore", "minimum_cycle_time")) or column == "buckling_factor"


EXAMPLES = {
    "main": """
\b
Examples:
  excavator-size init my-backhoe.toml         # start from the thesis machine
  excavator-size check --design my-backhoe.toml
  excavator-size report --design my-backhoe.toml
  excavator-size sweep --set duty.cycle_time_s=5
""",
}


# ----------------------------------------------------------------------------- group


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
             epilog=EXAMPLES["main"])
@click.version_option(__version__, "--version", "-V", prog_name="excavator-size",
                      message="%(prog)s %(version)s")
def main():
    """Size the hydraulics of a small backhoe excavator from first-principles dynamics.

    Every command but verify reads a design file (--design FILE; the bundled thesis machine by
    default) and takes --set KEY=VALUE overrides. Exit codes: 0 ok, 1 a limit fails (check) or a
    verification check fails (verify), 2 bad input.
    """


# ----------------------------------------------------------------------------- init


def _split_comment(text: str) -> tuple[str, str]:
    """Split a TOML value text into (value, '   # comment') at the first # outside a string."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            value = text[:i]
            stripped = value.rstrip()
            return stripped, value[len(stripped):] + text[i:]
    return text.rstrip(), ""


def _set_in_text(text: str, key: str, value) -> str:
    """Rewrite one dotted key of a TOML text in place, keeping its comments and layout.

    Handles ``key = value`` lines in their ``[table]``, keys of one-line inline tables
    (``barrel_pin = { body = "base", x_mm = ..., y_mm = ... }``) and commented-out keys
    (``# cutting_angle_deg = ...``: the new line goes right below); any other key is added at
    the end of its table (a new table at the end of the file if need be).
    """
    import re

    header = re.compile(r"^\s*\[([A-Za-z0-9_.\-]+)\]\s*(#.*)?$")
    parts = key.split(".")
    literal = _toml_literal(value)
    lines = text.split("\n")
    headers: dict[str, int] = {}
    for i, line in enumerate(lines):
        m = header.match(line)
        if m:
            headers.setdefault(m.group(1), i)
    cut = next((c for c in range(len(parts) - 1, 0, -1) if ".".join(parts[:c]) in headers), 0)
    table, rest = ".".join(parts[:cut]), parts[cut:]
    start = headers[table] + 1 if table else 0
    end = next((i for i in range(start, len(lines)) if header.match(lines[i])), len(lines))
    name = rest[0]
    assign = re.compile(rf"^(\s*){re.escape(name)}\s*=\s*(.*)$")
    for i in range(start, end):
        m = assign.match(lines[i])
        if not m:
            continue
        value_text, comment = _split_comment(m.group(2))
        if len(rest) == 1:
            if comment:
                spacing = comment[: len(comment) - len(comment.lstrip())]
                comment = f"{spacing}# init --set, was {value_text}; {comment.lstrip()[1:].lstrip()}"
            lines[i] = f"{m.group(1)}{name} = {literal}{comment}"
            return "\n".join(lines)
        if len(rest) == 2 and value_text.startswith("{") and value_text.endswith("}"):
            inner = value_text[1:-1].strip()
            sub = re.compile(rf"(^|,)(\s*){re.escape(rest[1])}\s*=\s*[^,]+")
            if sub.search(inner):
                inner = sub.sub(lambda mm: f"{mm.group(1)}{mm.group(2)}{rest[1]} = {literal}", inner, count=1)
            else:
                inner = f"{inner}, {rest[1]} = {literal}" if inner else f"{rest[1]} = {literal}"
            lines[i] = f"{m.group(1)}{name} = {{ {inner.strip()} }}{comment}"
            return "\n".join(lines)
    if len(rest) == 1:
        commented = re.compile(rf"^\s*#\s*{re.escape(name)}\s*=")
        for i in range(start, end):
            if commented.match(lines[i]):
                lines.insert(i + 1, f"{name} = {literal}")
                return "\n".join(lines)
    new_line = f"{'.'.join(rest)} = {literal}"
    if table and table not in headers:
        lines += ["", f"[{table}]", new_line, ""]
        return "\n".join(lines)
    while end > start and not lines[end - 1].strip():
        end -= 1
    lines.insert(end, new_line)
    return "\n".join(lines)


def _as_new_design(text: str, stem: str) -> str:
    """The reference design's text as the start of a new design: named after the file, no thesis claim.

    ``design.name`` becomes the file's stem (made a safe report-folder name), so a new design never
    writes over the reference report; ``thesis_reference = true`` is commented out (a changed machine
    is not the thesis's), with a note to put it back only for the thesis's own machine.
    """
    import re

    name = re.sub(r"[^A-Za-z0-9._-]+", "-", stem).strip(".-")[:100] or "my-design"
    text = _set_in_text(text, "design.name", name)
    return re.sub(r"(?m)^thesis_reference = true",
                  "# thesis_reference = true   # only for the thesis's own machine: reports then compare with the thesis",
                  text, count=1)


def _toml_literal(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_literal(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_literal(v)}" for k, v in value.items()) + " }"
    raise DesignError("", f"cannot write {value!r} into a design file")


@main.command(epilog="""
\b
Examples:
  excavator-size init                       # writes ./jkuat-backhoe.toml
  excavator-size init my-backhoe.toml --set engine.rated_power_hp=9
  excavator-size init my-backhoe.toml --force
  excavator-size init --scenario my-run.toml           # a commented scenario to edit
  excavator-size simulate --scenario my-run.toml --t-end 1
""")
@click.argument("path", required=False, metavar="[PATH]")
@click.option("--scenario", "scenario_path", metavar="PATH", default=None,
              help="Write the commented simulation scenario template (the thesis's Chapter 7 run) to PATH "
                   "instead of a design file.")
@click.option("--force", is_flag=True, help="Overwrite PATH if it exists.")
@_common_options
def init(path, scenario_path, force, sets, quiet):
    """Write the bundled reference design (the thesis machine, fully commented) to PATH.

    PATH defaults to ./jkuat-backhoe.toml. The file is refused if it exists, unless --force.
    --set overrides are written into the file (and validated first). With --scenario PATH, writes
    the commented scenario template for `simulate --scenario` instead (every key explained).
    """
    import tempfile
    import tomllib

    from .design import apply_overrides, load_design, parse_override

    if scenario_path is not None:
        _init_scenario(path, scenario_path, force, sets, quiet)
        return
    target = Path(path) if path else Path.cwd() / REFERENCE_DESIGN.name
    if target.is_dir():
        target = target / REFERENCE_DESIGN.name
    if target.exists() and not force:
        raise InputError("PATH", f"{target} exists; pass --force to overwrite it or give another PATH")
    text = _as_new_design(REFERENCE_DESIGN.read_text(encoding="utf-8"), target.stem)
    expected = apply_overrides(tomllib.loads(text), list(sets))  # names a bad key before anything else
    for item in sets:
        text = _set_in_text(text, *parse_override(item))
    try:
        written = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        written = None
    if written != expected:
        raise InputError("--set", "this override cannot be written into the file as text; run init without it "
                                  "and edit the file")
    with tempfile.TemporaryDirectory() as tmp:  # validate what would be written, before writing
        probe = Path(tmp) / "design.toml"
        probe.write_text(text, encoding="utf-8")
        load_design(probe)
    _write_file_atomically(target, text, "PATH")
    _info(quiet, f"wrote {target}; next: excavator-size check --design {target}")


def _write_file_atomically(target: Path, text: str, key: str):
    """Write ``text`` to a temporary file beside ``target`` and rename it into place."""
    if not target.parent.exists():
        raise InputError(key, f"folder {target.parent} does not exist; create it first")
    tmp_target = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        tmp_target.write_text(text, encoding="utf-8")
        os.replace(tmp_target, target)
    finally:
        if tmp_target.exists():
            tmp_target.unlink()


def _init_scenario(path, scenario_path, force, sets, quiet):
    """`init --scenario PATH`: the bundled default scenario, every key commented, validated first."""
    from .scenario import DEFAULT_SCENARIO, load_scenario

    if path is not None:
        raise InputError("PATH", "give a design PATH or --scenario PATH, not both; run init twice")
    if sets:
        raise InputError("--set", "overrides design keys; init --scenario writes the scenario template as it is "
                                  "(edit the file instead)")
    target = Path(scenario_path)
    if target.is_dir():
        target = target / DEFAULT_SCENARIO.name
    if target.exists() and not force:
        raise InputError("--scenario", f"{target} exists; pass --force to overwrite it or give another PATH")
    text = DEFAULT_SCENARIO.read_text(encoding="utf-8")
    load_scenario(DEFAULT_SCENARIO)  # the template must load as it is written
    _write_file_atomically(target, text, "--scenario")
    _info(quiet, f"wrote {target}; next: excavator-size simulate --scenario {target}")


# ----------------------------------------------------------------------------- report


@main.command(epilog="""
\b
Examples:
  excavator-size report                                  # -> reports/jkuat-backhoe/
  excavator-size report --design my-backhoe.toml          # -> reports/my-backhoe/ (design.name)
  excavator-size report --set duty.cycle_time_s=8 --out reports/fast-cycle --no-simulation
  excavator-size report --timeseries none --out reports/small  # no timeseries/*.csv
""")
@_design_option
@click.option("--out", "-o", "out", metavar="DIR", default=None,
              help="Report folder. Default: reports/<design-name>/ in the current folder.")
@click.option("--simulation/--no-simulation", "simulate", default=True, show_default=True,
              help="Include the coupled hydraulic-mechanical simulation (thesis Chapter 7) when available.")
@click.option("--timeseries", "timeseries", type=click.Choice(("full", "none")), default="full", show_default=True,
              help="full: write timeseries/<load>-<CASE>.csv (one row per sample); none: leave them out.")
@_common_options
def report(design_path, out, simulate, timeseries, sets, quiet):
    """Write the whole analysis into a report folder (CSV tables, PNG plots, summary.json, summary.md).

    The folder is written atomically: into a temporary folder beside it, renamed into place when
    complete, so an interrupted run leaves the previous report intact. An existing folder that is
    not a report of this tool is never touched. The exit code is 0 when the report is written,
    whatever the verdict (use check to gate).
    """
    import signal

    design = _load(design_path, sets, quiet)
    target = Path(out) if out else Path("reports") / design.name
    from . import report as rp

    rp.check_target(target)  # refuse early, before any work

    def _terminate(signum, frame):  # SIGTERM: unwind, so that the temporary folder is removed
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread: leave signals alone
        previous = None
    try:
        with _progress(quiet) as progress:
            path, _, check_result, note = rp.generate(design, target, overrides=sets, progress=progress,
                                                      simulate=simulate, timeseries=timeseries)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if simulate and note:
        _info(quiet, f"note: simulation not included: {note}")
    verdict = "PASS" if check_result.passed else "FAIL"
    _info(quiet, f"{verdict}: wrote report {path}/ (open {path / 'summary.md'})")


# ----------------------------------------------------------------------------- check


def _limit_line(row: dict) -> str:
    """One line per limit: state, then the library's message (which names the value, the limit and the margin)."""
    state = "ok  " if row.get("passed") else "FAIL"
    message = row.get("message") or f"{row.get('name')}: {row.get('value')} against {row.get('limit')} {row.get('unit', '')}"
    margin = row.get("margin")
    if "margin" not in message:
        message += " (margin n/a)" if margin is None else f" (margin {margin * 100:+.1f} %)"
    return f"{state} {message}"


@main.command(epilog="""
\b
Examples:
  excavator-size check                                   # the bundled design
  excavator-size check --design my-backhoe.toml --format json
  excavator-size check --set engine.rated_power_hp=0.5   # exits 1
\b
Exit codes: 0 every limit is met, 1 a limit fails, 2 bad input.
""")
@_design_option
@click.option("--basis", type=click.Choice(("hydraulic", "mechanical")), default=None,
              help="Power basis to gate on (default: sizing.power_basis of the design, normally hydraulic).")
@click.option("--format", "-f", "fmt", type=click.Choice(("text", "json")), default="text", show_default=True,
              help="text: one line per limit; json: the verdict and every limit, machine-readable.")
@_common_options
def check(design_path, basis, fmt, sets, quiet):
    """The CI gate: does the design stay within engine power, pump and valve ratings and supply pressure?

    Prints one line per limit (only failed ones with --quiet), each with its margin, and exits
    0 when every limit is met, 1 when one fails, 2 on bad input. Does not load the plotting stack.
    """
    design = _load(design_path, sets, quiet)
    result = _sizing().check_design(design, basis=basis)
    limits = _finite().guard_limits(_rows(result.limits))
    used_basis = basis or design.sizing.power_basis
    if fmt == "json":
        click.echo(json.dumps({"design": design.name, "source": design.source, "bores": "design", "basis": used_basis,
                               "mechanical_power_convention": design.sizing.mechanical_power_convention,
                               "passed": bool(result.passed), "verdict": "pass" if result.passed else "fail",
                               "limits": limits}, indent=2, allow_nan=False))
    else:
        for row in limits:
            if not quiet or not row.get("passed"):
                click.echo(_limit_line(row))
        failed = sum(1 for r in limits if not r.get("passed"))
        if not quiet:
            if result.passed:
                click.echo(f"PASS {design.name}: all {len(limits)} limits met ({used_basis} power basis)")
            else:
                click.echo(f"FAIL {design.name}: {failed} of {len(limits)} limits exceeded ({used_basis} power basis)")
    sys.exit(EXIT_OK if result.passed else EXIT_FAIL)


# ----------------------------------------------------------------------------- verify


@main.command(epilog="""
\b
Examples:
  excavator-size verify                                  # every case; exit 1 if one fails
  excavator-size verify --case two-link --case soil-factors --format json
  excavator-size verify --list
\b
Exit codes: 0 every check is within tolerance, 1 a check fails, 2 bad input.
""")
@click.option("--case", "-c", "cases", metavar="NAME", multiple=True,
              help="Run only this case (repeatable); default: every case.")
@click.option("--format", "-f", "fmt", type=click.Choice(("text", "json")), default="text", show_default=True,
              help="text: one row per compared quantity; json: the cases and rows, machine-readable.")
@click.option("--list", "list_cases", is_flag=True, help="List the cases and their references, run nothing.")
def verify(cases, fmt, list_cases):
    """Run the built-in verification cases: the tool's physics against independent references.

    Each row compares one quantity with its reference (a textbook closed form, an independent
    formulation such as recursive Newton-Euler or Nguyen's cylinder ODE, finite differences, an
    energy balance, or the thesis's printed value) and gives the error and the tolerance.
    --list names the cases and their references. Cases that need a machine use the bundled one.
    """
    from . import verify as vf

    if list_cases:
        for c in vf.CASES.values():
            click.echo(f"{c.name}: {c.title}; reference: {c.reference}")
        return

    unknown = [c for c in cases if c not in vf.CASES]
    if unknown:
        raise InputError("--case", f"unknown case {unknown[0]!r}; give one of {', '.join(vf.CASES)}")
    names = list(dict.fromkeys(cases)) or list(vf.CASES)
    rows = vf.run(names)
    passed = all(r.passed for r in rows)
    if fmt == "json":
        click.echo(json.dumps({"passed": passed, "verdict": "pass" if passed else "fail",
                               "cases": [{"name": n, "title": vf.CASES[n].title, "reference": vf.CASES[n].reference}
                                         for n in names],
                               "rows": [r.as_dict() for r in rows]}, indent=2, allow_nan=False))
    else:
        click.echo(vf.format_table(rows))
    sys.exit(EXIT_OK if passed else EXIT_FAIL)


# ----------------------------------------------------------------------------- sweep, size


@main.command(epilog="""
\b
Examples:
  excavator-size sweep
  excavator-size sweep --cycle-time 5 --format csv > sweep.csv
  excavator-size sweep --load digging --format json
  excavator-size sweep --bores sized --format csv    # the report's sweep.csv
""")
@_design_option
@click.option("--cycle-time", "cycle_time", type=float, default=None, metavar="S",
              help="Cycle time [s] (default: duty.cycle_time_s of the design).")
@click.option("--load", type=click.Choice(("all", "free", "digging")), default="all", show_default=True,
              help="Which load to show.")
@click.option("--bores", type=click.Choice(("design", "sized")), default="design", show_default=True,
              help="Pressures, flows and pump power with the design's own bores or the catalogue bores `size` proposes.")
@_format_option
@_common_options
def sweep(design_path, cycle_time, load, bores, fmt, sets, quiet):
    """Peak joint torques and powers of the eight motion cases (thesis Table 6.4), free and digging."""
    design = _load(design_path, sets, quiet)
    _check_cycle_time(cycle_time)
    with _progress(quiet) as progress:
        progress("sweeping the motion cases", 0, 1)
        rows = _rows(_finite().finite_rows(_sizing().sweep(design, cycle_time_s=cycle_time, bores=bores), "sweep"))
    if load != "all":
        rows = [r for r in rows if r.get("load") == load]
    t = cycle_time or design.duty.cycle_time_s
    shown = ["case", "load"] + [f"{j}_peak_torque_Nm" for j in JOINTS] + [
        "peak_total_power_W", "peak_total_flow_m3_s", "peak_pump_power_W", "sized", "critical"]
    _emit(rows, fmt, f"Motion-case sweep of {design.name} at a {t:g} s cycle (peak values, {bores} bores)",
          columns=None if fmt != "table" else [c for c in shown if any(c in r for r in rows)],
          note=None if quiet else "critical: the case with the highest peak power on the gated basis for its load "
                                  "(ties: Table 6.4 order); sized: in the sizing envelope. --format csv gives every column.")


def _check_cycle_time(value):
    if value is not None and not (math.isfinite(value) and 0.01 <= value <= 3600.0):
        raise InputError("--cycle-time", f"must be a number of seconds from 0.01 to 3600, got {value!r}")


@main.command(epilog="""
\b
Examples:
  excavator-size size
  excavator-size size --set pump.supply_pressure_mpa=16
  excavator-size size --table power --format csv
""")
@_design_option
@click.option("--table", "which", type=click.Choice(("all", "cylinders", "power")), default="all", show_default=True,
              help="Which table to print (csv prints one: cylinders unless --table power).")
@_format_option
@_common_options
def size(design_path, which, fmt, sets, quiet):
    """Cylinder bores (optimal and catalogue), valve ports, rod buckling and the power budget."""
    design = _load(design_path, sets, quiet)
    with _progress(quiet) as progress:
        progress("sizing the design", 0, 1)
        result = _sizing().size_design(design)
    fn = _finite()
    fn.finite_rows(result.cylinders, "cylinder sizing", not_applicable=SIZE_NOT_APPLICABLE)
    fn.finite_rows(result.power, "power budget", not_applicable=SIZE_NOT_APPLICABLE)
    fn.finite_rows([getattr(result, "pump", {}) or {}], "pump flow", not_applicable=SIZE_NOT_APPLICABLE)
    cylinders, power = _rows(result.cylinders), _rows(result.power)
    flags = _rows(getattr(result, "flags", []))
    if fmt == "json":
        obj = {"design": design.name}
        if which in ("all", "cylinders"):
            obj["cylinders"] = cylinders
        if which in ("all", "power"):
            obj["power"] = power
        if which == "all":
            obj["flags"] = flags
        _emit([], "json", "", json_obj=obj)
    elif fmt == "csv":
        _write_csv(power if which == "power" else cylinders)
    else:
        if which in ("all", "cylinders"):
            _print_table(cylinders, f"Cylinder sizing of {design.name}", transpose_by="cylinder")
        if which in ("all", "power"):
            _print_table(power, f"Power budget of {design.name}", transpose_by="basis")
            pump = _plain(getattr(result, "pump", {}) or {})
            if pump:
                _print_table([{"item": "pump", **pump}], f"Pump flow of {design.name}", transpose_by="item")
        if which == "all" and flags and not quiet:
            _print_table(flags, "Flags")


# ----------------------------------------------------------------------------- soil


@main.command(epilog="""
\b
Examples:
  excavator-size soil
  excavator-size soil --set soil.cutting_angle_deg=-15.2
  excavator-size soil --curve --format csv > nw.csv
""")
@_design_option
@click.option("--curve", is_flag=True, help="Print the N-factor curve against the slip angle instead of the summary.")
@_format_option
@_common_options
def soil(design_path, curve, fmt, sets, quiet):
    """The soil wedge model (thesis section 3.1.3): cutting and slip angles, N-factors, digging force."""
    import numpy as np

    from .soil import n_factor_curve, soil_factors

    design = _load(design_path, sets, quiet)
    sf = soil_factors(design)
    if curve:
        c = n_factor_curve(design)
        data = {"beta_rad": c["beta_rad"], "beta_deg": np.degrees(c["beta_rad"]), "N_w": c["N_w"], "N_c": c["N_c"],
                "N_q": c["N_q"]}
        rows = [dict(zip(data, vals)) for vals in zip(*(_plain(v) for v in data.values()))]
        _emit(rows, fmt, f"N-factors against slip angle (alpha = {np.degrees(sf['alpha_rad']):.2f} deg), {design.name}",
              json_obj=data)
        return
    deg = 180.0 / math.pi
    s = design.soil
    rows = [
        {"quantity": "soil model", "value": s.model, "unit": "", "equation": ""},
        {"quantity": "critical cutting angle alpha_c", "value": sf["alpha_c_rad"] * deg, "unit": "deg", "equation": "3.38"},
        {"quantity": "cutting angle alpha used", "value": sf["alpha_rad"] * deg, "unit": "deg",
         "equation": "soil.cutting_angle_deg or alpha_c"},
        {"quantity": "slip angle beta (minimises N_w)", "value": sf["beta_rad"] * deg, "unit": "deg", "equation": "3.35"},
        {"quantity": "N_w", "value": sf["N_w"], "unit": "-", "equation": "3.35"},
        {"quantity": "N_c", "value": sf["N_c"], "unit": "-", "equation": "3.36"},
        {"quantity": "N_q", "value": sf["N_q"], "unit": "-", "equation": "3.37"},
        {"quantity": "wedge force", "value": sf["wedge_force_N"], "unit": "N", "equation": "3.34"},
        {"quantity": "digging force used", "value": sf["force_N"], "unit": "N",
         "equation": "soil.critical_force_kn" if s.model == "critical-force" else "3.34"},
        {"quantity": "alpha reproducing the thesis's N_w = 0.6875 at 38 deg",
         "value": _plain(sf["alpha_reproducing_thesis_rad"] * deg), "unit": "deg", "equation": "docs/thesis-errata.md, item 3"},
    ]
    _emit(rows, fmt, f"Soil model of {design.name}", json_obj={"design": design.name, "model": s.model, **sf})


# ----------------------------------------------------------------------------- specs


@main.command(epilog="""
\b
Examples:
  excavator-size specs
  excavator-size specs --pose square              # ISO 6015 test pose: every cylinder at 90 deg to its lever
  excavator-size specs --pose 10,-90,60 --format json
  excavator-size specs --set relief.working_pressure_mpa=16 --format csv
""")
@_design_option
@click.option("--pose", "pose", metavar="POSE", default=None,
              help="Also evaluate the ISO 6015 digging forces at one pose: 'nominal', 'square' (each cylinder "
                   "at 90 deg to its lever) or BOOM,ARM,BUCKET joint angles in degrees.")
@click.option("--format", "-f", "fmt", type=click.Choice(("text", "table", "csv", "json")), default="text",
              show_default=True, help="text (= table): rich tables; csv: the summary figures; json: everything.")
@_common_options
def specs(design_path, pose, fmt, sets, quiet):
    """Spec-sheet figures: ISO 6015 digging forces, ISO 7135 working range, ISO 10567 lift capacity, pin loads."""
    from . import specs as sp

    design = _load(design_path, sets)
    sp.boom_foot_height_m(design)
    q, pose_name = sp.pose_from_text(design, pose)
    sheet = sp.spec_sheet(design, q, pose_name)
    if fmt == "json":
        click.echo(json.dumps(_plain(sheet), indent=2, allow_nan=False))
        return
    rows = sp.summary_rows(sheet)
    if fmt == "csv":
        _write_csv(rows, ("key", "quantity", "value", "unit"))
        return
    shown = {"Pa": ("MPa", 1e-6), "N": ("kN", 1e-3)}
    _print_table([{"quantity": r["quantity"], "unit": shown.get(r["unit"], (r["unit"], 1.0))[0],
                   "value": r["value"] * shown[r["unit"]][1] if r["unit"] in shown and r["value"] is not None else r["value"]}
                  for r in rows], f"Spec sheet of {design.name} (design bores)",
                 columns=("quantity", "value", "unit"), note=f"Conventions: {sheet['convention']}.")
    dig = []
    for label, d in [("bucket, max over its range", sheet["bucket_digging"]), ("arm, max over its range (tip on the line C-D)", sheet["arm_digging"])] + (
            [(f"bucket at pose {sheet['pose']['name']}", sheet["pose"]["bucket"]),
             (f"arm at pose {sheet['pose']['name']}", sheet["pose"]["arm"])] if sheet["pose"] else []):
        dig.append({"ISO 6015 force": label, "force_N": d["force_N"], "limited_by": d["limiting_cylinder"],
                    **{f"{j}_deg": d["angles_deg"][j] for j in JOINTS},
                    **{f"{j}_pressure_Pa": d["pressures_Pa"][j] for j in JOINTS}})
    _print_table(dig, "ISO 6015 digging forces (pressures per cylinder: + piston side, - rod side)")
    _print_table([{k: v for k, v in r.items() if k != "tipping_load_N" or sheet["lift_capacity"][0]["tipping_load_N"] is not None}
                  for r in sheet["lift_capacity"]],
                 f"ISO 10567 lift capacity at the bucket pin (grid {sheet['lift_grid_spacing_m']:g} m; rated = 87 % of "
                 "the hydraulic limit, tipping 75 % where given)")
    _print_table([{**{k: v for k, v in r.items() if k not in ("description", "min_diameter_m")},
                   "min_diameter_mm": None if r["min_diameter_m"] is None else r["min_diameter_m"] * 1e3}
                  for r in sheet["pin_loads"]],
                 "Peak pin loads over the motion, ISO 6015 and lift cases (direction from base x, counter-clockwise; "
                 + ("minimum diameter in shear at pins.allowable_shear_stress_mpa)" if sheet["pin_allowable_shear_stress_Pa"]
                    else "no [pins] table: no minimum diameter)"))


# ----------------------------------------------------------------------------- trajectory


TRAJECTORY_COLUMNS = ("time_s",) + tuple(f"{j}_{k}" for k in ("angle_rad", "rate_rad_s", "accel_rad_s2") for j in JOINTS)


@main.command(epilog="""
\b
Examples:
  excavator-size trajectory                          # case ERR, free space
  excavator-size trajectory --case REE --load digging --all-columns --format csv > ree.csv
  excavator-size trajectory --set duty.profile=cubic --rows 11
""")
@_design_option
@click.option("--case", "case", default="ERR", show_default=True, metavar="CASE",
              help="Motion case: three letters E (extend) or R (retract) for boom, arm, bucket (thesis Table 6.4).")
@click.option("--load", type=click.Choice(("free", "digging")), default="free", show_default=True)
@click.option("--cycle-time", "cycle_time", type=float, default=None, metavar="S",
              help="Cycle time [s] (default: duty.cycle_time_s).")
@click.option("--all-columns", is_flag=True, help="Every report column (torques, cylinders, flows), not only the joint motion.")
@click.option("--rows", "n_rows", type=click.IntRange(min=2), default=21, show_default=True,
              help="Rows shown in a table (csv and json give every sample).")
@_format_option
@_common_options
def trajectory(design_path, case, load, cycle_time, all_columns, n_rows, fmt, sets, quiet):
    """Joint angles, rates and accelerations of one motion case (thesis Figs 6.4-6.6)."""
    sizing = _sizing()
    case = case.upper()
    if case not in sizing.MOTION_CASES:
        raise InputError("--case", f"unknown motion case {case!r}; give one of {', '.join(sizing.MOTION_CASES)}")
    _check_cycle_time(cycle_time)
    design = _load(design_path, sets, quiet)
    data = sizing.case_timeseries(design, case, load, cycle_time_s=cycle_time)
    for c, values in data.items():
        _finite().require_finite(values, f"trajectory column {c} ({case}, {load})")
    columns = list(data.keys()) if all_columns else [c for c in TRAJECTORY_COLUMNS if c in data]
    n = len(data["time_s"])
    if fmt == "json":
        _emit([], "json", "", json_obj={"design": design.name, "case": case, "load": load,
                                        **{c: data[c] for c in columns}})
        return
    arrays = [data[c].tolist() for c in columns]
    if fmt == "table":
        idx = sorted({round(i * (n - 1) / (n_rows - 1)) for i in range(n_rows)}) if n > n_rows else range(n)
    else:
        idx = range(n)
    rows = [{c: arrays[k][i] for k, c in enumerate(columns)} for i in idx]
    note = None if quiet or fmt != "table" or n <= n_rows else f"{len(rows)} of {n} samples shown; --format csv gives all."
    _emit(rows, fmt, f"Case {case}, {load}, {design.name}", columns, note=note)


# ----------------------------------------------------------------------------- simulate


@main.command(epilog="""
\b
Examples:
  excavator-size simulate                                # thesis Chapter 7 scenario
  excavator-size simulate --scenario my-run.toml --format csv > run.csv
  excavator-size simulate --formulation pads --t-end 2 --format json
  excavator-size simulate --out sim/                     # simulation.csv, summary.json, Figs 7.4-7.8
""")
@_design_option
@click.option("--scenario", "scenario_path", metavar="FILE", default=None,
              help="Scenario file (TOML: valve commands, end time, supply). Default: the thesis Chapter 7 run.")
@click.option("--formulation", type=click.Choice(("mass-matrix", "pads")), default=None,
              help="Mechanical formulation (default: the scenario's, normally mass-matrix).")
@click.option("--t-end", "t_end", type=float, default=None, metavar="S", help="End time [s] (default: the scenario's).")
@click.option("--out", "-o", "out", metavar="DIR", default=None,
              help="Also write a folder (atomically, like report): simulation.csv, summary.json, plots of Figs 7.4-7.8.")
@_format_option
@_common_options
def simulate(design_path, scenario_path, formulation, t_end, out, fmt, sets, quiet):
    """Coupled hydraulic-mechanical forward simulation of the machine (thesis Chapter 7).

    table: the run's facts per cylinder; csv: every time sample on stdout; json: the run summary.
    """
    sim = _simulation_api()
    if t_end is not None and not (math.isfinite(t_end) and 0.001 <= t_end <= 600.0):
        raise InputError("--t-end", f"must be a number of seconds from 0.001 to 600 (as scenario.t_end_s), got {t_end!r}")
    design = _load(design_path, sets, quiet)
    if out is not None:
        from . import report as rp

        rp.check_target(Path(out))  # refuse early, before the run
    scenario = sim.load_scenario(scenario_path)
    _announce_cost(quiet, t_end if t_end is not None else scenario.t_end_s, scenario.output_step_s)
    with _progress(quiet) as progress:
        progress("simulating the coupled machine", 0, 1)
        result = sim.simulate_excavator(design, scenario, formulation=formulation, t_end_s=t_end)
        for column, values in result.columns().items():
            _finite().require_finite(values, f"simulation column {column}")
        if out is not None:
            folder = rp.write_simulation(design, result, Path(out), overrides=sets, progress=progress)
            _info(quiet, f"wrote {folder}/ (simulation.csv, summary.json, plots/)")
    if fmt == "csv":
        from .report import columns_to_csv

        click.echo(columns_to_csv(result.columns()), nl=False)
        return
    summary = _plain(result.to_summary())
    if fmt == "json":
        _emit([], "json", "", json_obj=summary)
        return
    per = summary.get("cylinders") or {}
    rows = [{"cylinder": j, **v} for j, v in per.items()]
    title = (f"Simulation of {design.name}: scenario {summary.get('scenario')}, {summary.get('formulation')}, "
             f"{summary.get('supply')} supply, {summary.get('t_end_s')} s")
    _print_table(rows, title, transpose_by="cylinder",
                 note=None if quiet else f"solver {summary.get('tolerances', {}).get('method', '')}: "
                                         f"{summary.get('n_rhs_evaluations')} right-hand-side evaluations; "
                                         "--format csv gives the time histories.")


def _announce_cost(quiet, t_end_s, output_step_s):
    """A note on stderr before a large run: its output samples and their measured memory and time."""
    from .scenario import (BYTES_PER_OUTPUT_SAMPLE, SECONDS_PER_OUTPUT_SAMPLE, check_output_grid)

    samples = check_output_grid(t_end_s, output_step_s)
    if samples > LARGE_RUN_SAMPLES:
        _info(quiet, f"note: {samples:,} output samples: about {samples * BYTES_PER_OUTPUT_SAMPLE / 2**20:.0f} MiB "
                     f"and {samples * SECONDS_PER_OUTPUT_SAMPLE:.0f} s for the output alone")


#: Output samples above which `simulate` says what the run will cost before it starts.
LARGE_RUN_SAMPLES = 20_000


# ----------------------------------------------------------------------------- explore, sensitivity, compare


def _study_inputs(design_path, sets, vary, study_path, need_uncertain=False, uncertain=()):
    """The design's raw mapping and the checked study (bad study: one DesignError line, nothing written)."""
    from . import study as st
    from .design import apply_overrides, read_toml

    path = Path(design_path) if design_path is not None else REFERENCE_DESIGN
    raw, _ = read_toml(path, "design file", f"give an existing file or run 'excavator-size init {path}'")
    study = st.build_study(raw, sets, vary, study_path, need_uncertain=need_uncertain, uncertain_args=uncertain)
    base = apply_overrides(raw, list(study.sets))  # unknown --set keys fail here, before anything runs
    from .validation import design_from_mapping

    try:
        design_from_mapping(st.base_mapping(base, study), str(path))
    except DesignError as exc:  # a bad --set value is a bad study; a base that a varied key fixes is not
        if exc.key in {k for k, _ in study.sets}:
            raise
    return path, raw, study


def _out_folder(out):
    from . import explore as ex

    target = Path(out)
    ex.check_folder(target)
    return target


@main.command(epilog="""
\b
Examples:
  excavator-size explore --vary duty.cycle_time_s=10:30:5 --out cycle/
  excavator-size explore --vary duty.cycle_time_s=10:30:3 --vary pump.supply_pressure_mpa=12:16:3 --out grid/
  excavator-size explore --vary soil.name=sandy-loam,clay,loam,gravel --size > soils.csv
  excavator-size explore --uncertain soil.critical_force_kn=normal:4.5:0.5 --monte-carlo 8 --seed 1 --out mc/
\b
Without --out the CSV streams to stdout. Exit codes: 0 the study ran (whatever the verdicts), 2 a bad study.
""")
@_design_option
@click.option("--vary", "vary", metavar="KEY=START:STOP:N|KEY=a,b", multiple=True,
              help="Vary a design key over N evenly spaced values from START to STOP (inclusive), or over listed "
                   "values (numbers, soil names, choices). Repeatable: the grid is the product of all.")
@click.option("--study", "study_path", metavar="FILE", default=None,
              help="Study file (TOML): [vary] axes and [uncertain] distributions (see README).")
@click.option("--size", "do_size", is_flag=True, help="Also size every point as `size` does (bores, flow, power, cycle time).")
@click.option("--uncertain", "uncertain", metavar="KEY=DIST:P1:P2[:P3]", multiple=True,
              help="An uncertain input for --monte-carlo: normal:MEAN:SD, uniform:LOW:HIGH or triangular:LOW:MODE:HIGH "
                   "(repeatable; wins over the study and design files).")
@click.option("--monte-carlo", "mc", type=click.IntRange(min=1), default=None, metavar="N",
              help="Draw N samples of the uncertain inputs instead of a grid (sizes every sample).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the Monte Carlo draws.")
@click.option("--out", "-o", "out", metavar="DIR", default=None,
              help="Write a folder: explore.csv (or montecarlo.csv, quantiles.csv), study.json, plots/.")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, metavar="N",
              help="Worker processes (default: all cores).")
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Run the points on a Dask cluster (pip install 'excavator-sizing[cluster]').")
@_common_options
def explore(design_path, vary, study_path, do_size, uncertain, mc, seed, out, jobs, scheduler, sets, quiet):
    """Evaluate a grid of designs (or Monte Carlo samples) as `check` does; one CSV row per point.

    Columns: point, the varied keys (dotted names, file units), passed, reason (why a point did not
    validate), failed_limits, one <limit id>_margin per limit, and with --size the sized outputs.
    """
    from . import explore as ex
    from . import study as st

    path, raw, study = _study_inputs(design_path, sets, vary, study_path, need_uncertain=mc is not None, uncertain=uncertain)
    if mc is None and not study.axes:
        raise InputError("--vary", "nothing to explore; give --vary KEY=START:STOP:N (or a [vary] table with --study) "
                                   "or --monte-carlo N")
    if mc is not None and study.axes:
        raise InputError("--monte-carlo", "give a grid (--vary / [vary]) or --monte-carlo, not both")
    mode = "monte-carlo" if mc is not None else "grid"
    n = mc if mc is not None else study.n_grid
    if n > 10_000_000:
        raise InputError("--vary", f"the grid has {n} points; keep it under 10,000,000")
    target = _out_folder(out) if out is not None else None
    ctx = ex.Context(raw=st.base_mapping(raw, study), source=str(path), study=study, size=do_size or mode == "monte-carlo",
                     mode=mode, seed=seed, n_points=n)
    with _progress(quiet) as progress:
        progress(f"{mode}: {n} points", 0, n)
        summary = ex.run_study(ctx, target, sys.stdout, jobs, scheduler,
                               progress=lambda d, t: progress(f"{mode}: {t} points", d, t))
    if summary is not None:
        pp = summary.pass_probability()
        _info(quiet, f"pass probability {pp['pass_probability']:.4f} ({pp['passed']} of {pp['samples']} samples; "
                     f"95 % Wilson interval {pp['ci95_low']:.4f}-{pp['ci95_high']:.4f}; {pp['invalid']} did not validate)")
    if target is not None:
        _info(quiet, f"wrote {target}/")


@main.command(epilog="""
\b
Examples:
  excavator-size sensitivity --key soil.critical_force_kn --key joints.min_transmission_angle_deg
  excavator-size sensitivity --key pump.efficiency --step 0.05 --format csv > sensitivity.csv
  excavator-size sensitivity --key engine.rated_power_hp --out sens/    # sensitivity.csv, ranked.csv, tornado.png
  (without --key: every numeric key of the design, 1 % steps)
""")
@_design_option
@click.option("--key", "keys", metavar="KEY", multiple=True, help="Only these keys (repeatable; default every numeric key).")
@click.option("--step", type=click.FloatRange(min=0.0, min_open=True), default=0.01, show_default=True,
              help="Relative step h / |x0| of the central difference (a key whose value is 0: absolute, in its unit).")
@click.option("--absolute", is_flag=True, help="--step is absolute, in each key's own unit (e.g. 0.5 for 0.5 deg or 0.5 mm).")
@click.option("--out", "-o", "out", metavar="DIR", default=None, help="Write sensitivity.csv, ranked.csv and plots/tornado.png.")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None, metavar="N", help="Worker processes (default: all cores).")
@_format_option
@_common_options
def sensitivity(design_path, keys, step, absolute, out, jobs, fmt, sets, quiet):
    """Elasticities of the headline outputs (bores, pump flow, peak power, shortest cycle, engine margin)
    to every numeric design key, by central differences; ranked, with a tornado plot.

    Elasticity = (x0 / y0) dy/dx; for the engine margin, x0 dm/dx (the margin's change per relative
    change of the key). Outputs are on the design's own bores except the optimal bores (see README).
    """
    from . import explore as ex
    from . import sensitivity as se
    from .design import read_toml

    path = Path(design_path) if design_path is not None else REFERENCE_DESIGN
    raw, _ = read_toml(path, "design file", f"give an existing file or run 'excavator-size init {path}'")
    raw.pop("uncertainty", None)
    from .design import parse_override

    pairs = [parse_override(x) for x in sets]
    if not absolute and step > 0.5:
        raise InputError("--step", f"a relative step must be at most 0.5, got {step:g}; give --absolute for a step in the key's unit")
    todo = se.tasks(raw, pairs, keys, step, absolute)  # bad keys fail here, before anything runs
    _load(design_path, sets)  # the base design must validate
    target = _out_folder(out) if out is not None else None
    with _progress(quiet) as progress:
        progress("sensitivity", 0, len(todo))
        rows = se.run(raw, pairs, keys, step, jobs=jobs or ex.default_jobs(), source=str(path),
                      progress=lambda d, t: progress(f"sensitivity: {t} keys", d, t), absolute=absolute)
    ranked = se.rank(rows, se.read_tags(path))
    if target is not None:
        se.write_folder(target, rows, ranked, str(raw.get("design", {}).get("name", "")))
        _info(quiet, f"wrote {target}/")
    if fmt == "json":
        _emit([], "json", "", json_obj={"design": str(path), "step": step, "ranked": ranked, "rows": rows})
    elif fmt == "csv":
        _write_csv(rows)
    else:
        shown = ranked
        _print_table([{k: (f"{v:+.3f}" if isinstance(v, float) and k in se.OUTPUTS else v) for k, v in r.items()} for r in shown],
                     f"Sensitivity of {path.name} ({step:g} {'absolute' if absolute else 'relative'} steps, central differences), "
                     "ranked by the largest |elasticity|",
                     columns=["rank", "key", "marked", "value", *se.OUTPUTS],
                     note=None if quiet else "cells: elasticity (x0/y0) dy/dx; engine_power_margin: x0 dm/dx. "
                                             "--format csv gives every difference.")


@main.command(epilog="""
\b
Examples:
  excavator-size init old.toml
  excavator-size init new.toml --set engine.rated_power_hp=12
  excavator-size compare old.toml new.toml
  excavator-size compare old.toml new.toml --format csv > diff.csv
  (a report folder in place of a design file compares its summary.json)
""")
@click.argument("a", metavar="A")
@click.argument("b", metavar="B")
@click.option("--format", "-f", "fmt", type=click.Choice(("text", "json", "csv")), default="text", show_default=True)
@click.option("--all", "show_all", is_flag=True, help="text: show unchanged outputs and limits too.")
@click.option("--quiet", "-q", is_flag=True, help="Print only the result.")
def compare(a, b, fmt, show_all, quiet):
    """Compare two designs (TOML files) or two report folders: keys that differ, headline outputs and
    every limit side by side with the change B - A. Exit 0 whatever the differences."""
    from . import compare as cm

    result = cm.compare(a, b)
    if fmt == "json":
        _emit([], "json", "", json_obj=result)
        return
    if fmt == "csv":
        _write_csv(cm.csv_rows(result), ["section", "name", "unit", "a", "b", "change"])
        return
    click.echo(f"A: {result['a']} ({'pass' if result['a_passed'] else 'fail'})")
    click.echo(f"B: {result['b']} ({'pass' if result['b_passed'] else 'fail'})")
    if result["identical"]:
        click.echo("no differences: the same keys, outputs and limits")
        return
    def _cell_text(v):  # one value of a key or an output, as the CSV writes it (9 significant digits)
        if v is None:
            return "-"
        return _cell_csv(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else str(v)

    click.echo(f"keys that differ: {len(result['keys'])}")
    for r in result["keys"]:
        click.echo(f"  {r['key']}: {_cell_text(r['a'])} -> {_cell_text(r['b'])}")
    click.echo("outputs (A -> B, change):")
    for r in result["outputs"]:
        if show_all or r["differs"]:
            rel = "" if r["relative_change"] is None else f" ({r['relative_change']:+.2%})"
            click.echo(f"  {r['quantity']}: {_cell_text(r['a'])} -> {_cell_text(r['b'])}{rel}")
    click.echo("limits (margin A -> B; verdict):")
    for r in result["limits"]:
        if show_all or r["differs"]:
            va = "-" if r["a_margin"] is None else f"{r['a_margin']:+.1%}"
            vb = "-" if r["b_margin"] is None else f"{r['b_margin']:+.1%}"
            pa = "ok" if r["a_passed"] else "FAIL"
            pb = "ok" if r["b_passed"] else "FAIL"
            click.echo(f"  {r['id']}: {va} -> {vb}; {pa} -> {pb}")


def _simulation_api():
    try:
        from . import simulation
    except ImportError as exc:  # pragma: no cover - the module ships with the package
        raise InputError("simulate", f"the simulation module cannot be imported: {exc}") from None
    if not hasattr(simulation, "simulate_excavator"):
        raise InputError("simulate", "this version has no coupled simulation (simulation.simulate_excavator)")
    return simulation


# ----------------------------------------------------------------------------- entry


if __name__ == "__main__":  # pragma: no cover
    main()
