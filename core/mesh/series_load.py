"""Reading every step of one or more series before they become objects, with progress and
cancel, on a worker thread or inline (no bpy: the import operator polls it from a timer).

Each job is (Series, packed): a packed job keeps the step blobs the .blend will hold
(``iter_packed``), a relative one only checks every step (``Series.scan``). A bad series is
that job's error and the next job goes on; cancelling stops every job, and then none of
them may become an object (the caller creates objects only from a finished, uncancelled
load, so nothing half-made is left).
"""
from __future__ import annotations

import threading

from ..errors import MeshError
from .series import SeriesCancelled, iter_packed


class SeriesLoad:
    def __init__(self, jobs: list):
        self.jobs = [(s, bool(packed)) for s, packed in jobs]
        self.total = sum(len(s) for s, _ in self.jobs)
        self.done = 0              # steps read so far, over all jobs
        self.results: list = [None] * len(self.jobs)  # per job: blobs (packed), True (relative) or None
        self.errors: list = [None] * len(self.jobs)   # per job: the message of a bad series
        self.cancelled: str | None = None             # "cancelled after i of n steps of <source>"
        self._cancel = False
        self._thread: threading.Thread | None = None

    @property
    def fraction(self) -> float:
        return self.done / self.total if self.total else 1.0

    def cancel(self):
        """Ask the load to stop before its next step (any thread)."""
        self._cancel = True

    def run(self):
        """Read every job's steps (the worker's body; call it directly to run inline)."""
        for j, (s, packed) in enumerate(self.jobs):
            base = self.done

            def progress(d, _n, base=base):
                self.done = base + d

            try:
                if packed:
                    self.results[j] = list(iter_packed(s, progress, self._cancelled))
                else:
                    s.scan(progress, self._cancelled)
                    self.results[j] = True
            except SeriesCancelled as e:  # "cancelled after i of n steps"
                self.cancelled = f"{e} of {s.source or 'the series'}"
                self.results = [None] * len(self.jobs)
                return
            except MeshError as e:
                self.errors[j] = str(e)
            except Exception as e:  # reported by the caller, not lost in the thread
                self.errors[j] = f"{s.source}: could not read the series: {type(e).__name__}: {e}"
            self.done = base + len(s)

    def _cancelled(self) -> bool:
        return self._cancel

    def start(self):
        self._thread = threading.Thread(target=self.run, name="tetra-series-load", daemon=True)
        self._thread.start()

    def finished(self) -> bool:
        return self._thread is None or not self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> bool:
        if self._thread is not None:
            self._thread.join(timeout)
        return self.finished()

