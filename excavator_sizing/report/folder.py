"""Report folders on disk: the marker file, the refusal of foreign targets, atomic replacement.

One implementation shared by ``excavator-size report`` and ``excavator-size simulate --out``: the
content is written into a temporary folder beside the target (``.tmp-<name>-*``) and moved into
place only when complete; an interrupted run removes its temporary folder and leaves the previous
folder as it was; an existing folder without the marker is never touched.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .. import __version__

MARKER = ".excavator-size-report"
TOOL = "excavator-size"


class ReportError(Exception):
    """A report folder that cannot be written; ``key`` names the option to change."""

    def __init__(self, key: str, message: str):
        self.key = key
        super().__init__(f"{key}: {message}" if key else message)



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

