"""Farm routes: the Flamenco job type's compileJob under Node against a fake of Flamenco's
author API, and the Slurm array script run locally as two array tasks. Both are executed
with a fake `blender` that reads its command line the way Blender does (-b FILE -o PATH -F FMT
-f A..B, processed in order) and writes the frame files it was asked for; the tests check that
every requested frame is rendered exactly once, by commands Blender accepts."""
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FLAMENCO = ROOT / "farm" / "flamenco"
SLURM = ROOT / "farm" / "slurm"
NODE = shutil.which("node")

FAKE_BLENDER = r'''#!{python}
import json, os, re, sys
args = sys.argv[1:]
log = {{"argv": args, "frames": []}}
i, blend, out = 0, None, "//render/frame_####"

def write(f, pattern):
    path = re.sub(r"#+", lambda m: str(f).zfill(len(m.group())), pattern)
    if path.startswith("//"):
        path = os.path.join(os.path.dirname(blend), path[2:])
    os.makedirs(os.path.dirname(path), exist_ok=True)
    open(path, "w").write(blend)
    log["frames"].append(f)
while i < len(args):
    a = args[i]
    if a in ("-b", "--background"):
        i += 1
    elif a in ("-o", "--render-output"):
        out = args[i + 1]; i += 2
    elif a in ("-F", "--render-format"):
        assert args[i + 1] in ("PNG", "OPEN_EXR"), args[i + 1]; i += 2
    elif a in ("-f", "--render-frame"):
        assert blend, "-f before the .blend: Blender would render the startup scene"
        for part in args[i + 1].split(","):
            lo, _, hi = part.partition("..")
            for f in range(int(lo), int(hi or lo) + 1):
                write(f, out + ".png")
        i += 2
    elif a in ("-P", "--python"):
        assert blend and os.path.isfile(args[i + 1]), "script after the .blend, and present"
        log["script"] = os.path.basename(args[i + 1])
        rest = args[args.index("--") + 1:]
        lo, hi = map(int, rest[rest.index("--frames") + 1: rest.index("--frames") + 3])
        for f in range(lo, hi + 1):
            write(f, rest[rest.index("--out") + 1])
        break
    elif a.endswith(".blend"):
        assert os.path.isfile(a), a
        blend = a; i += 1
    else:
        raise SystemExit(f"fake blender: unexpected argument {{a!r}}")
with open(os.environ["FAKE_BLENDER_LOG"], "a") as fh:
    fh.write(json.dumps(log) + "\n")
'''


@pytest.fixture()
def fake_blender(tmp_path):
    bindir = tmp_path / "bin"
    bindir.mkdir()
    exe = bindir / "blender"
    exe.write_text(FAKE_BLENDER.format(python=sys.executable))
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    blend = tmp_path / "shot" / "scene.blend"
    blend.parent.mkdir()
    blend.write_bytes(b"BLENDER-v500")
    log = tmp_path / "blender.log"
    env = dict(os.environ, FAKE_BLENDER_LOG=str(log), PATH=f"{bindir}{os.pathsep}{os.environ['PATH']}")
    return exe, blend, log, env


def _runs(log):
    return [json.loads(l) for l in log.read_text().splitlines()] if log.exists() else []


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_flamenco_job_type_under_node():
    res = subprocess.run([NODE, "--test", str(FLAMENCO / "test" / "compile_job.test.js")], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    assert "# fail 0" in res.stdout and "# pass 5" in res.stdout


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_flamenco_tasks_render_every_frame_once(fake_blender, tmp_path):
    exe, blend, log, env = fake_blender
    dump = tmp_path / "tasks.json"
    spec = {"blendfile": str(blend), "render_output_path": str(tmp_path / "out" / "frame_####"),
            "frames": "1-23,30", "chunk_size": 8, "blender_exe": str(exe),
            "volume_script": str(ROOT / "farm" / "render_frames.py")}
    res = subprocess.run([NODE, "--test", str(FLAMENCO / "test" / "compile_job.test.js")], capture_output=True,
                         text=True, timeout=120, env=dict(env, TETRA_FLAMENCO_DUMP=str(dump), TETRA_FLAMENCO_JOB=json.dumps(spec)))
    assert res.returncode == 0, res.stdout[-3000:]
    tasks = json.loads(dump.read_text())
    assert len(tasks) == 4  # 1-8, 9-16, 17-23, 30
    for argv in tasks:  # what a Worker runs
        subprocess.run(argv, check=True, env=env, timeout=60)
    frames = [f for r in _runs(log) for f in r["frames"]]
    assert sorted(frames) == list(range(1, 24)) + [30] and len(set(frames)) == len(frames)
    assert all(r["script"] == "render_frames.py" for r in _runs(log))
    assert sorted(p.name for p in (tmp_path / "out").iterdir())[:2] == ["frame_0001.png", "frame_0002.png"]


def _slurm_task(env, task_id, **kw):
    e = dict(env, SLURM_ARRAY_TASK_ID=str(task_id), **{k: str(v) for k, v in kw.items()})
    return subprocess.run(["bash", str(SLURM / "render_array.sbatch")], capture_output=True, text=True, env=e, timeout=60)


@pytest.mark.parametrize("mode", ["scene", "volume"])
def test_slurm_array_tasks_render_their_chunks(fake_blender, mode):
    exe, blend, log, env = fake_blender
    job = dict(BLEND=blend, FRAME_START=5, FRAME_END=19, CHUNK=10, MODE=mode)
    for task in (0, 1):
        res = _slurm_task(env, task, **job)
        assert res.returncode == 0, res.stderr
    runs = _runs(log)
    assert [r["frames"] for r in runs] == [list(range(5, 15)), list(range(15, 20))]
    assert runs[0]["argv"][:2] == ["-b", str(blend)]
    # relative output: next to the .blend, as Blender resolves //
    assert (blend.parent / "render" / "frame_0019.png").is_file()
    # a task past the end renders nothing; bad settings stop with a reason
    assert _slurm_task(env, 2, **job).returncode == 0 and len(_runs(log)) == 2
    assert runs[0].get("script") == ("render_frames.py" if mode == "volume" else None)
    bad = _slurm_task(env, 0, **dict(job, CHUNK=0))
    assert bad.returncode == 2 and "CHUNK must be a positive integer" in bad.stderr
    missing = _slurm_task(env, 0, FRAME_START=1, FRAME_END=3)
    assert missing.returncode != 0 and "BLEND" in missing.stderr


def test_slurm_submit_asks_for_one_task_per_chunk(fake_blender, tmp_path):
    _, blend, _, env = fake_blender
    sbatch = tmp_path / "bin" / "sbatch"
    sbatch.write_text(f"#!/bin/sh\necho \"$@\" > {tmp_path / 'sbatch.args'}\n")
    sbatch.chmod(0o755)
    res = subprocess.run(["bash", str(SLURM / "submit.sh")], capture_output=True, text=True, timeout=60,
                         env=dict(env, BLEND=str(blend), FRAME_START="1", FRAME_END="250", CHUNK="10"))
    assert res.returncode == 0, res.stderr
    args = (tmp_path / "sbatch.args").read_text().split()
    assert "--array=0-24" in args and args[-1].endswith("render_array.sbatch")
