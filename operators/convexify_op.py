"""Convexify operator: fills the exterior with imaginary convex cells (runs in a worker
thread with progress in the status bar; Esc cancels; in background mode it runs inline)."""
from __future__ import annotations

import threading

import bpy

from . import modal_progress, storage
from .storage import NeedsActiveTetra, active_tetra
from .safety import reported


def record_stats(ob, conv):
    st = conv.stats()
    ob.data["tetra_stats"] = {k: (float(v) if isinstance(v, float) else int(v)) for k, v in st.items() if isinstance(v, (int, float))}


class TETRA_OT_convexify(NeedsActiveTetra, bpy.types.Operator):
    """Split the space between the mesh and its convex hull (or bounding box) into imaginary convex cells, so that the visibility order is exact"""

    bl_idname = "tetra.convexify"
    bl_label = "Convexify"
    bl_options = {"REGISTER", "UNDO"}

    _thread = None
    _timer = None

    def _start(self, context):
        from ..core.convexify.result import ConvexifyCancelled
        from ..core.convexify.cutting import convexify

        ob = active_tetra(context)
        s = ob.tetra
        mesh = storage.load_mesh(ob.data)
        self._ob_name = ob.name
        self._state = {"fraction": 0.0, "message": "", "cancel": False, "result": None, "error": None}
        st = self._state

        def work():
            try:
                st["result"] = convexify(
                    mesh, exterior=s.exterior, candidates=s.candidates, seed=s.seed, restarts=s.restarts,
                    max_elongation=s.max_elongation if s.max_elongation >= 1.0 else None,
                    max_contacts=s.max_contacts or None,
                    progress=lambda f, m="": st.update(fraction=float(f), message=str(m)),
                    should_cancel=lambda: st["cancel"])
            except ConvexifyCancelled:
                st["error"] = "cancelled"
            except Exception as e:  # reported in the status bar, not as a traceback
                st["error"] = f"{type(e).__name__}: {e}"
        return work

    def _finish(self, context):
        st = self._state
        ob = bpy.data.objects.get(self._ob_name)
        if st["error"] == "cancelled":
            self.report({"WARNING"}, "Convexify cancelled; nothing changed")
            return {"CANCELLED"}
        if st["error"] or ob is None:
            self.report({"ERROR"}, f"Convexify failed: {st['error'] or 'object was removed'}")
            return {"CANCELLED"}
        conv = st["result"]
        storage.store_convexification(ob.data, conv)
        record_stats(ob, conv)
        from .volume_source import refresh_object

        refresh_object(ob)
        stt = conv.stats()
        self.report({"INFO"}, f"Convexified {ob.name}: {stt['imaginary_cells']} imaginary cells, "
                              f"{stt['imaginary_faces_mean']:.1f} faces per cell, {stt['cuts']} cuts, {stt['seconds']:.1f} s")
        return {"FINISHED"}

    @reported
    def execute(self, context):
        work = self._start(context)
        work()
        return self._finish(context)

    @reported
    def invoke(self, context, event):
        if bpy.app.background:
            return self.execute(context)
        work = self._start(context)
        self._thread = threading.Thread(target=work, daemon=True)
        self._thread.start()
        return modal_progress.begin(self, context)

    def modal(self, context, event):
        wm = context.window_manager
        if event.type == "ESC":
            self._state["cancel"] = True
        if event.type == "TIMER":
            wm.progress_update(int(1000 * self._state["fraction"]))
            context.workspace.status_text_set(f"Convexify: {self._state['message']} (Esc to cancel)")
            if not self._thread.is_alive():
                modal_progress.end(self, context)
                return self._finish(context)
        return {"RUNNING_MODAL"} if event.type == "ESC" else {"PASS_THROUGH"}


CLASSES = (TETRA_OT_convexify,)

register, unregister = bpy.utils.register_classes_factory(CLASSES)
