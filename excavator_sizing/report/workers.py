"""Worker processes of the report: the parallel drawing pool and the background simulation."""

from __future__ import annotations

import os
from pathlib import Path

from .data import ReportData
from .folder import ReportError
from .figures import _mpl, draw



def _worker_signals() -> None:
    """In a forked worker: ignore SIGINT and SIGTERM. The parent handles Ctrl-C and SIGTERM (also
    when they reach the whole process group) and then stops its workers itself: the drawing pool
    is shut down, the background simulation killed; a worker whose parent died reads EOF and exits."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _draw_child(func: str, path: str) -> str:
    """Worker side of the parallel drawing (forked: the data is inherited, not pickled)."""
    draw(func, _CHILD_DATA, Path(path))
    return path


def _jobs(n_plots: int) -> int:
    """Worker processes for drawing: EXCAVATOR_SIZE_JOBS, else up to 4 on a forking platform; 1 = in process."""
    import multiprocessing

    env = os.environ.get("EXCAVATOR_SIZE_JOBS", "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            raise ReportError("EXCAVATOR_SIZE_JOBS", f"must be a whole number, got {env!r}") from None
    if "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return max(1, min(os.cpu_count() or 1, 4, n_plots))


def _draw_all(data: ReportData, plots, folder: Path, progress, first: int, total: int, side_work) -> list[str]:
    """Draw every plot into ``folder``; ``side_work()`` (the CSV writing) runs while the workers draw."""
    global _CHILD_DATA
    jobs = _jobs(len(plots))
    _mpl()  # import once in the parent so that forked workers inherit it
    if jobs == 1:
        side_work()
        for k, (fname, _, _, func) in enumerate(plots):
            progress(f"drawing {fname}", first + k, total)
            draw(func, data, folder / fname)
        return [fname for fname, *_ in plots]
    import multiprocessing
    from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait

    _CHILD_DATA = data
    try:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_worker_signals) as pool:
            futures = [pool.submit(_draw_child, func, str(folder / fname)) for fname, _, _, func in plots]
            try:
                side_work()
                done_count = 0
                pending = set(futures)
                while pending:
                    done, pending = wait(pending, timeout=0.1, return_when=FIRST_EXCEPTION)
                    for f in done:
                        f.result()  # re-raises a drawing error here
                    if done:
                        done_count += len(done)
                        progress(f"drawing plots ({done_count}/{len(plots)})", first + done_count, total)
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
    finally:
        _CHILD_DATA = None
    return [fname for fname, *_ in plots]


class Background:
    """Run ``fn(*args)`` in a forked process; :meth:`result` returns its value or re-raises its error.

    Used to run the (slow) coupled simulation while the sizing tables and plots are written.
    """

    def __init__(self, fn, *args):
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_background_main, args=(send, fn, args), daemon=True)
        self._proc.start()
        send.close()
        self._outcome = None

    def result(self):
        if self._outcome is None:
            try:
                self._outcome = self._recv.recv()
            except EOFError:
                self._outcome = (False, RuntimeError("the background process ended without a result"))
            finally:
                self._proc.join()
        ok, value = self._outcome
        if ok:
            return value
        raise value

    def cancel(self) -> None:
        if self._proc.is_alive():
            self._proc.kill()  # the worker ignores SIGTERM (see _worker_signals)
        self._proc.join()
        self._recv.close()


def _background_main(conn, fn, args):
    _worker_signals()
    try:
        value = (True, fn(*args))
    except BaseException as exc:  # noqa: BLE001 - sent back to the parent
        value = (False, exc)
    try:
        conn.send(value)
    except Exception as exc:  # noqa: BLE001 - an unpicklable result or error
        conn.send((False, RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        conn.close()


