// A small fake of the globals Flamenco gives a job-type script (author.Job, author.Task,
// author.Command, job.addTask, task.addCommand, print), to run compileJob under Node.
"use strict";
const fs = require("fs");
const vm = require("vm");
const path = require("path");

function makeAuthor() {
    return {
        Job(name, type, priority, settings) {
            return { name, type, priority, settings, created: new Date(0), tasks: [],
                     addTask(t) { this.tasks.push(t); } };
        },
        Task(name, type) {
            if (typeof name !== "string" || typeof type !== "string") throw new TypeError("Task(name, type)");
            return { name, type, commands: [], dependencies: [],
                     addCommand(c) { this.commands.push(c); },
                     addDependency(t) { this.dependencies.push(t); } };
        },
        Command(type, parameters) {
            if (typeof type !== "string" || typeof parameters !== "object") throw new TypeError("Command(type, params)");
            return { type, parameters };
        },
    };
}

// Load a job-type script as Flamenco does (a plain script, not a module) and return its
// JOB_TYPE and compileJob.
function loadJobType(file) {
    const printed = [];
    const ctx = vm.createContext({ author: makeAuthor(), path: path.posix, print: (...a) => printed.push(a.join(" ")) });
    vm.runInContext(fs.readFileSync(file, "utf8") + "\n;this.JOB_TYPE = JOB_TYPE; this.compileJob = compileJob;", ctx,
                    { filename: file });
    return { JOB_TYPE: ctx.JOB_TYPE, compileJob: ctx.compileJob, author: ctx.author, printed };
}

// The worker's blender-render command line: exe, exeArgs, argsBefore, blendfile, args.
function commandLine(cmd, variables) {
    const sub = (s) => String(s).replace(/{(\w+)}/g, (m, k) => (k in variables ? variables[k] : m));
    const p = cmd.parameters;
    const exeArgs = sub(p.exeArgs || "").split(/\s+/).filter((x) => x.length);
    return [sub(p.exe), ...exeArgs, ...(p.argsBefore || []).map(sub), sub(p.blendfile), ...(p.args || []).map(sub)];
}

module.exports = { loadJobType, commandLine };
