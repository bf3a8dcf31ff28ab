#!/usr/bin/env node
// Validate glTF files with the Khronos glTF-Validator; prints one JSON report per file:
// {"file": ..., "errors": n, "warnings": n, "infos": n, "hints": n, "messages": [...]}.
// Usage: node validate.js FILE.gltf|FILE.glb...
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

async function validate(file) {
    const full = path.resolve(file);
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(full)), {
        uri: path.basename(full),
        maxIssues: 0,
        externalResourceFunction: (uri) => new Promise((resolve, reject) => {
            fs.readFile(path.resolve(path.dirname(full), decodeURIComponent(uri)),
                        (err, data) => (err ? reject(err.toString()) : resolve(new Uint8Array(data))));
        }),
    });
    const issues = report.issues;
    return {file, validator: report.validatorVersion, errors: issues.numErrors, warnings: issues.numWarnings,
            infos: issues.numInfos, hints: issues.numHints, messages: issues.messages, info: report.info};
}

(async () => {
    const out = [];
    for (const file of process.argv.slice(2)) {
        out.push(await validate(file));
    }
    process.stdout.write(JSON.stringify(out) + "\n");
})().catch((err) => {
    process.stderr.write(String(err) + "\n");
    process.exit(1);
});
