"""Sorting on a worker thread so that a viewport never waits for a sort.

``BackgroundSorter.request(key, eye)`` returns at once: the first time after sorting
synchronously (there is nothing to draw before), later with a ``LiveResult`` that shows
the last finished order while the worker sorts the newest requested view. Views asked
for while the worker is busy are coalesced: only the latest one is sorted next. The
compiled sort releases the GIL (ctypes), so the UI thread keeps running meanwhile.
A ``sort`` that hands back its previous result (reuse.ReusedSort) leaves ``generation``
as it is, so the caller knows there is nothing new to redraw.
No bpy here: the caller gathers everything the sort needs on the main thread.
"""
from __future__ import annotations

import threading
from typing import Any, Callable


class LiveResult:
    """A sort result that always reads the newest finished one (order, group_spans,
    groups and every other attribute)."""

    def __init__(self, sorter: "BackgroundSorter"):
        self._sorter = sorter

    def __getattr__(self, name):
        return getattr(self._sorter.latest(), name)


class BackgroundSorter:
    """Runs ``sort(eye)`` on one daemon worker thread, the latest request first."""

    def __init__(self, sort: Callable[[Any], Any]):
        self._sort = sort
        self._cv = threading.Condition()
        self._result = None      # newest finished result
        self._result_key = None  # the key it was sorted for
        self._pending = None     # (key, eye) waiting for the worker
        self._busy = False
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        self.live = LiveResult(self)
        self.generation = 0  # bumped when a new result object comes in (a reused one is not new)

    # ---- the caller's (main thread's) side
    def request(self, key, eye):
        """The result to draw now for view ``eye`` (identified by ``key``)."""
        self._raise_error()
        with self._cv:
            if self._result is None:  # first view: sort now, there is no older order
                first = True
            else:
                first = False
                if key != self._result_key:
                    self._pending = (key, eye)
                    self._start()
                    self._cv.notify()
        if first:
            res = self._sort(eye)
            with self._cv:
                self._result, self._result_key = res, key
        return self.live

    def latest(self):
        self._raise_error()
        with self._cv:
            return self._result

    def idle(self) -> bool:
        """True when no sort is running or waiting (the shown order is the newest view's)."""
        with self._cv:
            return not self._busy and self._pending is None

    def wait(self, timeout: float | None = None) -> bool:
        """Block until idle (tests, final renders); False on timeout."""
        with self._cv:
            ok = self._cv.wait_for(lambda: not self._busy and self._pending is None, timeout)
        self._raise_error()
        return ok

    def _raise_error(self):
        if self._error is not None:
            err, self._error = self._error, None
            raise err

    # ---- the worker's side
    def _start(self):
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._run, name="tetra-sort", daemon=True)
            self._thread.start()

    def _run(self):
        while True:
            with self._cv:
                if not self._cv.wait_for(lambda: self._pending is not None, timeout=30.0):
                    self._thread = None  # idle for a while: end; request() starts another
                    return
                key, eye = self._pending
                self._pending = None
                self._busy = True
            try:
                res = self._sort(eye)
                err = None
            except BaseException as e:  # surfaced on the caller's thread, not lost
                res, err = None, e
            with self._cv:
                if err is None:
                    self.generation += res is not self._result
                    self._result, self._result_key = res, key
                else:
                    self._error = err
                self._busy = False
                self._cv.notify_all()
