"""Reading a series' steps before it becomes an object (core/mesh/series_load.py): progress
over all jobs, cancel between steps with a message naming where it stopped and no result
kept, a bad series as that job's error while the others load, and the worker thread giving
what the inline run gives (the blobs pack_series makes)."""
import threading

import numpy as np
import pytest

from tetra_convexify.core.mesh.blobs import unpack_arrays
from tetra_convexify.core.mesh.series import Series, pack_series
from tetra_convexify.core.mesh.series_load import SeriesLoad
from tetra_convexify.sample_scenes.gen_series import write_series


@pytest.fixture()
def two_series(tmp_path):
    return write_series(tmp_path / "a", 3), write_series(tmp_path / "b", 4, name="wave")


def test_inline_load_reads_every_step_once_with_progress(two_series):
    a, b = two_series
    sa, sb = Series.open(a["pvd"]), Series.open(b["series"])
    load = SeriesLoad([(sa, True), (sb, False)])
    seen = []
    for s in (sa, sb):  # progress as the operator's timer sees it
        s._read = (lambda read: lambda step: (seen.append(load.done), read(step))[1])(s._read)
    load.run()
    assert load.total == 7 and load.done == 7 and load.fraction == 1.0
    # one file read per step, progress counted across jobs (Series.scan's summary may read
    # step 0 again once its LRU has dropped it)
    assert seen[:7] == [0, 1, 2, 3, 4, 5, 6] and seen[7:] in ([], [7])
    assert sa.reads == 3 and load.errors == [None, None] and load.cancelled is None
    want = pack_series(Series.open(a["pvd"]))  # an independent packing of the same files
    steps = [blob for kind, _, blob in load.results[0] if kind == "step"]
    assert len(steps) == 3
    for got, ref in zip(steps, want["steps"]):
        g, r = unpack_arrays(got), unpack_arrays(ref)
        assert sorted(g) == sorted(r) and all(np.array_equal(g[k], r[k]) for k in g)
    assert load.results[1] is True  # relative paths: checked, nothing kept


def test_cancel_between_steps_keeps_nothing_and_says_where(two_series):
    a, b = two_series
    sa, sb = Series.open(a["pvd"]), Series.open(b["pvd"])
    load = SeriesLoad([(sa, True), (sb, True)])
    read = sb._read

    def read_then_escape(step):  # Esc pressed while step 1 of the second series is read
        if step.index == 1:
            load.cancel()
        return read(step)

    sb._read = read_then_escape
    load.run()
    assert load.cancelled == f"cancelled after 2 of 4 steps of {b['pvd']}"
    assert load.results == [None, None]  # the finished first series is dropped too
    assert sb.reads == 2 and load.done == 3 + 2


def test_a_bad_series_is_its_jobs_error_and_the_next_one_loads(two_series):
    import meshio

    a, b = two_series
    m = meshio.read(str(a["files"][2]))
    del m.point_data["temperature"]
    meshio.write(str(a["files"][2]), m)
    load = SeriesLoad([(Series.open(a["pvd"]), True), (Series.open(b["pvd"]), True)])
    load.run()
    assert load.results[0] is None and "flow_0002.vtu" in load.errors[0] and "step 2" in load.errors[0]
    assert "'temperature'" in load.errors[0]
    assert load.errors[1] is None and sum(k == "step" for k, _, _ in load.results[1]) == 4
    assert load.cancelled is None


def test_the_worker_thread_gives_the_inline_result_and_can_be_cancelled(two_series):
    a, _ = two_series
    inline = SeriesLoad([(Series.open(a["pvd"]), True)])
    inline.run()
    threaded = SeriesLoad([(Series.open(a["pvd"]), True)])
    threaded.start()
    assert threaded.wait(60) and threaded.finished()
    assert [(k, key, bytes(v)) for k, key, v in threaded.results[0]] == [(k, key, bytes(v)) for k, key, v in inline.results[0]]
    # cancel while the worker is blocked inside a step
    s = Series.open(a["pvd"])
    gate, inside = threading.Event(), threading.Event()
    read = s._read
    s._read = lambda step: (inside.set(), gate.wait(10), read(step))[2]
    load = SeriesLoad([(s, True)])
    load.start()
    assert inside.wait(10) and not load.finished()
    load.cancel()
    gate.set()
    assert load.wait(60) and load.cancelled.startswith("cancelled after 1 of 3 steps") and load.results == [None]
