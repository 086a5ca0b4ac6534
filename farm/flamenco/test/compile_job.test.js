// node --test farm/flamenco/test/compile_job.test.js  (also run by tests/test_farm.py)
"use strict";
const test = require("node:test");
const assert = require("node:assert");
const path = require("path");
const fs = require("fs");
const { loadJobType, commandLine } = require("../fake/fake_author.js");

const SCRIPT = path.join(__dirname, "..", "tetra_convexify_render.js");

function job(settings) {
    const jt = loadJobType(SCRIPT);
    const defaults = Object.fromEntries(jt.JOB_TYPE.settings.filter((s) => "default" in s).map((s) => [s.key, s.default]));
    const j = jt.author.Job("test", "tetra-convexify-render", 50, { ...defaults, ...settings });
    jt.compileJob(j);
    return j;
}

// Frames a task renders, read back from its command line the way Blender reads -f.
function framesOf(argv) {
    const f = argv[argv.indexOf("-f") + 1];
    const out = [];
    for (const part of f.split(",")) {
        const [a, b] = part.split("..").map(Number);
        for (let k = a; k <= (b === undefined ? a : b); k++) out.push(k);
    }
    return out;
}

const BASE = { blendfile: "/farm/shots/scene.blend", render_output_path: "/farm/out/frame_####" };

test("splits a range into chunks of blender -b scene.blend -f A..B", () => {
    const j = job({ ...BASE, frames: "1-25", chunk_size: 10, renderer: "scene" });
    assert.deepStrictEqual(j.tasks.map((t) => t.name), ["render-1-10", "render-11-20", "render-21-25"]);
    for (const t of j.tasks) {
        assert.strictEqual(t.type, "blender");
        assert.strictEqual(t.commands.length, 1);
        const argv = commandLine(t.commands[0], { blender: "blender", blenderArgs: "" });
        assert.deepStrictEqual(argv.slice(0, 3), ["blender", "-b", "/farm/shots/scene.blend"]);
        assert.ok(argv.indexOf("-o") < argv.indexOf("-f"), "output must be set before -f renders");
        assert.strictEqual(argv[argv.indexOf("-o") + 1], "/farm/out/frame_####");
    }
    const all = j.tasks.flatMap((t) => framesOf(commandLine(t.commands[0], { blender: "blender" })));
    assert.deepStrictEqual(all, Array.from({ length: 25 }, (_, i) => i + 1));
});

test("volume renderer: render_frames.py -- --frames A B per chunk", () => {
    const j = job({ ...BASE, frames: "4-9", chunk_size: 4, volume_script: "/farm/tetra/render_frames.py" });
    const argv = j.tasks.map((t) => commandLine(t.commands[0], { blender: "blender", blenderArgs: "" }));
    assert.deepStrictEqual(argv[0], ["blender", "-b", "/farm/shots/scene.blend", "-P", "/farm/tetra/render_frames.py", "--",
                                     "--frames", "4", "7", "--out", "/farm/out/frame_####.png"]);
    assert.deepStrictEqual(argv[1].slice(-4, -2), ["8", "9"]);
});

test("lists and gaps: every frame exactly once, chunks never span a gap", () => {
    const j = job({ ...BASE, frames: "1-3, 7, 9..12, 3", chunk_size: 3, renderer: "scene" });
    const chunks = j.tasks.map((t) => framesOf(commandLine(t.commands[0], {})));
    assert.deepStrictEqual(chunks, [[1, 2, 3], [7], [9, 10, 11], [12]]);
    for (const c of chunks) {
        assert.ok(c.length <= 3);
        c.forEach((f, i) => i && assert.strictEqual(f, c[i - 1] + 1));
    }
});

test("bad settings are refused with a reason", () => {
    assert.throws(() => job({ ...BASE, frames: "1-x" }), /cannot read "1-x"/);
    assert.throws(() => job({ ...BASE, frames: "9-3" }), /ends before it starts/);
    assert.throws(() => job({ ...BASE, frames: "1-5", chunk_size: 0 }), /chunk_size/);
    assert.throws(() => job({ render_output_path: "/o", frames: "1" }), /blendfile/);
    assert.throws(() => job({ ...BASE, frames: "1", renderer: "cycles" }), /renderer must be/);
});

test("writes the task list for the Python test", () => {
    const out = process.env.TETRA_FLAMENCO_DUMP;
    if (!out) return;
    const spec = JSON.parse(process.env.TETRA_FLAMENCO_JOB);
    const j = job(spec);
    fs.writeFileSync(out, JSON.stringify(j.tasks.map((t) => commandLine(t.commands[0], { blender: spec.blender_exe, blenderArgs: "" }))));
});
