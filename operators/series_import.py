"""Reading the steps of the series an import found, then making their objects.

Background Blender (and any call without a window) reads inline. In the interactive UI a
worker thread reads (core/mesh/series_load.py) while a modal operator polls it from a
timer, like convexify_op: progress in the status bar, Esc cancels. Objects are made on the
main thread once every step is read; a cancelled load makes none.
"""
from __future__ import annotations

from dataclasses import dataclass

import bpy

from ..core.errors import MeshError
from ..core.mesh.series_load import SeriesLoad
from . import modal_progress
from .safety import reported
from .series import series_object
from .tetra_object import create_or_nothing, select_only


@dataclass
class PendingSeries:
    load: SeriesLoad
    paths: list
    field: str | None


_pending: list = []  # loads handed from the import operator to TETRA_OT_load_series


def load_series(op, context, jobs: list, field: str | None):
    """Read the series of ``jobs`` [(path, Series, packed)]. Inline: the new objects.
    Interactive: None at once; the modal operator makes the objects when the steps are in."""
    pend = PendingSeries(SeriesLoad([(s, packed) for _, s, packed in jobs]), [p for p, _, _ in jobs], field)
    if bpy.app.background or context.window is None:
        pend.load.run()
        return finish(op, context, pend)
    _pending.append(pend)
    try:
        bpy.ops.tetra.load_series("INVOKE_DEFAULT")
    except RuntimeError:  # no modal operator can start from here: read inline
        if pend in _pending:
            _pending.remove(pend)
        pend.load.run()
        return finish(op, context, pend)
    return None


def finish(op, context, pend: PendingSeries) -> list:
    """The objects of a finished load, each bad series reported; none after a cancel."""
    load = pend.load
    if load.cancelled:
        op.report({"WARNING"}, f"Series import {load.cancelled}; nothing was added")
        return []
    obs = []
    for j, (path, (s, packed)) in enumerate(zip(pend.paths, load.jobs)):
        if load.errors[j]:
            op.report({"ERROR"}, load.errors[j])
            continue
        blobs = load.results[j] if packed else None
        try:
            obs.append(create_or_nothing(series_object, op, context, path, s, blobs, pend.field))
        except MeshError as e:
            op.report({"ERROR"}, str(e))
        except Exception as e:  # never a traceback in the UI
            op.report({"ERROR"}, f"{path}: could not import the series: {type(e).__name__}: {e}")
    return obs


class TETRA_OT_load_series(bpy.types.Operator):
    """Read every step of the imported time series (Esc cancels)"""

    bl_idname = "tetra.load_series"
    bl_label = "Load Time Series"
    bl_options = {"REGISTER", "UNDO", "INTERNAL"}

    _timer = None
    _pend = None

    @reported
    def execute(self, context):  # no window: read inline
        if not _pending:
            self.report({"ERROR"}, "No time series is waiting to be loaded")
            return {"CANCELLED"}
        pend = _pending.pop(0)
        pend.load.run()
        return self._done(context, finish(self, context, pend))

    @reported
    def invoke(self, context, event):
        if not _pending or context.window is None:
            return self.execute(context)
        self._pend = _pending.pop(0)
        self._pend.load.start()
        return modal_progress.begin(self, context)

    def modal(self, context, event):
        load = self._pend.load
        if event.type == "ESC":
            load.cancel()
        if event.type == "TIMER":
            context.window_manager.progress_update(int(1000 * load.fraction))
            context.workspace.status_text_set(f"Loading time series: {load.done} of {load.total} steps (Esc to cancel)")
            if load.finished():
                self._stop(context)
                try:
                    obs = finish(self, context, self._pend)
                except Exception as e:  # never a traceback in the UI
                    self.report({"ERROR"}, f"{self.bl_label} failed: {type(e).__name__}: {e}")
                    return {"CANCELLED"}
                return self._done(context, obs)
        return {"RUNNING_MODAL"} if event.type == "ESC" else {"PASS_THROUGH"}

    def cancel(self, context):  # Blender ends the operator (a file is loaded, the window closes)
        self._pend.load.cancel()
        self._stop(context)

    def _stop(self, context):
        modal_progress.end(self, context)

    @staticmethod
    def _done(context, obs):
        if not obs:
            return {"CANCELLED"}
        select_only(context, obs)
        return {"FINISHED"}


CLASSES = (TETRA_OT_load_series,)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
