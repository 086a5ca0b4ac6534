"""A modal operator's timer and progress bar: started in invoke, ended when the work is
done or cancelled (convexify and the series load share it)."""
from __future__ import annotations


def begin(op, context, interval: float = 0.1):
    """Poll ``op.modal`` every ``interval`` seconds with a 0..1000 progress bar."""
    wm = context.window_manager
    op._timer = wm.event_timer_add(interval, window=context.window)
    wm.progress_begin(0, 1000)
    wm.modal_handler_add(op)
    return {"RUNNING_MODAL"}


def end(op, context):
    """Remove the timer and the progress bar and clear the status text (safe twice)."""
    wm = context.window_manager
    if getattr(op, "_timer", None) is not None:
        wm.event_timer_remove(op._timer)
        op._timer = None
    wm.progress_end()
    context.workspace.status_text_set(None)
