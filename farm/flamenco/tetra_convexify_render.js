// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type: render a Blender scene with a Tetra Convexify volume frame-parallel.
// Install: copy this file into the Manager's `scripts/` folder and restart the Manager;
// submit from Blender with the Flamenco add-on (job type "Tetra Convexify Render").
//
// The frame range is split into chunks of at most `chunk_size` consecutive frames; each chunk
// is one task on a Worker: `blender -b scene.blend -P render_frames.py -- --frames A B --out
// OUTPUT` (renderer "volume": the volumes through Render Volume to Image) or
// `blender -b scene.blend -o OUTPUT -F FORMAT -f A..B` (renderer "scene": Blender's render).
// A packed series travels inside the .blend (Series data: "Pack into .blend"); a series with
// relative paths needs its step files next to the .blend on shared storage (or in the
// Shaman checkout), exactly as the .blend saw them.

const JOB_TYPE = {
    label: "Tetra Convexify Render",
    description: "Render the frames of a scene holding tetrahedral volumes, in chunks of frames",
    settings: [
        { key: "frames", type: "string", required: true,
          eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
          description: "Frames to render, e.g. '1-100', '1-10,20,30-40'" },
        { key: "chunk_size", type: "int32", default: 10,
          description: "Frames per task (one Blender start per task)" },
        { key: "render_output_path", type: "string", subtype: "file_path", editable: false,
          eval: "str(Path(abspath(C.scene.render.filepath or '//render/'), 'frame_######'))",
          description: "Output path; #### becomes the frame number" },
        { key: "format", type: "string", default: "PNG", visible: "web",
          description: "Blender image format (-F): PNG or OPEN_EXR" },
        { key: "renderer", type: "string", default: "volume", choices: ["volume", "scene"],
          description: "volume: Tetra Convexify's Render Volume to Image per frame (farm/render_frames.py); "
                     + "scene: Blender's own render (-f), with whatever the scene's render engine draws" },
        { key: "volume_script", type: "string", default: "{tetra_farm}/render_frames.py", visible: "web",
          description: "Path of farm/render_frames.py on the Workers (renderer 'volume')" },
        { key: "blender_cmd", type: "string", default: "{blender}", visible: "hidden" },
        { key: "blendfile", type: "string", required: true, visible: "web",
          description: "The .blend to render (saved with the series packed, or next to its step files)" },
    ]
};

// "1-10, 15, 20-30" -> sorted unique frame numbers; throws on anything else.
function parseFrames(spec) {
    const frames = new Set();
    for (const part of String(spec).split(",")) {
        const p = part.trim();
        if (p === "") continue;
        const m = /^(-?\d+)\s*(?:(?:-|\.\.)\s*(-?\d+))?$/.exec(p);
        if (!m) throw `frames: cannot read ${JSON.stringify(p)} (use e.g. "1-100" or "1,5,10-20")`;
        const a = parseInt(m[1], 10), b = m[2] === undefined ? a : parseInt(m[2], 10);
        if (b < a) throw `frames: range ${p} ends before it starts`;
        for (let f = a; f <= b; f++) frames.add(f);
    }
    if (frames.size === 0) throw "frames: no frame to render";
    return Array.from(frames).sort((x, y) => x - y);
}

// Consecutive runs of at most `size` frames: [[a, b], ...] (inclusive).
function chunkFrames(frames, size) {
    if (!(size >= 1)) throw `chunk_size must be at least 1, got ${size}`;
    const chunks = [];
    let a = frames[0], b = frames[0];
    for (let i = 1; i <= frames.length; i++) {
        const f = frames[i];
        if (i < frames.length && f === b + 1 && f - a < size) {
            b = f;
            continue;
        }
        chunks.push([a, b]);
        a = b = f;
    }
    return chunks;
}

function compileJob(job) {
    const settings = job.settings;
    if (settings.renderer !== "volume" && settings.renderer !== "scene") throw `renderer must be "volume" or "scene", got ${settings.renderer}`;
    if (!settings.blendfile) throw "no blendfile setting";
    if (!settings.render_output_path) throw "no render_output_path setting";
    const chunks = chunkFrames(parseFrames(settings.frames), settings.chunk_size);
    const output = settings.render_output_path;
    for (const [a, b] of chunks) {
        const name = a === b ? `render-${a}` : `render-${a}-${b}`;
        const task = author.Task(name, "blender");
        const args = settings.renderer === "scene"
            ? ["-o", output, "-F", settings.format || "PNG", "-f", a === b ? `${a}` : `${a}..${b}`]
            : ["-P", settings.volume_script, "--", "--frames", `${a}`, `${b}`,
               "--out", output + (settings.format === "OPEN_EXR" ? ".exr" : ".png")];
        task.addCommand(author.Command("blender-render", {
            exe: settings.blender_cmd || "{blender}",
            exeArgs: "{blenderArgs}",
            argsBefore: ["-b"],
            blendfile: settings.blendfile,
            args: args,
        }));
        job.addTask(task);
    }
    print(`Tetra Convexify: ${chunks.length} render task(s) for frames ${settings.frames}`);
}
